"""Order selection at its edges: the bound's E(n) ≤ 1 at the tie, the searches, results, messages.

Truth here is closed forms (the lag 10/(0.4 s + 1)), python-control's ``pade`` and brute force
in the test, not the module's own numbers.
"""

from __future__ import annotations

import math

import control
import numpy as np
import pytest

from pilots.errors import ConfigError
from pilots.order import abs_maxima, minimum_order, signed_maxima
from pilots.order_bound import (
    bisect_passing_order,
    crossover_frequency,
    log_bound_error,
    smallest_passing_order,
)
from pilots.plant import StablePlant

PAPER = ([10.0], [0.4, 1.0])  # the seed paper's G0 = 10/(0.4 s + 1)
TAU = 0.5
# δ with E(3) = 1 to the last bit: found by stepping δ ulp by ulp from 2|G0(4n/(eτ))|, n = 3
# (the first try already gave log_bound_error == ln δ exactly)
TIE_DELTA = 5.448863196723182


def _lag(w):
    return 10.0 / (1 + 0.4j * np.asarray(w, dtype=float))


def test_bound_e_le_1_at_the_tie_selects_the_order():
    # E(n) = 1 exactly when ω_x = 4n/(eτ): there ε = 2|G0|·1 = δ (both sides of the kink)
    corner = 4 * 3 / (math.e * TAU)
    assert TIE_DELTA == pytest.approx(2 * abs(_lag(corner)), rel=1e-13)
    plant = StablePlant(*PAPER)
    omega_x = crossover_frequency(plant, TIE_DELTA)
    assert omega_x == pytest.approx(corner, rel=1e-13)
    assert log_bound_error(plant, TAU, 3, omega_x) == math.log(TIE_DELTA)  # the tie, in floats
    at_tie = minimum_order(*PAPER, TAU, TIE_DELTA, "bound")
    assert at_tie.order == 3  # E(3) ≤ 1 holds with equality
    assert at_tie.errors[at_tie.orders.index(3)] == TIE_DELTA
    below = minimum_order(*PAPER, TAU, math.nextafter(TIE_DELTA, 0.0), "bound")
    assert below.order == 4


def test_bound_result_carries_its_inputs_and_log10_errors():
    result = minimum_order(*PAPER, TAU, 0.02, "bound", w_max=7.0)
    assert (result.criterion, result.grid, result.delta, result.tau, result.w_max) == (
        "bound",
        "fine",
        0.02,
        TAU,
        7.0,
    )
    # log10 of each E(n)·δ: the closed form of the bound at ω_x (the maximum sits there while
    # ω_x is below the corner 4n/(eτ)): log10(2|G0(ω_x)|) + (2n+1)·log10(e ω_x τ/4n)
    wx = result.omega_x
    assert wx == pytest.approx(math.sqrt((20 / 0.02) ** 2 - 1) / 0.4, rel=1e-10)
    for n, log10_e in zip(result.orders, result.log10_errors, strict=True):
        corner = 4 * n / (math.e * TAU)
        if corner > wx:
            expected = math.log10(2 * abs(_lag(wx))) + (2 * n + 1) * math.log10(math.e * wx * TAU / (4 * n))
            assert log10_e == pytest.approx(expected, abs=1e-9)
    data = result.to_dict()
    assert data == {
        "order": result.order,
        "criterion": "bound",
        "delta": 0.02,
        "tau": TAU,
        "w_max": 7.0,
        "grid": "fine",
        "orders": list(result.orders),
        "errors": list(result.errors),
        "omega_x": wx,
        "log10_errors": list(result.log10_errors),
    }


def test_to_dict_of_signed_and_skipped_results():
    signed = minimum_order(*PAPER, TAU, 0.002, "signed", grid="paper")
    assert signed.to_dict() == {
        "order": 5,
        "criterion": "signed",
        "delta": 0.002,
        "tau": TAU,
        "w_max": 10.0,
        "grid": "paper",
        "orders": [1, 2, 3, 4, 5],
        "errors": list(signed.errors),
        "dP": list(signed.dP),
        "dQ": list(signed.dQ),
    }
    skipped = minimum_order(*PAPER, 10.0, 0.002, "mme")
    data = skipped.to_dict()
    assert set(data) == {"order", "criterion", "delta", "tau", "w_max", "grid", "orders", "errors", "note"}
    assert data["note"] == skipped.note and data["note"].startswith("orders 1..30 fail")


def _pade_error(w, order):
    """G0(jω)(e^{-jωτ} - P_n(jω)) from python-control's Padé polynomials (small n)."""
    num, den = control.pade(TAU, order)
    s = 1j * np.asarray(w, dtype=float)
    return _lag(w) * (np.exp(-s * TAU) - np.polyval(num, s) / np.polyval(den, s))


def test_maxima_on_a_given_grid_are_taken_on_that_grid():
    w = np.array([0.0, 1.0, 2.5, 4.0])  # coarse: the converged maxima are elsewhere
    d = _pade_error(w, 2)
    plant = StablePlant(*PAPER)
    got = abs_maxima(plant, TAU, 2, omega=w)
    assert got == pytest.approx((np.max(np.abs(d.real)), np.max(np.abs(d.imag))), rel=1e-12)
    assert signed_maxima(plant, TAU, 2, omega=w) == pytest.approx((np.max(d.real), np.max(d.imag)), rel=1e-12)
    fine = np.linspace(0.0, 10.0, 200_001)
    dense = _pade_error(fine, 2)
    assert abs_maxima(plant, TAU, 2) == pytest.approx(
        (np.max(np.abs(dense.real)), np.max(np.abs(dense.imag))), rel=1e-8
    )


def test_crossover_frequency_names_delta():
    with pytest.raises(ConfigError, match=r"^delta must be a finite number > 0, got 0.0$"):
        crossover_frequency(StablePlant(*PAPER), 0.0)


def test_log_bound_error_names_tau_and_is_minus_infinity_on_an_empty_band():
    plant = StablePlant(*PAPER)
    with pytest.raises(ConfigError, match=r"^tau must be a number in \[0.0001, 10\] s, got 20.0$"):
        log_bound_error(plant, 20.0, 3, 1.0)
    assert log_bound_error(plant, TAU, 3, 0.0) == -math.inf


@pytest.mark.parametrize("omega_x", [0.3, 1.0, 40.0, 3000.0])
@pytest.mark.parametrize("order", [1, 4, 60])
def test_log_bound_error_is_the_brute_force_maximum_of_2_9(order, omega_x):
    # ε(ω) = 2|G0|·min(1, eωτ/4n)^(2n+1) on (0, ω_x], maximised on a dense grid in the test
    w = np.concatenate([np.geomspace(omega_x * 1e-12, omega_x, 200_001), [4 * order / (math.e * TAU)]])
    w = w[w <= omega_x]
    ratio = np.minimum(1.0, math.e * w * TAU / (4 * order))
    log_eps = np.log(2 * np.abs(_lag(w))) + (2 * order + 1) * np.log(ratio)
    got = log_bound_error(StablePlant(*PAPER), TAU, order, omega_x)
    assert got == pytest.approx(float(np.max(log_eps)), abs=1e-9)


def test_smallest_passing_order_brute_force():
    for first in [1, 2, 3, 5, 8, 13, 64, 65, 100]:
        for top in [1, 2, 7, 64, 100, 129]:
            calls = []

            def passes(n, first=first, calls=calls):
                calls.append(n)
                return n >= first

            expected = first if first <= top else None
            assert smallest_passing_order(passes, top) == expected, (first, top)
            assert all(1 <= n <= top for n in calls)
    # the doubling: 1, 2, 4, ... then bisection between the last failure and the first pass
    seen = []
    smallest_passing_order(lambda n: seen.append(n) or n >= 5, 100)
    assert seen == [1, 2, 4, 8, 6, 5]
    assert bisect_passing_order(lambda n: n >= 1, 0, 1) == 1


@pytest.mark.parametrize("delta", [0.5, 0.02, 1e-4])
def test_crossover_frequency_of_a_plant_with_a_zero_at_the_origin(delta):
    # |s/(s+1)^2| = ω/(1+ω²) = δ/2: the last down-crossing is the larger root of a quadratic
    expected = (1 + math.sqrt(1 - delta**2)) / delta
    got = crossover_frequency(StablePlant([1.0, 0.0], [1.0, 2.0, 1.0]), delta)
    assert got == pytest.approx(expected, rel=1e-10)


@pytest.mark.parametrize("delta", [0.02, 2e-3])
def test_crossover_frequency_beyond_a_fast_zero(delta):
    # G0 = (s + 100)/((s + 1)(s + 2)): |G0|² = (ω² + 1e4)/((ω² + 1)(ω² + 4)) = (δ/2)² is a
    # quadratic in u = ω²; the zero is far above the poles, so ω_x lies far above them too
    q = (delta / 2) ** 2
    u = np.roots([q, 5 * q - 1, 4 * q - 1e4]).real.max()
    got = crossover_frequency(StablePlant([1.0, 100.0], [1.0, 3.0, 2.0]), delta)
    assert got == pytest.approx(math.sqrt(u), rel=1e-10)
