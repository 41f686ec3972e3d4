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

from pilots import LinearBlock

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
"""Limits that make a ground contact "hard" (every ground contact ends the run as crashed:
no task lands)."""
WEIGHT_ON_WHEELS = "gear/wow"
FLUSH_EVERY_S = 1.0
LEVELLER_DIVISOR = 4  # the lateral wings leveller runs every 4th step (30 Hz at 120 Hz)
RAD2DEG = 180.0 / math.pi


class Recorder(Protocol):
    """Receives a run's rows in blocks (about once a second) and its end.

    ``write`` gets a (rows, columns) float64 array in ``columns`` order.
    """

    def begin(self, spec: RunSpec, columns: list[tuple[str, str]]) -> None:
        """Start the log: the spec and the (name, unit) of every column."""

    def write(self, rows: np.ndarray) -> None:
        """Append a block of rows and make it durable."""

    def end(self, status: str, reason: str, t_end: float, metrics: dict) -> None:
        """Finish the log with the run's outcome (always called, also after errors)."""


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
        """True when the run completed."""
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
    _set_turbulence(ac, cfg.get("turbulence", {}), cfg["seed"])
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
    raw: list[tuple[float, ...]] = []  # per step: RAW_COLUMNS (+ pilot state when logged)
    flushed = 0
    status, reason, k = "completed", f"reached the end of the run ({cfg['duration_s']:g} s)", 0
    command = pilot_out = elevator_cmd = 0.0
    throttle = throttle_trim
    dev_ft = dev_deg = math.nan
    log_states = recorder is not None and n_states > 0
    snaps: list = []  # per step: a snapshot of the pilot state (logged runs only)
    logged: list[np.ndarray] = []  # blocks already passed to the recorder
    linear = _single_linear_block(pilot)
    snap = np.zeros(n_states + 1)
    r = [read[name] for name in ("theta", "q", "alpha", "phi", "psi", "p", "airspeed", "altitude",
                                 "agl", "hdot", "lat", "lon", "elevator_pos")]
    r_theta, r_q, r_alpha, r_phi, r_psi, r_p, r_speed, r_alt, r_agl, r_hdot, r_lat, r_lon, r_elev = r
    r_wow = ac.reader(WEIGHT_ON_WHEELS)
    last_sink = 0.0
    pilot_step = pilot.stepper() if hasattr(pilot, "stepper") else pilot.step
    step_fdm = ac.step
    state_values = getattr(pilot, "state_values", None) or (lambda: np.asarray(pilot.state, dtype=float).tolist())
    commands = task.command_sequence()  # precomputed (pitch) or None (computed per update)
    has_glide, append = task.has_glide_path, raw.append
    theta_lo, theta_hi = theta_trim - ENVELOPE["theta_dev_deg"], theta_trim + ENVELOPE["theta_dev_deg"]
    speed_lo, speed_hi = ENVELOPE["speed_ratio"][0] * speed_trim, ENVELOPE["speed_ratio"][1] * speed_trim
    phi_max, alpha_max = ENVELOPE["phi_deg"], ENVELOPE["alpha_deg"]
    lim = 1.0 - elevator_trim, -1.0 - elevator_trim  # limits of the change about trim
    try:
        for k in range(steps + 1):
            theta = r_theta(); q = r_q(); alpha = r_alpha(); phi = r_phi(); psi = r_psi(); p = r_p()
            airspeed = r_speed(); alt = r_alt(); agl = r_agl(); hdot = r_hdot(); lat = r_lat(); lon = r_lon()
            ended = None
            if has_glide:
                obs = _observation(k * dt, theta, q, alpha, phi, psi, p, airspeed, alt, agl, hdot, lat, lon)
                dev_ft, dev_deg = task.glide(obs)
            # fast in-envelope test at 30 Hz (every step on approaches); _check names the reason
            if k & 3 == 0 or has_glide:
                on_ground = r_wow() > 0.0
                if on_ground or not (theta_lo < theta < theta_hi and -phi_max < phi < phi_max
                                     and -alpha_max < alpha < alpha_max and speed_lo <= airspeed <= speed_hi
                                     and q == q):
                    obs = _observation(k * dt, theta, q, alpha, phi, psi, p, airspeed, alt, agl, hdot, lat, lon)
                    ended = _check(obs, theta_trim, speed_trim, on_ground, last_sink)
                last_sink = -hdot
            if has_glide and ended is None:
                ended = task.end(obs, dev_ft)
            if ended is None and (divisor == 1 or k % divisor == 0):
                command = commands[k] if commands is not None else task.command(k, obs)
                pilot_out = pilot_step(command - theta)
                change = sign * pilot_out
                elevator_cmd = lim[0] if change > lim[0] else (lim[1] if change < lim[1] else change)
                if log_states:
                    snap = linear.augmented_state if linear is not None else tuple(state_values())
                if has_glide:
                    thr = task.throttle(obs)
                    if thr is not None:
                        throttle = thr
                        for w in throttles:
                            w(throttle)
            append((command, pilot_out, elevator_cmd, theta, q, alpha, airspeed, alt, agl, hdot, phi, psi,
                    lat, lon, r_elev(), throttle, dev_ft, dev_deg))
            if log_states:
                snaps.append(snap)
            if recorder is not None and len(raw) - flushed >= flush_every:
                logged.append(_log_rows(raw, snaps, flushed, dt, elevator_trim, sign, n_states))
                recorder.write(logged[-1])
                flushed = len(raw)
            if ended:
                status, reason = ended
                break
            if k == steps:
                break
            set_elevator(elevator_cmd)  # a change about trim: the FCS adds the pitch trim
            if wings_leveller and k % LEVELLER_DIVISOR == 0:  # lateral helper, 30 Hz: hold heading
                heading_error = (heading_ref - psi + 180.0) % 360.0 - 180.0
                phi_cmd = 10.0 if heading_error > 10.0 else (-10.0 if heading_error < -10.0 else heading_error)
                aileron = 0.03 * (phi_cmd - phi) - 0.01 * RAD2DEG * p
                set_aileron(0.3 if aileron > 0.3 else (-0.3 if aileron < -0.3 else aileron))
            step_fdm()
    except KeyboardInterrupt:
        status, reason = "interrupted", "interrupted by the user"
    finally:
        t = min(k, max(len(raw) - 1, 0)) * dt
        if recorder is not None:
            if len(raw) > flushed:
                logged.append(_log_rows(raw, snaps, flushed, dt, elevator_trim, sign, n_states))
                recorder.write(logged[-1])
            # the logged blocks are the signals: no second conversion
            table = np.concatenate(logged) if logged else np.zeros((0, len(columns)))
        else:
            table = _table(raw, snaps, 0, dt, elevator_trim, sign, 0)
        signals = {name: table[:, i].copy() for i, (name, _) in enumerate(columns[:table.shape[1]])}
        metrics = compute_metrics(signals, spec, theta_trim) if raw else {}
        if recorder is not None:
            recorder.end(status, reason, t, metrics)
    return RunResult(spec, status, f"{reason} at t = {t:.3f} s", t, metrics, signals)


TURBULENCE_MODELS = {"milspec": 3, "tustin": 4}
"""Scenario turbulence type -> JSBSim ``atmosphere/turb-type``."""
KT_TO_FPS = 1.6878098571011957


def _set_turbulence(ac: JSBSimAircraft, turbulence: dict, seed: int) -> None:
    """Switch on JSBSim's seeded MIL-F-8785C turbulence after trim (trim is in still air)."""
    kind = turbulence.get("type", "none")
    if kind == "none":
        return
    ac.set("simulation/randomseed", seed)
    ac.set("atmosphere/turb-type", TURBULENCE_MODELS[kind])
    ac.set("atmosphere/turbulence/milspec/severity", turbulence["severity"])
    ac.set("atmosphere/turbulence/milspec/windspeed_at_20ft_AGL-fps",
           turbulence["wind_20ft_kts"] * KT_TO_FPS)


def _check(obs: Observation, theta_trim: float, speed_trim: float, on_ground: bool = False,
           last_sink: float = 0.0) -> tuple[str, str] | None:
    """Why the run must end now (NaN, ground contact, envelope), or None."""
    values = (obs.theta, obs.q, obs.alpha, obs.airspeed, obs.altitude, obs.phi)
    if not all(math.isfinite(v) for v in values):
        return "diverged", "NaN in the aircraft state"
    if on_ground or obs.agl <= 0.0:
        # the gear absorbs the sink within a few frames: judge it by the last airborne check too
        sink = max(-obs.hdot, last_sink)
        hard = (sink > CRASH["sink_fps"] or abs(obs.theta) > CRASH["theta_deg"]
                or abs(obs.phi) > CRASH["phi_deg"])
        return "crashed", (f"{'hard ' if hard else ''}ground contact at {sink:.1f} ft/s sink, "
                           f"theta {obs.theta:.1f} deg, phi {obs.phi:.1f} deg")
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


RAW_COLUMNS = ("command", "pilot_output", "elevator_change", "theta", "q_rad", "alpha", "airspeed",
               "altitude", "agl", "hdot", "phi", "psi", "lat", "lon", "elevator_pos", "throttle",
               "gs_dev_ft", "gs_dev_deg")
"""What the loop stores per step; the logged SIGNALS are derived from it in blocks."""


def _single_linear_block(pilot):
    """The pilot's only LinearBlock (state snapshots without copies), or None."""
    blocks = getattr(pilot, "blocks", None)
    if blocks is not None and len(blocks) == 1 and isinstance(blocks[0], LinearBlock):
        return blocks[0]
    return pilot if isinstance(pilot, LinearBlock) else None


def _table(raw: list[tuple[float, ...]], snaps: list, start: int, dt: float, elevator_trim: float,
           sign: float, n_states: int) -> np.ndarray:
    """Rows ``raw[start:]`` as a (rows, columns) array in SIGNALS order (+ pilot states)."""
    block = np.array(raw[start:], dtype=float).reshape(len(raw) - start, len(RAW_COLUMNS))
    n = block.shape[0]
    if n == 0:
        return np.zeros((0, len(SIGNALS) + n_states))
    c = {name: block[:, i] for i, name in enumerate(RAW_COLUMNS)}
    total = elevator_trim + sign * c["pilot_output"]
    out = np.empty((n, len(SIGNALS) + n_states))
    derived = {
        "time": (start + np.arange(n)) * dt, "tracked": c["theta"], "error": c["command"] - c["theta"],
        "elevator_cmd": elevator_trim + c["elevator_change"], "q": c["q_rad"] * RAD2DEG,
        "saturated": (np.abs(total) > 1.0).astype(float),
    }
    for i, (name, _) in enumerate(SIGNALS):
        out[:, i] = derived[name] if name in derived else c[name]
    if n_states:
        block_snaps = snaps[start:start + n]
        if isinstance(block_snaps[0], np.ndarray):  # LinearBlock snapshots [x; u]
            out[:, len(SIGNALS):] = np.concatenate(block_snaps).reshape(n, -1)[:, :n_states]
        else:
            out[:, len(SIGNALS):] = block_snaps
    return out


def _log_rows(raw, snaps, start, dt, elevator_trim, sign, n_states) -> np.ndarray:
    """The block of rows from ``start`` for the recorder: a C-contiguous (rows, columns) array."""
    return np.ascontiguousarray(_table(raw, snaps, start, dt, elevator_trim, sign, n_states))


def _observation(t, theta, q, alpha, phi, psi, p, airspeed, alt, agl, hdot, lat, lon) -> Observation:
    return Observation(t, theta, q * RAD2DEG, alpha, phi, psi, p * RAD2DEG, airspeed, alt, agl, hdot, lat, lon)
