"""Poles of the Padé approximant against a high-precision reference."""

import functools

import mpmath
import numpy as np
import pytest
from mp_reference import polished_roots

from pilots import MAX_PADE_ORDER, PadeApproximant, exact_coefficients, scaled_poles


@functools.cache
def mp_reference(order: int) -> list:
    """Zeros of the exact denominator polynomial, to ~50 digits.

    Orders <= 10: mpmath.polyroots of the exact coefficients (no input from pitl). Higher
    orders: Newton's method on the exact polynomial in order + 60 digit arithmetic, started
    from each computed pole (:func:`mp_reference.polished_roots` checks that the n roots found
    are distinct, so all n are found).
    """
    with mpmath.workdps(order + 60):
        coeffs = [mpmath.mpf(c.numerator) / c.denominator for c in exact_coefficients(order)]
        if order <= 10:
            roots = mpmath.polyroots(coeffs, maxsteps=500, extraprec=4 * order + 100, asc=True)
        else:
            roots = polished_roots(coeffs[::-1], scaled_poles(order))
        return [complex(r) for r in roots]


@pytest.mark.parametrize("order", [*range(1, 31), 40, 50, 75, 100, 150, 200])
def test_poles_match_high_precision_reference(order):
    z = scaled_poles(order)
    ref = np.array(mp_reference(order))
    assert z.size == ref.size == order
    rel = [np.min(np.abs(ref - p)) / abs(p) for p in z]
    assert max(rel) <= 1e-13
    # one-to-one: each reference root is matched by a distinct computed pole
    assert len({int(np.argmin(np.abs(ref - p))) for p in z}) == order


@pytest.mark.slow
def test_every_order_is_stable_conjugate_closed_and_sums_right():
    for n in range(1, MAX_PADE_ORDER + 1):
        z = scaled_poles(n)
        assert z.size == n
        assert z.real.max() < 0, n
        np.testing.assert_array_equal(np.sort_complex(z), np.sort_complex(np.conj(z)))
        # sum of the zeros of sum c_k z^k is -c_{n-1}/c_n = -n(n+1)
        assert abs(z.sum() + n * (n + 1)) <= 1e-13 * n * (n + 1), n


def test_poles_scale_with_tau():
    p = PadeApproximant(0.7, 150)
    np.testing.assert_allclose(p.poles * 0.7, scaled_poles(150), rtol=1e-15)
    np.testing.assert_allclose(p.zeros, -p.poles)


def test_poles_are_read_only():
    with pytest.raises(ValueError):
        scaled_poles(3)[0] = 0.0
