"""Pitch-attitude command signals, evaluated for a whole run at once (deterministic).

Every command is a change about the trim attitude, in degrees.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from pilots.errors import ConfigError

from .schema import Field, number, string

SCHEMAS: Mapping[str, dict] = {
    "step": {"type": string(), "amplitude_deg": number(2.0), "start_s": number(1.0)},
    "ramp": {"type": string(), "rate_deg_s": number(1.0), "start_s": number(1.0), "max_deg": number(5.0)},
    "doublet": {
        "type": string(),
        "amplitude_deg": number(2.0),
        "start_s": number(1.0),
        "width_s": number(2.0),
    },
    "square": {
        "type": string(),
        "amplitude_deg": number(2.0),
        "frequency_hz": number(0.3),
        "start_s": number(1.0),
    },
    "smooth_step": {
        "type": string(),
        "amplitude_deg": number(2.0),
        "start_s": number(3.0),
        "width_s": number(0.5),
    },
    "sum_of_sines": {
        "type": string(),
        "amplitude_deg": number(2.0),
        "n_sines": Field((int,), 8),
        "w_min_rad_s": number(0.2),
        "w_max_rad_s": number(4.0),
        "cutoff_rad_s": number(1.5),
        "base_period_s": number(60.0),
        "seed": Field((int,), 0),
    },
}
"""Command type -> schema of its table."""


def command_values(command: Mapping[str, Any], t: np.ndarray) -> np.ndarray:
    """Command (deg about trim) at times ``t`` (s) for a validated command table."""
    kind = command["type"]
    t = np.asarray(t, dtype=float)
    if kind == "step":
        return np.where(t >= command["start_s"], command["amplitude_deg"], 0.0)
    if kind == "ramp":
        ramp = np.clip(t - command["start_s"], 0.0, None) * command["rate_deg_s"]
        return np.clip(ramp, -abs(command["max_deg"]), abs(command["max_deg"]))
    if kind == "doublet":
        s, w, a = command["start_s"], command["width_s"], command["amplitude_deg"]
        return np.where((t >= s) & (t < s + w), a, np.where((t >= s + w) & (t < s + 2 * w), -a, 0.0))
    if kind == "square":
        s, f, a = command["start_s"], command["frequency_hz"], command["amplitude_deg"]
        phase = np.floor(np.clip(t - s, 0.0, None) * 2 * f)
        return np.where(t >= s, np.where(phase % 2 == 0, a, -a), 0.0)
    if kind == "smooth_step":  # an erf step: Gaussian spectrum, no jump or kink (centre start_s, σ width_s)
        from scipy.special import erf

        z = (t - command["start_s"]) / (np.sqrt(2.0) * command["width_s"])
        return 0.5 * command["amplitude_deg"] * (1.0 + erf(z))
    if kind == "sum_of_sines":
        return _sum_of_sines(command, t)
    raise ConfigError(f"unknown command type {kind!r}; known: {', '.join(SCHEMAS)}")


def sum_of_sines_components(command: Mapping[str, Any]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Frequencies (rad/s), amplitudes (deg) and phases (rad) of the tracking task.

    McRuer-style: ``n_sines`` frequencies log-spaced in [w_min, w_max], each snapped
    to a whole number of cycles in ``base_period_s`` (so the signal is periodic and
    its spectrum is clean), amplitudes flat below ``cutoff_rad_s`` and 1/10 above,
    scaled so that the RMS equals ``amplitude_deg``; random phases from ``seed``.
    """
    n = command["n_sines"]
    if n < 1:
        raise ConfigError(f"sum_of_sines n_sines must be >= 1, got {n}")
    base = 2 * np.pi / command["base_period_s"]
    raw = np.geomspace(command["w_min_rad_s"], command["w_max_rad_s"], n)
    cycles = np.maximum(np.round(raw / base), 1)
    for i in range(1, n):  # keep the harmonics distinct
        cycles[i] = max(cycles[i], cycles[i - 1] + 1)
    freqs = cycles * base
    amps = np.where(freqs <= command["cutoff_rad_s"], 1.0, 0.1)
    amps *= command["amplitude_deg"] / np.sqrt(0.5 * np.sum(amps**2))
    phases = np.random.default_rng(command["seed"]).uniform(0, 2 * np.pi, n)
    return freqs, amps, phases


def _sum_of_sines(command: Mapping[str, Any], t: np.ndarray) -> np.ndarray:
    freqs, amps, phases = sum_of_sines_components(command)
    return np.sum(amps[:, None] * np.sin(freqs[:, None] * t[None, :] + phases[:, None]), axis=0)
