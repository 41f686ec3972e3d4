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

Searches that cannot succeed stop at once. A tolerance below the rounding floor
(:data:`ROUNDING_FLOOR` × max|G0| on the band) is refused. On the fine grid, orders
that provably fail are skipped: :math:`\varphi_n > -n\pi`, so
:math:`\Delta\varphi` reaches π (where :math:`|e^{-j\omega\tau} - P_n| = 2`) at some
:math:`\omega \le \Omega_n = (n+1)\pi/\tau`; if :math:`\Omega_n \le W`, the MME is at
least :math:`2\min_{[0,\Omega_n]}|G_0|` and max(|ΔP|, |ΔQ|) at least that over √2. A
delay whose ripple on [0, W] the fine grid cannot resolve is refused for the rest.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from ._checks import DELTA_RANGE, MAX_PADE_ORDER, W_MAX_RANGE, check_delay, check_range
from .errors import ConfigError
from .order_bound import bisect_passing_order, bound_search
from .pade import pade_phase
from .plant import MAX_GRID, StablePlant, supremum

CRITERIA = ("signed", "abs", "mme", "bound")
"""Order-selection criteria, see the module docstring."""

GRIDS = ("fine", "paper")
"""``fine``: converged supremum; ``paper``: MATLAB's ``linspace(0, W)`` (100 points)."""

DEFAULT_W_MAX = 10.0
PAPER_GRID_POINTS = 100
MAX_BOUND_ORDER = 2**50
ROUNDING_FLOOR = 1e-13
"""Smallest δ / max|G0| that ``signed``, ``abs`` and ``mme`` accept: the computed error
has an absolute floor of ~1e-15..1e-14 × max|G0| (growing slowly with n, measured to n = 400)."""
RIPPLE_POINTS = 40
"""Fine-grid points per period 2π/τ of the delay's ripple."""


def delay_error(omega: np.ndarray | float, tau: float, order: int) -> np.ndarray:
    r"""Complex :math:`e^{-j\omega\tau} - P_n(j\omega)`, accurate to ~1e-14 absolute.

    Parameters
    ----------
    omega : float or array_like
        Frequency ω in rad/s (≥ 0).
    tau : float
        Delay τ in s.
    order : int
        Padé order n.
    """
    w = np.asarray(omega, dtype=float)
    phi = pade_phase(w, tau, order)
    dphi = phi + w * tau
    return -2j * np.sin(0.5 * dphi) * np.exp(0.5j * (phi - w * tau))


def model_error(plant: StablePlant, omega: np.ndarray | float, tau: float, order: int) -> np.ndarray:
    r""":math:`G(j\omega) - \hat G(j\omega) = \Delta P + j\Delta Q` (complex array).

    Parameters
    ----------
    plant : StablePlant
        The delay-free plant G0.
    omega : float or array_like
        Frequency ω in rad/s (≥ 0).
    tau : float
        Delay τ in s.
    order : int
        Padé order n.
    """
    return plant.response(omega) * delay_error(omega, tau, order)


def _grid_size(plant: StablePlant, tau: float, w_max: float) -> int:
    """Uniform-grid size resolving the delay's ripple and the plant's resonances."""
    size = max(1025, int(RIPPLE_POINTS * w_max * tau / (2 * np.pi)) + 1)
    near = plant.poles[np.abs(plant.poles.imag) <= 2 * w_max]
    if near.size:
        size = max(size, int(4 * w_max / np.min(-near.real)) + 1)
    return min(size, MAX_GRID)


def signed_maxima(
    plant: StablePlant, tau: float, order: int, w_max: float = DEFAULT_W_MAX, omega: np.ndarray | None = None
) -> tuple[float, float]:
    """Signed maxima ``(max ΔP, max ΔQ)``: on ``omega`` if given, else converged on [0, W].

    Parameters
    ----------
    plant : StablePlant
        The delay-free plant G0.
    tau : float
        Delay τ in s.
    order : int
        Padé order n.
    w_max : float
        Upper end W of the band [0, W] in rad/s.
    omega : array_like, optional
        Frequencies (rad/s) to take the maxima on instead of the converged supremum.
    """
    return _component_maxima(plant, tau, order, w_max, omega, np.real, np.imag)


def abs_maxima(
    plant: StablePlant, tau: float, order: int, w_max: float = DEFAULT_W_MAX, omega: np.ndarray | None = None
) -> tuple[float, float]:
    """``(max |ΔP|, max |ΔQ|)``: on ``omega`` if given, else converged on [0, W].

    Parameters
    ----------
    plant : StablePlant
        The delay-free plant G0.
    tau : float
        Delay τ in s.
    order : int
        Padé order n.
    w_max : float
        Upper end W of the band [0, W] in rad/s.
    omega : array_like, optional
        Frequencies (rad/s) to take the maxima on instead of the converged supremum.
    """
    return _component_maxima(
        plant, tau, order, w_max, omega, lambda d: np.abs(d.real), lambda d: np.abs(d.imag)
    )


def _component_maxima(
    plant: StablePlant,
    tau: float,
    order: int,
    w_max: float,
    omega: np.ndarray | None,
    first: Callable[[np.ndarray], np.ndarray],
    second: Callable[[np.ndarray], np.ndarray],
) -> tuple[float, float]:
    if omega is not None:
        d = model_error(plant, np.asarray(omega, dtype=float), tau, order)
        return float(np.max(first(d))), float(np.max(second(d)))
    size = _grid_size(plant, tau, w_max)

    def maximum(part: Callable[[np.ndarray], np.ndarray]) -> float:
        return supremum(lambda w: part(model_error(plant, w, tau, order)), w_max, size)[0]

    return maximum(first), maximum(second)


def model_matching_error(
    plant: StablePlant, tau: float, order: int, w_max: float = DEFAULT_W_MAX, omega: np.ndarray | None = None
) -> float:
    r"""MME (2.6) on the band: :math:`\sup_{0\le\omega\le W}|G(j\omega) - \hat G(j\omega)|`.

    Parameters
    ----------
    plant : StablePlant
        The delay-free plant G0.
    tau : float
        Delay τ in s.
    order : int
        Padé order n.
    w_max : float
        Upper end W of the band [0, W] in rad/s.
    omega : array_like, optional
        Frequencies (rad/s) to take the maxima on instead of the converged supremum.
    """

    def func(w: np.ndarray) -> np.ndarray:
        return np.abs(plant.response(w)) * np.abs(delay_error(w, tau, order))

    if omega is not None:
        return float(np.max(func(np.asarray(omega, dtype=float))))
    return supremum(func, w_max, _grid_size(plant, tau, w_max))[0]


@dataclass(frozen=True)
class OrderResult:
    """Outcome of :func:`minimum_order`.

    Parameters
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
    note : str or None
        Why orders were skipped without being evaluated (they provably fail).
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
    note: str | None = None

    def to_dict(self) -> dict[str, object]:
        """JSON-ready dict: ``order``, ``criterion``, ``errors``, ``orders`` and the inputs."""
        data: dict[str, object] = {
            "order": self.order,
            "criterion": self.criterion,
            "delta": self.delta,
            "tau": self.tau,
            "w_max": self.w_max,
            "grid": self.grid,
            "orders": list(self.orders),
            "errors": list(self.errors),
        }
        if self.dP is not None and self.dQ is not None:
            data["dP"], data["dQ"] = list(self.dP), list(self.dQ)
        if self.omega_x is not None:
            data["omega_x"] = self.omega_x
        if self.log10_errors is not None:
            data["log10_errors"] = list(self.log10_errors)
        if self.note is not None:
            data["note"] = self.note
        return data


def minimum_order(
    num: Sequence[float],
    den: Sequence[float],
    tau: float,
    delta: float,
    criterion: str = "mme",
    w_max: float = DEFAULT_W_MAX,
    grid: str = "fine",
    max_order: int | None = None,
    progress: Callable[[int, int, float], None] | None = None,
) -> OrderResult:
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
    progress : callable, optional
        Called as ``progress(n, max_order, error)`` after each order evaluated
        (``signed``, ``abs``, ``mme``).

    Returns
    -------
    OrderResult

    Raises
    ------
    ConfigError
        A bad argument; δ below the rounding floor (``signed``, ``abs``, ``mme``); or, on
        the fine grid, a delay whose ripple on [0, W] the grid cannot resolve (τ·W above
        :func:`max_ripple_span`) when the orders are not already ruled out.

    Examples
    --------
    >>> minimum_order([10], [0.4, 1], 0.5, 0.002, "signed").order
    5
    >>> minimum_order([10], [0.4, 1], 0.5, 0.002, "mme").order
    6
    """
    if criterion not in CRITERIA:
        raise ConfigError(f"criterion must be one of {', '.join(CRITERIA)}, got {criterion!r}")
    if grid not in GRIDS:
        raise ConfigError(f"grid must be one of {', '.join(GRIDS)}, got {grid!r}")
    if criterion == "bound" and grid != "fine":
        raise ConfigError("grid 'paper' applies to signed, abs and mme; bound uses [0, omega_x]")
    tau = check_delay(tau, "tau")
    delta = check_range(delta, "delta", *DELTA_RANGE)
    w_max = check_range(w_max, "w_max", *W_MAX_RANGE, " rad/s")
    plant = StablePlant(tuple(num), tuple(den))
    limit = MAX_BOUND_ORDER if criterion == "bound" else MAX_PADE_ORDER
    if max_order is None:
        max_order = limit
    elif (
        isinstance(max_order, bool)
        or not isinstance(max_order, (int, np.integer))
        or not 1 <= max_order <= limit
    ):
        raise ConfigError(f"max_order must be an integer in 1..{limit}, got {max_order!r}")
    if criterion == "bound":
        return _bound_order(plant, tau, delta, w_max, int(max_order))
    _check_reachable(plant, delta, w_max)
    first, note = 1, None
    if grid == "fine":
        first, note = _first_possible_order(plant, tau, delta, w_max, criterion, int(max_order))
        if first > max_order:
            return OrderResult(criterion, grid, delta, tau, w_max, None, (), (), note=note)
        if tau * w_max > max_ripple_span():
            raise ConfigError(
                f"tau × w_max = {tau * w_max:.6g} rad is more than the fine "
                f"frequency grid resolves ({max_ripple_span():.6g} rad: "
                f"{RIPPLE_POINTS} points per ripple period 2π/tau, at most "
                f"{MAX_GRID} points); use a smaller tau or w_max, or grid 'paper'"
            )
    omega = np.linspace(0.0, w_max, PAPER_GRID_POINTS) if grid == "paper" else None
    orders, errors, dps, dqs = [], [], [], []
    found = None
    for n in range(first, int(max_order) + 1):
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
        if progress is not None:
            progress(n, int(max_order), float(err))
        if err <= delta:
            found = n
            break
    dP, dQ = (tuple(dps), tuple(dqs)) if criterion != "mme" else (None, None)
    return OrderResult(
        criterion, grid, delta, tau, w_max, found, tuple(orders), tuple(errors), dP, dQ, note=note
    )


def max_ripple_span() -> float:
    """Largest τ·W (rad) whose delay ripple the fine grid resolves."""
    return 2 * np.pi * (MAX_GRID - 1) / RIPPLE_POINTS


def _check_reachable(plant: StablePlant, delta: float, w_max: float) -> None:
    """Refuse a δ that rounding alone exceeds (the computed error cannot go below it)."""
    peak = supremum(lambda w: np.abs(plant.response(w)), w_max)[0]
    floor = ROUNDING_FLOOR * peak
    if delta < floor:
        raise ConfigError(
            f"delta must be >= {floor:.3g} ({ROUNDING_FLOOR:g} × max|G0| = "
            f"{peak:.6g} on [0, {w_max:g}] rad/s; below it the error is rounding "
            f"noise and no order can be shown to meet it), got {delta:g}"
        )


def _min_magnitude(plant: StablePlant, omega: float) -> float:
    r""":math:`\min_{[0,\Omega]}|G_0(j\omega)|` (converged, polished)."""
    return -supremum(lambda w: -np.abs(plant.response(w)), omega)[0]


def _first_possible_order(
    plant: StablePlant, tau: float, delta: float, w_max: float, criterion: str, max_order: int
) -> tuple[int, str | None]:
    """Smallest order not ruled out by the phase argument (module docstring), and why the
    ones below it are (None if none is)."""
    if criterion == "signed":
        return 1, None
    factor = 2.0 if criterion == "mme" else math.sqrt(2.0)

    def fails(n: int) -> bool:  # provably, for this n and (monotonically) every smaller one
        omega = (n + 1) * math.pi / tau
        return omega <= w_max and factor * _min_magnitude(plant, omega) > delta * (1 + 1e-9)

    if not fails(1):
        return 1, None
    # lo: the last order that fails (all up to it do)
    lo = max_order if fails(max_order) else bisect_passing_order(lambda n: not fails(n), 1, max_order) - 1
    omega = (lo + 1) * math.pi / tau
    why = (
        f"orders 1..{lo} fail: P_n lags the delay by π below ω = (n+1)π/tau <= "
        f"{omega:.6g} rad/s, where the error is >= {factor * _min_magnitude(plant, omega):.6g}"
        f" > delta"
    )
    return lo + 1, why


def _bound_order(plant: StablePlant, tau: float, delta: float, w_max: float, max_order: int) -> OrderResult:
    omega_x, found, tried = bound_search(plant, tau, delta, max_order)
    orders = tuple(sorted(tried))
    errors = tuple(float(math.exp(tried[n])) for n in orders)
    log10 = tuple(float(tried[n] / math.log(10.0)) for n in orders)
    return OrderResult(
        "bound", "fine", delta, tau, w_max, found, orders, errors, omega_x=omega_x, log10_errors=log10
    )
