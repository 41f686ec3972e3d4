"""The person's stick as the pilot block: ``pilot.kind = "human"``.

:class:`StickPilot` has the user-pilot interface (``reset()``, ``step(error) -> output``,
``state``) that the run engine's Python executor flies (:mod:`sim.engine.loop`): it ignores
the error it is given (the person sees it on the screen) and returns the device's stick
after :class:`StickMapping`; the run applies the aircraft's elevator sign, the clip about trim
and the saturation count as for any pilot. Its logged state is the raw stick.

The engine does not build it (it imports nothing from :mod:`sim.realtime`): the caller hands
it in, ``run(spec, user_pilot=stick_builder(spec))`` (:func:`sim.realtime.session.fly`).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

from sim.engine.spec import RunSpec
from sim.realtime.devices import Device, open_device


@dataclass(frozen=True)
class StickMapping:
    """Raw stick (-1..1) -> pilot output: invert, dead zone (rescaled), gain.

    ``out = gain · sign(s) · (|s| - deadzone) / (1 - deadzone)`` for ``|s| > deadzone``, else 0,
    with ``s`` the raw value, negated first when ``invert``: full deflection stays ``±gain``
    and the output is continuous at the dead zone's edge.

    Attributes
    ----------
    invert : bool
        Negate the raw stick.
    deadzone : float
        Half-width of the dead zone about centre (0-0.9).
    stick_gain : float
        Pilot output at full stick.
    """

    invert: bool = False
    deadzone: float = 0.05
    stick_gain: float = 1.0

    @classmethod
    def from_config(cls, cfg: Mapping[str, Any]) -> StickMapping:
        """From a validated ``pilot.input`` table.

        Parameters
        ----------
        cfg : Mapping
            ``invert``, ``deadzone`` and ``stick_gain`` (other keys are ignored).
        """
        return cls(bool(cfg["invert"]), float(cfg["deadzone"]), float(cfg["stick_gain"]))

    def __call__(self, raw: float) -> float:
        """The pilot output of raw stick value ``raw``."""
        s = -raw if self.invert else raw
        magnitude = abs(s) - self.deadzone
        if magnitude <= 0.0:
            return 0.0
        shaped = magnitude / (1.0 - self.deadzone)
        return self.stick_gain * (shaped if s > 0 else -shaped)


class StickPilot:
    """A person's stick as a pilot (see the module docstring).

    Parameters
    ----------
    device : Device
        Where the stick comes from (:func:`sim.realtime.devices.open_device`).
    mapping : StickMapping
        Invert, dead zone and gain.
    dt : float
        The pilot sample time, s: update ``k`` reads the device at ``t = k dt``.
    """

    def __init__(self, device: Device, mapping: StickMapping, dt: float) -> None:
        self.device, self.mapping, self.dt = device, mapping, dt
        self._k = 0
        self._raw = 0.0

    def reset(self) -> None:
        """Start again from ``t = 0``."""
        self._k = 0
        self._raw = 0.0

    def step(self, error: float) -> float:
        """The mapped stick at this update's time.

        Parameters
        ----------
        error : float
            The tracking error (shown to the person, not used here).
        """
        self._raw = self.device.read(self._k * self.dt)
        self._k += 1
        return self.mapping(self._raw)

    @property
    def state(self) -> list[float]:
        """The raw stick value of the last update (logged as ``pilot_state_0``)."""
        return [self._raw]

    def close(self) -> None:
        """Release the device."""
        self.device.close()


def stick_pilot(input_cfg: Mapping[str, Any], dt: float) -> StickPilot:
    """The stick pilot of a validated ``pilot.input`` table (opens its device).

    Parameters
    ----------
    input_cfg : Mapping
        ``device``, ``axis``, ``invert``, ``deadzone``, ``stick_gain``.
    dt : float
        The pilot sample time, s.

    Raises
    ------
    pilots.errors.ConfigError
        The device cannot be opened (the message names it and lists those found).
    """
    device = open_device(input_cfg["device"], int(input_cfg["axis"]))
    return StickPilot(device, StickMapping.from_config(input_cfg), dt)


def stick_builder(spec: RunSpec) -> Callable[[], StickPilot] | None:
    """What builds a person's stick pilot for ``spec`` (the run's ``user_pilot``); None for a model.

    The device is opened when the run calls it (once the aircraft is trimmed), and closed by
    the run at its end.

    Parameters
    ----------
    spec : RunSpec
        The run (``pilot.kind = "human"`` and its ``pilot.input``, or a model pilot's).
    """
    if not spec.is_human_pilot:
        return None
    input_cfg, dt = spec.config["pilot"]["input"], spec.pilot_dt
    return lambda: stick_pilot(input_cfg, dt)


__all__ = ["StickMapping", "StickPilot", "stick_builder", "stick_pilot"]
