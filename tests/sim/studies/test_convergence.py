"""Convergence study: the delay input, the regimes, the prediction against flown runs.

References not written here: pitch-step deviations measured independently of pitl's code
(c172p, τ = 0.3 s, FOH, 120 Hz; quoted below the table in docs/convergence.md); the ring
buffer the engine logs; scipy's own evaluation of a rational transfer function; closed forms
of synthetic curves.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import signal

from pilots import PadeApproximant
from pilots.errors import ConfigError
from sim.engine.spec import RunSpec
from sim.studies.convergence import (
    DelayReplay,
    band_order,
    convergence_study,
    delay_input,
    fit_regimes,
    predicted_min_order,
)

SMOOTH = 'task.command={type="smooth_step",amplitude_deg=2.0,start_s=3.0,width_s=0.5}'
# measured independently: max|Δθ| (deg) of the pitch step against the exact delay, per Padé order
INDEPENDENT_STEP = {8: 3.4e-3, 16: 7.7e-4, 32: 4.4e-4, 64: 3.3e-4, 128: 1.4e-4, 256: 7.6e-5, 500: 3.9e-5}


def test_fit_regimes_recovers_a_synthetic_curve():
    """exp(-0.7 n) up to n = 10, then continued as c/n: rate 0.7, slope -1, hand-over at 10."""
    orders = [*range(1, 11), 14, 20, 28, 40, 56, 80, 113, 160, 226, 320, 452]
    c = math.exp(-7.0) * 10
    values = [math.exp(-0.7 * n) if n <= 10 else c / n for n in orders]
    fit = fit_regimes(orders, values)
    assert fit["fast"]["rate_per_order"] == pytest.approx(0.7, rel=1e-9)
    assert fit["fast"]["orders"] in ([1, 9], [1, 10])  # n = 10 lies on both curves
    assert fit["slow"]["slope"] == pytest.approx(-1.0, rel=1e-9)
    assert fit["slow"]["orders"] in ([10, 452], [14, 452])
    assert 9 <= fit["handover_order"] <= 14


def test_fit_regimes_needs_points():
    assert fit_regimes([1, 2], [0.1, 0.01]) == {"fast": None, "slow": None, "handover_order": None}
    # zero and missing deviations are left out, not taken as log(0)
    values = [0.1, None, 0.0, 1e-4, 1e-5, 1e-6, 7e-7, 7e-7 * 7 / 8, 7e-7 * 7 / 9]
    fit = fit_regimes(range(1, 10), values)
    assert fit["fast"]["orders"] == [1, 6] and fit["slow"]["orders"] == [7, 9]
    assert fit["fast"]["factor_per_order"] == pytest.approx(0.1, rel=1e-9)
    assert fit["slow"]["slope"] == pytest.approx(-1.0, rel=1e-9)


def test_pade_part_of_a_sinusoid_is_the_frequency_response_error():
    """A sine of integer cycles: the Padé part is (P_n(jω0) - e^{-jω0τ}) times it, as scipy evaluates P_n."""
    dt, tau, n, w0 = 1 / 120, 0.3, 3, 2 * np.pi * 2.0
    t = np.arange(2400) * dt
    u = np.sin(w0 * t) * (t >= 0)
    ol = DelayReplay(u, tau, dt)
    part = ol.pade_part(n)
    num, den = (
        PadeApproximant(tau, n).to_control("tf").num[0][0],
        PadeApproximant(tau, n).to_control("tf").den[0][0],
    )
    _, p = signal.freqs(num, den, worN=[w0])
    err = p[0] - np.exp(-1j * w0 * tau)
    expected = np.imag(err * np.exp(1j * w0 * t))  # the steady response to sin(w0 t)
    mid = slice(600, 1800)  # away from the start (no pre-history) and the taper
    assert np.max(np.abs(part[mid] - expected[mid])) < 1e-3 * abs(err)
    assert abs(err) > 1e-3  # a real error at this order
    # a unit sine all along u shows as a line of height 1
    k = np.argmin(np.abs(ol.omega - w0))
    assert ol.amplitude()[k] == pytest.approx(1.0, rel=0.02)


def test_band_order_against_a_brute_force_scan():
    """The smallest n with |e^{-jωτ} - P_n(jω)| < 0.01 on all of [0, 50] rad/s, by scipy on a fine grid."""
    tau, omega, tol = 0.3, 50.0, 0.01
    grid = np.linspace(0.0, omega, 20001)

    def max_error(n: int) -> float:
        tf = PadeApproximant(tau, n).to_control("tf")
        _, p = signal.freqs(tf.num[0][0], tf.den[0][0], worN=grid)
        return float(np.max(np.abs(p - np.exp(-1j * grid * tau))))

    brute = next(n for n in range(1, 40) if max_error(n) < tol)
    assert 5 < brute < 20
    assert band_order(tau, omega, tol, hi=40) == brute
    assert band_order(tau, 1e6, tol, hi=20) is None


@pytest.mark.jsbsim
def test_delay_input_is_the_logged_ring_input(tmp_path):
    """The delay input rebuilt from the unlogged signals equals the newest ring sample a logged run stores."""
    from sim.logs.recorder import run_logged

    spec = RunSpec.from_scenario(
        "pitch_step", ['pilot.kind="PD-1O-TD"', "pilot.params={Kp=0.03,Tp=0.3,T1=0.1}"], duration=2.0
    )
    result = run_logged(spec, tmp_path, output_dir=tmp_path)
    assert result.ok
    eq_order = 1  # PD-1O-TD: one equaliser state, then the ring, newest sample first
    logged = result.signals[f"pilot_state_{eq_order}"]
    rebuilt = delay_input(spec, result.signals)
    # the executor sums the equaliser's matrix column by column, the block row by row: rounding apart
    np.testing.assert_allclose(rebuilt, logged, rtol=1e-12, atol=1e-18)
    assert np.max(np.abs(logged)) > 0.01  # the equaliser's lead shows in it: not just Kp·error
    assert np.max(np.abs(rebuilt - 0.03 * result.signals["error"])) > 1e-3


@pytest.mark.jsbsim
def test_pitch_step_reproduces_the_independent_numbers_and_slow_slope():
    """Each max|Δθ| within 15 % of the independent measurement's; the fitted slow slope within
    0.15 of the slope of those numbers."""
    spec = RunSpec.from_scenario("pitch_step")
    orders = sorted(INDEPENDENT_STEP)
    result = convergence_study(spec, orders=orders, linear=False, tolerances=())
    (case,) = result["cases"]
    measured = {r["order"]: r["nonlinear"]["max_abs_dtheta_deg"] for r in case["rows"]}
    for n, ref in INDEPENDENT_STEP.items():
        assert measured[n] == pytest.approx(ref, rel=0.15), n
    fit = case["regimes"]["nonlinear"]
    first, last = fit["slow"]["orders"]
    assert first <= 64 and last == 500
    slow = [n for n in orders if first <= n <= last]
    reference_slope = np.polyfit(np.log(slow), np.log([INDEPENDENT_STEP[n] for n in slow]), 1)[0]
    assert fit["slow"]["slope"] == pytest.approx(reference_slope, abs=0.15)
    assert -1.2 < fit["slow"]["slope"] < -0.6
    # from n = 64 the Padé part is gone: the hold part is all of the predicted deviation
    rows = {r["order"]: r["predicted"] for r in case["rows"]}
    assert rows[64]["pade_dtheta_deg"] < 1e-3 * rows[64]["hold_dtheta_deg"]
    assert rows[8]["regime"] == "fast" and rows[128]["regime"] == "slow"


SCENARIOS = [
    ("pitch_step", 8.0),
    ("pitch_sum_of_sines", 30.0),
    ("glide_path_c172p", 60.0),
]


@pytest.mark.jsbsim
@pytest.mark.parametrize("scenario, duration", SCENARIOS)
def test_prediction_brackets_the_measured_min_order(scenario, duration):
    spec = RunSpec.from_scenario(scenario, duration=duration)
    result = convergence_study(spec, orders=range(1, 25), linear=False)
    (case,) = result["cases"]
    for tol, m in case["min_order"].items():
        lo, hi = m["bracket"]
        assert m["measured"] is not None, tol
        assert lo <= m["measured"] <= hi, (tol, m)
        assert abs(m["predicted"] - m["measured"]) <= 1, (tol, m)  # the prediction is within one order
        assert hi < 2 * m["measured"] + 2  # a bracket that says something


@pytest.mark.jsbsim
def test_smooth_command_keeps_the_fast_regime_far_below_the_step():
    """No jump: the Padé part falls exponentially to ~1e-9 deg; the step's stays ~1e-4 (its jump)."""
    orders = [1, 2, 3, 4, 6, 8, 11, 14, 20]
    step = convergence_study(RunSpec.from_scenario("pitch_step", duration=8.0), orders=orders, linear=False)
    smooth = convergence_study(
        RunSpec.from_scenario("pitch_step", [SMOOTH], duration=8.0), orders=orders, linear=False
    )
    s_rows = {r["order"]: r for r in smooth["cases"][0]["rows"]}
    t_rows = {r["order"]: r for r in step["cases"][0]["rows"]}
    # the band-limited Padé error: exponential for the smooth command, algebraic for the step
    assert s_rows[14]["predicted"]["pade_dtheta_deg"] < 1e-7
    assert t_rows[14]["predicted"]["pade_dtheta_deg"] > 1e-4
    s_drop = s_rows[1]["predicted"]["pade_dtheta_deg"] / s_rows[8]["predicted"]["pade_dtheta_deg"]
    t_drop = t_rows[1]["predicted"]["pade_dtheta_deg"] / t_rows[8]["predicted"]["pade_dtheta_deg"]
    assert s_drop > 1e5 and t_drop < 1e3
    # JSBSim: the smooth command's deviation at its hand-over is far below the step's at the step's
    s_fit, t_fit = smooth["cases"][0]["regimes"]["nonlinear"], step["cases"][0]["regimes"]["nonlinear"]
    s_level = min(r["nonlinear"]["max_abs_dtheta_deg"] for r in s_rows.values() if r["order"] <= 8)
    t_level = min(r["nonlinear"]["max_abs_dtheta_deg"] for r in t_rows.values() if r["order"] <= 8)
    assert s_level < t_level / 30
    assert s_fit["fast"] is not None and t_fit["fast"] is not None


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"methods": ("foh", "cubic")}, "--methods"),
        ({"orders": (0, 4)}, "1..500"),
        ({"orders": (4, 501)}, "1..500"),
        ({"tolerances": (0.0,)}, "tolerance"),
        ({"rates": (1e9,)}, "rate_hz"),
    ],
)
def test_bad_input_is_a_config_error(kwargs, message):
    spec = RunSpec.from_scenario("pitch_step", duration=0.5)
    with pytest.raises(ConfigError, match=message):
        convergence_study(spec, **kwargs)


def test_predicted_min_order_checks_the_tolerance():
    spec = RunSpec.from_scenario("pitch_step", duration=0.5)
    with pytest.raises(ConfigError, match="tolerance"):
        predicted_min_order(spec, -1.0)
