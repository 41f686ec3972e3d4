"""Every run metric of ``compute_metrics`` on signals whose values are known in closed form.

Nothing flies: the signals are written here (a sine error, a quadratic elevator, a saturation
pattern, a descent through the glide-slope gates) and each metric is checked against its value
worked out by hand: the RMS of a sine over whole cycles is A/√2, the rates of t² are its
differences, a gate is the first sample at or below it. The specs are the real scenarios'.
"""

from __future__ import annotations

import math
import warnings
from types import SimpleNamespace

import numpy as np
import pytest

from sim.engine.metrics import (
    GLIDE_GATES_FT,
    compute_metrics,
    detect_pio,
    deviation,
    glide_metrics,
    step_metrics,
)
from sim.engine.spec import RunSpec

SINES = RunSpec.from_scenario("pitch_sum_of_sines")  # a pitch task, not a step
STEP = RunSpec.from_scenario("pitch_step")  # a 2-degree step at 1 s
GLIDE = RunSpec.from_scenario("glide_path_c172p")  # trimmed at 70 kt
DT = 0.01  # not any spec's dt (1/120 s): the metrics must use the samples' own step


def pitch_signals(n: int, dt: float = DT) -> dict[str, np.ndarray]:
    """n rows: a 1.5-degree sine error of 8 whole cycles, elevator 0.1 + 0.2 t², every 4th row saturated."""
    t = np.arange(n) * dt
    k = np.arange(n)
    return {
        "time": t,
        "error": 1.5 * np.sin(2 * np.pi * 8 * k / n),
        "elevator_cmd": 0.1 + 0.2 * t**2,
        "saturated": k % 4 == 0,
        "theta": np.zeros(n),
    }


def test_tracking_elevator_and_saturation_metrics_are_their_closed_forms():
    n = 800
    out = compute_metrics(pitch_signals(n), SINES, theta_trim=0.0)
    assert out["rms_error_deg"] == pytest.approx(1.5 / math.sqrt(2), rel=1e-12)
    assert out["max_abs_error_deg"] == pytest.approx(1.5, rel=1e-12)  # k = n/32 is a crest
    # elevator - its first value is 0.2 t²: RMS 0.2 dt² √(Σk⁴/n), Σk⁴ = m(m+1)(2m+1)(3m²+3m-1)/30
    m = n - 1
    sum_k4 = m * (m + 1) * (2 * m + 1) * (3 * m**2 + 3 * m - 1) / 30
    assert out["elevator_rms"] == pytest.approx(0.2 * DT**2 * math.sqrt(sum_k4 / n), rel=1e-12)
    # its rate between rows k and k+1 is 0.2 dt (2k + 1): Σ(2k+1)² over k < m is m(2m-1)(2m+1)/3
    assert out["elevator_rate_rms_per_s"] == pytest.approx(
        0.2 * DT * math.sqrt((2 * m - 1) * (2 * m + 1) / 3), rel=1e-9
    )
    assert out["elevator_rate_max_per_s"] == pytest.approx(0.2 * DT * (2 * m - 1), rel=1e-9)
    assert out["saturation_fraction"] == 0.25
    assert out["pio"] == detect_pio(np.arange(n) * DT, pitch_signals(n)["error"])
    assert out["pio"]["detected"] is True and out["pio"]["period_s"] == pytest.approx(n * DT / 8, rel=1e-2)
    for key in ("overshoot_pct", "settling_time_s", "final_value_deg", "glide_dev_ft_at_agl"):
        assert key not in out  # not a step, not a glide path


def test_the_rates_use_the_sample_step_wherever_the_time_starts():
    late = {**pitch_signals(2), "time": np.array([7.0, 7.0 + DT])}  # a log cut from 7 s on
    out = compute_metrics(late, SINES, theta_trim=0.0)
    assert out["elevator_rate_max_per_s"] == pytest.approx(0.2 * DT, rel=1e-9)  # (0.2 dt²)/dt


def test_a_run_of_one_row_has_no_rates_and_one_of_none_has_no_metrics():
    one = compute_metrics(pitch_signals(1), SINES, theta_trim=0.0)
    assert one["rms_error_deg"] == 0.0 and one["max_abs_error_deg"] == 0.0 and one["elevator_rms"] == 0.0
    assert one["elevator_rate_rms_per_s"] is None and one["elevator_rate_max_per_s"] is None
    assert one["saturation_fraction"] == 1.0  # row 0 is saturated
    two = compute_metrics(pitch_signals(2), SINES, theta_trim=0.0)
    assert two["elevator_rate_max_per_s"] == pytest.approx(0.2 * DT, rel=1e-12)  # (0.2 dt²)/dt
    assert two["elevator_rate_rms_per_s"] == pytest.approx(0.2 * DT, rel=1e-12)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no "mean of empty slice" on the way: the user sees warnings
        none = compute_metrics(pitch_signals(0), SINES, theta_trim=0.0)
    assert none["pio"] == {
        "detected": False,
        "amplitude_deg": None,
        "period_s": None,
        "growth_rate_per_s": None,
    }
    assert {k: v for k, v in none.items() if k != "pio"} == dict.fromkeys(
        [
            "rms_error_deg",
            "max_abs_error_deg",
            "elevator_rms",
            "elevator_rate_rms_per_s",
            "elevator_rate_max_per_s",
            "saturation_fraction",
        ]
    )


def test_a_step_run_has_its_step_metrics_about_the_trim_attitude():
    # θ = trim + 2 (1 - e^{-(t-1)}) after the 1-s step: no overshoot, final value ~2 deg
    t = np.arange(0.0, 30.0, DT)
    trim = 3.7
    rise = np.where(t >= 1.0, 2.0 * (1.0 - np.exp(-(t - 1.0))), 0.0)
    signals = {**pitch_signals(t.size), "time": t, "theta": trim + rise}
    out = compute_metrics(signals, STEP, theta_trim=trim)
    assert out["overshoot_pct"] == 0.0
    assert out["final_value_deg"] == pytest.approx(2.0, abs=1e-11)
    # last outside the 5 % band: 2 e^{-s} = 0.1 at s = ln 20; the metric is the next sample
    assert math.log(20) <= out["settling_time_s"] <= math.log(20) + DT + 1e-9


def test_step_metrics_need_a_step_and_two_samples_after_it():
    t = np.arange(0.0, 3.0, 0.5)  # 0, 0.5, ..., 2.5
    y = np.ones(t.size)
    assert step_metrics(t, y, 0.0, 0.0) == dict.fromkeys(
        ("overshoot_pct", "settling_time_s", "final_value_deg")
    )
    assert step_metrics(t, y, 1.0, 2.5)["final_value_deg"] is None  # one sample at or after the step
    two = step_metrics(t, y, 1.0, 2.0)  # two: 2.0 (the tie t >= start) and 2.5
    assert two == {"overshoot_pct": 0.0, "settling_time_s": 0.0, "final_value_deg": 1.0}


def test_the_final_value_is_the_mean_of_the_last_second_inclusive():
    t = np.arange(0.0, 5.5, 0.5)  # ends at 5.0: the last second is 4.0, 4.5, 5.0
    y = np.zeros(t.size)
    y[-3:] = [1.0, 2.0, 3.0]
    y[-4] = 100.0  # 3.5 s: outside the last second
    out = step_metrics(t, y, 2.0, 0.0)
    assert out["final_value_deg"] == pytest.approx(2.0, rel=1e-15)
    assert out["overshoot_pct"] == pytest.approx((100.0 - 2.0) / 2.0 * 100, rel=1e-15)
    assert out["settling_time_s"] is None  # the last sample (3) is outside 2 ± 0.1


def test_a_negative_step_is_measured_in_its_own_direction():
    t = np.arange(0.0, 10.0, DT)
    y = np.where(t >= 1.0, -3.0 * 1.2, 0.0)  # overshoots a -3 step by 20 % and stays there
    y[t >= 5.0] = -3.0
    out = step_metrics(t, y, -3.0, 1.0)
    assert out["overshoot_pct"] == pytest.approx(20.0, rel=1e-12)
    assert out["final_value_deg"] == pytest.approx(-3.0, rel=1e-15)
    assert out["settling_time_s"] == pytest.approx(4.0, abs=1e-9)  # first sample at 5 s, after 1 s


def descent(agl: np.ndarray, **extra: np.ndarray) -> dict[str, np.ndarray]:
    """A glide path's signals: dev_ft = agl/100 + 1, dev_deg = agl/1000, airspeed trim + 13 whole cycles of 4 cos."""
    k = np.arange(agl.size)
    return {
        "agl": agl,
        "gs_dev_ft": agl / 100.0 + 1.0,
        "gs_dev_deg": agl / 1000.0,
        "airspeed": GLIDE.trim_point.speed_kts + 4.0 * np.cos(2 * np.pi * 13 * k / agl.size),
        **extra,
    }


def test_glide_gates_are_the_first_sample_at_or_below_each_gate():
    assert GLIDE_GATES_FT == (1000, 500, 200, 100)  # docs/runs.md: the 1000, 500, 200, 100 ft gates
    agl = np.linspace(1200.0, 0.0, 481)  # every 2.5 ft: 1000, 500, 200 and 100 are samples
    out = glide_metrics(descent(agl), GLIDE)
    assert out["glide_dev_ft_at_agl"] == {"1000": 11.0, "500": 6.0, "200": 3.0, "100": 2.0}
    assert out["glide_dev_deg_at_agl"] == {"1000": 1.0, "500": 0.5, "200": 0.2, "100": 0.1}
    shifted = glide_metrics(descent(agl + 1.0), GLIDE)  # now 1001, 998.5: 1000 is first reached at 998.5
    assert shifted["glide_dev_ft_at_agl"]["1000"] == pytest.approx(998.5 / 100 + 1.0, rel=1e-15)
    # airspeed error 4 cos over 13 whole cycles: RMS 4/√2, max 4 (at row 0)
    assert out["airspeed_error_rms_kt"] == pytest.approx(4.0 / math.sqrt(2), rel=1e-12)
    assert out["airspeed_error_max_kt"] == pytest.approx(4.0, rel=1e-12)


def test_a_gate_never_reached_has_no_deviation():
    out = glide_metrics(descent(np.linspace(1200.0, 150.0, 100)), GLIDE)
    assert out["glide_dev_ft_at_agl"]["100"] is None and out["glide_dev_deg_at_agl"]["100"] is None
    assert out["glide_dev_ft_at_agl"]["200"] is not None
    high = glide_metrics(descent(np.linspace(3000.0, 1100.0, 100)), GLIDE)
    assert high["glide_dev_max_abs_ft_1000_200"] is None  # never between 1000 and 200 ft
    assert set(high["glide_dev_ft_at_agl"].values()) == {None}


def test_the_largest_deviation_is_taken_between_1000_and_200_ft_inclusive():
    agl = np.array([1000.5, 1000.0, 600.0, 200.0, 199.5])
    dev = np.array([-90.0, 7.0, -3.0, -8.0, 95.0])  # the ends outside the window are the largest
    out = glide_metrics({**descent(agl), "gs_dev_ft": dev}, GLIDE)
    assert out["glide_dev_max_abs_ft_1000_200"] == 8.0
    dev[1] = -9.0  # the 1000-ft edge is inside too
    assert glide_metrics({**descent(agl), "gs_dev_ft": dev}, GLIDE)["glide_dev_max_abs_ft_1000_200"] == 9.0


def test_a_glide_path_run_has_the_glide_metrics_and_no_step_metrics():
    agl = np.linspace(1200.0, 0.0, 481)
    signals = {**pitch_signals(agl.size), **descent(agl)}
    out = compute_metrics(signals, GLIDE, theta_trim=0.0)
    assert out["glide_dev_ft_at_agl"]["500"] == 6.0 and "overshoot_pct" not in out
    assert out["airspeed_error_max_kt"] == pytest.approx(4.0, rel=1e-12)


def test_a_non_finite_metric_is_none():
    signals = pitch_signals(50)
    signals["error"][3] = np.inf
    out = compute_metrics(signals, SINES, theta_trim=0.0)
    assert out["rms_error_deg"] is None and out["max_abs_error_deg"] is None
    assert out["elevator_rms"] is not None and isinstance(out["elevator_rms"], float)


def run(t, theta, elevator):
    return SimpleNamespace(
        signals={"time": np.asarray(t), "theta": np.asarray(theta), "elevator_cmd": np.asarray(elevator)}
    )


def test_deviation_is_over_the_common_span():
    base = run([0, 1, 2, 3], [0.0, 1.0, 2.0, 3.0], [0.5, 0.5, 0.5, 0.5])
    other = run([0, 1, 2], [0.0, 4.0, -2.0], [0.5, 0.25, 1.0])  # stops one row early
    d = deviation(other, base)
    assert d["max_abs_dtheta_deg"] == 4.0  # rows 0..2: Δθ = 0, 3, -4
    assert d["rms_dtheta_deg"] == pytest.approx(math.sqrt(25.0 / 3.0), rel=1e-15)
    assert d["max_abs_delevator"] == 0.5
    assert deviation(base, other) == pytest.approx({**d})  # symmetric in |Δ|
    assert deviation(run([], [], []), base) == dict.fromkeys(
        ("max_abs_dtheta_deg", "rms_dtheta_deg", "max_abs_delevator")
    )


def test_pio_period_amplitude_and_growth_of_a_growing_sine():
    # 1.25 (e^{0.03 t}) sin(2π t / 2.5) over 40 s: period 2.5 s, growth 0.03/s; the last half
    # (t ≥ 20) has peaks 1.25 e^{0.03 t_k}, whose median is at the middle of that half
    t = np.arange(0.0, 40.0, 0.001)
    out = detect_pio(t, 1.25 * np.exp(0.03 * t) * np.sin(2 * np.pi * t / 2.5))
    assert out["detected"] is True
    assert out["period_s"] == pytest.approx(2.5, rel=2e-3)
    assert out["growth_rate_per_s"] == pytest.approx(0.03, rel=2e-2)
    assert out["amplitude_deg"] == pytest.approx(1.25 * math.exp(0.03 * 30.0), rel=5e-2)


def test_pio_peaks_are_each_half_cycles_own():
    # plateaus of 10 samples: +1 -1 +2 -2 ... +5 -5, twice; the last half is the second time,
    # of mean 0. Its 9 zero crossings bound 8 half-cycles, whose peaks are their plateaus'
    # heights 1 2 2 3 3 4 4 5 (the first and the last plateau are not between two crossings)
    heights = np.repeat([1.0, 2.0, 3.0, 4.0, 5.0], 2) * np.tile([1.0, -1.0], 5)
    err = np.tile(np.repeat(heights, 10), 2)
    t = np.arange(err.size) * 0.05  # the last half starts on row 100 (t = 5 >= 9.95 / 2)
    out = detect_pio(t, err)
    assert out["amplitude_deg"] == 3.0  # the median of 1 2 2 3 3 4 4 5
    assert out["period_s"] == pytest.approx(2 * 10 * 0.05, rel=1e-12)
    assert out["detected"] is True and out["growth_rate_per_s"] > 0


def test_pio_is_found_about_an_offset():
    # a sustained oscillation about a standing 5-degree error is still a PIO: the mean is removed
    t = np.arange(0.0, 20.0, 0.01)
    out = detect_pio(t, 5.0 + 2.0 * np.sin(2 * np.pi * 0.5 * t))
    assert out["detected"] is True and out["amplitude_deg"] == pytest.approx(2.0, rel=1e-3)


def test_pio_is_looked_for_in_the_last_half_only():
    # a large oscillation that stops at 10 s of 20: nothing sustained in the last half
    t = np.arange(0.0, 20.0, 0.01)
    err = np.where(t < 9.9, 3.0 * np.sin(2 * np.pi * t), 0.0) + 1e-3 * np.sin(2 * np.pi * 0.1 * t)
    assert detect_pio(t, err)["detected"] is False
    late = np.where(t >= 10.0, 3.0 * np.sin(2 * np.pi * t), 0.0)
    assert detect_pio(t, late)["detected"] is True
    assert detect_pio(t, late)["amplitude_deg"] == pytest.approx(3.0, rel=1e-3)


def test_pio_needs_twenty_samples_and_two_crossings_a_cycle_plus_one():
    t = np.arange(20) * 0.25  # 20 samples; the last half, t >= 2.375, is rows 10..19
    err = np.array([1.0, -1.0] * 10)  # 9 zero crossings there
    assert detect_pio(t, err, min_cycles=4)["detected"] is True  # 9 = 2 x 4 + 1: enough
    assert detect_pio(t, err, min_cycles=5) == detect_pio(t[:0], err[:0])  # 11 needed: nothing found
    assert detect_pio(t[:19], err[:19], min_cycles=1)["period_s"] is None  # 19 samples: not looked at


def test_the_last_half_starts_at_half_the_end_time_inclusive():
    t = np.arange(21) * 0.25  # ends at 5.0: the last half starts on row 10 (t = 2.5, the tie)
    err = np.zeros(21)
    err[10:] = [-1.0, 1.0, 1.0, -1.0, 1.0, -1.0, 1.0, -1.0, 1.0, -1.0, 1.0]
    # rows 11..20 cross zero 8 times, row 10 adds the 9th that min_cycles = 4 needs
    assert detect_pio(t, err, min_cycles=4)["period_s"] is not None
    err[10] = 1.0
    assert detect_pio(t, err, min_cycles=4)["period_s"] is None
    # 20 rows, ending at 4.75: the half is 2.375, between rows 9 and 10; row 9 is not in it
    t, err = t[:20], np.zeros(20)
    err[9:] = [-1.0, 1.0, 1.0, -1.0, 1.0, -1.0, 1.0, -1.0, 1.0, -1.0, 1.0]
    assert detect_pio(t, err, min_cycles=4)["period_s"] is None  # rows 10..19: 8 crossings


def test_the_default_pio_thresholds_are_three_cycles_half_a_degree_and_a_decay_of_001():
    # docs/handling_qualities.md: "three cycles there with an envelope that does not decay
    # faster than 0.01/s"; the amplitude threshold, 0.5 deg, is detect_pio's signature
    t = np.arange(0.0, 20.0, 0.001)
    half_hz = np.sin(2 * np.pi * 0.5 * t)
    assert detect_pio(t, 0.5 * half_hz)["detected"] is True  # the peaks are 0.5 to 1e-5
    assert detect_pio(t, 0.499 * half_hz)["detected"] is False
    assert detect_pio(t, 2.0 * np.exp(-0.009 * t) * half_hz)["detected"] is True
    assert detect_pio(t, 2.0 * np.exp(-0.011 * t) * half_hz)["detected"] is False
    small = detect_pio(t, 0.9 * np.exp(-0.011 * t) * half_hz)  # peaks below 1 deg decay the same
    assert small["detected"] is False and small["growth_rate_per_s"] == pytest.approx(-0.011, rel=1e-2)
