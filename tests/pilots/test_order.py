"""pilots.order: criteria, accuracy of the delay error, the bound (2.9) and bad input."""

from __future__ import annotations

import math

import mpmath
import numpy as np
import pytest

from pilots import error_bound, exact_coefficients
from pilots.order import (
    CRITERIA,
    delay_error,
    minimum_order,
    model_error,
    model_matching_error,
    signed_maxima,
)
from pilots.order_bound import crossover_frequency, log_bound_error, log_error_bound
from pilots.plant import StablePlant, supremum

PAPER = ([10.0], [0.4, 1.0])


@pytest.mark.parametrize("criterion, expected", [("signed", 5), ("abs", 6), ("mme", 6)])
def test_paper_plant_orders_at_delta_0002(criterion, expected):
    result = minimum_order(*PAPER, 0.5, 0.002, criterion)
    assert result.order == expected
    assert result.orders == tuple(range(1, expected + 1))
    assert result.errors[-1] <= 0.002 < result.errors[-2]


def test_signed_on_paper_grid_is_table1():
    result = minimum_order(*PAPER, 0.5, 0.002, "signed", grid="paper")
    assert result.order == 5
    assert result.dP[0] == pytest.approx(4.7642, abs=5e-5)
    assert result.dQ[3] == pytest.approx(0.0012, abs=5e-5)


def test_mme_at_n5_comes_from_negative_dq_at_band_edge():
    plant = StablePlant(*PAPER)
    mme = model_matching_error(plant, 0.5, 5)
    d = model_error(plant, 10.0, 0.5, 5)
    assert mme == pytest.approx(abs(d), rel=1e-9)  # the sup sits at ω = W = 10
    assert d.imag == pytest.approx(-0.0063688, rel=1e-4)
    assert signed_maxima(plant, 0.5, 5)[1] < 1e-4  # the signed criterion cannot see it


def test_delay_error_n1_closed_form():
    w = np.linspace(0.0, 40.0, 401)
    x = 0.5 * w
    p1 = (2 - 1j * x) / (2 + 1j * x)
    np.testing.assert_allclose(delay_error(w, 0.5, 1), np.exp(-1j * x) - p1, atol=1e-15)


@pytest.mark.parametrize("order, omega", [(6, 0.2), (6, 2.0), (12, 1.0), (30, 5.0)])
def test_delay_error_without_cancellation_vs_mpmath(order, omega):
    with mpmath.workdps(80):
        c = [mpmath.mpf(f.numerator) / f.denominator for f in exact_coefficients(order)]
        z = mpmath.mpc(0, omega * 0.3)
        num = sum((-1) ** k * ck * z**k for k, ck in enumerate(c))
        den = sum(ck * z**k for k, ck in enumerate(c))
        exact = complex(mpmath.exp(-z) - num / den)
    ours = complex(delay_error(omega, 0.3, order))
    assert abs(ours - exact) <= 1e-14 + 1e-9 * abs(exact)


@pytest.mark.parametrize("order", [1, 2, 5, 13, 40])
def test_bound_29_holds(order):
    x = np.linspace(0.0, 4 * order / np.e, 4001)[1:]
    err = np.abs(delay_error(x, 1.0, order))
    big = err > 1e-11  # above the rounding floor
    assert np.all(np.log(err[big]) <= log_error_bound(x[big], 1.0, order) + 1e-12)


def test_log_bound_matches_pilots_error_bound_and_scales_past_500():
    w = np.linspace(0.1, 80.0, 50)
    np.testing.assert_allclose(np.exp(log_error_bound(w, 0.5, 20)), error_bound(w, 0.5, 20), rtol=1e-12)
    big = log_error_bound(np.array([1.0, 1e5, 1e9]), 0.5, 10**6)
    assert np.all(np.isfinite(big[:2])) and big[0] < -1e7 and big[2] == pytest.approx(math.log(2))


def test_crossover_frequency_closed_form():
    for delta in (0.02, 1e-4):
        expected = math.sqrt((20 / delta) ** 2 - 1) / 0.4
        assert crossover_frequency(StablePlant(*PAPER), delta) == pytest.approx(expected, rel=1e-10)
    assert crossover_frequency(StablePlant([0.001], [1.0, 1.0]), 0.01) == 0.0


def test_bound_order_is_the_first_with_e_le_1():
    plant = StablePlant(*PAPER)
    result = minimum_order(*PAPER, 0.5, 0.02, "bound")
    wx = result.omega_x
    assert result.order == 850
    assert log_bound_error(plant, 0.5, 850, wx) <= math.log(0.02)
    assert log_bound_error(plant, 0.5, 849, wx) > math.log(0.02)
    assert 4 * 850 / (np.e * 0.5) >= wx  # E(n) <= 1 needs the corner beyond ω_x


PLANTS = [
    ([10.0], [0.4, 1.0]),
    ([1.0], [1.0, 2.0, 1.0]),
    ([4.0], [1.0, 0.4, 4.0]),  # lightly damped resonance at 2 rad/s
    ([100.0], [1.0, 17.0, 80.0, 100.0]),
    ([2.0, 6.0], [1.0, 11.0, 34.0, 24.0]),
]


@pytest.mark.parametrize("num, den", PLANTS)
@pytest.mark.parametrize("tau, delta", [(0.5, 0.02), (0.3, 2e-3), (0.2, 1e-4)])
def test_bound_never_below_mme(num, den, tau, delta):
    mme = minimum_order(num, den, tau, delta, "mme")
    bound = minimum_order(num, den, tau, delta, "bound")
    assert mme.order is not None and bound.order is not None
    assert bound.order >= mme.order


def test_supremum_converges_to_interior_and_edge_maxima():
    value, arg = supremum(lambda w: -((w - 3.3) ** 2) + 1.5, 10.0)
    assert value == pytest.approx(1.5, abs=1e-12) and arg == pytest.approx(3.3, abs=1e-5)
    value, arg = supremum(lambda w: np.sin(w), 2.0)  # interior maximum at π/2
    assert value == pytest.approx(1.0, abs=1e-12)
    value, arg = supremum(lambda w: w, 7.0)
    assert (value, arg) == (7.0, 7.0)


def test_fine_sup_agrees_with_brute_force_grid():
    plant = StablePlant([4.0], [1.0, 0.4, 4.0])
    w = np.linspace(0.0, 10.0, 1_000_001)
    brute = np.max(np.abs(model_error(plant, w, 0.3, 3)))
    assert model_matching_error(plant, 0.3, 3) == pytest.approx(brute, rel=1e-8)


@pytest.mark.parametrize(
    "num, den, match",
    [
        ([1.0, 1.0], [1.0, 1.0], "strictly proper"),
        ([1.0, 0.0, 0.0], [1.0, 1.0], "strictly proper"),
        ([1.0], [1.0, -1.0], "stable"),
        ([1.0], [1.0, 0.0], "stable"),
        ([1.0], [1.0, 0.0, 4.0], "stable"),
        ([0.0], [1.0, 1.0], "numerator"),
        ([float("nan")], [1.0, 1.0], "finite"),
        (["a"], [1.0, 1.0], "numbers"),
    ],
)
def test_bad_plants(num, den, match):
    with pytest.raises(ValueError, match=match):
        minimum_order(num, den, 0.5, 0.01)


def test_leading_zeros_are_dropped():
    assert StablePlant([0.0, 10.0], [0.0, 0.4, 1.0]).den == (0.4, 1.0)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"delta": 0.0}, r"delta must be a number in \[1e-12, 1e\+06\], got 0.0"),
        ({"delta": -1.0}, "delta"),
        ({"w_max": 0.0}, r"w_max must be a number in \[1e-06, 1e\+06\] rad/s, got 0.0"),
        ({"tau": -0.5}, "tau"),
        ({"criterion": "bogus"}, "criterion must be one of signed, abs, mme, bound"),
        ({"grid": "coarse"}, "grid must be one of"),
        ({"criterion": "bound", "grid": "paper"}, "grid 'paper'"),
        ({"max_order": 501}, "max_order"),
    ],
)
def test_bad_arguments(kwargs, match):
    args = {"tau": 0.5, "delta": 0.01, **kwargs}
    with pytest.raises(ValueError, match=match):
        minimum_order(*PAPER, **args)


def test_not_reached_returns_none():
    result = minimum_order(*PAPER, 0.5, 1e-12, "mme", max_order=3)
    assert result.order is None and result.orders == (1, 2, 3)
    assert set(CRITERIA) == {"signed", "abs", "mme", "bound"}


def test_to_dict_has_required_keys():
    data = minimum_order(*PAPER, 0.5, 0.002, "bound").to_dict()
    assert data["order"] == 8495 and data["criterion"] == "bound"
    assert len(data["errors"]) == len(data["orders"]) == len(data["log10_errors"])


# -- searches that cannot succeed stop at once ------------------------------------------
def _brute_force_mme_order(num, den, tau, delta, top):
    plant = StablePlant(num, den)
    errors = {n: model_matching_error(plant, tau, n) for n in range(1, top + 1)}
    return next(n for n, e in errors.items() if e <= delta), errors


def test_orders_ruled_out_by_the_phase_argument_are_skipped_not_changed():
    tau, delta = 10.0, 0.002
    result = minimum_order(*PAPER, tau, delta, "mme")
    expected, errors = _brute_force_mme_order(*PAPER, tau, delta, result.order)
    assert result.order == expected
    # (n+1)π/τ <= W = 10 for n <= 30; |G0| >= 10/sqrt(1 + (0.4·10)^2) = 2.43 there
    skipped = [n for n in errors if n < result.orders[0]]
    assert skipped == list(range(1, 31)) and "1..30 fail" in result.note
    assert all(errors[n] >= 2 * 10 / math.hypot(1, 0.4 * (n + 1) * math.pi / tau) for n in skipped)
    assert result.errors == tuple(errors[n] for n in result.orders)


@pytest.mark.parametrize("criterion", ["mme", "abs"])
def test_longest_delay_skips_the_orders_the_phase_argument_rules_out(criterion):
    import time

    t0 = time.perf_counter()
    result = minimum_order(*PAPER, 10.0, 1e-12, criterion, max_order=40)
    assert time.perf_counter() - t0 < 10.0
    # (n+1)π/τ <= W = 10 rad/s for n <= 30: those orders lag by a half-turn inside the band
    assert result.order is None and result.orders[0] == 31 and "orders 1..30 fail" in result.note
    # the proof's witness, checked directly: at n = 30 some ω <= 31π/τ has |e - P_n| = 2
    omega = np.linspace(0.0, 31 * math.pi / 10.0, 20001)
    assert np.max(np.abs(delay_error(omega, 10.0, 30))) == pytest.approx(2.0, abs=1e-6)


def test_unreachable_delta_and_unresolvable_tau_are_config_errors():
    from pilots.errors import ConfigError

    for criterion in ("signed", "abs", "mme"):
        with pytest.raises(ConfigError, match=r"delta must be a number in \[1e-12, 1e\+06\], got 1e-300"):
            minimum_order(*PAPER, 0.5, 1e-300, criterion)
        # inside the stated range but below the rounding floor 1e-13 × max|G0| (= 1e-9 here)
        with pytest.raises(ConfigError, match=r"rounding noise"):
            minimum_order([1e4], [0.4, 1], 0.5, 1e-10, criterion)
    with pytest.raises(ConfigError, match=r"tau must be a number in \[0.0001, 10\] s, got 1000000"):
        minimum_order(*PAPER, 1e6, 0.002, "signed")
    # just above the floor is still reachable (the errors' noise is ~1.5e-14 here)
    assert minimum_order(*PAPER, 0.5, 1e-12, "mme", max_order=20).order is not None
