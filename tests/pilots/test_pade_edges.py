"""Padé numerics at their edges: cold builds, the float64 limits at their ties, messages, inputs.

The poles, the coefficients and the cascade realisation are cached per order
(``functools.cache``); a test that only ever sees a warm cache cannot see a wrong build, so the
cold-build tests here clear the caches first (``pilots.pade.clear_caches``).
"""

from __future__ import annotations

import math
import re
import sys
import warnings
from fractions import Fraction

import control
import mpmath
import numpy as np
import pytest
from scipy.optimize import brentq

from pilots import (
    PadeApproximant,
    error_bound,
    exact_coefficients,
    pade_coefficients,
    pade_polynomials,
    scaled_poles,
)
from pilots.errors import ConfigError
from pilots.pade import clear_caches


def _mp_poles(order: int) -> np.ndarray:
    """Zeros of sum c_k z^k by mpmath.polyroots on the exact coefficients (no pitl numerics)."""
    with mpmath.workdps(60):
        c = [mpmath.mpf(f.numerator) / f.denominator for f in exact_coefficients(order)]
        return np.array([complex(r) for r in mpmath.polyroots(c, maxsteps=500, extraprec=400, asc=True)])


def _cold() -> None:
    clear_caches()
    pade_coefficients._exact.cache_clear()


@pytest.mark.parametrize("order", [*range(1, 12), 20, 21, 50, 51])
def test_a_cold_build_gives_the_reference_poles(order):
    _cold()
    z = scaled_poles(order)
    if order <= 11:
        ref = _mp_poles(order)
    else:  # too ill-conditioned for polyroots: the sum of the zeros, -c_{n-1}/c_n = -n(n+1)
        ref = None
    assert z.size == order and np.all(z.real < 0)
    if ref is not None:
        assert max(np.min(np.abs(ref - p)) / abs(p) for p in z) <= 1e-13
    assert abs(z.sum() + order * (order + 1)) <= 1e-13 * order * (order + 1)
    # the product of the zeros is c_0/c_n·(-1)^n = (-1)^n (2n)!/n!
    log_prod = float(np.sum(np.log(np.abs(z))))
    assert log_prod == pytest.approx(math.lgamma(2 * order + 1) - math.lgamma(order + 1), rel=1e-13)
    # canonical layout: conjugate pairs adjacent (upper first) by |Im|, the real pole last
    pairs = z[: 2 * (order // 2)]
    np.testing.assert_array_equal(pairs[1::2], np.conj(pairs[0::2]))
    assert np.all(pairs[0::2].imag > 0) and np.all(np.diff(pairs[0::2].imag) > 0)
    if order % 2:
        assert z[-1].imag == 0.0


@pytest.mark.parametrize("order", [1, 2, 3, 6, 7])
def test_a_cold_cascade_realises_python_controls_pade(order):
    _cold()
    A, B, C, D = PadeApproximant(0.4, order).state_space()
    num, den = control.pade(0.4, order)
    w = np.array([0.0, 0.7, 3.0, 20.0])
    ss = np.array([(C @ np.linalg.solve(1j * wi * np.eye(order) - A, B) + D)[0, 0] for wi in w])
    np.testing.assert_allclose(ss, np.polyval(num, 1j * w) / np.polyval(den, 1j * w), rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(A + A.T + B @ B.T, 0.0, atol=1e-10 * np.abs(A).max())


def test_a_cold_coefficient_table_is_eq_2_8():
    _cold()
    f = math.factorial
    for n in (1, 2, 7):
        expected = tuple(Fraction(f(2 * n - k) * f(n), f(2 * n) * f(k) * f(n - k)) for k in range(n + 1))
        assert exact_coefficients(n) == expected


def test_the_underflow_limit_is_inclusive_at_the_smallest_normal_double():
    # order 1: c_1 tau = tau/2, which is exactly sys.float_info.min = 2**-1022 at tau = 2**-1021
    tiny = sys.float_info.min
    num, den = pade_polynomials(2.0 * tiny, 1)  # the tie: a normal double, accepted
    assert den.tolist() == [tiny, 1.0] and num.tolist() == [-tiny, 1.0]
    with pytest.raises(
        OverflowError,
        match=r"^Padé coefficient c_1\*tau\^1 = 2.23e-308 for order 1, tau 4.45014771701440[12]\d*e-308 underflows",
    ):
        pade_polynomials(math.nextafter(2.0 * tiny, 0.0), 1)


def test_the_float64_limit_messages_end_with_the_advice():
    with pytest.raises(
        OverflowError,
        match=r"underflows float64; use the poles \(scaled_poles\) instead of the coefficients$",
    ):
        pade_polynomials(1.0, 200)
    with pytest.raises(
        OverflowError,
        match=r"^Padé coefficient c_\d+\*tau\^\d+ for order 60, tau 1000000000.0 exceeds float64; "
        r"use the poles \(scaled_poles\) instead of the coefficients$",
    ):
        pade_polynomials(1e9, 60)


@pytest.mark.parametrize("tau", [0.0, -1.0, math.inf])
def test_pade_polynomials_names_tau(tau):
    with pytest.raises(ConfigError, match=r"^tau must be a finite number > 0, got " + re.escape(repr(tau))):
        pade_polynomials(tau, 3)


def test_error_bound_names_tau_and_takes_any_real_frequency():
    with pytest.raises(ConfigError, match=r"^tau must be a number in \[0.0001, 10\] s, got 0.0$"):
        error_bound(1.0, 0.0, 3)
    exact = 2 * (np.e * 0.5 * 0.5 / 12) ** 7
    assert float(error_bound(Fraction(1, 2), 0.5, 3)) == pytest.approx(exact, rel=1e-14)
    assert float(PadeApproximant(0.5, 3).error_bound(Fraction(1, 2))) == pytest.approx(exact, rel=1e-14)
    with pytest.raises(TypeError):  # a complex frequency is refused, not taken by its modulus
        error_bound(1j, 0.5, 3)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # log(0) at ω = 0 is expected: no RuntimeWarning
        assert float(error_bound(0.0, 0.5, 3)) == 0.0


def test_the_method_error_bound_is_the_bound_of_its_own_tau_and_order():
    p = PadeApproximant(0.3, 4)
    w = np.array([0.5, 2.0, 9.0, 60.0])
    ratio = np.e * w * 0.3 / 16
    expected = np.where(ratio <= 1, 2 * ratio**9, 2.0)
    np.testing.assert_allclose(p.error_bound(w), expected, rtol=1e-13)


def _error_n1(x: float) -> float:
    """|e^{-jx} - P_1(jx)| for tau = 1 in closed form: P_1 = (2 - jx)/(2 + jx)."""
    return abs(np.exp(-1j * x) - (2 - 1j * x) / (2 + 1j * x))


@pytest.mark.parametrize("tau", [0.5, 2.0])
def test_accurate_band_of_order_1_is_the_closed_form_crossing(tau):
    # below x ≈ 0.1 the direct difference is accurate to ~1e-16, well below the tolerance 1e-9
    x_star = brentq(lambda x: _error_n1(x) - 1e-9, 1e-4, 0.5, xtol=1e-15)
    p = PadeApproximant(tau, 1)
    assert p.accurate_band() == pytest.approx(x_star / tau, rel=1e-9)  # the default tolerance is 1e-9
    big = brentq(lambda x: _error_n1(x) - 1e-3, 1e-3, 1.5, xtol=1e-15)
    assert p.accurate_band(1e-3) == pytest.approx(big / tau, rel=1e-9)
    with pytest.raises(ConfigError, match=r"^tolerance must be a finite number > 0, got 0$"):
        p.accurate_band(0)


@pytest.mark.parametrize("tau", [1.0, 2.0])
def test_accurate_band_is_strictly_below_the_tolerance_at_its_ties(tau):
    p = PadeApproximant(tau, 1)
    # error(1/tau) == tolerance: the doubling's first point is not below it ...
    tol = float(p.error(1.0 / tau))
    band = p.accurate_band(tol)
    assert band < 1.0 / tau and band == pytest.approx(1.0 / tau, rel=1e-11)
    # ... and error(0.5/tau) == tolerance, the bisection's first midpoint, is not below it either
    tol = float(p.error(0.5 / tau))
    band = p.accurate_band(tol)
    assert band < 0.5 / tau and band == pytest.approx(0.5 / tau, rel=1e-11)


@pytest.mark.parametrize("tau, order, tol", [(10.0, 1, 1e-9), (0.3, 4, 1e-6), (0.05, 30, 1e-3)])
def test_accurate_band_is_resolved_to_1e_12(tau, order, tol):
    p = PadeApproximant(tau, order)
    band = p.accurate_band(tol)
    w = np.linspace(0.0, band, 20001)
    assert np.max(p.error(w)) < tol  # below the tolerance on all of [0, band] ...
    assert float(p.error(band * (1 + 1.1e-12))) >= tol  # ... and not beyond it


def test_error_and_frequency_response_take_any_real_frequency():
    p = PadeApproximant(0.5, 2)
    x = 0.25  # ω τ for ω = 1/2
    exact = abs(np.exp(-1j * x) - (1 - x * 1j / 2 - x**2 / 12) / (1 + x * 1j / 2 - x**2 / 12))
    assert float(p.error(Fraction(1, 2))) == pytest.approx(exact, rel=1e-9)
    ref = (1 - x * 1j / 2 - x**2 / 12) / (1 + x * 1j / 2 - x**2 / 12)
    response = p.frequency_response(Fraction(1, 2))
    assert response.dtype == np.complex128 and complex(response) == pytest.approx(ref, rel=1e-14)
    # arrays of any real numbers give float arrays of the same shape (not object arrays)
    omega = [[Fraction(1, 2), 1], [2, Fraction(3, 2)]]
    assert p.frequency_response(omega).dtype == np.complex128 and p.frequency_response(omega).shape == (2, 2)
    assert p.error(omega).dtype == np.float64 and p.error(omega).shape == (2, 2)
    assert error_bound(omega, 0.5, 2).dtype == np.float64


@pytest.mark.parametrize("tol", [1.5, 1.9, 1.99])
def test_accurate_band_ends_at_the_first_crossing_for_a_large_tolerance(tol):
    # order 1, tau = 1: the error 2|sin(Δφ/2)|, Δφ = x - 2 arctan(x/2), first reaches tol at
    # Δφ = 2 asin(tol/2); past Δφ = π it falls again (the doubling once jumped into a dip:
    # accurate_band(1.9) was 1023.5, where the error had long reached 2)
    first = brentq(lambda x: x - 2 * math.atan(x / 2) - 2 * math.asin(tol / 2), 0.1, 20.0, xtol=1e-14)
    band = PadeApproximant(1.0, 1).accurate_band(tol)
    assert band == pytest.approx(first, rel=1e-9)
    w = np.linspace(0.0, band, 20001)
    assert np.max(PadeApproximant(1.0, 1).error(w)) < tol
