"""Scenario files (TOML) in this folder, their schema and loader.

A scenario names an aircraft and trim point, a task (``pitch`` tracking of a command,
or a ``glide_path`` ILS approach), the pilot and its delay, the rates and the
duration. Unknown keys and wrong types are errors naming the key and the file.
Overrides (``--set key=value``) use dotted key paths and TOML values.
"""

from __future__ import annotations

import copy
import tomllib
from importlib import resources
from pathlib import Path
from typing import Any, Iterable, Mapping

from . import commands
from .schema import ConfigError, Field, MapOf, load_toml, number, string, validate

TURBULENCE_TYPES = ("none", "milspec", "tustin")

DELAY_SCHEMA = {
    "kind": string("exact", ("exact", "pade", "none")),
    "order": Field((int,), None),
    "tau": number(0.3),
    "method": string("foh", ("foh", "zoh", "tustin")),
}
PILOT_SCHEMA = {
    "kind": string(""),  # empty: the aircraft's default pilot
    "params": MapOf(Field((float, int, str)), {}),
    "delay": DELAY_SCHEMA,
}
TOP_SCHEMA = {
    "name": string(""), "description": string(""),
    "aircraft": string("c172p"), "trim": string(""),
    "trim_overrides": {"altitude_ft": number(None), "speed_kts": number(None), "flaps": number(None),
                       "gear": number(None), "gamma_deg": number(None)},
    "duration_s": number(20.0), "rate_hz": number(120.0),
    "pilot_divisor": Field((int,), 1), "seed": Field((int,), 0),
    "task": Field((dict,)),  # checked by its own type's schema below
    "pilot": PILOT_SCHEMA,
    # JSBSim's MIL-F-8785C turbulence (Dryden form "milspec", or its Tustin discretisation),
    # seeded with the top-level ``seed``; severity 0-7, wind at 20 ft AGL in kt
    "turbulence": {"type": string("none", TURBULENCE_TYPES), "severity": Field((int,), 3),
                   "wind_20ft_kts": number(15.0)},
}
GLIDE_PATH_SCHEMA = {
    "type": string(),
    "runway": {"lat_deg": number(), "lon_deg": number(), "elevation_ft": number(),
               "heading_deg": number(), "length_ft": number(10000.0), "width_ft": number(150.0)},
    "glide_slope_deg": number(3.0),
    "aim_point_ft": number(1000.0),
    "start_distance_nmi": number(5.0),
    "start_offset_ft": number(0.0),  # start this far above (+) or below (-) the beam
    "end_agl_ft": number(100.0),
    "decision_height_ft": number(200.0),
    "max_dev_below_dh_ft": number(75.0),
    "outer_pilot": {"kind": string("P-TD"), "params": MapOf(Field((float, int, str)), {}),
                    "ki": number(0.0), "delay": DELAY_SCHEMA},
    "autothrottle": {"enabled": Field((bool,), True), "kp": number(0.05), "ki": number(0.01)},
    "wings_leveller": Field((bool,), True),
}
PITCH_SCHEMA = {"type": string(), "command": Field((dict,)), "wings_leveller": Field((bool,), True)}
TASK_TYPES = ("pitch", "glide_path")


def folder() -> Path:
    """The folder holding the shipped scenario files."""
    return Path(str(resources.files(__name__)))


def names() -> list[str]:
    """Names of the shipped scenarios."""
    return sorted(p.stem for p in folder().glob("*.toml"))


def resolve(path_or_name: str | Path) -> Path:
    """A scenario path: an existing file, or the name of a shipped scenario."""
    path = Path(path_or_name)
    if path.is_file():
        return path
    shipped = folder() / (path.stem + ".toml")
    if path.suffix in ("", ".toml") and shipped.is_file() and not path.exists():
        return shipped
    raise ConfigError(f"scenario {str(path_or_name)!r} not found (a .toml file or one of: "
                      f"{', '.join(names())})")


def parse_override(text: str) -> tuple[list[str], Any]:
    """``"a.b=value"`` -> (["a", "b"], value) with TOML typing (bare words are strings)."""
    key, sep, raw = text.partition("=")
    if not sep or not key.strip():
        raise ConfigError(f"override {text!r} must look like key=value (e.g. pilot.params.Kp=0.05)")
    try:
        value = tomllib.loads(f"v = {raw.strip()}")["v"]
    except tomllib.TOMLDecodeError:
        value = raw.strip()
    return [k.strip() for k in key.split(".")], value


def apply_overrides(data: dict, overrides: Iterable[str]) -> dict:
    """Copy of ``data`` with each dotted ``key=value`` override set."""
    data = copy.deepcopy(data)
    for text in overrides:
        keys, value = parse_override(text)
        node = data
        for k in keys[:-1]:
            node = node.setdefault(k, {})
            if not isinstance(node, dict):
                raise ConfigError(f"override {text!r}: {k!r} is not a table")
        node[keys[-1]] = value
    return data


def _between(lo: float | None, hi: float | None, lo_open: bool = False, allowed: str = ""):
    """A range rule: (test, description) for lo <(=) v <= hi."""
    def test(v: float) -> bool:
        return ((lo is None or (v > lo if lo_open else v >= lo)) and (hi is None or v <= hi))
    if allowed:
        return test, allowed
    if hi is None:
        return test, f"{'>' if lo_open else '>='} {lo:g}"
    return test, f"in {'(' if lo_open else '['}{lo:g}, {hi:g}]"


POSITIVE = _between(0, None, lo_open=True)
NON_NEGATIVE = _between(0, None)
RANGES = {
    "duration_s": POSITIVE, "rate_hz": POSITIVE, "pilot_divisor": _between(1, None, allowed="an integer >= 1"),
    "turbulence.severity": _between(0, 7, allowed="an integer in 0..7"), "turbulence.wind_20ft_kts": NON_NEGATIVE,
    "trim_overrides.speed_kts": POSITIVE, "trim_overrides.flaps": _between(0, 1),
    "trim_overrides.gear": _between(0, 1), "pilot.delay.tau": POSITIVE,
    "task.command.start_s": NON_NEGATIVE, "task.command.width_s": POSITIVE,
    "task.command.frequency_hz": POSITIVE, "task.command.max_deg": NON_NEGATIVE,
    "task.command.n_sines": _between(1, None), "task.command.w_min_rad_s": POSITIVE,
    "task.command.w_max_rad_s": POSITIVE, "task.command.cutoff_rad_s": NON_NEGATIVE,
    "task.command.base_period_s": POSITIVE,
    "task.runway.lat_deg": _between(-90, 90), "task.runway.lon_deg": _between(-180, 180),
    "task.runway.heading_deg": _between(0, 360), "task.runway.length_ft": POSITIVE,
    "task.runway.width_ft": POSITIVE, "task.glide_slope_deg": _between(0, 10, lo_open=True),
    "task.aim_point_ft": NON_NEGATIVE, "task.start_distance_nmi": POSITIVE,
    "task.decision_height_ft": NON_NEGATIVE, "task.max_dev_below_dh_ft": POSITIVE,
    "task.outer_pilot.ki": NON_NEGATIVE, "task.outer_pilot.delay.tau": POSITIVE,
    "task.autothrottle.kp": NON_NEGATIVE, "task.autothrottle.ki": NON_NEGATIVE,
}
"""Allowed ranges of numeric keys (checked when the key is present)."""


def _check_ranges(config: Mapping[str, Any], source: str) -> None:
    for path, (test, allowed) in RANGES.items():
        node: Any = config
        for key in path.split("."):
            node = node.get(key) if isinstance(node, Mapping) else None
        if node is not None and not test(node):
            raise ConfigError(f"{source}: {path!r} must be {allowed}, got {node!r}")


def validate_config(data: Mapping[str, Any], source: str) -> dict:
    """Validate a whole scenario mapping (top level, task and command)."""
    config = validate(data, TOP_SCHEMA, source)
    task = config["task"]
    kind = task.get("type")
    if kind not in TASK_TYPES:
        raise ConfigError(f"{source}: 'task.type' must be one of {', '.join(map(repr, TASK_TYPES))}, "
                          f"got {kind!r}")
    if kind == "pitch":
        task = validate(task, PITCH_SCHEMA, source, "task.")
        ctype = task["command"].get("type")
        if ctype not in commands.SCHEMAS:
            raise ConfigError(f"{source}: 'task.command.type' must be one of "
                              f"{', '.join(map(repr, commands.SCHEMAS))}, got {ctype!r}")
        task["command"] = validate(task["command"], commands.SCHEMAS[ctype], source, "task.command.")
    else:
        task = validate(task, GLIDE_PATH_SCHEMA, source, "task.")
    config["task"] = task
    _check_ranges(config, source)
    return config


def load(path_or_name: str | Path, overrides: Iterable[str] = ()) -> dict:
    """Load, override and validate a scenario; returns the full config (defaults filled)."""
    path = resolve(path_or_name)
    data = apply_overrides(load_toml(path), overrides)
    config = validate_config(data, str(path))
    if not config["name"]:
        config["name"] = path.stem
    return config


__all__ = ["ConfigError", "apply_overrides", "folder", "load", "names", "parse_override",
           "resolve", "validate_config"]
