r"""Minimum Padé order for a tolerance δ: the seed paper's question, four ways.

For a plant :math:`G(s) = G_0(s)e^{-s\tau}` with :math:`G_0` strictly proper and stable,
and its model :math:`\hat G(s) = G_0(s)P_n(s)`, the difference on the imaginary axis is

.. math:: G(j\omega) - \hat G(j\omega) = G_0(j\omega)\,\bigl(e^{-j\omega\tau} - P_n(j\omega)\bigr)
          = \Delta P(\omega) + j\,\Delta Q(\omega).

Criteria (:data:`CRITERIA`), each asking for the smallest n with error ≤ δ:

``signed``
    the paper's (7.11)-(7.12) literally: :math:`\max_\omega \Delta P \le \delta` and
    :math:`\max_\omega \Delta Q \le \delta` (signed maxima; a large *negative* error passes);
``abs``
    :math:`\max|\Delta P| \le \delta` and :math:`\max|\Delta Q| \le \delta`;
``mme``
    the model-matching error (2.6) on the band,
    :math:`\sup_{0\le\omega\le W}|G_0(j\omega)|\,|e^{-j\omega\tau} - P_n(j\omega)| \le \delta`;
``bound``
    the paper's Section 2.1 (steps 1-3, eqs 2.10-2.13): the bound (2.9) times
    :math:`|G_0|` on :math:`[0, \omega_x]`, where :math:`|G_0(j\omega)| \le \delta/2` for
    every :math:`\omega \ge \omega_x`. It bounds the MME over *all* ω, so its order is
    never below ``mme``'s; for slowly rolling-off plants it is in the thousands.

The delay error is computed without cancellation: with :math:`\varphi_n` the phase of
the all-pass :math:`P_n(j\omega)` and :math:`\Delta\varphi = \varphi_n + \omega\tau`,

.. math:: e^{-j\omega\tau} - P_n(j\omega) = -2j\sin(\Delta\varphi/2)\,e^{j(\varphi_n - \omega\tau)/2},

with :math:`\varphi_n` summed from the accurate poles (absolute floor ~1e-14).
Suprema are taken on a uniform grid, polished by bounded Brent searches around the
largest local maxima, and the grid is doubled until the value changes by less than
1e-9 (relative).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable

import numpy as np
from scipy.optimize import minimize_scalar

from ._checks import MAX_PADE_ORDER, check_order, check_positive
from .pade_poles import scaled_poles

CRITERIA = ("signed", "abs", "mme", "bound")
"""Order-selection criteria, see the module docstring."""

GRIDS = ("fine", "paper")
"""``fine``: converged supremum; ``paper``: MATLAB's ``linspace(0, W)`` (100 points)."""

DEFAULT_W_MAX = 10.0
PAPER_GRID_POINTS = 100
MAX_BOUND_ORDER = 2**50

_RTOL = 1e-9
_MAX_GRID = 2**18 + 1
_CHUNK = 2_000_000


@dataclass(frozen=True)
class Plant:
    r"""A strictly proper, stable rational :math:`G_0(s) = \mathrm{num}(s)/\mathrm{den}(s)`.

    Parameters
    ----------
    num, den : sequence of float
        Coefficients, highest power first (as python-control); leading zeros are dropped.

    Raises
    ------
    ValueError
        If a coefficient is not finite, the numerator is zero, G0 is not strictly
        proper, or a pole has a real part ≥ 0.

    Examples
    --------
    >>> g = Plant([10.0], [0.4, 1.0])
    >>> round(float(abs(g.response(0.0))), 12)
    10.0
    """

    num: tuple[float, ...]
    den: tuple[float, ...]
    gain: float = field(init=False, repr=False)
    poles: np.ndarray = field(init=False, repr=False, compare=False)
    zeros: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        num, den = _trimmed(self.num, "num"), _trimmed(self.den, "den")
        if num.size == 0:
            raise ValueError("G0 numerator must not be all zeros")
        if num.size >= den.size:
            raise ValueError(f"G0 must be strictly proper (deg num < deg den), got deg num = "
                             f"{num.size - 1}, deg den = {den.size - 1}")
        poles = np.roots(den).astype(complex)
        unstable = poles[poles.real >= 0]
        if unstable.size:
            p = unstable[np.argmax(unstable.real)]
            raise ValueError(f"G0 must be stable (all poles with Re < 0), got pole "
                             f"{p.real:.6g}{p.imag:+.6g}j")
        object.__setattr__(self, "num", tuple(float(c) for c in num))
        object.__setattr__(self, "den", tuple(float(c) for c in den))
        object.__setattr__(self, "gain", float(num[0] / den[0]))
        object.__setattr__(self, "poles", poles)
        object.__setattr__(self, "zeros", np.roots(num).astype(complex))

    def response(self, omega: np.ndarray | float) -> np.ndarray:
        """:math:`G_0(j\\omega)` from the factored form (no overflow at large ω)."""
        jw = 1j * np.asarray(omega, dtype=float)[..., None]
        return (self.gain * np.prod(jw - self.zeros, axis=-1)
                / np.prod(jw - self.poles, axis=-1))

    def log_magnitude(self, omega: np.ndarray | float) -> np.ndarray:
        """:math:`\\ln|G_0(j\\omega)|` (finite for every ω ≥ 0 unless a zero sits on it)."""
        jw = 1j * np.asarray(omega, dtype=float)[..., None]
        with np.errstate(divide="ignore"):
            return (math.log(abs(self.gain)) + np.sum(np.log(np.abs(jw - self.zeros)), axis=-1)
                    - np.sum(np.log(np.abs(jw - self.poles)), axis=-1))


def _trimmed(coefficients: object, name: str) -> np.ndarray:
    try:
        arr = np.atleast_1d(np.asarray(coefficients, dtype=float))
    except (TypeError, ValueError):
        raise ValueError(f"G0 {name} must be a list of numbers, got {coefficients!r}") from None
    if arr.ndim != 1 or not np.all(np.isfinite(arr)):
        raise ValueError(f"G0 {name} must be a list of finite numbers, got {coefficients!r}")
    nonzero = np.flatnonzero(arr)
    return arr[nonzero[0]:] if nonzero.size else arr[:0]


def pade_phase(omega: np.ndarray | float, tau: float, order: int) -> np.ndarray:
    r"""Unwrapped phase :math:`\varphi_n(\omega)` of :math:`P_n(j\omega)` in rad.

    With scaled poles :math:`z_k = -\sigma_k + j\beta_k` and :math:`x = \omega\tau`,
    :math:`\varphi_n = -\sum_k [\arctan((x + \beta_k)/\sigma_k) + \arctan((x - \beta_k)/\sigma_k)]`;
    evaluated in chunks, so any grid size fits in memory.
    """
    tau = check_positive(tau, "tau")
    z = scaled_poles(check_order(order))
    upper = z[z.imag >= 0]
    weight = np.where(upper.imag > 0, 2.0, 1.0)
    sigma, beta = -upper.real, upper.imag
    x = np.asarray(omega, dtype=float) * tau
    flat = x.ravel()
    out = np.empty(flat.shape)
    step = max(1, _CHUNK // upper.size)
    for i in range(0, flat.size, step):
        xs = flat[i:i + step, None]
        out[i:i + step] = -np.sum(weight * (np.arctan((xs + beta) / sigma)
                                            + np.arctan((xs - beta) / sigma)), axis=-1)
    return out.reshape(x.shape)


def delay_error(omega: np.ndarray | float, tau: float, order: int) -> np.ndarray:
    r"""Complex :math:`e^{-j\omega\tau} - P_n(j\omega)`, accurate to ~1e-14 absolute."""
    w = np.asarray(omega, dtype=float)
    phi = pade_phase(w, tau, order)
    dphi = phi + w * tau
    return -2j * np.sin(0.5 * dphi) * np.exp(0.5j * (phi - w * tau))


def model_error(plant: Plant, omega: np.ndarray | float, tau: float, order: int) -> np.ndarray:
    r""":math:`G(j\omega) - \hat G(j\omega) = \Delta P + j\Delta Q` (complex array)."""
    return plant.response(omega) * delay_error(omega, tau, order)


def log_error_bound(omega: np.ndarray | float, tau: float, order: int) -> np.ndarray:
    r"""Natural log of the bound (2.9), for any order n ≥ 1 (no Padé is built).

    :math:`\ln 2 + (2n+1)\ln(e\omega\tau/4n)` for :math:`\omega \le 4n/(e\tau)`, else
    :math:`\ln 2`; ``-inf`` at ω = 0.
    """
    tau = check_positive(tau, "tau")
    n = _check_big_order(order)
    w = np.abs(np.asarray(omega, dtype=float))
    with np.errstate(divide="ignore"):
        log_ratio = np.log(np.e * tau / (4 * n)) + np.log(w)
    return math.log(2.0) + (2 * n + 1) * np.minimum(log_ratio, 0.0)


def _check_big_order(order: object) -> int:
    if isinstance(order, bool) or not isinstance(order, (int, np.integer)) or order < 1:
        raise ValueError(f"order must be an integer >= 1, got {order!r}")
    return int(order)


def _grid_size(plant: Plant, tau: float, w_max: float) -> int:
    """Uniform-grid size resolving the delay's ripple and the plant's resonances."""
    size = max(1025, int(40 * w_max * tau / (2 * np.pi)) + 1)
    near = plant.poles[np.abs(plant.poles.imag) <= 2 * w_max]
    if near.size:
        size = max(size, int(4 * w_max / np.min(-near.real)) + 1)
    return min(size, _MAX_GRID)


def supremum(func: Callable[[np.ndarray], np.ndarray], w_max: float, size: int = 1025,
             candidates: int = 8) -> tuple[float, float]:
    """Converged ``(max, argmax)`` of a smooth real ``func`` on ``[0, w_max]``.

    Parameters
    ----------
    func : callable
        Vectorised function of ω (rad/s).
    w_max : float
        Upper end of the band, > 0.
    size : int
        Initial number of uniform grid points; doubled until converged.
    candidates : int
        Number of largest local maxima polished by a bounded Brent search.

    Returns
    -------
    value, omega : float
        The supremum and where it is attained.
    """
    w_max = check_positive(w_max, "w_max")
    previous = None
    while True:
        w = np.linspace(0.0, w_max, size)
        value, arg = _polished_max(func, w, func(w), candidates)
        if previous is not None and abs(value - previous) <= _RTOL * abs(value) + 1e-300:
            return value, arg
        if size >= _MAX_GRID:
            return value, arg
        previous, size = value, min(2 * size - 1, _MAX_GRID)


def _polished_max(func, w: np.ndarray, y: np.ndarray, candidates: int) -> tuple[float, float]:
    padded = np.concatenate([[-np.inf], y, [-np.inf]])
    peaks = np.flatnonzero((padded[1:-1] >= padded[:-2]) & (padded[1:-1] >= padded[2:]))
    peaks = peaks[np.argsort(y[peaks])[::-1][:candidates]]
    best, arg = float(y[peaks[0]]), float(w[peaks[0]])
    for i in peaks:
        lo, hi = w[max(i - 1, 0)], w[min(i + 1, w.size - 1)]
        res = minimize_scalar(lambda v: -float(func(np.array([v]))[0]), bounds=(lo, hi),
                              method="bounded", options={"xatol": 1e-12 * w[-1]})
        if -res.fun > best:
            best, arg = float(-res.fun), float(res.x)
    return best, arg


def signed_maxima(plant: Plant, tau: float, order: int, w_max: float = DEFAULT_W_MAX,
                  omega: np.ndarray | None = None) -> tuple[float, float]:
    """Signed maxima ``(max ΔP, max ΔQ)``: on ``omega`` if given, else converged on [0, W]."""
    return _component_maxima(plant, tau, order, w_max, omega, np.real, np.imag)


def abs_maxima(plant: Plant, tau: float, order: int, w_max: float = DEFAULT_W_MAX,
               omega: np.ndarray | None = None) -> tuple[float, float]:
    """``(max |ΔP|, max |ΔQ|)``: on ``omega`` if given, else converged on [0, W]."""
    return _component_maxima(plant, tau, order, w_max, omega,
                             lambda d: np.abs(d.real), lambda d: np.abs(d.imag))


def _component_maxima(plant, tau, order, w_max, omega, first, second) -> tuple[float, float]:
    if omega is not None:
        d = model_error(plant, np.asarray(omega, dtype=float), tau, order)
        return float(np.max(first(d))), float(np.max(second(d)))
    size = _grid_size(plant, tau, w_max)
    return tuple(supremum(lambda w, part=part: part(model_error(plant, w, tau, order)),
                          w_max, size)[0] for part in (first, second))  # type: ignore[return-value]


def model_matching_error(plant: Plant, tau: float, order: int, w_max: float = DEFAULT_W_MAX,
                         omega: np.ndarray | None = None) -> float:
    r"""MME (2.6) on the band: :math:`\sup_{0\le\omega\le W}|G(j\omega) - \hat G(j\omega)|`."""
    def func(w: np.ndarray) -> np.ndarray:
        return np.abs(plant.response(w)) * np.abs(delay_error(w, tau, order))
    if omega is not None:
        return float(np.max(func(np.asarray(omega, dtype=float))))
    return supremum(func, w_max, _grid_size(plant, tau, w_max))[0]


def crossover_frequency(plant: Plant, delta: float) -> float:
    r"""Step 1 (2.10): the smallest :math:`\omega_x` with :math:`|G_0(j\omega)| \le \delta/2`
    for every :math:`\omega \ge \omega_x` (0 if that holds everywhere).

    Found as the last down-crossing of :math:`\delta/2` on a dense logarithmic grid
    (plus the plant's resonant frequencies), refined by bisection; the grid ends where
    the factor bound :math:`|k|\prod(\omega+|z_i|)/\prod(\omega-|p_i|)` proves
    :math:`|G_0| \le \delta/2` beyond it.
    """
    delta = check_positive(delta, "delta")
    level = math.log(delta / 2)
    radii = np.abs(np.concatenate([plant.poles, plant.zeros]))
    radii = radii[radii > 0]
    top = float(np.max(np.abs(plant.poles)))
    hi = 2.0 * max(top, 1e-300)
    log_k = math.log(abs(plant.gain))
    while (log_k + np.sum(np.log(hi + np.abs(plant.zeros)))
           - np.sum(np.log(hi - np.abs(plant.poles)))) > level:
        hi *= 2.0
    lo = min(float(np.min(radii)) if radii.size else 1.0, hi) * 1e-6
    grid = np.unique(np.concatenate([[0.0], np.geomspace(lo, hi, 20001),
                                     np.abs(plant.poles.imag), [hi]]))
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


def log_bound_error(plant: Plant, tau: float, order: int, omega_x: float) -> float:
    r"""Step 2-3: :math:`\ln\max_{[0,\omega_x]}\varepsilon(\omega)` of (2.12), any order n ≥ 1.

    ε is :math:`2|G_0|(e\omega\tau/4n)^{2n+1}` below :math:`4n/(e\tau)` and :math:`2|G_0|`
    above; evaluated in log space on a log+uniform grid holding the kink
    :math:`4n/(e\tau)`, :math:`\omega_x` and the resonances, polished by Brent searches.
    """
    tau = check_positive(tau, "tau")
    n = _check_big_order(order)
    if not omega_x > 0:
        return -math.inf
    corner = 4 * n / (np.e * tau)
    special = [omega_x, corner] + list(np.abs(plant.poles.imag))
    grid = np.concatenate([np.geomspace(omega_x * 1e-9, omega_x, 4001),
                           np.linspace(0.0, omega_x, 2001)[1:], special])
    grid = np.unique(grid[(grid > 0) & (grid <= omega_x)])

    def func(w: np.ndarray) -> np.ndarray:
        return plant.log_magnitude(w) + log_error_bound(w, tau, n)
    return _polished_max(func, grid, func(grid), 8)[0]


@dataclass(frozen=True)
class OrderResult:
    """Outcome of :func:`minimum_order`.

    Attributes
    ----------
    criterion, grid : str
    delta, tau, w_max : float
        Tolerance, delay (s) and band [0, W] (rad/s; for ``bound`` the band is [0, ω_x]).
    order : int or None
        Minimum order, or ``None`` if not reached by ``max_order``.
    orders, errors : tuple
        Every order tried (increasing) and its error, comparable with δ (``signed``:
        max(max ΔP, max ΔQ); ``abs``: max(max|ΔP|, max|ΔQ|); ``mme``: the MME;
        ``bound``: :math:`\\delta E(n)`).
    dP, dQ : tuple or None
        Per-order components for ``signed`` and ``abs``.
    omega_x : float or None
        Step-1 frequency (rad/s) for ``bound``.
    log10_errors : tuple or None
        For ``bound``: log10 of ``errors`` (which underflow to 0 at large orders).
    """

    criterion: str
    grid: str
    delta: float
    tau: float
    w_max: float
    order: int | None
    orders: tuple[int, ...]
    errors: tuple[float, ...]
    dP: tuple[float, ...] | None = None
    dQ: tuple[float, ...] | None = None
    omega_x: float | None = None
    log10_errors: tuple[float, ...] | None = None

    def to_dict(self) -> dict:
        """JSON-ready dict: ``order``, ``criterion``, ``errors``, ``orders`` and the inputs."""
        data = {"order": self.order, "criterion": self.criterion, "delta": self.delta,
                "tau": self.tau, "w_max": self.w_max, "grid": self.grid,
                "orders": list(self.orders), "errors": list(self.errors)}
        if self.dP is not None:
            data["dP"], data["dQ"] = list(self.dP), list(self.dQ)
        if self.omega_x is not None:
            data["omega_x"] = self.omega_x
        if self.log10_errors is not None:
            data["log10_errors"] = list(self.log10_errors)
        return data


def minimum_order(num, den, tau: float, delta: float, criterion: str = "mme",
                  w_max: float = DEFAULT_W_MAX, grid: str = "fine",
                  max_order: int | None = None) -> OrderResult:
    """Smallest Padé order n whose error meets δ by ``criterion``.

    Parameters
    ----------
    num, den : sequence of float
        G0(s) coefficients, highest power first; G0 strictly proper and stable.
    tau : float
        Delay in s, > 0.
    delta : float
        Tolerance δ, > 0.
    criterion : {"signed", "abs", "mme", "bound"}
        See the module docstring. ``signed``, ``abs`` and ``mme`` try n = 1, 2, ...;
        ``bound`` (whose E(n) is non-increasing in n) doubles n, then bisects.
    w_max : float
        Band [0, W] in rad/s (not used by ``bound``, which uses [0, ω_x]).
    grid : {"fine", "paper"}
        ``fine``: converged suprema; ``paper``: ``linspace(0, W, 100)`` as MATLAB.
    max_order : int, optional
        Give up above this order (default 500, the Padé limit; 2**50 for ``bound``).

    Returns
    -------
    OrderResult

    Examples
    --------
    >>> minimum_order([10], [0.4, 1], 0.5, 0.002, "signed").order
    5
    >>> minimum_order([10], [0.4, 1], 0.5, 0.002, "mme").order
    6
    """
    if criterion not in CRITERIA:
        raise ValueError(f"criterion must be one of {', '.join(CRITERIA)}, got {criterion!r}")
    if grid not in GRIDS:
        raise ValueError(f"grid must be one of {', '.join(GRIDS)}, got {grid!r}")
    if criterion == "bound" and grid != "fine":
        raise ValueError("grid 'paper' applies to signed, abs and mme; bound uses [0, omega_x]")
    tau = check_positive(tau, "tau")
    delta = check_positive(delta, "delta")
    w_max = check_positive(w_max, "w_max")
    plant = Plant(num, den)
    limit = MAX_BOUND_ORDER if criterion == "bound" else MAX_PADE_ORDER
    if max_order is None:
        max_order = limit
    elif isinstance(max_order, bool) or not isinstance(max_order, (int, np.integer)) \
            or not 1 <= max_order <= limit:
        raise ValueError(f"max_order must be an integer in 1..{limit}, got {max_order!r}")
    if criterion == "bound":
        return _bound_order(plant, tau, delta, w_max, int(max_order))
    omega = np.linspace(0.0, w_max, PAPER_GRID_POINTS) if grid == "paper" else None
    orders, errors, dps, dqs = [], [], [], []
    found = None
    for n in range(1, int(max_order) + 1):
        if criterion == "mme":
            err = model_matching_error(plant, tau, n, w_max, omega)
        else:
            maxima = signed_maxima if criterion == "signed" else abs_maxima
            dp, dq = maxima(plant, tau, n, w_max, omega)
            dps.append(dp)
            dqs.append(dq)
            err = max(dp, dq)
        orders.append(n)
        errors.append(float(err))
        if err <= delta:
            found = n
            break
    parts = (tuple(dps), tuple(dqs)) if criterion != "mme" else (None, None)
    return OrderResult(criterion, grid, delta, tau, w_max, found, tuple(orders),
                       tuple(errors), *parts)


def _bound_order(plant: Plant, tau: float, delta: float, w_max: float,
                 max_order: int) -> OrderResult:
    omega_x = crossover_frequency(plant, delta)
    log_delta = math.log(delta)
    tried: dict[int, float] = {}

    def passes(n: int) -> bool:
        tried[n] = log_bound_error(plant, tau, n, omega_x)
        return tried[n] <= log_delta

    hi = 1
    while not passes(hi):
        if hi >= max_order:
            hi = 0
            break
        hi = min(2 * hi, max_order)
    found = None
    if hi:
        lo = hi // 2  # fails (or 0)
        while hi - lo > 1:
            mid = (lo + hi) // 2
            if passes(mid):
                hi = mid
            else:
                lo = mid
        found = hi
    orders = tuple(sorted(tried))
    errors = tuple(float(math.exp(tried[n])) for n in orders)
    log10 = tuple(float(tried[n] / math.log(10.0)) for n in orders)
    return OrderResult("bound", "fine", delta, tau, w_max, found, orders, errors,
                       omega_x=omega_x, log10_errors=log10)
