"""The spellings every ``pitl`` subcommand shares: one argparse ``type=`` per kind of value.

* polynomials (``--num``/``--den``): ``--den 0.4 1`` or ``--den 0.4,1``, highest power
  first (:func:`coefficients`); other lists (``--tolerances``, ``--rates``, ``--methods``)
  the same way (:func:`add_list_argument`);
* Padé orders (``--orders``): ``1-8``, ``1,2,4`` or ``1-3,8``
  (:func:`sim.sweep.grid.parse_orders`);
* delays in s (``--taus``): ``0.1:0.5:0.05`` (stop included) or ``0.2,0.3``
  (:func:`sim.sweep.grid.parse_taus`); one delay (``hq --tau``) in pitl's stated range
  (:func:`delay_s`);
* delay models (``--delay``, ``--compare``): ``exact``, ``none``, ``pade:N``, and comma
  lists of them (:meth:`pilots.DelaySpec.parse`, :func:`sim.studies.compare.parse_variants`);
* overrides (``--set``, ``--param``, ``identify --fix``): ``key.sub=VALUE``, VALUE a TOML
  literal (bare words are strings), repeatable (:func:`scenarios.parse_override`);
* sweep grid keys (``sweep --grid``): ``key=V1,V2`` or ``key=START:STOP:STEP``
  (:func:`sim.sweep.grid.parse_grid`);
* review selectors and viewer addresses (``--select``, ``--url``)
  (:func:`sim.review.recording.parse_selectors`, :func:`sim.review.recording.check_viewer_url`);
* live streams (``--live``): ``spawn``, ``connect[:URL]``, ``serve[:PORT]``, ``none``
  (:func:`sim.realtime.live.parse_live`); where a server listens (``--bind``)
  (:func:`sim.review.viewer_address.parse_bind`); input devices (``fly --input``)
  (:func:`sim.realtime.devices.parse_device`).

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

from pilots import MAX_DELAY_S, MIN_DELAY_S, check_range
from pilots.errors import PitlError

T = TypeVar("T")

_FLAG_PREFIX = re.compile(r"^--[\w-]+:?\s+")


def _library(parse: Callable[[Any], T], text: Any) -> T:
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


def tolerances_deg(text: str) -> list[float]:
    """One ``--tolerances`` word -> max|Δθ| tolerances in deg (each > 0).

    Parameters
    ----------
    text : str
        One command-line word: numbers separated by commas or spaces.

    Returns
    -------
    list of float
    """
    return number_list(
        text, "tolerance", "give tolerances in deg, e.g. --tolerances 0.01 0.001 or 0.01,0.001", positive=True
    )


def rates_hz(text: str) -> list[float]:
    """One ``--rates`` word -> JSBSim rates in Hz (each > 0; the scenario's range judges them further).

    Parameters
    ----------
    text : str
        One command-line word: numbers separated by commas or spaces.

    Returns
    -------
    list of float
    """
    return number_list(text, "rate", "give rates in Hz, e.g. --rates 60 120 or --rates 60,120", positive=True)


class _Concatenate(argparse.Action):
    """Store the words' lists as one list (``nargs="+"`` with a list-valued ``type``)."""

    def __call__(self, parser, namespace, values, option_string=None) -> None:  # type: ignore[override]
        setattr(namespace, self.dest, [v for word in values for v in word])


def hold_methods(text: str) -> list[str]:
    """One ``--methods`` word (``foh,zoh`` or ``foh zoh``), checked by :func:`sim.studies.convergence_settings.check_methods`.

    Parameters
    ----------
    text : str

    Returns
    -------
    list of str
        The methods, repeats dropped.
    """
    from sim.studies.convergence_settings import check_methods

    return _library(check_methods, text.replace(",", " ").split())


def add_list_argument(
    parser: argparse.ArgumentParser,
    flag: str,
    parse: Callable[[str], list[Any]],
    help: str,
    **kwargs: Any,
) -> None:
    """``FLAG X [X ...]``: a list as words or comma lists (``0.4 1``, ``0.4,1``, mixed), one list.

    Parameters
    ----------
    parser : argparse.ArgumentParser
    flag : str
    parse : callable
        One word -> its items (:func:`coefficients`, :func:`tolerances_deg`, :func:`rates_hz`,
        :func:`hold_methods`).
    help : str
    **kwargs
        Passed on to ``add_argument`` (``default``, ``required``, ``metavar``).
    """
    parser.add_argument(flag, nargs="+", type=parse, action=_Concatenate, help=help, **kwargs)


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
        add_list_argument(
            parser,
            flag,
            coefficients,
            f"{name} coefficients of {what}, highest power first, spaces or commas (e.g. {example})",
            required=required,
            metavar="C",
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


DELAY_RANGE = f"{MIN_DELAY_S:g} to {MAX_DELAY_S:g} s"
"""The delays pitl takes (:data:`pilots.MIN_DELAY_S`, :data:`pilots.MAX_DELAY_S`), for the help."""


def delay_s(text: str) -> float:
    """One delay τ in s, inside pitl's stated range (:func:`pilots.check_range`).

    Parameters
    ----------
    text : str

    Returns
    -------
    float

    Raises
    ------
    argparse.ArgumentTypeError
        Not a number, or outside [:data:`pilots.MIN_DELAY_S`, :data:`pilots.MAX_DELAY_S`] (NaN too).
    """
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"{text!r} is not a number; give a delay in s ({DELAY_RANGE})"
        ) from None
    return _library(lambda v: check_range(v, "the delay", MIN_DELAY_S, MAX_DELAY_S, " s"), value)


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


def parameter_values(items: Sequence[str]) -> dict[str, object]:
    """``NAME=VALUE`` items (checked by :func:`override`) -> {NAME: VALUE}.

    Integers become floats: pilot parameters are gains and times.

    Parameters
    ----------
    items : sequence of str
        ``--param`` or ``--fix`` items, e.g. ``Kp=0.04``, ``element=rate``.

    Returns
    -------
    dict
        A dotted key stays dotted (``a.b=1`` -> ``{"a.b": 1.0}``).
    """
    from scenarios import parse_override

    out: dict[str, object] = {}
    for item in items:
        keys, value = parse_override(item)
        number = isinstance(value, int) and not isinstance(value, bool)
        out[".".join(keys)] = float(value) if number else value
    return out


# -- grids, selectors, viewers, live streams, devices ----------------------------------------
def grid_item(text: str) -> str:
    """``key=V1,V2`` or ``key=START:STOP:STEP``, checked by :func:`sim.sweep.grid.parse_grid`.

    Parameters
    ----------
    text : str

    Returns
    -------
    str
        ``text`` (the sweep parses its items together: a key given twice, the product's size).
    """
    from sim.sweep.grid import parse_grid

    _library(lambda t: parse_grid([t]), text)
    return text


def selector(text: str) -> str:
    """``key=VALUE[,VALUE...]`` of ``review --select``, checked by :func:`sim.review.recording.parse_selectors`.

    Parameters
    ----------
    text : str

    Returns
    -------
    str
        ``text`` (the review parses its selectors with the aliases of what it reads).
    """
    from sim.review.recording import parse_selectors

    _library(lambda t: parse_selectors([t]), text)
    return text


def viewer_url(text: str) -> str:
    """A Rerun viewer's address (``review --url``), checked by :func:`sim.review.recording.check_viewer_url`.

    Parameters
    ----------
    text : str

    Returns
    -------
    str
    """
    from sim.review.recording import check_viewer_url

    return _library(lambda t: check_viewer_url(t, "--url"), text)


def bind_address(text: str) -> str:
    """An IP address a server listens on (``--bind``), checked by :func:`sim.review.viewer_address.parse_bind`.

    Parameters
    ----------
    text : str

    Returns
    -------
    str
        The address in its canonical form.
    """
    from sim.review.viewer_address import parse_bind

    return _library(parse_bind, text)


def add_bind_argument(parser: argparse.ArgumentParser, what: str) -> None:
    """``--bind ADDR``: where ``what`` listens (default 127.0.0.1, this machine only).

    Parameters
    ----------
    parser : argparse.ArgumentParser
    what : str
        The options whose servers it applies to, for the help.
    """
    parser.add_argument(
        "--bind",
        type=bind_address,
        metavar="ADDR",
        help=f"IP address the viewer or server of {what} listens on (default 127.0.0.1: this "
        "machine only; 0.0.0.0 or :: opens it to the network)",
    )


def live_mode(text: str) -> str:
    """``spawn``, ``connect[:URL]``, ``serve[:PORT]`` or ``none``, checked by :func:`sim.realtime.live.parse_live`.

    Parameters
    ----------
    text : str

    Returns
    -------
    str
        ``text`` (:func:`sim.realtime.live.open_stream` opens it).
    """
    if text == "none":  # the default, always valid: no need to import sim.realtime.live (~80 ms)
        return text
    from sim.realtime.live import parse_live

    _library(parse_live, text)
    return text


def input_device(text: str) -> str:
    """``joystick[:N]``, ``gamepad[:N]``, ``keyboard`` or ``replay:FILE``, checked by :func:`sim.realtime.devices.parse_device`.

    Parameters
    ----------
    text : str

    Returns
    -------
    str
        ``text`` (the device is looked for when the run starts).
    """
    from sim.realtime.devices import parse_device

    _library(parse_device, text)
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
