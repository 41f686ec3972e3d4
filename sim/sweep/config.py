"""Sweep TOML files: a ``[sweep]`` table with the same settings as ``pitl sweep``'s options.

Example::

    [sweep]
    scenario = "pitch_step"          # shipped name, or a path relative to this file
    orders = "1-8"                   # or [1, 2, 4]
    taus = "0.1:0.4:0.1"             # or [0.2, 0.3]
    duration_s = 10.0
    set = ["pilot.params.Kp=0.05"]
    tolerances = [0.1, 0.01, 0.001]

    [sweep.grid]
    "pilot.params.Kp" = [0.04, 0.08]
"""

from __future__ import annotations

import json
import tomllib
from pathlib import Path
from typing import Any

from pilots.errors import ConfigError

KEYS = {"scenario", "orders", "taus", "duration_s", "set", "tolerances", "grid"}


def _literal(value: Any) -> str:
    """A TOML literal for a grid value (strings quoted, booleans lower case)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (int, float)):
        return repr(value)
    if isinstance(value, str):
        return json.dumps(value)
    raise ConfigError(f"sweep file: grid value {value!r} must be a number, string or boolean")


def _list_text(value: Any, name: str) -> str:
    if isinstance(value, str):
        return value
    if isinstance(value, list) and all(isinstance(v, (int, float)) for v in value):
        return ",".join(repr(v) for v in value)
    raise ConfigError(f"sweep file: {name} must be a string like '1-8' or a list of numbers")


def load_sweep_file(path: str | Path) -> dict[str, Any] | None:
    """Settings from a TOML file's ``[sweep]`` table; None if it is not a sweep file.

    Parameters
    ----------
    path : str or Path
        The file; one that does not exist, does not end in ``.toml`` or has no
        ``[sweep]`` table is not a sweep file. A relative ``scenario`` path in it is
        taken relative to the file's folder when a file is there.

    Returns
    -------
    dict or None
        ``scenario``, ``orders`` / ``taus`` (option strings), ``grid`` (``key=v1,v2``
        strings), ``set``, ``duration``, ``tolerances`` (comma string); absent keys omitted.

    Raises
    ------
    ConfigError
        Unknown keys or badly typed values.
    """
    path = Path(path)
    if path.suffix != ".toml" or not path.is_file():
        return None
    try:
        data = tomllib.loads(path.read_text())
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{path}: not valid TOML ({exc})") from None
    table = data.get("sweep")
    if table is None:
        return None
    unknown = set(table) - KEYS
    if unknown:
        raise ConfigError(f"{path}: unknown [sweep] keys {sorted(unknown)} (known: {sorted(KEYS)})")
    out: dict[str, Any] = {}
    if "scenario" in table:
        scenario = str(table["scenario"])
        local = path.parent / scenario
        out["scenario"] = str(local) if local.is_file() else scenario
    for name in ("orders", "taus"):
        if name in table:
            out[name] = _list_text(table[name], name)
    if "tolerances" in table:
        out["tolerances"] = _list_text(table["tolerances"], "tolerances")
    if "duration_s" in table:
        out["duration"] = float(table["duration_s"])
    if "set" in table:
        if not isinstance(table["set"], list) or not all(isinstance(s, str) for s in table["set"]):
            raise ConfigError(f"{path}: [sweep] set must be a list of 'key=value' strings")
        out["set"] = list(table["set"])
    if "grid" in table:
        grid = table["grid"]
        if not isinstance(grid, dict):
            raise ConfigError(f"{path}: [sweep.grid] must be a table of key = [values]")
        out["grid"] = [
            f"{k}=" + ",".join(_literal(v) for v in (vals if isinstance(vals, list) else [vals]))
            for k, vals in grid.items()
        ]
    return out
