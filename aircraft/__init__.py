"""The aircraft catalogue: one TOML file per aircraft in this folder.

Each file names its JSBSim model, named trim points (``cruise`` and ``approach`` at
least), the elevator sign, the default pilot (a stable, well-damped pitch loop with
tau = 0.3 s) and the pitch-step targets that pilot meets.
"""

from __future__ import annotations

import functools
from collections.abc import Mapping
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from types import MappingProxyType
from typing import Any

from pilots.errors import ConfigError, ConfigTypeError
from scenarios.schema import Field, MapOf, number, string, validate
from scenarios.user_files import load_toml

TRIM_SCHEMA = {
    "altitude_ft": number(),
    "speed_kts": number(),
    "flaps": number(0.0),
    "gear": number(1.0),
    "gamma_deg": number(0.0),
}
SCHEMA = {
    "name": string(),
    "model": string(),
    "description": string(""),
    "elevator_sign": Field((float, int), -1.0, (-1.0, 1.0, -1, 1)),
    "default_trim": string("cruise"),
    "trim": MapOf(TRIM_SCHEMA),
    "pilot": {"kind": string(), "params": MapOf(Field((float, int, str)), {})},
    "targets": {"max_overshoot_pct": number(), "max_settling_time_s": number()},
}


@dataclass(frozen=True)
class TrimPoint:
    """A named flight condition to trim at.

    Attributes
    ----------
    name : str
        Its key in the aircraft's ``[trim]`` table (e.g. ``cruise``).
    altitude_ft : float
        Altitude above sea level in ft.
    speed_kts : float
        Calibrated airspeed in kt.
    flaps : float
        Flap command, normalised 0 (up) to 1 (fully down).
    gear : float
        Landing gear command, normalised: 0 up, 1 down (ignored by a fixed gear).
    gamma_deg : float
        Flight path angle in deg (negative: descending).
    """

    name: str
    altitude_ft: float
    speed_kts: float
    flaps: float = 0.0
    gear: float = 1.0
    gamma_deg: float = 0.0


@dataclass(frozen=True)
class Aircraft:
    """One catalogue entry (build with :func:`load`).

    Attributes
    ----------
    name : str
        Catalogue name (the file's stem).
    model : str
        JSBSim aircraft model name.
    description : str
        One line for people ("" if not given).
    elevator_sign : float
        -1.0 or 1.0: the pilot's output times this is the elevator command (-1: a positive
        JSBSim elevator command is nose-down).
    default_trim : str
        Name of the trim point used when a scenario names none.
    trim_points : Mapping of str to TrimPoint
        Named trim points, ``cruise`` and ``approach`` at least.
    pilot_kind : str
        Kind of the default pilot (a key of :data:`pilots.models.KINDS`, e.g. ``P-TD``).
    pilot_params : Mapping of str to object
        Parameters of the default pilot (a scenario that leaves ``pilot.kind`` empty flies
        it, its own ``pilot.params`` overriding these).
    targets : Mapping of str to float
        What the default pilot meets on a pitch step: ``max_overshoot_pct`` and
        ``max_settling_time_s``.
    """

    name: str
    model: str
    description: str
    elevator_sign: float
    default_trim: str
    trim_points: Mapping[str, TrimPoint]
    pilot_kind: str
    pilot_params: Mapping[str, Any]
    targets: Mapping[str, float] = field(default_factory=dict)

    def trim_point(self, name: str | None = None) -> TrimPoint:
        """The named trim point (default: ``default_trim``).

        Parameters
        ----------
        name : str, optional
            A key of :attr:`trim_points`; None or "": :attr:`default_trim`.

        Raises
        ------
        ConfigError
            The aircraft has no trim point of that name.
        """
        name = name or self.default_trim
        if not isinstance(name, str) or name not in self.trim_points:
            raise ConfigError(
                f"aircraft {self.name!r} has no trim point {name!r}; known: {', '.join(self.trim_points)}"
            )
        return self.trim_points[name]


def _folder() -> Path:
    return Path(str(resources.files(__name__)))


def names() -> list[str]:
    """Names of the catalogue aircraft, sorted."""
    return sorted(p.stem for p in _folder().glob("*.toml"))


def load(name: str) -> Aircraft:
    """Load and validate the catalogue entry ``name`` (parsed once per process).

    Parameters
    ----------
    name : str
        A catalogue name (:func:`names`), never a path.

    Raises
    ------
    ConfigTypeError
        ``name`` is not a string.
    ConfigError
        ``name`` is not in the catalogue, or its file is invalid (e.g. it lacks the
        ``cruise`` or ``approach`` trim point).
    """
    if not isinstance(name, str):
        raise ConfigTypeError(f"aircraft must be a catalogue name ({', '.join(names())}), got {name!r}")
    return _load(name)


@functools.cache
def _load(name: str) -> Aircraft:
    if name not in names():  # a catalogue name only, never a path
        raise ConfigError(f"unknown aircraft {name!r}; known: {', '.join(names())}")
    path = _folder() / f"{name}.toml"
    data = validate(load_toml(path), SCHEMA, str(path))
    points = MappingProxyType({k: TrimPoint(k, **v) for k, v in data["trim"].items()})
    for required in ("cruise", "approach"):
        if required not in points:
            raise ConfigError(f"{path}: missing trim point {required!r}")
    return Aircraft(
        data["name"],
        data["model"],
        data["description"],
        float(data["elevator_sign"]),
        data["default_trim"],
        points,
        data["pilot"]["kind"],
        MappingProxyType(data["pilot"]["params"]),
        MappingProxyType(data["targets"]),
    )
