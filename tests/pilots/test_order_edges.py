"""Order selection at its edges: the bound's E(n) ≤ 1 at the tie, the searches, results, messages.

Truth here is closed forms (the lag 10/(0.4 s + 1)), python-control's ``pade`` and brute force
in the test, not the module's own numbers.
"""

from __future__ import annotations

import math
import re
import warnings
from fractions import Fraction

import control
import numpy as np
import pytest

from pilots.errors import ConfigError
from pilots.order import abs_maxima, minimum_order, signed_maxima
from pilots.order_bound import (
    bisect_passing_order,
    crossover_frequency,
    log_bound_error,
    log_error_bound,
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


# -- the phase argument's skip (module docstring of pilots.order), at its edges ----------------
def test_signed_is_never_skipped_by_the_phase_argument():
    # signed maxima pass a large negative error, so no order is ruled out (mme skips 1..30 here)
    result = minimum_order(*PAPER, 10.0, 0.002, "signed", max_order=2)
    assert result.orders == (1, 2) and result.note is None


@pytest.mark.parametrize("criterion, factor", [("mme", 2.0), ("abs", math.sqrt(2.0))])
def test_the_skip_note_gives_the_band_and_the_proven_error(criterion, factor):
    # τ = 10, W = 10: Ω_n = (n+1)π/τ <= W for n <= 30; |G0| falls, so its minimum on [0, Ω_30]
    # is |G0(Ω_30)| = 10/sqrt(1 + (0.4 Ω_30)²); the proven error is factor × that
    omega = 31 * math.pi / 10.0
    bound = factor * 10 / math.hypot(1, 0.4 * omega)
    result = minimum_order(*PAPER, 10.0, 0.002, criterion, max_order=31)
    assert result.orders == (31,)
    assert result.note == (
        f"orders 1..30 fail: P_n lags the delay by π below ω = (n+1)π/tau <= {omega:.6g} rad/s, "
        f"where the error is >= {bound:.6g} > delta"
    )


def test_orders_ruled_out_at_the_band_edge_tie():
    # τ = π, W = 31: Ω_30 = 31π/π = 31 = W exactly, and "Ω_n <= W" rules order 30 out too
    assert 31 * math.pi / math.pi == 31.0
    result = minimum_order(*PAPER, math.pi, 0.002, "mme", w_max=31.0, max_order=31)
    assert result.orders[0] == 31 and result.note.startswith("orders 1..30 fail")


def test_the_skip_keeps_its_slack_of_1e_9():
    # δ = 2|G0(Ω_30)| (τ = 10, W = 10): order 30's proven error equals δ, within the 1e-9 slack,
    # so it is evaluated, not skipped; at 3/4 of it, order 30 provably fails
    omega = 31 * math.pi / 10.0
    tie = 2 * 10 / math.hypot(1, 0.4 * omega)
    at_tie = minimum_order(*PAPER, 10.0, tie, "mme", max_order=30)
    assert at_tie.orders[0] == 30 and at_tie.note.startswith("orders 1..29 fail")
    below = minimum_order(*PAPER, 10.0, 0.75 * tie, "mme", max_order=31)
    assert below.orders[0] == 31 and below.note.startswith("orders 1..30 fail")


def test_only_order_1_ruled_out():
    # τ = 0.7, W = 10: Ω_1 = 2π/0.7 = 8.98 <= 10 < Ω_2 = 13.5, and 2|G0(Ω_1)| = 5.4 > δ
    result = minimum_order(*PAPER, 0.7, 0.002, "mme", max_order=2)
    assert result.orders == (2,) and result.note.startswith("orders 1..1 fail")


def test_every_order_ruled_out_evaluates_none():
    result = minimum_order(*PAPER, 10.0, 0.002, "mme", max_order=20)
    assert result.order is None and result.orders == () and result.note.startswith("orders 1..20 fail")


def test_the_fine_grids_ripple_limit_at_its_tie():
    # 40 points per ripple period 2π/τ on at most 2**18 + 1 points: τ·W up to 2π·2**18/40 rad
    span = 2 * math.pi * 2**18 / 40
    with pytest.raises(
        ConfigError,
        match=rf"^tau × w_max = {span * (1 + 1e-6):.6g} rad is more than .*\({span:.6g} rad: 40 points per ripple period 2π/tau, at most 262145 points\)",
    ):
        minimum_order(*PAPER, 10.0, 0.002, "signed", w_max=span * (1 + 1e-6) / 10.0, max_order=1)
    result = minimum_order(*PAPER, 10.0, 1e6, "signed", w_max=span / 10.0 * (1 - 1e-12), max_order=1)
    assert result.order == 1  # just inside: accepted (δ = 1e6: order 1 meets it)


@pytest.mark.parametrize("order", [0, -3, True, 2.5, "3", None])
def test_the_bound_order_check_refuses_by_name(order):
    with pytest.raises(ConfigError, match=rf"^order must be an integer >= 1, got {re.escape(repr(order))}$"):
        log_error_bound(1.0, TAU, order)


def test_log_error_bound_names_tau_takes_any_real_frequency_and_does_not_warn():
    with pytest.raises(ConfigError, match=r"^tau must be a number in \[0.0001, 10\] s, got 0.0$"):
        log_error_bound(1.0, 0.0, 3)
    exact = math.log(2) + 7 * math.log(math.e * 0.5 * TAU / 12)
    assert float(log_error_bound(Fraction(1, 2), TAU, 3)) == pytest.approx(exact, rel=1e-14)
    assert log_error_bound([Fraction(1, 2), 2], TAU, 3).dtype == np.float64
    assert float(log_error_bound(np.int64(10**6), TAU, 3)) == pytest.approx(math.log(2), rel=1e-15)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert float(log_error_bound(0.0, TAU, 3)) == -math.inf


def test_crossover_frequency_below_the_grid():
    # |1/(s+1)| = 1/sqrt(1+ω²) = δ/2 at ω = sqrt((2/δ)² − 1): for δ/2 = 1 − ε the crossing
    # sqrt(2ε − ε²)/(1 − ε) ≈ 4.5e-7 rad/s is below the log grid's start (1e-6 × the pole);
    # the grid's point at ω = 0 brackets it (computed |G0| carries ~1e-16 of rounding: 1e-3 here)
    eps = 1e-13
    delta = 2 * (1 - eps)
    e = 1 - delta / 2  # the ε that δ holds exactly
    expected = math.sqrt(2 * e - e * e) / (1 - e)
    assert expected < 1e-6
    got = crossover_frequency(StablePlant([1.0], [1.0, 1.0]), delta)
    assert got == pytest.approx(expected, rel=1e-2)


def test_crossover_frequency_below_the_grid_of_complex_poles():
    # the same below the grid for 1/(s² + 1.6 s + 1) (poles -0.8 ± 0.6j: no pole puts ω = 0 in
    # the grid): |G0|⁻² = 1 + 0.56 ω² + ω⁴ = (2/δ)², a quadratic in u = ω² (no cancellation)
    delta = 2 * (1 - 1e-13)
    e = 1 - delta / 2
    c = (2 * e - e * e) / (1 - e) ** 2  # (2/δ)² − 1
    expected = math.sqrt(2 * c / (0.56 + math.sqrt(0.56**2 + 4 * c)))
    assert expected < 1e-6
    got = crossover_frequency(StablePlant([1.0], [1.0, 1.6, 1.0]), delta)
    assert got == pytest.approx(expected, rel=1e-2)
