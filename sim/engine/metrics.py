"""Run metrics: tracking error, step response, elevator activity, PIO, glide path; the deviation
of one run from another."""

from __future__ import annotations

import itertools
import math
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any, Protocol, TypedDict, cast

import numpy as np

if TYPE_CHECKING:  # the spec module imports the engine's plan, which imports these metrics
    from sim.engine.spec import RunSpec

SETTLING_BAND = 0.05  # of the step amplitude, around the final value
GLIDE_GATES_FT = (1000, 500, 200, 100)


class PioMetrics(TypedDict):
    """What :func:`detect_pio` found: a sustained oscillation, and its size (None when none)."""

    detected: bool
    amplitude_deg: float | None
    period_s: float | None
    growth_rate_per_s: float | None


class RunMetrics(TypedDict, total=False):
    """A run's metrics (:func:`compute_metrics`): JSON-able, a NaN given as None.

    Every run with rows has the tracking and elevator figures and ``pio``; a pitch step
    adds its step response (:func:`step_metrics`), a glide path its beam deviations
    (:func:`glide_metrics`), a run with a localizer its ILS figures in dots (:func:`ils_metrics`).
    A paced run adds ``realtime`` (its pacer's figures), a run
    shown live ``live_view`` (the view's). A run without rows has none.
    """

    rms_error_deg: float | None
    max_abs_error_deg: float | None
    elevator_rms: float | None
    elevator_rate_rms_per_s: float | None
    elevator_rate_max_per_s: float | None
    saturation_fraction: float | None
    pio: PioMetrics
    overshoot_pct: float | None
    settling_time_s: float | None
    final_value_deg: float | None
    glide_dev_ft_at_agl: dict[str, float | None]
    glide_dev_deg_at_agl: dict[str, float | None]
    glide_dev_max_abs_ft_1000_200: float | None
    airspeed_error_rms_kt: float | None
    airspeed_error_max_kt: float | None
    localizer_dots_at_dh: float | None
    glideslope_dots_at_dh: float | None
    localizer_dots_max_abs_below_1000ft: float | None
    glideslope_dots_max_abs_below_1000ft: float | None
    bank_deg_at_dh: float | None
    crab_deg_at_dh: float | None
    localizer_dots_final: float | None
    realtime: dict[str, Any]
    live_view: dict[str, Any]
    channels: dict[str, dict[str, Any]]
    """Per ``[task.channels.NAME]`` loop (:func:`channel_metrics`); absent when the run has none."""


def compute_metrics(signals: Mapping[str, np.ndarray], spec: RunSpec, theta_trim: float) -> RunMetrics:
    """All metrics of a run as a JSON-able dict (NaN -> None)."""
    t = signals["time"]
    err = signals["error"]
    elev = signals["elevator_cmd"]
    dt = float(t[1] - t[0]) if t.size > 1 else spec.dt
    out: dict[str, Any] = {
        "rms_error_deg": _rms(err),
        "max_abs_error_deg": float(np.max(np.abs(err))) if err.size else None,
        "elevator_rms": _rms(elev - elev[0]) if elev.size else None,
        "elevator_rate_rms_per_s": _rms(np.diff(elev) / dt) if elev.size > 1 else None,
        "elevator_rate_max_per_s": float(np.max(np.abs(np.diff(elev)))) / dt if elev.size > 1 else None,
        "saturation_fraction": float(np.mean(signals["saturated"])) if elev.size else None,
        "pio": detect_pio(t, err),
    }
    task = spec.config["task"]
    if task["type"] == "pitch" and task["command"]["type"] == "step":
        out.update(
            step_metrics(
                t, signals["theta"] - theta_trim, task["command"]["amplitude_deg"], task["command"]["start_s"]
            )
        )
    if task["type"] == "glide_path":
        out.update(glide_metrics(signals, spec))
    if task.get("localizer") is not None and "loc_dots" in signals:
        dh = task["decision_height_ft"] if task["type"] == "glide_path" else None
        out.update(ils_metrics(signals, dh))
    if task.get("channels"):
        out["channels"] = {
            name: channel_metrics(signals, name, cfg) for name, cfg in task["channels"].items()
        }
    return cast(RunMetrics, _clean(out))


def channel_metrics(
    signals: Mapping[str, np.ndarray], name: str, channel: Mapping[str, Any]
) -> dict[str, Any]:
    """A channel's tracking figures, as the pitch loop's: its error's RMS and largest size, its
    effector change's RMS (an outer loop: its output's about its bias, ``output_rms``), and for a
    step command the step response of its measured signal.

    Parameters
    ----------
    signals : mapping of str to numpy.ndarray
        The run's logged signals (the channel's are ``NAME_command``, ``NAME_error``, ...).
    name : str
        The channel.
    channel : mapping
        Its ``[task.channels.NAME]`` table.
    """
    err = signals[f"{name}_error"]
    effector = channel.get("effector")
    out: dict[str, Any] = {
        "rms_error": _rms(err),
        "max_abs_error": float(np.max(np.abs(err))) if err.size else None,
    }
    if effector is not None:
        out["effector_rms"] = _rms(signals[f"{name}_{effector}_change"])
    else:  # an outer loop: its output (another channel's command) about its bias
        out["output_rms"] = _rms(signals[f"{name}_output"] - float(channel.get("bias") or 0.0))
    command = channel.get("command")
    if command is not None and command["type"] == "step":
        measured = signals[channel["measured"]] - float(channel["command_offset"])
        out.update(step_metrics(signals["time"], measured, command["amplitude_deg"], command["start_s"]))
    return out


def step_metrics(t: np.ndarray, y: np.ndarray, amplitude: float, start: float) -> dict[str, Any]:
    """Overshoot (% of the step) and settling time (s after the step) of a step response.

    Overshoot is the peak beyond the commanded change; settling time is when the response
    last leaves a ±5 %-of-step band around its final value (mean of the last second).
    """
    after = t >= start
    if amplitude == 0 or after.sum() < 2:
        return {"overshoot_pct": None, "settling_time_s": None, "final_value_deg": None}
    ya, ta = y[after] * np.sign(amplitude), t[after]
    amp = abs(amplitude)
    final = float(np.mean(ya[ta >= ta[-1] - 1.0]))
    outside = np.nonzero(np.abs(ya - final) > SETTLING_BAND * amp)[0]
    if outside.size == 0:
        settling = 0.0
    elif outside[-1] == ya.size - 1:
        settling = None
    else:
        settling = float(ta[outside[-1] + 1] - start)
    return {
        "overshoot_pct": float(max(0.0, (ya.max() - amp) / amp * 100)),
        "settling_time_s": settling,
        "final_value_deg": final * np.sign(amplitude),
    }


def detect_pio(
    t: np.ndarray,
    err: np.ndarray,
    min_cycles: int = 3,
    min_amplitude_deg: float = 0.5,
    max_decay_per_s: float = 0.01,
) -> PioMetrics:
    """Sustained oscillation of the tracking error over the last half of the run.

    The (mean-removed) error must cross zero at least ``2*min_cycles`` times, its median
    half-cycle peak must reach ``min_amplitude_deg``, and its envelope must not decay:
    the growth rate (slope of ln|peak| against time, 1/s) must be above
    ``-max_decay_per_s``. Reports amplitude (median |peak|, deg), period (s) and growth rate.
    """
    none: PioMetrics = {"detected": False, "amplitude_deg": None, "period_s": None, "growth_rate_per_s": None}
    if t.size < 20:
        return none
    half = t >= t[-1] / 2
    x = err[half] - np.mean(err[half])
    tt = t[half]
    crossings = np.nonzero(np.diff(np.signbit(x)))[0]
    if crossings.size < 2 * min_cycles + 1:
        return none
    spans = list(itertools.pairwise(crossings))
    peak_idx = np.array([a + int(np.argmax(np.abs(x[a : b + 1]))) for a, b in spans])
    peaks = np.abs(x[peak_idx])
    period = 2.0 * float(np.mean(np.diff(tt[crossings])))
    amplitude = float(np.median(peaks))
    growth = float(np.polyfit(tt[peak_idx], np.log(np.maximum(peaks, 1e-300)), 1)[0])
    detected = bool(growth > -max_decay_per_s and amplitude >= min_amplitude_deg)
    return {"detected": detected, "amplitude_deg": amplitude, "period_s": period, "growth_rate_per_s": growth}


def glide_metrics(signals: Mapping[str, np.ndarray], spec: RunSpec) -> dict[str, Any]:
    """Deviation from the beam (ft, deg) at the AGL gates and the airspeed error."""
    agl, dev_ft, dev_deg = signals["agl"], signals["gs_dev_ft"], signals["gs_dev_deg"]
    at_ft: dict[str, float | None] = {}
    at_deg: dict[str, float | None] = {}
    for gate in GLIDE_GATES_FT:
        idx = np.nonzero(agl <= gate)[0]
        key = str(gate)
        if idx.size:
            at_ft[key], at_deg[key] = float(dev_ft[idx[0]]), float(dev_deg[idx[0]])
        else:
            at_ft[key] = at_deg[key] = None
    speed_err = signals["airspeed"] - spec.trim_point.speed_kts
    window = (agl <= 1000) & (agl >= 200)
    return {
        "glide_dev_ft_at_agl": at_ft,
        "glide_dev_deg_at_agl": at_deg,
        "glide_dev_max_abs_ft_1000_200": float(np.max(np.abs(dev_ft[window]))) if window.any() else None,
        "airspeed_error_rms_kt": _rms(speed_err),
        "airspeed_error_max_kt": float(np.max(np.abs(speed_err))),
    }


ILS_WINDOW_FT = 1000.0
"""The largest deviations in dots are taken below this height above the runway."""


def ils_metrics(signals: Mapping[str, np.ndarray], decision_height_ft: float | None) -> dict[str, Any]:
    """A run's ILS figures: both beams' dots, the bank and the crab at the decision height,
    the largest deviations in dots below :data:`ILS_WINDOW_FT`, the localizer's last dots.

    The decision height is the first row at or below ``decision_height_ft`` AGL (None where the
    run never gets there or has none). The crab angle is the heading minus the ground track
    (positive: nose right of the track, as into a wind from the right), the track taken from the
    positions of the rows either side in their local east-north plane.

    Parameters
    ----------
    signals : mapping of str to numpy.ndarray
        The run's logged signals (``loc_dots``, ``gs_dots``, ``agl``, ``phi``, ``psi``, ``lat``, ``lon``).
    decision_height_ft : float or None
        The task's decision height (ft above the runway), None for a task without one.
    """
    from scenarios.geodesy import enu_rotation, geodetic_to_ecef

    agl, loc, gs = signals["agl"], signals["loc_dots"], signals["gs_dots"]
    below = agl <= ILS_WINDOW_FT
    out: dict[str, Any] = {
        "localizer_dots_max_abs_below_1000ft": float(np.max(np.abs(loc[below]))) if below.any() else None,
        "glideslope_dots_max_abs_below_1000ft": float(np.max(np.abs(gs[below]))) if below.any() else None,
        "localizer_dots_final": float(loc[-1]) if loc.size else None,
    }
    at = np.nonzero(agl <= decision_height_ft)[0] if decision_height_ft is not None else np.zeros(0, int)
    if not at.size:
        return out | dict.fromkeys(
            ("localizer_dots_at_dh", "glideslope_dots_at_dh", "bank_deg_at_dh", "crab_deg_at_dh")
        )
    i = int(at[0])
    crab = None
    a, b = max(i - 1, 0), min(i + 1, agl.size - 1)
    if b > a:
        lat, lon = signals["lat"], signals["lon"]
        step = enu_rotation(float(lat[i]), float(lon[i])) @ (
            geodetic_to_ecef(float(lat[b]), float(lon[b]), 0.0)
            - geodetic_to_ecef(float(lat[a]), float(lon[a]), 0.0)
        )
        track = math.degrees(math.atan2(float(step[0]), float(step[1])))
        crab = (float(signals["psi"][i]) - track + 180.0) % 360.0 - 180.0
    return out | {
        "localizer_dots_at_dh": float(loc[i]),
        "glideslope_dots_at_dh": float(gs[i]),
        "bank_deg_at_dh": float(signals["phi"][i]),
        "crab_deg_at_dh": crab,
    }


def _rms(x: np.ndarray) -> float | None:
    return float(np.sqrt(np.mean(np.square(x)))) if x.size else None


def _clean(value: Any) -> Any:
    if isinstance(value, dict):
        return {k: _clean(v) for k, v in value.items()}
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, np.floating):
        return _clean(float(value))
    return value


class HasSignals(Protocol):
    """A run's logged columns by name: a RunResult, a RunLog or a sweep worker's baseline."""

    @property
    def signals(self) -> Mapping[str, np.ndarray]:
        """Logged columns (``time``, ``theta``, ``elevator_cmd``, ...), one array each."""
        ...


def deviation(run_a: HasSignals, baseline: HasSignals) -> dict[str, float | None]:
    """Max and RMS |Δθ| (deg) and max |Δδe| (norm) over the common time span.

    Parameters
    ----------
    run_a, baseline : HasSignals
        The run and the run it is compared with (``time``, ``theta`` and ``elevator_cmd``).
    """
    n = min(run_a.signals["time"].size, baseline.signals["time"].size)
    if n == 0:
        return {"max_abs_dtheta_deg": None, "rms_dtheta_deg": None, "max_abs_delevator": None}
    dtheta = run_a.signals["theta"][:n] - baseline.signals["theta"][:n]
    delev = run_a.signals["elevator_cmd"][:n] - baseline.signals["elevator_cmd"][:n]
    return {
        "max_abs_dtheta_deg": float(np.max(np.abs(dtheta))),
        "rms_dtheta_deg": float(np.sqrt(np.mean(dtheta**2))),
        "max_abs_delevator": float(np.max(np.abs(delev))),
    }
