"""Scenario files (TOML) in this folder, their schema and loader.

A scenario names an aircraft and trim point, a task (``pitch`` tracking of a command,
or a ``glide_path`` ILS approach), the pilot and its delay, the rates and the
duration. Unknown keys and wrong types are errors naming the key and the file.
Overrides (``--set key=value``) use dotted key paths and TOML values.

Every numeric key has one stated range (:data:`RANGES`; the pilot parameters have
theirs in :data:`pilots.models.PARAM_RANGES`), checked with the cross-key rules (the
pilot step fits in the run) before anything is allocated or flown. The scenario
``name`` becomes a file name and must be a plain one (:func:`check_name`). All
errors are :class:`pilots.errors.ConfigError`.
"""

from __future__ import annotations

import copy
import tomllib
from collections.abc import Iterable, Mapping
from importlib import resources
from pathlib import Path
from typing import Any

from pilots import MAX_DELAY_S, MAX_PADE_ORDER, MIN_DELAY_S
from pilots.errors import ConfigError

from . import commands
from .schema import Field, MapOf, number, shown, string, validate
from .user_files import load_toml

TURBULENCE_TYPES = ("none", "milspec", "tustin")

DELAY_SCHEMA = {
    "kind": string("exact", ("exact", "pade", "none")),
    "order": Field((int,), None),
    "tau": number(0.3),
    "method": string("foh", ("foh", "zoh", "tustin")),
}
REMNANT_SCHEMA = {
    # exactly one of the two sizes: the remnant's power relative to the pilot's output
    # power, or its RMS in the pilot's output units; shaped by 1/(Tn s + 1), seeded by the
    # scenario's top-level ``seed``
    "ratio": number(None),
    "rms": number(None),
    "Tn": number(0.1),
}
HUMAN_INPUT_SCHEMA = {
    # a person's stick (``pilot.kind = "human"``): joystick[:N], gamepad[:N], keyboard or
    # replay:FILE (a CSV with columns time,stick); the stick (-1..1, + nose up) after dead
    # zone and gain is the elevator command about trim
    "device": string("joystick"),
    "axis": Field((int,), 1),
    "invert": Field((bool,), False),
    "deadzone": number(0.05),
    "stick_gain": number(1.0),
}
PILOT_SCHEMA = {
    "kind": string(""),  # empty: the aircraft's default pilot
    "params": MapOf(Field((float, int, str)), {}),
    "delay": DELAY_SCHEMA,
    # optional tables: absent from the canonical config (and the run id) unless given
    "remnant": Field((dict,), None),
    "input": Field((dict,), None),
}
TOP_SCHEMA = {
    "name": string(""),
    "description": string(""),
    "aircraft": string("c172p"),
    "trim": string(""),
    "trim_overrides": {
        "altitude_ft": number(None),
        "speed_kts": number(None),
        "flaps": number(None),
        "gear": number(None),
        "gamma_deg": number(None),
    },
    "duration_s": number(20.0),
    "rate_hz": number(120.0),
    "pilot_divisor": Field((int,), 1),
    "seed": Field((int,), 0),
    "task": Field((dict,)),  # checked by its own type's schema below
    "pilot": PILOT_SCHEMA,
    # JSBSim's MIL-F-8785C turbulence (Dryden form "milspec", or its Tustin discretisation),
    # seeded with the top-level ``seed``; severity 0-7, wind at 20 ft AGL in kt
    "turbulence": {
        "type": string("none", TURBULENCE_TYPES),
        "severity": Field((int,), 3),
        "wind_20ft_kts": number(15.0),
    },
    # optional: a steady wind (``[wind]``, WIND_SCHEMA), set after trim; absent from the
    # canonical config (and the run id) unless given
    "wind": Field((dict,), None),
}
WIND_SCHEMA = {
    # meteorological convention: the direction the wind blows FROM (deg true), its speed in kt
    "speed_kts": number(0.0),
    "from_deg": number(0.0),
}
LOCALIZER_SCHEMA = {
    # the localizer antenna beyond the runway's stop end, and the course width at the
    # threshold (sim.engine.ils; docs/ils.md)
    "antenna_beyond_ft": number(1000.0),
    "course_width_ft": number(700.0),
}
GLIDE_PATH_SCHEMA = {
    "type": string(),
    "runway": {
        "lat_deg": number(),
        "lon_deg": number(),
        "elevation_ft": number(),
        "heading_deg": number(),
        "length_ft": number(10000.0),
        "width_ft": number(150.0),
    },
    "glide_slope_deg": number(3.0),
    "aim_point_ft": number(1000.0),
    "start_distance_nmi": number(5.0),
    "start_offset_ft": number(0.0),  # start this far above (+) or below (-) the beam
    "end_agl_ft": number(100.0),
    "decision_height_ft": number(200.0),
    "max_dev_below_dh_ft": number(75.0),
    "outer_pilot": {
        "kind": string("P-TD"),
        "params": MapOf(Field((float, int, str)), {}),
        "ki": number(0.0),
        "delay": DELAY_SCHEMA,
    },
    "autothrottle": {"enabled": Field((bool,), True), "kp": number(0.05), "ki": number(0.01)},
    "wings_leveller": Field((bool,), True),
    # optional: absent from the canonical config (and the run id) unless given
    "localizer": Field((dict,), None),  # LOCALIZER_SCHEMA: the runway's localizer (logged, measurable)
    "channels": MapOf(Field((dict,)), None),
}
CHANNEL_SCHEMA = {
    # one more loop of the pilot (``[task.channels.NAME]``): error = command - measured, the
    # pilot's output (sign applied, clipped about trim) drives the effector; the names a
    # channel may measure and drive are the engine's (sim.engine.plan.MEASURED, EFFECTOR_NAMES).
    # Without an effector it is an outer loop: its output (bias + sign y + sign ki * integral of
    # the error) is the command of the channel that names it as its ``source``.
    "measured": string(),
    "effector": string(None),
    "command": Field((dict,), None),  # a command table (as task.command), in the measured signal's unit
    "source": string(None),  # instead of a command: an earlier channel without effector
    "bias": number(None),  # an outer loop's output bias (e.g. the runway heading)
    "ki": number(None),  # an outer loop's integral gain
    "command_offset": number(0.0),  # added to the command table
    "sign": number(1.0),  # pilot output -> effector change
    "kind": string(),
    "params": MapOf(Field((float, int, str)), {}),
    "delay": DELAY_SCHEMA,
    "pilot_divisor": Field((int,), None),  # its own rate; absent: the run's pilot_divisor
}
PITCH_SCHEMA = {
    "type": string(),
    "command": Field((dict,)),
    "wings_leveller": Field((bool,), True),  # off while a channel drives the ailerons
    # optional: absent from the canonical config (and the run id) unless given
    "channels": MapOf(Field((dict,)), None),
    "localizer": Field((dict,), None),  # PITCH_LOCALIZER_SCHEMA: a runway's beams measured on the way
}
PITCH_LOCALIZER_SCHEMA = {
    **LOCALIZER_SCHEMA,
    "runway": GLIDE_PATH_SCHEMA["runway"],
    "glide_slope_deg": number(3.0),
    "aim_point_ft": number(1000.0),
    "start_distance_nmi": number(10.0),  # before the aim point
    "start_cross_ft": number(0.0),  # right (+) of the centreline
    "intercept_deg": number(0.0),  # the start heading minus the runway's
}
TASK_TYPES = ("pitch", "glide_path")


def folder() -> Path:
    """The folder holding the shipped scenario files."""
    return Path(str(resources.files(__name__)))


def names() -> list[str]:
    """Names of the shipped scenarios."""
    return sorted(p.stem for p in folder().glob("*.toml"))


def resolve(path_or_name: str | Path) -> Path:
    """A scenario path: an existing file, or the bare name of a shipped scenario.

    Only a bare name (no folder, no suffix, e.g. ``pitch_step``) means a shipped
    scenario; a path that does not exist is an error, never the shipped file of
    the same stem.

    Parameters
    ----------
    path_or_name : str or Path
        A path to a scenario file, or the name of a shipped one (:func:`names`). An
        existing file wins over a shipped name; a shipped name wins over a folder.

    Returns
    -------
    Path
        The scenario file.

    Raises
    ------
    ConfigError
        The text holds a NUL character, names a folder, or is neither an existing file
        nor a shipped name.
    """
    text = str(path_or_name)
    if "\0" in text:
        raise ConfigError(f"scenario path {text!r} contains a NUL character")
    path = Path(text)
    if path.is_file():
        return path
    bare = text and path.name == text and not path.suffix
    if bare and (folder() / f"{text}.toml").is_file():  # even if a folder of that name is here
        return folder() / f"{text}.toml"
    if path.is_dir():
        raise ConfigError(f"scenario {text!r} is a folder, not a .toml file")
    raise ConfigError(
        f"scenario {text!r} not found (a .toml file, or one of the shipped names: {', '.join(names())})"
    )


def parse_override(text: str) -> tuple[list[str], Any]:
    """``"a.b=value"`` -> (["a", "b"], value) with TOML typing (bare words are strings).

    Parameters
    ----------
    text : str
        One ``--set`` override: a dotted key path, ``=``, and a TOML value (``0.05``,
        ``true``, ``[1, 2]``, ``"text"``); a value that is not TOML is kept as a string
        (stripped).

    Returns
    -------
    keys : list of str
        The key path, each part stripped.
    value : object
        The parsed value.

    Raises
    ------
    ConfigError
        No ``=`` in ``text``, or nothing before it.
    """
    key, sep, raw = text.partition("=")
    if not sep or not key.strip():
        raise ConfigError(f"override {text!r} must look like key=value (e.g. pilot.params.Kp=0.05)")
    try:
        value = tomllib.loads(f"v = {raw.strip()}")["v"]
    except (tomllib.TOMLDecodeError, ValueError, RecursionError):  # not a TOML value: a string
        value = raw.strip()
    return [k.strip() for k in key.split(".")], value


def apply_overrides(data: dict, overrides: Iterable[str]) -> dict:
    """Copy of ``data`` with each dotted ``key=value`` override set.

    Parameters
    ----------
    data : dict
        A scenario mapping (not changed: a deep copy is returned).
    overrides : iterable of str
        ``key=value`` texts (see :func:`parse_override`), applied in order; missing
        tables on the key path are created. The result is not validated here.

    Returns
    -------
    dict
        The overridden copy.

    Raises
    ------
    ConfigError
        A malformed override, or a key path through a value that is not a table.
    """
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


class Range:
    """A stated range ``lo <(=) v <= hi`` (both finite) of one numeric key.

    Parameters
    ----------
    lo, hi : float
        Lower and upper bound; ``hi`` is always included.
    unit : str, optional
        Unit shown after the range in messages (e.g. ``"s"``; "" for none).
    lo_open : bool, optional
        Exclude ``lo`` (``lo < v``) instead of including it.
    integer : bool, optional
        Describe the range as integers (``an integer in 1..100``); whether a value is an
        integer is the schema's type check, not :meth:`test`'s.
    """

    def __init__(
        self, lo: float, hi: float, unit: str = "", *, lo_open: bool = False, integer: bool = False
    ) -> None:
        self.lo, self.hi, self.unit, self.lo_open, self.integer = lo, hi, unit, lo_open, integer

    def test(self, value: float) -> bool:
        """Whether ``value`` is inside (NaN never is).

        Parameters
        ----------
        value : float
            The value to test.
        """
        above = value > self.lo if self.lo_open else value >= self.lo
        return bool(above and value <= self.hi)

    def describe(self) -> str:
        """E.g. ``in (0, 3600] s`` or ``an integer in 1..100``."""
        if self.integer:
            return f"an integer in {int(self.lo)}..{int(self.hi)}"
        unit = f" {self.unit}" if self.unit else ""
        return f"in {'(' if self.lo_open else '['}{self.lo:g}, {self.hi:g}]{unit}"


MAX_DURATION_S = 3600.0
"""Longest run: one hour of simulated time. Every piloted task here lasts minutes (an
ILS approach from 5 nmi takes about 2-4 min, a tracking run 1-5 min), and the run
keeps all its logged rows in memory (at least 22 float64 signals per step, 76 MB for
an hour at 120 Hz, 630 MB at the highest rate)."""
RATE_RANGE_HZ = (10.0, 1000.0)
"""JSBSim step rate: JSBSim's models are tuned at 60-120 Hz; below 10 Hz the equations
of motion and a 0.1-0.3 s reaction delay (1-3 samples) are no longer resolved, above
1000 Hz nothing is gained and each simulated second costs more."""
MAX_PILOT_DIVISOR = 100
DELAY_RANGE = Range(MIN_DELAY_S, MAX_DELAY_S, "s")
MAX_N_SINES = 100
"""Sum-of-sines tasks use 5-12 sines (McRuer); 100 is far beyond and stays cheap."""
TIME_S = Range(0, MAX_DURATION_S, "s")
POSITIVE_TIME_S = Range(0, MAX_DURATION_S, "s", lo_open=True)
FREQUENCY_RAD_S = Range(0, 1000, "rad/s", lo_open=True)
PITCH_DEG = Range(-90, 90, "deg")
GAIN = Range(0, 100)
LENGTH_FT = Range(0, 1e5, "ft", lo_open=True)
HEIGHT_FT = Range(0, 1e4, "ft")

RANGES: Mapping[str, Range] = {
    "duration_s": POSITIVE_TIME_S,
    "rate_hz": Range(*RATE_RANGE_HZ, "Hz"),
    "pilot_divisor": Range(1, MAX_PILOT_DIVISOR, integer=True),
    "seed": Range(0, 2**31 - 1, integer=True),  # JSBSim's random seed is a C int
    "turbulence.severity": Range(0, 7, integer=True),  # MIL-F-8785C probability of exceedance
    "turbulence.wind_20ft_kts": Range(0, 100, "kt"),
    "trim_overrides.altitude_ft": Range(-1000, 60000, "ft"),
    "trim_overrides.speed_kts": Range(0, 1000, "kt", lo_open=True),
    "trim_overrides.flaps": Range(0, 1),
    "trim_overrides.gear": Range(0, 1),
    "trim_overrides.gamma_deg": Range(-30, 30, "deg"),
    "pilot.delay.tau": DELAY_RANGE,
    "pilot.delay.order": Range(1, MAX_PADE_ORDER, integer=True),
    "pilot.remnant.ratio": Range(0, 10),
    "pilot.remnant.rms": Range(0, 10),
    "pilot.remnant.Tn": Range(0, 10, "s", lo_open=True),
    "pilot.input.axis": Range(0, 63, integer=True),
    "pilot.input.deadzone": Range(0, 0.9),
    "pilot.input.stick_gain": Range(0, 10, lo_open=True),
    "task.command.amplitude_deg": PITCH_DEG,
    "task.command.start_s": TIME_S,
    "task.command.width_s": POSITIVE_TIME_S,
    "task.command.rate_deg_s": Range(-100, 100, "deg/s"),
    "task.command.max_deg": Range(0, 90, "deg"),
    "task.command.frequency_hz": Range(0, 100, "Hz", lo_open=True),
    "task.command.n_sines": Range(1, MAX_N_SINES, integer=True),
    "task.command.w_min_rad_s": FREQUENCY_RAD_S,
    "task.command.w_max_rad_s": FREQUENCY_RAD_S,
    "task.command.cutoff_rad_s": Range(0, 1000, "rad/s"),
    "task.command.base_period_s": POSITIVE_TIME_S,
    "task.command.seed": Range(0, 2**63 - 1, integer=True),
    "task.runway.lat_deg": Range(-90, 90, "deg"),
    "task.runway.lon_deg": Range(-180, 180, "deg"),
    "task.runway.elevation_ft": Range(-1500, 15000, "ft"),  # Dead Sea shore to the highest airports
    "task.runway.heading_deg": Range(0, 360, "deg"),
    "task.runway.length_ft": LENGTH_FT,
    "task.runway.width_ft": Range(0, 1000, "ft", lo_open=True),
    "task.glide_slope_deg": Range(0, 10, "deg", lo_open=True),
    "task.aim_point_ft": HEIGHT_FT,
    "task.start_distance_nmi": Range(0, 100, "nmi", lo_open=True),
    "task.start_offset_ft": Range(-5000, 5000, "ft"),
    "task.end_agl_ft": HEIGHT_FT,
    "task.decision_height_ft": HEIGHT_FT,
    "task.max_dev_below_dh_ft": Range(0, 1e4, "ft", lo_open=True),
    "task.outer_pilot.ki": GAIN,
    "task.outer_pilot.delay.tau": DELAY_RANGE,
    "task.outer_pilot.delay.order": Range(1, MAX_PADE_ORDER, integer=True),
    "task.autothrottle.kp": GAIN,
    "task.autothrottle.ki": GAIN,
    "wind.speed_kts": Range(0, 100, "kt"),
    "wind.from_deg": Range(0, 360, "deg"),
    "task.localizer.antenna_beyond_ft": Range(0, 1e4, "ft"),
    "task.localizer.course_width_ft": Range(0, 5000, "ft", lo_open=True),
    "task.localizer.runway.lat_deg": Range(-90, 90, "deg"),
    "task.localizer.runway.lon_deg": Range(-180, 180, "deg"),
    "task.localizer.runway.elevation_ft": Range(-1500, 15000, "ft"),
    "task.localizer.runway.heading_deg": Range(0, 360, "deg"),
    "task.localizer.runway.length_ft": LENGTH_FT,
    "task.localizer.runway.width_ft": Range(0, 1000, "ft", lo_open=True),
    "task.localizer.glide_slope_deg": Range(0, 10, "deg", lo_open=True),
    "task.localizer.aim_point_ft": HEIGHT_FT,
    "task.localizer.start_distance_nmi": Range(0, 100, "nmi", lo_open=True),
    "task.localizer.start_cross_ft": Range(-1e5, 1e5, "ft"),
    "task.localizer.intercept_deg": Range(-90, 90, "deg"),
}
"""Stated range of every numeric scenario key (the pilot parameters have theirs in
:data:`pilots.models.PARAM_RANGES`); checked before anything is allocated or flown."""

MAX_NAME_LENGTH = 100
"""Longest scenario name: it becomes part of log file names (with aircraft and delay
suffixes), which most file systems limit to 255 bytes."""


CHANNEL_RANGES: Mapping[str, Range] = {
    "command_offset": Range(-360, 360),
    "sign": Range(-10, 10),
    "bias": Range(-360, 360),
    "ki": GAIN,
    "pilot_divisor": RANGES["pilot_divisor"],
    "delay.tau": DELAY_RANGE,
    "delay.order": RANGES["pilot.delay.order"],
    **{
        path.removeprefix("task."): allowed
        for path, allowed in RANGES.items()
        if path.startswith("task.command.")
    },
}
"""Stated ranges of a ``[task.channels.NAME]`` table's keys (its command's as ``task.command``'s;
an amplitude in deg is an attitude's, within ±90)."""


def _validated_command(command: Mapping[str, Any], source: str, prefix: str) -> dict:
    """A command table checked against its type's schema."""
    ctype = command.get("type")
    if ctype not in commands.SCHEMAS:
        raise ConfigError(
            f"{source}: '{prefix}type' must be one of {', '.join(map(repr, commands.SCHEMAS))}, got {ctype!r}"
        )
    return validate(command, commands.SCHEMAS[ctype], source, prefix)


def _check_ranges(config: Mapping[str, Any], source: str) -> None:
    checks = list(RANGES.items())
    for name in config["task"].get("channels") or {}:
        prefix = f"task.channels.{name}."
        checks += [(prefix + path, allowed) for path, allowed in CHANNEL_RANGES.items()]
    for path, allowed in checks:
        node: Any = config
        for key in path.split("."):
            node = node.get(key) if isinstance(node, Mapping) else None
        if node is not None and not allowed.test(node):
            raise ConfigError(f"{source}: {path!r} must be {allowed.describe()}, got {shown(node)}")


def _check_consistency(config: Mapping[str, Any], source: str) -> None:
    """Cross-key rules: the pilot step fits in the run; a frequency band is not reversed."""
    pilot_step = config["pilot_divisor"] / config["rate_hz"]
    if pilot_step > config["duration_s"]:
        raise ConfigError(
            f"{source}: the pilot step pilot_divisor/rate_hz = {pilot_step:g} s "
            f"is longer than the run ('duration_s' = {config['duration_s']!r})"
        )
    command = config["task"].get("command", {})
    if "w_min_rad_s" in command and command["w_min_rad_s"] > command["w_max_rad_s"]:
        raise ConfigError(
            f"{source}: 'task.command.w_min_rad_s' ({command['w_min_rad_s']!r}) "
            f"must be <= 'task.command.w_max_rad_s' ({command['w_max_rad_s']!r})"
        )


def check_name(name: object, source: str) -> str:
    """``name`` if it is usable as (part of) a file name, else a :class:`ConfigError`.

    The scenario name becomes a log file name inside ``--out``: it must be 1 to
    :data:`MAX_NAME_LENGTH` characters without a path separator, ``..``, a leading
    dot or a control character, so that no file is ever written outside ``--out``.

    Parameters
    ----------
    name : object
        The name (its ``str`` is checked and returned).
    source : str
        Where the name comes from, first in the error message.

    Returns
    -------
    str
        The name as text.

    Raises
    ------
    ConfigError
        The name is empty, has a path separator, a control character, a leading dot or
        ``..``, or is longer than :data:`MAX_NAME_LENGTH` bytes in UTF-8.
    """
    text = str(name)
    if not text:
        raise ConfigError(f"{source}: 'name' must not be empty")
    unsafe = any(c in "/\\" or ord(c) < 32 or ord(c) == 127 for c in text)
    if unsafe or text.startswith(".") or ".." in text:
        raise ConfigError(
            f"{source}: 'name' must be a plain file name (no '/', '\\', control "
            f"character, leading '.' or '..'), got {text!r}"
        )
    if len(text.encode()) > MAX_NAME_LENGTH:
        raise ConfigError(
            f"{source}: 'name' must be at most {MAX_NAME_LENGTH} bytes, "
            f"got {len(text.encode())} bytes ({text[:20]!r}...)"
        )
    return text


def validate_config(data: Mapping[str, Any], source: str) -> dict:
    """Validate a whole scenario mapping (top level, task and command).

    Checks every table against its schema, the optional ``pilot.remnant`` and
    ``pilot.input`` tables, the task and command by their ``type``, every numeric key
    against :data:`RANGES`, the cross-key rules and a given ``name`` (:func:`check_name`).

    Parameters
    ----------
    data : Mapping
        The scenario (a parsed TOML file, overrides applied).
    source : str
        Where it comes from (a file name), first in every error message.

    Returns
    -------
    dict
        A copy with every default filled in (``name`` stays "" if not given).

    Raises
    ------
    ConfigError
        The first problem found: an unknown or missing key, a wrong type, an unknown task
        or command type, a value out of its range, a remnant with neither or both of
        ``ratio`` and ``rms``, a pilot step longer than the run, a reversed frequency band
        or an unusable name.
    """
    config = validate(data, TOP_SCHEMA, source)
    pilot = config["pilot"]
    for key, schema in (("remnant", REMNANT_SCHEMA), ("input", HUMAN_INPUT_SCHEMA)):
        if pilot.get(key) is not None:
            pilot[key] = validate(pilot[key], schema, source, f"pilot.{key}.")
    remnant = pilot.get("remnant")
    if remnant is not None and (remnant.get("ratio") is None) == (remnant.get("rms") is None):
        raise ConfigError(
            f"{source}: 'pilot.remnant' needs exactly one of 'ratio' and 'rms', got {remnant!r}"
        )
    task = config["task"]
    kind = task.get("type")
    if kind not in TASK_TYPES:
        raise ConfigError(
            f"{source}: 'task.type' must be one of {', '.join(map(repr, TASK_TYPES))}, got {kind!r}"
        )
    if kind == "pitch":
        task = validate(task, PITCH_SCHEMA, source, "task.")
        task["command"] = _validated_command(task["command"], source, "task.command.")
    else:
        task = validate(task, GLIDE_PATH_SCHEMA, source, "task.")
    if task.get("localizer") is not None:
        schema = PITCH_LOCALIZER_SCHEMA if kind == "pitch" else LOCALIZER_SCHEMA
        task["localizer"] = validate(task["localizer"], schema, source, "task.localizer.")
    outer_loops: set[str] = set()
    for name, channel in (task.get("channels") or {}).items():
        prefix = f"task.channels.{name}."
        if not (isinstance(name, str) and name.isidentifier() and name.islower()):
            raise ConfigError(f"{source}: channel name {name!r} must be a lower-case identifier")
        channel = validate(channel, CHANNEL_SCHEMA, source, prefix)
        if (channel.get("command") is None) == (channel.get("source") is None):
            raise ConfigError(f"{source}: {prefix.rstrip('.')!r} needs exactly one of 'command' and 'source'")
        if channel.get("command") is not None:
            channel["command"] = _validated_command(channel["command"], source, prefix + "command.")
        else:
            if channel["source"] not in outer_loops:
                raise ConfigError(
                    f"{source}: '{prefix}source' must name an earlier channel without effector, "
                    f"got {channel['source']!r}"
                )
            outer_loops.discard(channel["source"])
        if channel.get("effector") is None:
            outer_loops.add(name)
        task["channels"][name] = channel
    if outer_loops:
        raise ConfigError(
            f"{source}: channel {sorted(outer_loops)[0]!r} has no effector and no channel names it as 'source'"
        )
    config["task"] = task
    if config.get("wind") is not None:
        config["wind"] = validate(config["wind"], WIND_SCHEMA, source, "wind.")
    _check_ranges(config, source)
    _check_consistency(config, source)
    if config["name"]:
        check_name(config["name"], source)
    return config


def load(path_or_name: str | Path, overrides: Iterable[str] = ()) -> dict:
    """Load, override and validate a scenario; returns the full config (defaults filled).

    Parameters
    ----------
    path_or_name : str or Path
        A scenario file or the name of a shipped scenario (see :func:`resolve`).
    overrides : iterable of str, optional
        ``key=value`` overrides (``--set``) applied before validation.

    Returns
    -------
    dict
        The validated scenario; ``name`` defaults to the file's stem.

    Raises
    ------
    ConfigError
        The file cannot be found or read, or the scenario (overrides applied) is invalid.
    """
    path = resolve(path_or_name)
    data = apply_overrides(load_toml(path), overrides)
    config = validate_config(data, str(path))
    if not config["name"]:
        config["name"] = check_name(path.stem, f"{path} (the name defaults to the file name)")
    return config


__all__ = [
    "RANGES",
    "Range",
    "apply_overrides",
    "check_name",
    "folder",
    "load",
    "names",
    "parse_override",
    "resolve",
    "validate_config",
]
