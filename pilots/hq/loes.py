r"""Low-order equivalent system of the pitch attitude response, and CAP.

Sources: MIL-STD-1797A 4.2.1.2 and its Appendix A (equivalent systems), after
Hodgkinson, "Equivalent systems criteria for handling qualities of military aircraft",
AGARD-CP-333, 1982; MIL-F-8785C 3.2.2.1 (ω_sp, ζ_sp, CAP).

The LOES is

.. math:: \hat G(s) = \frac{K (T_{\theta_2} s + 1)\, e^{-\tau_e s}}
          {s\,(s^2 + 2\zeta_{sp}\omega_{sp} s + \omega_{sp}^2)},

fitted to G = θ/δ (:class:`pilots.hq.system.DelayedResponse`) at :data:`FIT_POINTS`
log-spaced frequencies over :data:`FIT_BAND_RAD_S` by minimising the standard mismatch

.. math:: M = \frac{20}{n} \sum_{i=1}^{n} \left[(|G|_{dB} - |\hat G|_{dB})^2
          + 0.01745\,(\angle G - \angle\hat G)^2\right]

(gains in dB, phases in degrees; 0.01745 ≈ π/180 weighs 1 dB like 7.6°). The phases are
the continuous ones of both systems, so no 360° jump enters the cost. Minimised by
``scipy.optimize.least_squares`` (trust-region reflective, bounds
:data:`BOUNDS`) from a few starting points (the plant's own short-period-like poles and a
fixed set of frequencies); the best fit is kept.

**Phugoid.** When θ/δ has no integrator (a bare airframe with its phugoid), 1/s is
replaced by the plant's own low-frequency part
:math:`F(s) = \prod (s - z_l) / \prod (s - p_l)` — its m poles below
:math:`\omega_L = 2|p_{ph}|` (:math:`p_{ph}` the slowest complex pole pair, the
phugoid) and its m − 1 slowest zeros (1/T_θ1 and those cancelling slow states such as
altitude), so F ~ 1/s above ω_L — fixed, not fitted (MIL-STD-1797A Appendix A allows the
phugoid in the LOES with its parameters taken from the high-order system). Used only when
the phugoid is slower than half the fastest pole; otherwise 1/s is kept.
``low_frequency`` says which was used.

CAP (MIL-F-8785C 3.2.2.1.1) is :math:`\omega_{sp}^2 / n_\alpha`, with
:math:`n_\alpha = V/(g\,T_{\theta_2})` g/rad (the short-period approximation, V true
airspeed) unless n_α is given.
"""

from __future__ import annotations

import math
from typing import NotRequired, Protocol, TypedDict

import numpy as np
from numpy.typing import ArrayLike, NDArray

from . import levels
from .system import DelayedResponse

FIT_BAND_RAD_S = (0.1, 10.0)
FIT_POINTS = 40
PHASE_WEIGHT = 0.01745
GOOD_ENOUGH = 1e-3  # a start whose mismatch is below this ends the search
SPREAD_ABOVE = 1.0  # the fixed spread of starts is tried only if the plant's own poles do worse
G0_FT_S2 = 32.174  # standard gravity
# (K via log, T_theta2, zeta, log omega_sp, tau_e)
BOUNDS = (
    np.array([-np.inf, 0.0, 0.02, math.log(0.05), 0.0]),
    np.array([np.inf, 50.0, 10.0, math.log(100.0), 1.0]),
)

LowFrequencyPart = tuple[NDArray[np.complex128], NDArray[np.complex128]]
"""(zeros, poles) of the fixed low-frequency part F (module docstring)."""
Response = tuple[NDArray[np.float64], NDArray[np.float64]]
"""(magnitude in dB, continuous phase in degrees) at a set of frequencies."""


class LoesResult(TypedDict):
    """What :func:`fit_loes` returns (frequencies in rad/s, times in s)."""

    w_sp_rad_s: float
    zeta_sp: float
    T_theta2_s: float
    tau_e_s: float
    K: float
    mismatch: float
    low_frequency: str  # "1/s" or "phugoid of the plant"
    level: int


class CapResult(TypedDict):
    """What :func:`cap` returns (``None`` + ``note`` when n_α is undefined)."""

    cap: float | None
    n_alpha: float | None
    level: int | None
    note: NotRequired[str]


class _LeastSquaresFit(Protocol):
    """The part of ``scipy.optimize.least_squares``'s result read here."""

    x: NDArray[np.float64]
    fun: NDArray[np.float64]
    cost: float


def loes_response(
    omega: ArrayLike,
    K: float,
    t_theta2: float,
    zeta: float,
    w_sp: float,
    tau_e: float,
    low: Response | None = None,
) -> Response:
    """(|Ĝ| in dB, continuous phase of Ĝ in degrees) of the LOES at ``omega`` (K > 0).

    ``low`` = (dB, deg) of the fixed low-frequency part F at ``omega``; None: 1/s.

    Parameters
    ----------
    omega : array_like
        Frequencies in rad/s (> 0).
    K : float
        Gain (> 0).
    t_theta2 : float
        Numerator time constant T_θ2 in s.
    zeta : float
        Short-period damping ratio ζ_sp.
    w_sp : float
        Short-period frequency ω_sp in rad/s.
    tau_e : float
        Equivalent time delay τ_e in s.
    low : tuple of ndarray, optional
        (dB, deg) of F at ``omega`` (:func:`low_frequency_response`); None: 1/s.
    """
    w = np.asarray(omega, dtype=float)
    jw = 1j * w
    sp = w_sp**2 - w**2 + 2j * zeta * w_sp * w
    low_db, low_deg = (-20 * np.log10(w), -90.0) if low is None else low
    db = 20 * np.log10(K) + 20 * np.log10(np.abs(t_theta2 * jw + 1)) - 20 * np.log10(np.abs(sp)) + low_db
    # continuous: the short-period factor's angle goes 0 -> pi through w_sp
    phase = np.arctan(t_theta2 * w) - np.arctan2(2 * zeta * w_sp * w, w_sp**2 - w**2) - w * tau_e
    return db, np.degrees(phase) + low_deg


def low_frequency_part(g: DelayedResponse) -> LowFrequencyPart | None:
    """(zeros, poles) of the plant's fixed phugoid part F (module docstring), or None for 1/s.

    Parameters
    ----------
    g : DelayedResponse
        θ/δ with its delay model (only its plant is read).
    """
    p = np.asarray(g.plant.poles, dtype=complex)
    z = np.asarray(g.plant.zeros, dtype=complex)
    if p.size == 0 or np.any(np.abs(p) == 0):
        return None
    pairs = p[p.imag > 0]
    if pairs.size == 0:
        return None
    slow = float(np.min(np.abs(pairs)))
    if slow >= 0.5 * float(np.max(np.abs(p))):
        return None
    pl = p[np.abs(p) < 2 * slow]
    if pl.size < 2 or z.size < pl.size - 1:
        return None
    zl = z[np.argsort(np.abs(z))[: pl.size - 1]]  # the slowest zeros, one fewer than poles
    if zl.size and float(np.max(np.abs(zl))) >= float(np.max(np.abs(p))):
        return None
    return zl, pl


def low_frequency_response(part: LowFrequencyPart, w: ArrayLike) -> Response:
    """(dB, deg) of F = prod(s - z)/prod(s - p), continuous, with the -90 deg branch at high w.

    Parameters
    ----------
    part : tuple of ndarray
        (zeros, poles) of F, from :func:`low_frequency_part`.
    w : array_like
        Frequencies in rad/s (> 0).
    """
    from pilots.margins import RationalDelayLoop

    zl, pl = part
    f = RationalDelayLoop(zl, pl, 1.0, 0.0)
    ph = f.phase(w)
    ph = ph - 2 * math.pi * round((f.phase_at_infinity() + math.pi / 2) / (2 * math.pi))
    return f.log_magnitude(w) * (20 / math.log(10)), np.degrees(ph)


def _residuals(
    x: NDArray[np.float64],
    w: NDArray[np.float64],
    db: NDArray[np.float64],
    ph: NDArray[np.float64],
    low: Response | None,
) -> NDArray[np.float64]:
    m_db, m_ph = loes_response(w, math.exp(x[0]), x[1], x[2], math.exp(x[3]), x[4], low)
    scale = math.sqrt(20.0 / w.size)
    return scale * np.concatenate([m_db - db, math.sqrt(PHASE_WEIGHT) * (m_ph - ph)])


def _starts(g: DelayedResponse) -> tuple[list[float], int]:
    """Candidate ω_sp: the plant's fastest complex poles in the fit band first, then a spread."""
    p = np.asarray(g.plant.poles, dtype=complex)
    lo, hi = FIT_BAND_RAD_S
    own = sorted(float(abs(q)) for q in p if q.imag > 0 and lo <= abs(q) <= 3 * hi)[::-1][:2]
    return own + [w for w in (1.0, 3.0, 8.0) if w not in own], len(own)


def fit_loes(g: DelayedResponse, category: str = "A") -> LoesResult:
    """The LOES parameters, the mismatch and the Level (worse of ζ_sp and τ_e).

    Parameters
    ----------
    g : DelayedResponse
        θ/δ with its delay model.
    category : str, optional
        Flight-phase category (:data:`pilots.hq.levels.CATEGORIES`).
    """
    w = np.geomspace(*FIT_BAND_RAD_S, FIT_POINTS)
    db, ph = g.magnitude_db(w), g.phase_deg(w)
    part = low_frequency_part(g)
    low = None if part is None else low_frequency_response(part, w)
    best: _LeastSquaresFit | None = None
    from scipy.optimize import least_squares  # here: ~0.13 s to import, the CLI's start needs none

    starts, n_own = _starts(g)
    for i, w0 in enumerate(starts):
        k0 = 10 ** (np.interp(math.log(w0), np.log(w), db) / 20) * w0  # |G(jw0)| ~ K/w0 at w_sp
        x0 = np.array([math.log(max(k0, 1e-12)), 1.0 / w0, 0.7, math.log(w0), 0.05])
        x0 = np.clip(x0, BOUNDS[0] + 1e-9, BOUNDS[1] - 1e-9)
        r: _LeastSquaresFit = least_squares(
            _residuals,
            x0,
            bounds=BOUNDS,
            args=(w, db, ph, low),
            x_scale="jac",
            method="trf",
            ftol=1e-12,
            xtol=1e-12,
            gtol=1e-12,
        )
        if best is None or r.cost < best.cost:
            best = r
        if 2 * best.cost < GOOD_ENOUGH or (i + 1 >= n_own and 2 * best.cost < SPREAD_ABOVE):
            break
    assert best is not None  # _starts gives at least one start
    K, t2, zeta, w_sp, tau_e = (
        math.exp(best.x[0]),
        float(best.x[1]),
        float(best.x[2]),
        math.exp(best.x[3]),
        float(best.x[4]),
    )
    mismatch = float(np.sum(best.fun**2))
    return {
        "w_sp_rad_s": w_sp,
        "zeta_sp": zeta,
        "T_theta2_s": t2,
        "tau_e_s": tau_e,
        "K": K,
        "mismatch": mismatch,
        "low_frequency": "1/s" if part is None else "phugoid of the plant",
        "level": max(levels.zeta_level(zeta, category), levels.tau_e_level(tau_e)),
    }


def cap(
    loes: LoesResult, category: str = "A", airspeed_ft_s: float | None = None, n_alpha: float | None = None
) -> CapResult:
    """CAP = ω_sp²/n_α and its Level; n_α (g/rad) from ``n_alpha`` or V/(g T_θ2).

    Parameters
    ----------
    loes : LoesResult
        The fit (:func:`fit_loes`); ``w_sp_rad_s`` and ``T_theta2_s`` are read.
    category : str, optional
        Flight-phase category (:data:`pilots.hq.levels.CATEGORIES`).
    airspeed_ft_s : float, optional
        True airspeed V in ft/s, for n_α = V/(g T_θ2).
    n_alpha : float, optional
        n_α in g/rad; overrides the estimate from ``airspeed_ft_s``.
    """
    if n_alpha is None:
        if airspeed_ft_s is None:
            return {"cap": None, "n_alpha": None, "level": None, "note": "no airspeed or n_alpha given"}
        if loes["T_theta2_s"] <= 0:
            return {"cap": None, "n_alpha": None, "level": None, "note": "T_theta2 = 0: n_alpha undefined"}
        n_alpha = airspeed_ft_s / (G0_FT_S2 * loes["T_theta2_s"])
    value = loes["w_sp_rad_s"] ** 2 / n_alpha
    return {"cap": value, "n_alpha": n_alpha, "level": levels.cap_level(value, loes["w_sp_rad_s"], category)}
