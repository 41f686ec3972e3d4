r"""The seed paper's Section 2.1 order selection: the bound (2.9) over [0, ω_x], any order.

No Padé approximant is built, so orders in the thousands (which slowly rolling-off
plants demand) cost nothing; everything is evaluated in log space.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from ._checks import check_delay, check_positive
from .errors import ConfigError
from .plant import StablePlant, polished_max


def log_error_bound(omega: np.ndarray | float, tau: float, order: int) -> np.ndarray:
    r"""Natural log of the bound (2.9), for any order n ≥ 1 (no Padé is built).

    :math:`\ln 2 + (2n+1)\ln(e\omega\tau/4n)` for :math:`\omega \le 4n/(e\tau)`, else
    :math:`\ln 2`; ``-inf`` at ω = 0.

    Parameters
    ----------
    omega : float or array_like
        Frequency ω in rad/s (≥ 0).
    tau : float
        Delay τ in s.
    order : int
        Padé order n.
    """
    tau = check_delay(tau, "tau")
    n = _check_big_order(order)
    w = np.abs(np.asarray(omega, dtype=float))
    with np.errstate(divide="ignore"):
        log_ratio = np.log(np.e * tau / (4 * n)) + np.log(w)
    return math.log(2.0) + (2 * n + 1) * np.minimum(log_ratio, 0.0)


def _check_big_order(order: object) -> int:
    if isinstance(order, bool) or not isinstance(order, (int, np.integer)) or order < 1:
        raise ConfigError(f"order must be an integer >= 1, got {order!r}")
    return int(order)


def crossover_frequency(plant: StablePlant, delta: float) -> float:
    r"""Step 1 (2.10): the smallest :math:`\omega_x` with :math:`|G_0(j\omega)| \le \delta/2`
    for every :math:`\omega \ge \omega_x` (0 if that holds everywhere).

    Found as the last down-crossing of :math:`\delta/2` on a dense logarithmic grid
    (plus the plant's resonant frequencies), refined by bisection; the grid ends where
    the factor bound :math:`|k|\prod(\omega+|z_i|)/\prod(\omega-|p_i|)` proves
    :math:`|G_0| \le \delta/2` beyond it.

    Parameters
    ----------
    plant : StablePlant
        The delay-free plant G0.
    delta : float
        Tolerance δ (> 0).
    """
    delta = check_positive(delta, "delta")
    level = math.log(delta / 2)
    radii = np.abs(np.concatenate([plant.poles, plant.zeros]))
    radii = radii[radii > 0]
    top = float(np.max(np.abs(plant.poles)))
    hi = 2.0 * max(top, 1e-300)
    log_k = math.log(abs(plant.gain))
    while (
        log_k + np.sum(np.log(hi + np.abs(plant.zeros))) - np.sum(np.log(hi - np.abs(plant.poles)))
    ) > level:
        hi *= 2.0
    lo = min(float(np.min(radii)) if radii.size else 1.0, hi) * 1e-6
    grid = np.unique(np.concatenate([[0.0], np.geomspace(lo, hi, 20001), np.abs(plant.poles.imag), [hi]]))
    grid = grid[grid <= hi]
    above = np.flatnonzero(plant.log_magnitude(grid) > level)
    if above.size == 0:
        return 0.0
    a, b = grid[above[-1]], grid[above[-1] + 1]
    for _ in range(200):
        mid = 0.5 * (a + b)
        if plant.log_magnitude(mid) > level:
            a = mid
        else:
            b = mid
        if b - a <= 1e-13 * b:
            break
    return float(b)


def log_bound_error(plant: StablePlant, tau: float, order: int, omega_x: float) -> float:
    r"""Step 2-3: :math:`\ln\max_{[0,\omega_x]}\varepsilon(\omega)` of (2.12), any order n ≥ 1.

    ε is :math:`2|G_0|(e\omega\tau/4n)^{2n+1}` below :math:`4n/(e\tau)` and :math:`2|G_0|`
    above; evaluated in log space on a log+uniform grid holding the kink
    :math:`4n/(e\tau)`, :math:`\omega_x` and the resonances, polished by Brent searches.

    Parameters
    ----------
    plant : StablePlant
        The delay-free plant G0.
    tau : float
        Delay τ in s.
    order : int
        Padé order n (any n ≥ 1).
    omega_x : float
        Upper end of the band, from :func:`crossover_frequency`.
    """
    tau = check_delay(tau, "tau")
    n = _check_big_order(order)
    if not omega_x > 0:
        return -math.inf
    corner = 4 * n / (np.e * tau)
    special = [omega_x, corner, *np.abs(plant.poles.imag)]
    grid = np.concatenate(
        [np.geomspace(omega_x * 1e-9, omega_x, 4001), np.linspace(0.0, omega_x, 2001)[1:], special]
    )
    grid = np.unique(grid[(grid > 0) & (grid <= omega_x)])

    def func(w: np.ndarray) -> np.ndarray:
        return plant.log_magnitude(w) + log_error_bound(w, tau, n)

    return polished_max(func, grid, func(grid), 8)[0]


def smallest_passing_order(passes: Callable[[int], bool], max_order: int) -> int | None:
    """Smallest n in 1..max_order with ``passes(n)``: doubling, then bisection (None: none passes).

    ``passes`` is taken to be monotone (false, then true); the bisection runs between the
    last order seen failing and the first seen passing.

    Parameters
    ----------
    passes : callable
        Whether order n is enough.
    max_order : int
        The largest order tried.
    """
    lo, hi = 0, 1
    while not passes(hi):
        if hi >= max_order:
            return None
        lo, hi = hi, min(2 * hi, max_order)
    return bisect_passing_order(passes, lo, hi)


def bisect_passing_order(passes: Callable[[int], bool], lo: int, hi: int) -> int:
    """Smallest n in (lo, hi] with ``passes(n)``, by bisection, given that ``hi`` passes.

    Parameters
    ----------
    passes : callable
        Whether order n is enough (monotone: false, then true).
    lo : int
        An order known to fail (0: none).
    hi : int
        An order known to pass.
    """
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if passes(mid):
            hi = mid
        else:
            lo = mid
    return hi


def bound_search(
    plant: StablePlant, tau: float, delta: float, max_order: int
) -> tuple[float, int | None, dict[int, float]]:
    """Smallest n with E(n) ≤ 1 (2.13): doubling then bisection (E is non-increasing in n).

    Returns ``(omega_x, order or None, {n: ln max eps})`` for every order tried.

    Parameters
    ----------
    plant : StablePlant
        The delay-free plant G0.
    tau : float
        Delay τ in s.
    delta : float
        Tolerance δ (> 0).
    max_order : int
        Largest order tried.
    """
    omega_x = crossover_frequency(plant, delta)
    log_delta = math.log(delta)
    tried: dict[int, float] = {}

    def passes(n: int) -> bool:
        tried[n] = log_bound_error(plant, tau, n, omega_x)
        return tried[n] <= log_delta

    return omega_x, smallest_passing_order(passes, max_order), tried
