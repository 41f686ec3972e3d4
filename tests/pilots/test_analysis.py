"""pilots.analysis: closed-form margins of ωc·e^{-sτ}/s, Padé convergence, poles, tuning, errors."""

import itertools
import math

import control
import numpy as np
import pytest
from scipy.optimize import brentq

from pilots import DelaySpec, PilotSpec
from pilots.analysis import OpenLoop, analyze, as_plant, closed_loop_poles, gain_for_crossover, margins

INTEGRATOR = ([1.0], [1.0, 0.0])


@pytest.mark.parametrize("wc, tau", [(2.0, 0.2), (1.0, 0.3), (5.0, 0.1), (0.5, 0.5), (3.0, 0.4)])
def test_integrator_with_p_td_matches_the_closed_form(p_td, wc, tau):
    m = analyze(p_td(wc, tau), INTEGRATOR, orders=[]).exact
    pm = 90.0 - wc * tau * 180.0 / math.pi
    gm = math.pi / (2 * wc * tau)
    assert m.crossover_rad_s == pytest.approx(wc, rel=1e-12)
    # exact to rounding
    assert m.phase_margin_deg == pytest.approx(pm, abs=1e-9)
    assert m.gain_margin == pytest.approx(gm, rel=1e-12)
    assert m.pio_freq_rad_s == pytest.approx(math.pi / (2 * tau), rel=1e-12)
    assert m.critical_gain == pytest.approx(math.pi / (2 * tau), rel=1e-12)


def test_pade_orders_converge_to_the_exact_delay(p_td):
    wc, tau = 2.0, 0.3
    a = analyze(p_td(wc, tau), INTEGRATOR, orders=[1, 2, 3, 4, 6, 8, 16])
    pm_err = [abs(a.orders[n].margins.phase_margin_deg - a.exact.phase_margin_deg) for n in a.orders]
    gm_err = [abs(a.orders[n].margins.gain_margin / a.exact.gain_margin - 1) for n in a.orders]
    assert all(x > y for x, y in itertools.pairwise(gm_err[:6]))
    assert all(x >= y for x, y in itertools.pairwise(pm_err[:5]))
    assert gm_err[0] > 0.1  # Padé-1 overestimates the critical gain by > 10 % here
    assert gm_err[5] < 1e-8 and pm_err[5] < 1e-8
    assert a.orders[16].margins.critical_gain == pytest.approx(a.exact.critical_gain, rel=1e-10)


def test_pade_1_closed_loop_poles_match_the_characteristic_polynomial(p_td):
    k, tau = 2.0, 0.3
    poles = closed_loop_poles(p_td(k, tau), INTEGRATOR, 1)
    # s(1 + sτ/2) + K(1 - sτ/2) = τ/2 s² + (1 - Kτ/2) s + K
    expected = np.roots([tau / 2, 1 - k * tau / 2, k])
    assert np.sort_complex(poles) == pytest.approx(np.sort_complex(expected), rel=1e-12)


@pytest.mark.parametrize("order", [4, 8, 30])
def test_padé_loop_is_stable_just_below_and_unstable_just_above_its_critical_gain(p_td, order):
    tau = 0.3
    crit = margins(OpenLoop(p_td(1.0, tau), INTEGRATOR, order)).critical_gain
    below = analyze(p_td(0.99 * crit, tau), INTEGRATOR, orders=[order]).orders[order]
    above = analyze(p_td(1.01 * crit, tau), INTEGRATOR, orders=[order]).orders[order]
    assert below.stable and not above.stable
    # at the critical gain a closed-loop pole pair sits on the imaginary axis at the PIO frequency
    at = closed_loop_poles(p_td(crit, tau), INTEGRATOR, order)
    top = at[np.argmax(at.real)]
    assert abs(top.real) < 1e-6 and abs(top.imag) == pytest.approx(below.margins.pio_freq_rad_s, rel=1e-6)


def test_open_loop_matches_the_pilot_and_plant_frequency_responses():
    spec = PilotSpec("PD-1O-TD", {"Kp": 3.0, "Tp": 0.8, "T1": 0.2}, DelaySpec("exact", 0.25))
    num, den = [2.0, 1.0], [1.0, 1.4, 4.0, 0.0]
    w = np.geomspace(1e-2, 1e3, 400)
    plant = np.polyval(num, 1j * w) / np.polyval(den, 1j * w)
    exact = OpenLoop(spec, (num, den)).frequency_response(w)
    assert exact == pytest.approx(spec.frequency_response(w) * plant, rel=1e-10)
    pade = OpenLoop(spec, (num, den), 3).frequency_response(w)
    ref = spec.with_delay(DelaySpec("pade", 0.25, 3)).frequency_response(w) * plant
    assert pade == pytest.approx(ref, rel=1e-10)


def test_state_space_and_transfer_function_plants_agree(p_td):
    sys_tf = control.tf([4.0, 2.0], [1.0, 3.0, 5.0, 1.0])
    spec = p_td(1.5, 0.2)
    a = analyze(spec, sys_tf, orders=[2]).to_dict()
    b = analyze(spec, control.tf2ss(sys_tf), orders=[2]).to_dict()
    assert set(a["exact"]) == set(b["exact"])
    for key, value in a["exact"].items():
        if isinstance(value, float):
            assert b["exact"][key] == pytest.approx(value, rel=1e-8)
        elif isinstance(value, list) and value and isinstance(value[0], dict):
            assert [list(x.values()) for x in b["exact"][key]] == [
                pytest.approx(list(x.values()), rel=1e-8) for x in value
            ]
        else:
            assert b["exact"][key] == value
    assert np.array(b["orders"]["2"]["closed_loop_poles"]) == pytest.approx(
        np.array(a["orders"]["2"]["closed_loop_poles"]), rel=1e-8
    )


def test_crossover_tuning_puts_the_crossover_at_the_target():
    spec = PilotSpec("crossover", {"Kp": 1.0, "element": "rate"}, DelaySpec("exact", 0.3))
    tuned = gain_for_crossover(spec, ([3.0], [1.0, 0.0]), 2.5)  # Yc = 3/s, Yp = Kp e^{-sτ}
    assert tuned.params["Kp"] == pytest.approx(2.5 / 3.0, rel=1e-12)
    assert margins(OpenLoop(tuned, ([3.0], [1.0, 0.0]))).crossover_rad_s == pytest.approx(2.5, rel=1e-10)
    # a second-order plant with a lag pilot
    spec = PilotSpec("crossover", {"Kp": 1.0, "element": "short_period", "TI": 0.5}, DelaySpec("exact", 0.3))
    plant = ([10.0], [1.0, 2.0, 10.0])
    tuned = gain_for_crossover(spec, plant, 3.0)
    assert 3.0 in [pytest.approx(w, rel=1e-9) for w in margins(OpenLoop(tuned, plant)).gain_crossings_rad_s]


def test_no_crossings_give_none(p_td):
    m = margins(OpenLoop(p_td(0.1, 0.3), ([1.0], [1.0, 1.0])))  # |L| < 1 everywhere
    assert m.crossover_rad_s is None and m.phase_margin_deg is None
    # the delay still crosses -180°: atan(ω) + 0.3 ω = π, where 1/|L| = sqrt(1 + ω²)/0.1
    w180 = brentq(lambda w: math.atan(w) + 0.3 * w - math.pi, 1.0, 100.0, xtol=1e-14)
    assert m.pio_freq_rad_s == pytest.approx(w180, rel=1e-10)
    assert m.gain_margin == pytest.approx(math.hypot(1.0, w180) / 0.1, rel=1e-10)
    m = margins(OpenLoop(PilotSpec("P-TD", {"Kp": 2.0}, DelaySpec("none", 0.3)), INTEGRATOR))
    assert m.phase_margin_deg == pytest.approx(90.0) and m.gain_margin is None


@pytest.mark.parametrize(
    "plant, match",
    [
        (([1.0, 0.0, 0.0], [1.0, 0.0]), "improper"),
        (([], [1.0, 0.0]), "numerator --num must be a non-empty list"),
        (([1.0], []), "denominator --den must be a non-empty list"),
        (([1.0], [0.0, 0.0]), "denominator is zero"),
        (([0.0], [1.0, 1.0]), "numerator is zero"),
        (([1.0], [1.0, math.nan]), "list of finite numbers, got"),
        (control.tf([[[1.0]], [[1.0]]], [[[1.0, 1.0]], [[1.0, 2.0]]]), "SISO"),
        (control.tf([1.0], [1.0, 1.0], 0.1), "continuous"),
    ],
)
def test_bad_plants_raise_value_error(p_td, plant, match):
    with pytest.raises(ValueError, match=match):
        analyze(p_td(1.0, 0.3), plant, orders=[1])


def test_bad_delays_and_orders(p_td):
    with pytest.raises(ValueError, match=r"tau must be a number in \[0.0001, 10\] s"):
        p_td(1.0, 0.0)
    with pytest.raises(ValueError, match=r"tau must be a number in \[0.0001, 10\] s"):
        p_td(1.0, -0.1)
    with pytest.raises(ValueError, match="needs a pilot delay"):
        OpenLoop(PilotSpec("P-TD", {"Kp": 1.0}, DelaySpec("none", 0.3)), INTEGRATOR, 2)
    with pytest.raises(ValueError, match=r"order must be an integer in 1\.\.500"):
        analyze(p_td(1.0, 0.3), INTEGRATOR, orders=[0])
    with pytest.raises(ValueError, match="crossover frequency must be"):
        gain_for_crossover(p_td(1.0, 0.3), INTEGRATOR, -1.0)
    with pytest.raises(TypeError, match="plant must be"):
        as_plant("1/s")
