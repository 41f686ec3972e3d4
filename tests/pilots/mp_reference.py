"""High-precision helpers shared by the Padé tests (mpmath)."""

import mpmath
import numpy as np


def horner(coeffs, z):
    """Polynomial (coefficients highest power first) at z, in the arithmetic of z."""
    acc = 0
    for c in coeffs:
        acc = acc * z + c
    return acc


def _value_and_slope(coeffs, z):
    """``(p(z), p'(z))`` in one Horner pass (coefficients highest power first)."""
    value = slope = 0
    for c in coeffs:
        slope = slope * z + value
        value = value * z + c
    return value, slope


def polished_roots(coeffs, starts, max_steps: int = 8) -> list:
    """Every root of a real polynomial, by Newton's method in mpmath from approximate roots.

    The polynomial (``coeffs`` real mpmath numbers, highest power first) is evaluated in the
    current mpmath precision. Only the starts with ``Im >= 0`` are polished; the other roots
    are their conjugates (real coefficients). Each root is iterated until a Newton step is
    below 1e-25 of its size (quadratic convergence: the error left is then ~1e-50). Checked:
    every iteration converged, and the roots are ``len(coeffs) - 1`` distinct numbers, so they
    are all the roots whatever the starts were.

    Returns
    -------
    list of mpmath.mpc
        The roots, conjugate pairs adjacent (upper member first).
    """
    roots = []
    for z0 in starts:
        if z0.imag < 0:
            continue
        z = mpmath.mpc(z0.real, z0.imag)
        for _ in range(max_steps):
            value, slope = _value_and_slope(coeffs, z)
            step = value / slope
            z -= step
            if abs(step) <= 1e-25 * abs(z):
                break
        else:
            raise AssertionError(f"Newton's method did not converge from {z0}")
        roots.append(z)
        if z.imag != 0:
            roots.append(mpmath.conj(z))
    assert len(roots) == len(coeffs) - 1, (len(roots), len(coeffs) - 1)
    approx = np.array([complex(r) for r in roots])
    gaps = np.abs(approx[:, None] - approx[None, :])
    np.fill_diagonal(gaps, np.inf)
    assert gaps.min() > 1e-6, "two roots coincide: one was not found"
    return roots
