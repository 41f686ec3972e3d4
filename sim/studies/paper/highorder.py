"""High-order Padé delays: python-control's coefficient route against pitl's poles.

The paper remarks that MATLAB's ``pade.m`` "starts to fail" above n ≈ 68 for τ = 0.5 s.
This module measures the equivalent python-control route,
``control.pade`` → ``control.tf2ss`` → ``control.c2d(…, 1/120)`` (zero-order hold),
against pitl's :class:`~pilots.PadeApproximant` poles (accurate to ~1e-16, cross-checked
with mpmath) and its ZOH :class:`~pilots.PadeDelay`, which reproduces the continuous
step response of :math:`P_n` exactly at the samples. Every failure of the
python-control route (exception, overflow warning, NaN) is recorded, never raised.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np
from scipy.optimize import linear_sum_assignment

from pilots import PadeApproximant, PadeDelay, exact_coefficients

TAU = 0.5
DT = 1.0 / 120.0
ORDERS = (10, 20, 30, 50, 68, 100, 200, 500)
MPMATH_ORDERS = (10, 20)
STEP_SECONDS = 2.0
FREQ_MAX = 40.0


@dataclass(frozen=True)
class HighOrderRow:
    """One order of the comparison. ``nan`` marks a quantity that could not be computed.

    Attributes
    ----------
    order : int
    control_status : str
        ``ok`` or what went wrong, stage by stage (``pade: …; c2d: …``).
    control_pole_error : float
        Worst relative error of the poles of ``tf2ss``'s A matrix (matched one to one).
    control_rhp_poles : int
        Continuous poles with Re ≥ 0 (-1 if none could be computed).
    control_spectral_radius : float
        Largest |eigenvalue| of the discrete A (≥ 1: unstable).
    control_step_error : float
        Max |y_control − y_pitl| over the 120 Hz step response (inf/nan if it blew up).
    control_freq_error : float
        Max |num(jω)/den(jω) − P_n(jω)| of ``control.pade``'s coefficients on
        0 ≤ ω ≤ :data:`FREQ_MAX` rad/s.
    pitl_max_real : float
        Largest real part of pitl's poles (rad/s).
    pitl_spectral_radius, pitl_norm : float
        Spectral radius :math:`\\max|e^{p\\,T}|` and 2-norm of pitl's discrete A (the norm
        is ≤ 1 up to rounding: a contraction).
    pitl_mpmath_error : float
        Worst relative pole error against mpmath ``polyroots`` (``nan``: not checked).
    """

    order: int
    control_status: str
    control_pole_error: float
    control_rhp_poles: int
    control_spectral_radius: float
    control_step_error: float
    control_freq_error: float
    pitl_max_real: float
    pitl_spectral_radius: float
    pitl_norm: float
    pitl_mpmath_error: float


def matched_relative_error(reference: np.ndarray, poles: np.ndarray) -> float:
    """Worst ``|p - q| / |p|`` after matching the two pole sets one to one.

    Parameters
    ----------
    reference : ndarray
        The true poles p.
    poles : array_like
        The poles q compared with them (NaN if the sizes differ or one is not finite).
    """
    poles = np.asarray(poles, dtype=complex)
    if poles.size != reference.size or not np.all(np.isfinite(poles)):
        return float("nan")
    cost = np.abs(reference[:, None] - poles[None, :])
    rows, cols = linear_sum_assignment(cost)
    return float(np.max(cost[rows, cols] / np.abs(reference[rows])))


def mpmath_poles(order: int, tau: float = TAU) -> np.ndarray:
    """Poles from mpmath ``polyroots`` on the exact coefficients (slow: n ≤ ~30).

    Parameters
    ----------
    order : int
        Padé order n.
    tau : float
        Delay τ in s.
    """
    import mpmath

    with mpmath.workdps(30 + order):
        coeffs = [mpmath.mpf(c.numerator) / c.denominator for c in exact_coefficients(order)]
        try:  # mpmath >= 1.4 takes ascending coefficients with asc=True
            roots = mpmath.polyroots(coeffs, maxsteps=200, extraprec=4 * order, asc=True)
        except TypeError:
            roots = mpmath.polyroots(coeffs[::-1], maxsteps=200, extraprec=4 * order)
        return np.array([complex(r) for r in roots]) / tau


def _stage(name: str, problems: list[str], func, *args):
    """Run one python-control stage; note exceptions and numerical warnings."""
    with warnings.catch_warnings(record=True) as caught, np.errstate(all="warn"):
        warnings.simplefilter("always")
        try:
            result = func(*args)
        except Exception as exc:  # python-control may raise anything here
            problems.append(f"{name}: {type(exc).__name__}: {exc}".replace("\n", " "))
            return None
    kinds = sorted({str(w.message).split(" encountered")[0] for w in caught})
    if kinds:
        problems.append(f"{name}: {', '.join(kinds)}")
    return result


def _step(A: np.ndarray, B: np.ndarray, C: np.ndarray, D: np.ndarray, steps: int) -> np.ndarray:
    x = np.zeros(A.shape[0])
    b, c, d = B.ravel(), C.ravel(), float(D.ravel()[0])
    out = np.empty(steps)
    with np.errstate(all="ignore"):
        for k in range(steps):
            out[k] = c @ x + d
            x = A @ x + b
    return out


def compare_order(order: int, tau: float = TAU, dt: float = DT, with_mpmath: bool = False) -> HighOrderRow:
    """Measure both routes at one order (see :class:`HighOrderRow`).

    Parameters
    ----------
    order : int
        Padé order n.
    tau : float
        Delay τ in s.
    dt : float
        Sample time of the discrete checks in s.
    with_mpmath : bool
        Also check pitl's poles against mpmath (:func:`mpmath_poles`).
    """
    import control

    nan = float("nan")
    approx = PadeApproximant(tau, order)
    reference = approx.poles
    block = PadeDelay(tau, order, dt, "zoh")
    steps = round(STEP_SECONDS / dt)
    y_ref = block.simulate(np.ones(steps))
    Ad = block.matrices[0]
    mp_err = matched_relative_error(reference, mpmath_poles(order, tau)) if with_mpmath else nan

    problems: list[str] = []
    pole_err, rhp, radius, step_err, freq_err = nan, -1, nan, nan, nan
    tf = _stage("pade", problems, control.pade, tau, order)
    if tf is not None and not all(np.all(np.isfinite(c)) for c in tf):
        problems.append("pade: non-finite coefficients")
    elif tf is not None:
        w = np.linspace(0.0, FREQ_MAX, 2001)
        with np.errstate(all="ignore"):
            h = np.polyval(tf[0], 1j * w) / np.polyval(tf[1], 1j * w)
        freq_err = float(np.max(np.abs(h - approx.frequency_response(w))))
    ss = _stage("tf2ss", problems, control.tf2ss, *tf) if tf is not None else None
    if ss is not None:
        A = np.asarray(ss.A, dtype=float)
        if np.all(np.isfinite(A)):
            poles = _stage("eig", problems, np.linalg.eigvals, A)
            if poles is not None:
                pole_err = matched_relative_error(reference, poles)
                rhp = int(np.sum(poles.real >= 0))
        else:
            problems.append("tf2ss: non-finite A")
        sd = _stage("c2d", problems, control.c2d, ss, dt)
        if sd is not None:
            mats = [np.asarray(m, dtype=float) for m in (sd.A, sd.B, sd.C, sd.D)]
            if all(np.all(np.isfinite(m)) for m in mats):
                radius = float(np.max(np.abs(np.linalg.eigvals(mats[0]))))
                y = _step(*mats, steps)
                step_err = float(np.max(np.abs(y - y_ref))) if np.all(np.isfinite(y)) else np.inf
                if not np.all(np.isfinite(y)):
                    problems.append("step: response overflows")
            else:
                problems.append("c2d: NaN/inf in the discrete matrices")
    return HighOrderRow(
        order,
        "; ".join(problems) or "ok",
        pole_err,
        rhp,
        radius,
        step_err,
        freq_err,
        float(reference.real.max()),
        float(np.exp(reference.real.max() * dt)),
        float(np.linalg.norm(Ad, 2)),
        mp_err,
    )


def high_order_table(
    orders: tuple[int, ...] = ORDERS, tau: float = TAU, dt: float = DT
) -> list[HighOrderRow]:
    """:func:`compare_order` at every order (mpmath check at :data:`MPMATH_ORDERS`).

    Parameters
    ----------
    orders : tuple of int
        The Padé orders, one row each.
    tau : float
        Delay τ in s.
    dt : float
        Sample time of the discrete checks in s.
    """
    return [compare_order(n, tau, dt, n in MPMATH_ORDERS) for n in orders]


@dataclass(frozen=True)
class Breakpoints:
    """First order at which each symptom of the python-control route appears (None: not seen).

    Attributes
    ----------
    step_error_1e6 : int or None
        120 Hz step response off by more than 1e-6 (or not finite).
    c2d_nonfinite : int or None
        ``c2d`` returns NaN/inf matrices.
    pole_error_1e3 : int or None
        Worst relative pole error of ``tf2ss``'s A above 1e-3.
    rhp_pole : int or None
        ``tf2ss``'s A has an eigenvalue with Re ≥ 0.
    pade_fails : int or None
        ``control.pade`` itself raises.
    scanned : tuple of int
        ``(first, last)`` order scanned.
    """

    step_error_1e6: int | None
    c2d_nonfinite: int | None
    pole_error_1e3: int | None
    rhp_pole: int | None
    pade_fails: int | None
    scanned: tuple[int, int]


def breakpoints(tau: float = TAU, dt: float = DT, last: int = 220) -> Breakpoints:
    """Scan n = 1..``last``; the time-domain checks stop once ``c2d`` has failed.

    Pole errors are checked while pitl's poles are cheap (n ≤ 40, beyond which the
    error is already O(1)); right-half-plane poles and ``pade`` failures are scanned to
    ``last``.

    Parameters
    ----------
    tau : float
        Delay τ in s.
    dt : float
        Sample time of the discrete checks in s.
    last : int
        Highest order scanned.
    """
    import control

    found: dict[str, int | None] = dict.fromkeys(("step", "c2d", "pole", "rhp", "pade"), None)
    steps = round(1.0 / dt)
    for n in range(1, last + 1):
        problems: list[str] = []
        tf = _stage("pade", problems, control.pade, tau, n)
        if tf is None:
            found["pade"] = n
            break
        ss = _stage("tf2ss", problems, control.tf2ss, *tf)
        if ss is None or not np.all(np.isfinite(ss.A)):
            continue
        poles = np.linalg.eigvals(np.asarray(ss.A, dtype=float))
        if found["rhp"] is None and np.any(poles.real >= 0):
            found["rhp"] = n
        if found["pole"] is None and n <= 40:
            if matched_relative_error(PadeApproximant(tau, n).poles, poles) > 1e-3:
                found["pole"] = n
        if found["c2d"] is None:
            sd = _stage("c2d", problems, control.c2d, ss, dt)
            mats = [np.asarray(m, dtype=float) for m in (sd.A, sd.B, sd.C, sd.D)] if sd is not None else []
            if not mats or not all(np.all(np.isfinite(m)) for m in mats):
                found["c2d"] = n
                found["step"] = found["step"] or n
            elif found["step"] is None:
                y_ref = PadeDelay(tau, n, dt, "zoh").simulate(np.ones(steps))
                y = _step(*mats, steps)
                if not np.max(np.abs(y - y_ref)) <= 1e-6:
                    found["step"] = n
    return Breakpoints(found["step"], found["c2d"], found["pole"], found["rhp"], found["pade"], (1, last))
