r"""Poles of the diagonal [n/n] Padé approximant of :math:`e^{-z}`, robust to n = 500.

The denominator of the Padé approximant in the scaled variable :math:`z = s\tau` is

.. math:: D_n(z) = \sum_{k=0}^{n} c_k z^k = {}_1F_1(-n; -2n; z),

(eq. 2.8 of the seed paper).  It satisfies Kummer's equation
:math:`z D'' - (2n + z) D' + n D = 0`, so at each zero :math:`z_k` we have
:math:`D''(z_k)/D'(z_k) = 2n/z_k + 1`, and since
:math:`D''(z_k)/D'(z_k) = \sum_{j \ne k} 2/(z_k - z_j)` the zeros solve the
*electrostatic equations*

.. math:: F_k(z) = \sum_{j \ne k} \frac{1}{z_k - z_j} - \frac{n}{z_k} - \frac12 = 0.

We solve them by Newton's method (full complex Jacobian), seeded from the poles of a
lower order mapped onto the same asymptotic curve, and grow the order geometrically.
No coefficient polynomial is ever root-found and no ill-conditioned eigenvalue
problem is solved, so the relative accuracy is ~1e-16 for every order up to 500
(the coefficients themselves under/overflow float64 beyond n ~ 130).

The poles do not depend on :math:`\tau`: the poles in ``s`` are :math:`z_k/\tau`.
"""

from __future__ import annotations

import functools

import numpy as np

from ._checks import check_order
from .pade_coefficients import exact_coefficients

_SMALL_ORDERS = 8
_GROWTH = 2.5
_MAX_NEWTON = 60
_CHORD_CONTRACTION = 0.05
_ROUNDING_STEP = 1e-15


def scaled_poles(order: int) -> np.ndarray:
    """Poles of the [n/n] Padé approximant of ``exp(-z)`` in the scaled variable ``z = s*tau``.

    Parameters
    ----------
    order : int
        Approximation order n, 1 <= n <= 500.

    Returns
    -------
    numpy.ndarray
        ``n`` complex poles, all with negative real part, closed under conjugation
        (conjugate pairs adjacent, upper member first, real pole last for odd n),
        sorted by increasing imaginary part magnitude. Read-only.

    Examples
    --------
    >>> scaled_poles(1)
    array([-2.+0.j])
    """
    return _poles(check_order(order))


def clear_pole_cache() -> None:
    """Forget every computed pole set: the next :func:`scaled_poles` of each order solves afresh.

    For timing a cold build (``bench/bench_pade.py``); results do not depend on the cache.
    """
    _poles.cache_clear()


@functools.cache
def _poles(order: int) -> np.ndarray:
    if order == 1:
        z = np.array([-2.0 + 0.0j])
    elif order <= _SMALL_ORDERS:
        z = _newton(_small_order_seed(order), order)
    else:
        lower = max(_SMALL_ORDERS, int(order / _GROWTH))
        lowest = max(_SMALL_ORDERS, int(lower / _GROWTH))
        z = _newton(_seed_from(_poles(lower), _poles(lowest), order), order)
    z = _canonical(z, order)
    z.setflags(write=False)
    return z


def _small_order_seed(order: int) -> np.ndarray:
    """Seeds for n <= 8 from the companion matrix of the exact coefficients.

    At these orders the coefficient polynomial is benign (condition < 1e4); the seeds
    are then polished by the same Newton iteration as every other order.
    """
    coeffs = [float(c) for c in exact_coefficients(order)]
    return np.roots(coeffs[::-1]).astype(complex)


def _upper_half(z: np.ndarray) -> np.ndarray:
    """Poles with Im >= 0 (real pole included), sorted by imaginary part."""
    half = z[z.imag >= -1e-300]
    half = half[np.argsort(half.imag)]
    return half


def _seed_from(lower_poles: np.ndarray, lowest_poles: np.ndarray, order: int) -> np.ndarray:
    """Map the poles of two lower orders onto initial guesses for ``order``.

    The scaled zeros ``z/(n+1)`` lie close to a fixed curve, and the k-th zero of the
    upper half plane sits near the parameter ``u = (2k + (n+1) mod 2) / n`` along it.
    We interpolate each lower order's curve in ``u`` (cubic, extrapolating at the ends),
    read it at the new order's parameters, and extrapolate the two readings in ``1/(n+1)``
    (the curve's leading correction): the median seed error at n = 500 falls from 2e-3 to
    1e-6. With one lower order (``lowest_poles`` of the same order) there is no extrapolation.
    """
    upper = _curve_at(lower_poles, order)
    m, k = lower_poles.size, lowest_poles.size
    if k < m:
        slope = (upper - _curve_at(lowest_poles, order)) / (1 / (m + 1) - 1 / (k + 1))
        upper = upper + slope * (1 / (order + 1) - 1 / (m + 1))
    upper = upper * (order + 1)
    if order % 2:
        upper[0] = upper[0].real + 0.0j
        seeds = np.concatenate([upper, np.conj(upper[1:])])
    else:
        upper = np.where(upper.imag <= 0, upper.real + 1e-3j * abs(upper), upper)
        seeds = np.concatenate([upper, np.conj(upper)])
    return seeds


def _curve_at(lower_poles: np.ndarray, order: int) -> np.ndarray:
    """The scaled upper-half zeros ``z/(m+1)`` of a lower order m, read at ``order``'s ``u``."""
    m = lower_poles.size
    half_m = _upper_half(lower_poles)
    u_m = (2 * np.arange(half_m.size) + (m + 1) % 2) / m
    u_n = (2 * np.arange((order + 1) // 2) + (order + 1) % 2) / order
    deg = 3 if half_m.size >= 4 else max(half_m.size - 1, 0)
    return _local_poly_interp(u_m, half_m / (m + 1), u_n, deg)


def _local_poly_interp(x: np.ndarray, y: np.ndarray, x_new: np.ndarray, deg: int) -> np.ndarray:
    """Piecewise polynomial interpolation of complex data through ``deg+1`` nearest nodes."""
    if x.size == 1:
        return np.full(x_new.shape, y[0], dtype=complex)
    npts = deg + 1
    lo = np.clip(np.searchsorted(x, x_new) - npts // 2, 0, x.size - npts)
    nodes = lo[:, None] + np.arange(npts)
    xs, ys = x[nodes], y[nodes]
    # Lagrange form: stable enough for 4 nodes
    out = np.zeros(x_new.shape, dtype=complex)
    for a in range(npts):
        weight = np.ones(x_new.shape)
        for b in range(npts):
            if b != a:
                weight *= (x_new - xs[:, b]) / (xs[:, a] - xs[:, b])
        out += weight * ys[:, a]
    return out


def _symmetric_layout(z: np.ndarray, order: int) -> np.ndarray:
    """Seeds as ``[upper, conj(upper), real]``: m = n // 2 poles with Im > 0, their exact
    conjugates, and the real pole of an odd order last."""
    z = np.asarray(z, dtype=complex)
    real = []
    if order % 2:
        k = int(np.argmin(np.abs(z.imag)))
        real, z = [complex(z[k].real, 0.0)], np.delete(z, k)
    upper = z[np.argsort(z.imag)][order // 2 :]  # the m largest imaginary parts
    upper = np.where(upper.imag > 0, upper, upper.real + 1e-3j * np.abs(upper))
    return np.concatenate([upper, np.conj(upper), np.array(real, dtype=complex)])


def _residual(z: np.ndarray, order: int) -> tuple[np.ndarray, np.ndarray]:
    """Residuals of the upper poles and the real one (if any), and the ``1/(z_k - z_j)`` behind them.

    The other equations are the conjugates of these (``z`` in :func:`_symmetric_layout`).
    """
    rows = np.r_[0 : order // 2, 2 * (order // 2) : order]
    own = (np.arange(rows.size), rows)
    diff = z[rows, None] - z[None, :]
    diff[own] = 1.0
    inv = 1.0 / diff
    inv[own] = 0.0
    return inv.sum(axis=1) - order / z[rows] - 0.5, inv


def _real_jacobian(inv: np.ndarray, z: np.ndarray, order: int) -> np.ndarray:
    """The complex Newton system at ``z`` (``inv`` from :func:`_residual`), as the real n x n
    system it is.

    With the lower poles tied to the upper ones (``dz = [du, conj(du), dr]``, ``dr`` real),
    each upper row reads ``(A + B) x + i (A - B) y + C dr = F`` for ``du = x + i y``
    (``A``, ``B``, ``C``: the Jacobian's columns of the upper, lower and real poles); its real
    and imaginary parts and the real part of the real pole's row are n real equations. A real
    solve costs a quarter of the complex one and gives the same step.
    """
    m = order // 2
    rows = np.r_[0:m, 2 * m : order]
    own = (np.arange(rows.size), rows)
    jac = inv * inv
    jac[own] = -jac.sum(axis=1) + order / (z[rows] * z[rows])
    a, b, c = jac[:, :m], jac[:, m : 2 * m], jac[:, 2 * m :]
    block = np.hstack([a + b, 1j * (a - b), c])
    upper, real = block[:m], block[m:]
    return np.vstack([upper.real, upper.imag, real.real])


def _symmetric_step(res: np.ndarray, factors: tuple[np.ndarray, np.ndarray], order: int) -> np.ndarray:
    """The step ``dz = [du, conj(du), dr]`` from the LU factors of :func:`_real_jacobian`."""
    import scipy.linalg

    m = order // 2
    rhs = np.concatenate([res[:m].real, res[:m].imag, res[m:].real])
    sol = scipy.linalg.lu_solve(factors, rhs, check_finite=False)
    du = sol[:m] + 1j * sol[m : 2 * m]
    return np.concatenate([du, np.conj(du), sol[2 * m :].astype(complex)])


def _norm(res: np.ndarray, order: int) -> float:
    """Norm of the full residual (the upper rows stand for their conjugates too)."""
    m = order // 2
    return float(np.sqrt(2.0 * np.sum(np.abs(res[:m]) ** 2) + np.sum(np.abs(res[m:]) ** 2)))


def _newton(z: np.ndarray, order: int) -> np.ndarray:
    """Damped Newton-chord iteration on the electrostatic equations (conjugate-symmetric).

    The Jacobian is factored, and its factors are reused while each step still cuts the
    residual by ``_CHORD_CONTRACTION`` (near the solution a reused Jacobian contracts by
    about the error it was factored at); a damped step or a slow one refactors. A solve
    with reused factors costs O(n^2) instead of O(n^3).
    """
    import scipy.linalg  # here: ~0.16 s to import, and `import pilots` should stay light

    z = _symmetric_layout(z, order)
    rows = np.r_[0 : order // 2, 2 * (order // 2) : order]
    res, inv = _residual(z, order)
    norm = _norm(res, order)
    factors = None
    fresh = False
    previous_size = np.inf
    for _ in range(_MAX_NEWTON):
        if factors is None:
            factors = scipy.linalg.lu_factor(_real_jacobian(inv, z, order), check_finite=False)
            fresh = True
        step = _symmetric_step(res, factors, order)
        lam = 1.0
        while True:
            trial = z - lam * step
            if np.all(np.isfinite(trial)) and np.unique(trial).size == trial.size:
                t_res, t_inv = _residual(trial, order)
                t_norm = _norm(t_res, order)
                if t_norm < norm or lam < 1e-3 or norm < 1e-10:
                    break
            lam *= 0.5
        contraction = t_norm / norm if norm > 0 else 0.0
        z, res, inv, norm = trial, t_res, t_inv, t_norm
        size = lam * float(np.max(np.abs(step) / np.abs(z)))
        # converged: the step is at rounding level, or no longer shrinks once tiny
        if size < _ROUNDING_STEP or (size < 1e-10 and size > 0.5 * previous_size):
            break
        previous_size = size
        if lam < 1.0 or (not fresh and contraction > _CHORD_CONTRACTION):
            factors = None
        fresh = False
    if not np.max(np.abs(res) * np.abs(z[rows])) < 1e-9 * order:
        raise ArithmeticError(f"Padé pole iteration did not converge for order {order}")
    return z


def _canonical(z: np.ndarray, order: int) -> np.ndarray:
    """Enforce exact conjugate symmetry and a canonical ordering."""
    z = z[np.argsort(np.abs(z.imag))]
    n_pairs = order // 2
    real = None
    if order % 2:
        real, z = z[0].real, z[1:]
    pairs = z[z.imag > 0]
    lower = z[z.imag < 0]
    if pairs.size != n_pairs or lower.size != n_pairs:
        raise ArithmeticError(f"Padé poles of order {order} are not conjugate-closed")
    # average each pair with its partner for exact symmetry
    out = np.empty(order, dtype=complex)
    if n_pairs:
        pairs = pairs[np.argsort(pairs.imag)]
        partner = lower[np.argmin(np.abs(lower[None, :] - np.conj(pairs)[:, None]), axis=1)]
        q = 0.5 * (pairs + np.conj(partner))
        out[0 : 2 * n_pairs : 2], out[1 : 2 * n_pairs : 2] = q, np.conj(q)
    if real is not None:
        out[-1] = complex(real, 0.0)
    return out
