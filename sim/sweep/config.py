"""Sweep TOML files: a ``[sweep]`` table with the same settings as ``pitl sweep``'s options.

Example::

    [sweep]
    scenario = "pitch_step"          # shipped name, or a path relative to this file
    channel = "pitch"                # the channel swept (--channel); optional
    orders = "1-8"                   # or [1, 2, 4]
    taus = "0.1:0.4:0.1"             # or [0.2, 0.3]
    duration_s = 10.0
    set = ["pilot.params.Kp=0.05"]
    tolerances = [0.1, 0.01, 0.001]

    [sweep.grid]
    "pilot.params.Kp" = [0.04, 0.08]

The file is read as a scenario file is (:func:`scenarios.user_files.load_toml`: bounded,
UTF-8) and checked against :data:`SCHEMA` by the scenarios' own validator
(:func:`scenarios.schema.validate`), then each list's items and each range as the option
they stand for: every error is one :class:`~pilots.errors.ConfigError` naming the file and
the key.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from pathlib import Path
from typing import Any, TypeVar

from pilots.errors import ConfigError
from scenarios.schema import Field, number, shown, string, validate
from scenarios.user_files import check_items, is_finite_number, load_toml
from sim.sweep.grid import parse_grid, parse_orders, parse_taus

A = TypeVar("A")
T = TypeVar("T")

_NUMBERS_OR_TEXT = Field((str, list), None)
SWEEP_SCHEMA = {
    "scenario": string(None),
    "channel": string(None),
    "orders": _NUMBERS_OR_TEXT,
    "taus": _NUMBERS_OR_TEXT,
    "duration_s": number(None),
    "set": Field((list,), None),
    "tolerances": _NUMBERS_OR_TEXT,
    "grid": Field((dict,), None),  # key -> a value or a list of them, each checked by _literal
}
"""What the ``[sweep]`` table may hold (:mod:`scenarios.schema`); every key is optional."""

SCHEMA = {"sweep": SWEEP_SCHEMA}
"""A sweep file: the ``[sweep]`` table and nothing else."""

KEYS = set(SWEEP_SCHEMA)


def _list_text(source: str, key: str, value: str | list[Any], item: Callable[[Any], bool], what: str) -> str:
    """A string as given, or a list's items (each checked) as the option's comma list."""
    if isinstance(value, str):
        return value
    return ",".join(repr(v) for v in check_items(value, item, what, source, f"sweep.{key}"))


def _as_option(source: str, key: str, parse: Callable[[A], T], value: A) -> T:
    """``parse(value)``, its error naming the file and the key instead of the option."""
    try:
        return parse(value)
    except ConfigError as exc:
        raise ConfigError(f"{source}: 'sweep.{key}': {str(exc).removeprefix(f'--{key}: ')}") from None


def _literal(source: str, key: str, value: Any) -> str:
    """A TOML literal for a grid value (strings quoted, booleans lower case)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (int, float)):
        return repr(value)
    if isinstance(value, str):
        return json.dumps(value)
    raise ConfigError(
        f"{source}: 'sweep.grid.{key}' values must be numbers, strings or booleans, got {shown(value)}"
    )


def _grid(source: str, grid: dict[str, Any]) -> list[str]:
    """``[sweep.grid]`` as ``--grid`` items, checked as ``--grid`` checks them."""
    items = [
        f"{k}=" + ",".join(_literal(source, k, v) for v in (vals if isinstance(vals, list) else [vals]))
        for k, vals in grid.items()
    ]
    _as_option(source, "grid", parse_grid, items)
    return items


def load_sweep_file(path: str | Path) -> dict[str, Any] | None:
    """Settings from a TOML file's ``[sweep]`` table; None if it is not a sweep file.

    Parameters
    ----------
    path : str or Path
        The file; one that does not exist, does not end in ``.toml`` or has no ``sweep``
        key is not a sweep file. A relative ``scenario`` path in it is taken relative to
        the file's folder when a file is there.

    Returns
    -------
    dict or None
        ``scenario``, ``channel``, ``orders`` (list of int), ``taus`` (list of float), ``grid``
        (``key=v1,v2`` strings), ``set``, ``duration``, ``tolerances`` (comma string);
        absent keys omitted.

    Raises
    ------
    ConfigError
        The file is not UTF-8 TOML (see :func:`~scenarios.user_files.load_toml`), has keys
        other than ``[sweep]``'s, or a value of the wrong type or out of range; the message
        names the file and the key.
    """
    path = Path(path)
    if path.suffix != ".toml" or not path.is_file():
        return None
    data = load_toml(path)
    if "sweep" not in data:
        return None
    source = str(path)
    if not isinstance(data["sweep"], dict):
        raise ConfigError(f"{source}: 'sweep' must be a table ([sweep]), got {shown(data['sweep'])}")
    table = validate(data, SCHEMA, source)["sweep"]
    out: dict[str, Any] = {}
    if "channel" in table:
        out["channel"] = table["channel"]
    if "scenario" in table:
        local = path.parent / table["scenario"]
        out["scenario"] = str(local) if local.is_file() else table["scenario"]
    integer = "an integer"
    for key, parse, ok, what in (
        ("orders", parse_orders, lambda v: isinstance(v, int) and not isinstance(v, bool), integer),
        ("taus", parse_taus, is_finite_number, "a finite number"),
    ):
        if key in table:
            out[key] = _as_option(source, key, parse, _list_text(source, key, table[key], ok, what))
    if "tolerances" in table:
        number = "a finite number"
        out["tolerances"] = _list_text(source, "tolerances", table["tolerances"], is_finite_number, number)
    if "duration_s" in table:
        duration = table["duration_s"]
        if not (math.isfinite(duration) and duration > 0):
            raise ConfigError(f"{source}: 'sweep.duration_s' must be a number > 0 (s), got {duration!r}")
        out["duration"] = duration
    if "set" in table:
        out["set"] = check_items(
            table["set"], lambda s: isinstance(s, str), "a 'key=value' string", source, "sweep.set"
        )
    if "grid" in table:
        out["grid"] = _grid(source, table["grid"])
    return out
