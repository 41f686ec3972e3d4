"""One closed-loop run: JSBSim + task + pilot, observe -> command -> pilot -> elevator -> step.

The pilot runs every ``pilot_divisor`` JSBSim steps and holds its output in between.
Its output is a change of elevator about trim; the sign is the aircraft's (positive
``fcs/elevator-cmd-norm`` is nose-down on the catalogue aircraft) and the total
(trim + change) is clipped to ±1, counted as saturation. A run ends ``completed``,
``crashed``, ``diverged`` or ``interrupted``, always with a reason and time.
"""

from __future__ import annotations

import math
import os
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from .custom_pilot import build_custom_pilot
from .jsbsim_aircraft import JSBSimAircraft
from .metrics import compute_metrics
from .spec import RunSpec
from .tasks import Observation, make_task

SIGNALS: tuple[tuple[str, str], ...] = (
    ("time", "s"), ("command", "deg"), ("tracked", "deg"), ("error", "deg"),
    ("pilot_output", "norm"), ("elevator_cmd", "norm"), ("elevator_pos", "norm"),
    ("theta", "deg"), ("q", "deg/s"), ("alpha", "deg"), ("airspeed", "kt"),
    ("altitude", "ft"), ("agl", "ft"), ("hdot", "ft/s"), ("phi", "deg"), ("psi", "deg"),
    ("lat", "deg"), ("lon", "deg"), ("throttle", "norm"), ("gs_dev_ft", "ft"),
    ("gs_dev_deg", "deg"), ("saturated", "bool"),
)
"""Logged signals (name, unit), in column order; pilot states follow as ``pilot_state_<i>``."""

READS = {
    "theta": "attitude/theta-deg", "q": "velocities/q-rad_sec", "alpha": "aero/alpha-deg",
    "phi": "attitude/phi-deg", "psi": "attitude/psi-deg", "p": "velocities/p-rad_sec",
    "airspeed": "velocities/vc-kts", "altitude": "position/h-sl-ft", "agl": "position/h-agl-ft",
    "hdot": "velocities/h-dot-fps", "lat": "position/lat-geod-deg", "lon": "position/long-gc-deg",
    "elevator_pos": "fcs/elevator-pos-norm",
}
"""Properties read every step."""

ENVELOPE = {"theta_dev_deg": 45.0, "phi_deg": 60.0, "alpha_deg": 25.0, "speed_ratio": (0.5, 2.0)}
CRASH = {"sink_fps": 10.0, "theta_deg": 20.0, "phi_deg": 20.0}
FLUSH_EVERY_S = 1.0
RAD2DEG = 180.0 / math.pi


class Recorder(Protocol):
    """Receives a run's rows in blocks (about once a second) and its end."""

    def begin(self, spec: RunSpec, columns: list[tuple[str, str]]) -> None: ...

    def write(self, rows: list[tuple[float, ...]]) -> None: ...

    def end(self, status: str, reason: str, t_end: float, metrics: dict) -> None: ...


@dataclass
class RunResult:
    """Outcome of one run."""

    spec: RunSpec
    status: str
    reason: str
    t_end: float
    metrics: dict[str, Any]
    signals: dict[str, np.ndarray] = field(repr=False)
    log_path: Path | None = None

    @property
    def ok(self) -> bool:
        return self.status == "completed"


def _build_pilot(spec: RunSpec, dt: float):
    if spec.is_custom_pilot:
        p = spec.config["pilot"]
        return build_custom_pilot(p["kind"], p["params"], dt)
    return spec.pilot_spec().build(dt)


def _pilot_state_size(pilot) -> int:
    state = getattr(pilot, "state", None)
    return 0 if state is None else int(np.asarray(state).size)


def run(spec: RunSpec, output_dir: str | os.PathLike | None = None,
        recorder: Recorder | None = None) -> RunResult:
    """Fly ``spec`` once. JSBSim writes only into ``output_dir`` (a temp dir if None)."""
    if output_dir is None:
        with tempfile.TemporaryDirectory(prefix="pitl-") as tmp:
            return run(spec, tmp, recorder)
    cfg = spec.config
    entry = spec.aircraft
    trim = spec.trim_point
    dt, divisor = spec.dt, cfg["pilot_divisor"]
    task = make_task(cfg["task"], trim, cfg["duration_s"], dt)
    ac = JSBSimAircraft(entry.model, output_dir, dt)
    ac.set_initial_condition(task.initial_condition())
    ac.trim(f"trim point {cfg['trim']!r} ({trim.altitude_ft:g} ft, {trim.speed_kts:g} kt)")
    read = {k: ac.reader(v) for k, v in READS.items()}
    set_elevator = ac.writer("fcs/elevator-cmd-norm")
    set_aileron = ac.writer("fcs/aileron-cmd-norm")
    throttles = [ac.writer(f"fcs/throttle-cmd-norm[{i}]") for i in range(ac.engine_count)]
    elevator_trim = ac.get("fcs/pitch-trim-cmd-norm")
    throttle_trim = ac.get("fcs/throttle-cmd-norm[0]")
    theta_trim, speed_trim = read["theta"](), read["airspeed"]()
    pilot = _build_pilot(spec, spec.pilot_dt)
    pilot.reset()
    task.start(theta_trim, throttle_trim, spec.pilot_dt)
    sign = entry.elevator_sign
    n_states = _pilot_state_size(pilot)
    columns = list(SIGNALS) + [(f"pilot_state_{i}", "") for i in range(n_states)]
    if recorder is not None:
        recorder.begin(spec, columns)
    wings_leveller = cfg["task"].get("wings_leveller", True)
    heading_ref = task.heading
    steps = int(round(cfg["duration_s"] / dt))
    flush_every = max(1, int(round(FLUSH_EVERY_S / dt)))
    rows: list[tuple[float, ...]] = []
    flushed = 0
    obs = Observation()
    status, reason, t = "completed", f"reached the end of the run ({cfg['duration_s']:g} s)", 0.0
    command = pilot_out = elevator_cmd = 0.0
    saturated = 0.0
    throttle = throttle_trim
    dev_ft = dev_deg = math.nan
    state = (0.0,) * n_states
    r_theta, r_q, r_alpha, r_phi, r_psi, r_p = (read[k] for k in ("theta", "q", "alpha", "phi", "psi", "p"))
    r_speed, r_alt, r_agl, r_hdot, r_lat, r_lon = (read[k] for k in ("airspeed", "altitude", "agl", "hdot", "lat", "lon"))
    r_elev = read["elevator_pos"]
    pilot_step = pilot.step
    state_values = getattr(pilot, "state_values", None) or (lambda: np.asarray(pilot.state, dtype=float).tolist())
    glide, task_end, task_command, task_throttle = task.glide, task.end, task.command, task.throttle
    has_glide, append = task.has_glide_path, rows.append
    theta_lo, theta_hi = theta_trim - ENVELOPE["theta_dev_deg"], theta_trim + ENVELOPE["theta_dev_deg"]
    speed_lo, speed_hi = ENVELOPE["speed_ratio"][0] * speed_trim, ENVELOPE["speed_ratio"][1] * speed_trim
    phi_max, alpha_max = ENVELOPE["phi_deg"], ENVELOPE["alpha_deg"]
    try:
        for k in range(steps + 1):
            t = k * dt
            theta = r_theta(); q = r_q() * RAD2DEG; alpha = r_alpha(); phi = r_phi()
            psi = r_psi(); airspeed = r_speed(); agl = r_agl()
            obs.t, obs.theta, obs.q, obs.alpha, obs.phi, obs.psi = t, theta, q, alpha, phi, psi
            obs.p, obs.airspeed, obs.agl = r_p() * RAD2DEG, airspeed, agl
            obs.altitude, obs.hdot, obs.lat, obs.lon = r_alt(), r_hdot(), r_lat(), r_lon()
            if has_glide:
                dev_ft, dev_deg = glide(obs)
            # fast in-envelope test; the detailed check names the reason
            if (theta_lo < theta < theta_hi and -phi_max < phi < phi_max and -alpha_max < alpha < alpha_max
                    and speed_lo <= airspeed <= speed_hi and agl > 3.0 and q == q):
                ended = task_end(obs, dev_ft) if has_glide else None
            else:
                ended = _check(obs, theta_trim, speed_trim) or task_end(obs, dev_ft)
            if ended is None and k % divisor == 0:
                command = task_command(k, obs)
                pilot_out = pilot_step(command - theta)
                total = elevator_trim + sign * pilot_out
                elevator_cmd = 1.0 if total > 1.0 else (-1.0 if total < -1.0 else total)
                saturated = 0.0 if elevator_cmd == total else 1.0
                if n_states:
                    state = tuple(state_values())
                if has_glide:
                    thr = task_throttle(obs)
                    if thr is not None:
                        throttle = thr
                        for w in throttles:
                            w(throttle)
            append((t, command, theta, command - theta, pilot_out, elevator_cmd, r_elev(), theta, q,
                    alpha, airspeed, obs.altitude, agl, obs.hdot, phi, psi, obs.lat, obs.lon,
                    throttle, dev_ft, dev_deg, saturated) + state)
            if recorder is not None and len(rows) - flushed >= flush_every:
                recorder.write(rows[flushed:])
                flushed = len(rows)
            if ended:
                status, reason = ended
                break
            if k == steps:
                break
            set_elevator(elevator_cmd - elevator_trim)  # the FCS adds the pitch trim
            if wings_leveller:
                set_aileron(_level_wings(obs, heading_ref))
            ac.step()
    except KeyboardInterrupt:
        status, reason = "interrupted", "interrupted by the user"
    finally:
        signals = _columns(rows, columns)
        metrics = compute_metrics(signals, spec, theta_trim) if rows else {}
        if recorder is not None:
            if len(rows) > flushed:
                recorder.write(rows[flushed:])
            recorder.end(status, reason, t, metrics)
    return RunResult(spec, status, f"{reason} at t = {t:.3f} s", t, metrics, signals)


def _check(obs: Observation, theta_trim: float, speed_trim: float) -> tuple[str, str] | None:
    values = (obs.theta, obs.q, obs.alpha, obs.airspeed, obs.altitude, obs.phi)
    if not all(math.isfinite(v) for v in values):
        return "diverged", "NaN in the aircraft state"
    if obs.agl <= 3.0:
        if -obs.hdot > CRASH["sink_fps"] or abs(obs.theta) > CRASH["theta_deg"] or abs(obs.phi) > CRASH["phi_deg"]:
            return "crashed", (f"ground contact at {-obs.hdot:.1f} ft/s sink, theta {obs.theta:.1f} deg, "
                               f"phi {obs.phi:.1f} deg")
        return "crashed", "ground contact"
    if abs(obs.theta - theta_trim) > ENVELOPE["theta_dev_deg"]:
        return "diverged", f"envelope exceeded: theta {obs.theta:.1f} deg"
    if abs(obs.phi) > ENVELOPE["phi_deg"]:
        return "diverged", f"envelope exceeded: bank {obs.phi:.1f} deg"
    if abs(obs.alpha) > ENVELOPE["alpha_deg"]:
        return "diverged", f"envelope exceeded: alpha {obs.alpha:.1f} deg"
    lo, hi = ENVELOPE["speed_ratio"]
    if not lo * speed_trim <= obs.airspeed <= hi * speed_trim:
        return "diverged", f"envelope exceeded: airspeed {obs.airspeed:.0f} kt"
    return None


def _level_wings(obs: Observation, heading_ref: float) -> float:
    """Lateral helper (not the pilot under study): hold heading with small bank."""
    heading_error = (heading_ref - obs.psi + 180.0) % 360.0 - 180.0
    phi_cmd = max(-10.0, min(10.0, 1.0 * heading_error))
    return max(-0.3, min(0.3, 0.03 * (phi_cmd - obs.phi) - 0.01 * obs.p))


def _columns(rows: list[tuple[float, ...]], columns: list[tuple[str, str]]) -> dict[str, np.ndarray]:
    if not rows:
        return {name: np.zeros(0) for name, _ in columns}
    table = np.array(rows, dtype=float)
    return {name: table[:, i].copy() for i, (name, _) in enumerate(columns)}
