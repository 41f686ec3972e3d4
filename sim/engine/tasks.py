"""What the pilot is asked to do: pitch tracking or an ILS glide-path approach.

A task gives the initial condition and what :func:`sim.engine.plan.plan` needs to
describe the command: the pitch command table, or the beam frame, outer pilot and
autothrottle of an approach (the plan holds the per-step work of both).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from aircraft import TrimPoint
from pilots import PilotSpec
from scenarios.commands import command_values
from scenarios.geodesy import FT_PER_NMI, LocalFrame, ecef_to_geodetic
from sim.engine.jsbsim_aircraft import InitialCondition
from sim.engine.spec import delay_from_config

DEFAULT_POSITION = (37.6189, -122.375, 13.0, 280.0)  # lat, lon, terrain ft, heading deg


@dataclass
class Observation:
    """Aircraft state read once per step (degrees, knots, feet)."""

    t: float = 0.0
    theta: float = 0.0
    q: float = 0.0
    alpha: float = 0.0
    phi: float = 0.0
    psi: float = 0.0
    p: float = 0.0
    airspeed: float = 0.0
    altitude: float = 0.0
    agl: float = 0.0
    hdot: float = 0.0
    lat: float = 0.0
    lon: float = 0.0


def aim_point_frame(runway: Mapping[str, Any], aim_point_ft: float) -> LocalFrame:
    """The runway's local frame at its aim point, ``aim_point_ft`` past the threshold."""
    threshold = LocalFrame(
        runway["lat_deg"], runway["lon_deg"], runway["elevation_ft"], runway["heading_deg"]
    )
    lat, lon, h = ecef_to_geodetic(threshold.to_ecef([aim_point_ft, 0.0, 0.0]))
    return LocalFrame(lat, lon, h, runway["heading_deg"])


class PitchTask:
    """Track ``theta_trim + command(t)``; ends at the scenario duration.

    With a ``localizer`` table the run starts near its runway (``start_distance_nmi`` before
    the aim point, ``start_cross_ft`` right of the centreline, heading the runway's plus
    ``intercept_deg``, at the trim point's height above the runway) and the plan measures the
    beams there (:attr:`frame`).
    """

    has_glide_path = False

    def __init__(self, task: Mapping[str, Any], trim: TrimPoint, duration: float, dt: float) -> None:
        self.task = task
        self.trim = trim
        self.times = np.arange(round(duration / dt) + 1) * dt
        self.delta = command_values(task["command"], self.times)
        self.heading = DEFAULT_POSITION[3]
        self.theta_trim = 0.0
        self.localizer = task.get("localizer")
        if self.localizer is not None:
            rw = self.localizer["runway"]
            self.frame = aim_point_frame(rw, self.localizer["aim_point_ft"])
            self.heading = (rw["heading_deg"] + self.localizer["intercept_deg"]) % 360.0

    def initial_condition(self) -> InitialCondition:
        """Where the run starts (trimmed there)."""
        lat, lon, terrain, heading = DEFAULT_POSITION
        if self.localizer is not None:
            d = self.localizer["start_distance_nmi"] * FT_PER_NMI
            lat, lon, _ = ecef_to_geodetic(self.frame.to_ecef([-d, self.localizer["start_cross_ft"], 0.0]))
            terrain, heading = self.localizer["runway"]["elevation_ft"], self.heading
        return InitialCondition(
            lat,
            lon,
            terrain,
            self.trim.altitude_ft + terrain,
            self.trim.speed_kts,
            self.trim.gamma_deg,
            heading,
            self.trim.flaps,
            self.trim.gear,
        )

    def start(self, theta_trim: float, throttle_trim: float, pilot_dt: float) -> None:
        """Called after trim with the trim attitude, throttle and the pilot sample time."""
        self.theta_trim = theta_trim

    def command_sequence(self) -> list[float]:
        """The whole command (deg), one value per JSBSim step (it does not depend on the state)."""
        return (self.theta_trim + self.delta).tolist()


class GlidePathTask:
    """ILS approach: outer pilot on glide-slope deviation (ft) commands pitch attitude."""

    has_glide_path = True

    def __init__(self, task: Mapping[str, Any], trim: TrimPoint, duration: float, dt: float) -> None:
        self.task = task
        self.trim = trim
        rw = task["runway"]
        self.heading = rw["heading_deg"]
        self.frame = aim_point_frame(rw, task["aim_point_ft"])
        self.tan_gs = math.tan(math.radians(task["glide_slope_deg"]))
        outer = task["outer_pilot"]
        self.outer_spec = PilotSpec(outer["kind"], outer["params"], delay_from_config(outer["delay"]))
        self.ki = outer["ki"]
        self.autothrottle = task["autothrottle"]

    def initial_condition(self) -> InitialCondition:
        """Where the run starts (trimmed there)."""
        d = self.task["start_distance_nmi"] * FT_PER_NMI
        start = self.frame.to_ecef([-d, 0.0, d * self.tan_gs + self.task["start_offset_ft"]])
        lat, lon, h = ecef_to_geodetic(start)
        rw = self.task["runway"]
        return InitialCondition(
            lat,
            lon,
            rw["elevation_ft"],
            h,
            self.trim.speed_kts,
            -self.task["glide_slope_deg"],
            self.heading,
            self.trim.flaps,
            self.trim.gear,
        )

    def start(self, theta_trim: float, throttle_trim: float, pilot_dt: float) -> None:
        """Called after trim with the trim attitude, throttle and the pilot sample time."""
        self.theta_trim = theta_trim
        self.throttle_trim = throttle_trim
        self.speed_ref = self.trim.speed_kts

    def command_sequence(self) -> None:
        """The command depends on the state: computed at each pilot update."""
        return None


def make_task(task: Mapping[str, Any], trim: TrimPoint, duration: float, dt: float):
    """The task object for a validated task table."""
    cls = PitchTask if task["type"] == "pitch" else GlidePathTask
    return cls(task, trim, duration, dt)
