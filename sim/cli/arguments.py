"""The spellings every ``pitl`` subcommand shares: one argparse ``type=`` per kind of value.

* polynomials (``--num``/``--den``): ``--den 0.4 1`` or ``--den 0.4,1``, highest power
  first (:func:`coefficients`);
* Padé orders (``--orders``): ``1-8``, ``1,2,4`` or ``1-3,8``
  (:func:`sim.sweep.grid.parse_orders`);
* delays in s (``--taus``): ``0.1:0.5:0.05`` (stop included) or ``0.2,0.3``
  (:func:`sim.sweep.grid.parse_taus`);
* delay models (``--delay``, ``--compare``): ``exact``, ``none``, ``pade:N``, and comma
  lists of them (:meth:`pilots.DelaySpec.parse`, :func:`sim.studies.compare.parse_variants`);
* overrides (``--set``, ``--param``): ``key.sub=VALUE``, VALUE a TOML literal (bare words
  are strings), repeatable (:func:`scenarios.parse_override`).

The ``type=`` functions only check and convert; the parsers they wrap are the library's
(one implementation each). A bad value is reported by argparse as one line naming the
flag, what is allowed and the value given (exit code 2).
"""

from __future__ import annotations

import argparse
import math
import re
from collections.abc import Callable, Sequence
from typing import Any, TypeVar

from pilots.errors import PitlError

T = TypeVar("T")

_FLAG_PREFIX = re.compile(r"^--[\w-]+:?\s+")


def _library(parse: Callable[[str], T], text: str) -> T:
    """``parse(text)``; its PitlError becomes an argparse error (argparse names the flag)."""
    try:
        return parse(text)
    except PitlError as exc:
        # argparse puts "argument --flag:" in front; drop the library's own "--flag:"
        raise argparse.ArgumentTypeError(_FLAG_PREFIX.sub("", str(exc), count=1)) from None


# -- lists of numbers ----------------------------------------------------------------------
def number_list(text: str, noun: str, example: str, positive: bool = False) -> list[float]:
    """One command-line word of numbers separated by commas or spaces -> floats.

    Parameters
    ----------
    text : str
        The word.
    noun : str
        What one number is, for the messages (``"coefficient"``, ``"frequency"``).
    example : str
        A hint that ends every message (``"e.g. --den 0.4 1 or --den 0.4,1"``).
    positive : bool
        Only numbers > 0 are allowed.

    Raises
    ------
    argparse.ArgumentTypeError
        A part that is not a finite number (> 0 if ``positive``), or a word without numbers.
    """
    values = []
    for part in (p for p in text.replace(",", " ").split() if p):
        try:
            value = float(part)
        except ValueError:
            value = math.nan
        if not (math.isfinite(value) and (value > 0 or not positive)):
            kind = f"a {noun} > 0" if positive else "a finite number"
            raise argparse.ArgumentTypeError(f"{part!r} is not {kind}; {example}")
        values.append(value)
    if not values:
        raise argparse.ArgumentTypeError(f"no {noun} in {text!r}; {example}")
    return values


def coefficients(text: str) -> list[float]:
    """One ``--num``/``--den`` word -> its numbers: ``"0.4,1"`` -> [0.4, 1.0], ``"1"`` -> [1.0].

    Parameters
    ----------
    text : str
        One command-line word: numbers separated by commas or spaces.

    Returns
    -------
    list of float

    Raises
    ------
    argparse.ArgumentTypeError
        A part that is not a finite number, or a word without numbers.
    """
    return number_list(
        text, "coefficient", "give coefficients highest power first, e.g. --den 0.4 1 or --den 0.4,1"
    )


class _Concatenate(argparse.Action):
    """Store the words' lists as one list (``nargs="+"`` with a list-valued ``type``)."""

    def __call__(self, parser, namespace, values, option_string=None) -> None:  # type: ignore[override]
        setattr(namespace, self.dest, [v for word in values for v in word])


def add_plant_arguments(parser: argparse.ArgumentParser, *, required: bool = False, what: str = "G") -> None:
    """``--num C [C ...]`` and ``--den C [C ...]``: a transfer function, highest power first.

    Parameters
    ----------
    parser : argparse.ArgumentParser
    required : bool
        Whether both are required (else both default to None).
    what : str
        How the help names the transfer function.
    """
    for flag, example, name in (("--num", "10", "numerator"), ("--den", "0.4 1 or 0.4,1", "denominator")):
        parser.add_argument(
            flag,
            nargs="+",
            type=coefficients,
            action=_Concatenate,
            required=required,
            metavar="C",
            help=f"{name} coefficients of {what}, highest power first, spaces or commas (e.g. {example})",
        )


# -- Padé orders, delays ---------------------------------------------------------------------
def pade_orders(text: str) -> list[int]:
    """``"1-8"``, ``"1,2,4"`` or ``"1-3,8"`` -> sorted unique orders (:func:`sim.sweep.grid.parse_orders`).

    Parameters
    ----------
    text : str

    Returns
    -------
    list of int
    """
    from sim.sweep.grid import parse_orders

    return _library(parse_orders, text)


def add_orders_argument(parser: argparse.ArgumentParser, default: Sequence[int] | None = None) -> None:
    """``--orders``: Padé orders as ranges and lists (``1-8``, ``1,2,4``), parsed by :func:`pade_orders`.

    Parameters
    ----------
    parser : argparse.ArgumentParser
    default : sequence of int, optional
        The orders when the flag is not given (None: not given is None).
    """
    shown = "" if default is None else f" (default {','.join(map(str, default))})"
    parser.add_argument(
        "--orders",
        type=pade_orders,
        default=None if default is None else list(default),
        metavar="ORDERS",
        help=f"Padé orders: a range 1-8, a list 1,2,4 or both 1-3,8{shown}",
    )


def delays_s(text: str) -> list[float]:
    """``"0.1:0.5:0.05"`` or ``"0.2,0.3"`` -> delays in s (:func:`sim.sweep.grid.parse_taus`).

    Parameters
    ----------
    text : str

    Returns
    -------
    list of float
    """
    from sim.sweep.grid import parse_taus

    return _library(parse_taus, text)


def delay(text: str) -> str:
    """``exact``, ``none`` or ``pade:N``, checked by :meth:`pilots.DelaySpec.parse`.

    Parameters
    ----------
    text : str

    Returns
    -------
    str
        The delay's label (``pade:04`` -> ``pade:4``): the delay τ and the discretisation
        come from the scenario, which parses it again with its own.
    """
    from pilots import DelaySpec

    default = DelaySpec()
    return _library(lambda t: DelaySpec.parse(t, default.tau, default.method).label, text)


def delay_list(text: str) -> str:
    """``exact,pade:1,pade:4``, checked by :func:`sim.studies.compare.parse_variants`.

    Parameters
    ----------
    text : str

    Returns
    -------
    str
        ``text`` (parsed again with the scenario's delay τ).
    """
    from pilots import DelaySpec
    from sim.studies.compare import parse_variants

    default = DelaySpec()
    _library(lambda t: parse_variants(t, default.tau, default.method), text)
    return text


# -- key=value overrides -------------------------------------------------------------------
def override(text: str) -> str:
    """``key.sub=VALUE``, checked by :func:`scenarios.parse_override`.

    Parameters
    ----------
    text : str

    Returns
    -------
    str
        ``text`` (the scenario loader applies it).
    """
    from scenarios import parse_override

    _library(parse_override, text)
    return text


def add_override_argument(
    parser: argparse.ArgumentParser,
    flag: str = "--set",
    help: str = "override a scenario key, e.g. pilot.params.Kp=0.05 (repeatable)",
    **kwargs: Any,
) -> None:
    """A repeatable ``KEY=VALUE`` option (default ``--set``), each item checked by :func:`override`.

    Parameters
    ----------
    parser : argparse.ArgumentParser
    flag : str
    help : str
    **kwargs
        Passed on to ``add_argument``.
    """
    parser.add_argument(
        flag, action="append", default=[], type=override, metavar="KEY=VALUE", help=help, **kwargs
    )
