r"""Neal-Smith criterion: the pilot compensation needed to close the attitude loop.

Source: T. P. Neal and R. E. Smith, "An in-flight investigation to develop control
system design criteria for fighter airplanes", AFFDL-TR-70-74, 1970; MIL-STD-1797A
Appendix A 4.2.1.2. Numbers (bandwidth per category, droop, pilot delay, chart) in
:data:`pilots.hq.levels.NEAL_SMITH`.

The pilot is :math:`Y_p = K_p e^{-\tau s}(T_1 s + 1)/(T_2 s + 1)` (τ = the pilot delay,
exact or Padé-n like the aircraft's), the closed loop
:math:`\theta/\theta_c = L/(1 + L)`, :math:`L = Y_p G`. The lead-lag is parametrised by
its phase φ at the bandwidth ω_BW, with its largest phase placed at ω_BW
(:math:`T_1 T_2 = 1/\omega_{BW}^2`, :math:`T_1/T_2 = (1 + \sin φ)/(1 - \sin φ)`); for
each φ the gain K_p that puts the closed-loop phase at −90° at ω_BW (Neal and Smith's
bandwidth definition) is, with g = L/K_p at ω_BW, :math:`K_p = -\Re g/|g|^2` (it exists
when g lies in the third quadrant). The pilot taken is the φ in [−85°, 85°] with the
smallest resonance :math:`\max_\omega |\theta/\theta_c|` over [0.1, 10 ω_BW] rad/s among
those whose closed loop is stable (Nyquist count of :mod:`pilots.margins`) and whose droop
:math:`\min_{0.1 \le \omega \le \omega_{BW}} |\theta/\theta_c|` is at least −3 dB (from
0.1 rad/s up, so that the phugoid does not count).

Search (global on the φ grid). Resonance and droop are sampled for every φ of a 0.5° grid at
:data:`GRID_POINTS` log-spaced frequencies (vectorised). Candidates: every local minimum of
the sampled resonance among the φ meeting the droop, refined by a bounded search between
its grid neighbours, and every grid step where the droop crosses −3 dB, solved for the
crossing (the optimum is often there: the resonance falls as the lead grows, the droop
with it). Each candidate's resonance and droop are the *accurate* ones: the sampled peak
and dip polished between frequency samples (:func:`pilots.plant.polished_max`), so the
choice is made on the values reported. Candidates are taken best sampled first; a grid
region sampled more than ``_PRUNE_DB`` above the best stable pilot found is not refined.

(Until issue 23 the choice was made on a 300-point sampled resonance and only the chosen
pilot's peak was refined: a sharp peak falling between samples read up to 3 dB low, so
the search stopped at a φ whose sampled peak happened to be low, e.g. 27.10°/30.12 dB
where the optimum on the droop limit is 28.17°/27.94 dB; see docs/handling_qualities.md.)

Reported: ``pilot_compensation_deg`` = φ, ``resonance_db``, the droop, K_p, T_1, T_2 and
the Level of the (rectangular, unverified) chart in :mod:`pilots.hq.levels`.
"""

from __future__ import annotations

import math
from typing import NotRequired, Protocol, TypedDict

import numpy as np
from numpy.typing import ArrayLike, NDArray

from pilots.margins import RationalDelayLoop, crossings
from pilots.plant import polished_max

from . import levels
from .system import DelayedResponse, delay_factor

GRID_POINTS = 2000
_POLISH_RTOL = 1e-8  # a peak's frequency to 1e-8 of the band: its dB value to far below 1e-6
PHASE_GRID_DEG = np.arange(-85.0, 85.25, 0.5)


class NealSmithResult(TypedDict):
    """What :func:`neal_smith` returns (``None`` + ``note`` when no pilot qualifies).

    The pilot's ``droop_db``, ``Kp``, ``T1_s`` and ``T2_s`` are there only when one does.
    """

    pilot_compensation_deg: float | None
    resonance_db: float | None
    level: int | None
    bandwidth_rad_s: float
    droop_db: NotRequired[float]
    Kp: NotRequired[float]
    T1_s: NotRequired[float]
    T2_s: NotRequired[float]
    note: NotRequired[str]


class _ScalarMinimum(Protocol):
    """The part of ``scipy.optimize.minimize_scalar``'s result read here."""

    x: float
    fun: float


def _lead_lag(phi: ArrayLike, w_bw: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    sin = np.sin(np.asarray(phi, dtype=float))
    root = np.sqrt((1 + sin) / (1 - sin))
    return root / w_bw, 1.0 / (root * w_bw)


class _Loop:
    """L/Kp = e^{-τs}(T1 s + 1)/(T2 s + 1) G on the grid, for any φ, and the closed loop."""

    def __init__(self, g: DelayedResponse, pilot_delay: float, w_bw: float) -> None:
        self.g, self.w_bw = g, w_bw
        self.dz, self.dp, self.dg, self.exact = delay_factor(pilot_delay, g.order)
        self.w = np.unique(np.concatenate([np.geomspace(0.1, 10 * w_bw, GRID_POINTS), [w_bw]]))
        self.base = self.open_loop(self.w)
        self.base_bw = complex(self.open_loop(np.array([w_bw]))[0])
        self.droop_mask = self.w <= w_bw * (1 + 1e-12)

    def open_loop(self, w: NDArray[np.float64]) -> NDArray[np.complex128]:
        """e^{-τ jω} (exact or Padé) G(jω)."""
        delay = np.exp(-1j * w * self.exact)
        if self.dz.size:
            jw = 1j * w[:, None]
            delay = delay * self.dg * np.prod((jw - self.dz) / (jw - self.dp), axis=-1)
        return self.g.frequency_response(w) * delay

    def gains(self, phi: NDArray[np.float64]) -> NDArray[np.float64]:
        """K_p per φ putting the closed-loop phase at −90° at ω_BW (NaN where none does)."""
        t1, t2 = _lead_lag(phi, self.w_bw)
        g = self.base_bw * (1j * self.w_bw * t1 + 1) / (1j * self.w_bw * t2 + 1)
        return np.where((g.real < 0) & (g.imag < 0), -g.real / np.abs(g) ** 2, np.nan)

    def closed_loop_db(self, phi: float, kp: float, w: NDArray[np.float64]) -> NDArray[np.float64]:
        """|θ/θc| in dB at the frequencies ``w``."""
        t1, t2 = _lead_lag(phi, self.w_bw)
        L = kp * self.open_loop(w) * (1j * w * t1 + 1) / (1j * w * t2 + 1)
        return np.asarray(20 * np.log10(np.abs(L / (1 + L))), dtype=float)

    def sampled(self, phi: NDArray[np.float64]) -> tuple[NDArray[np.float64], ...]:
        """(K_p, resonance dB, droop dB) per φ on the frequency grid (vectorised over φ)."""
        kp = self.gains(phi)
        t1, t2 = _lead_lag(phi, self.w_bw)
        jw = 1j * self.w
        L = kp[:, None] * self.base * (jw * t1[:, None] + 1) / (jw * t2[:, None] + 1)
        with np.errstate(invalid="ignore", divide="ignore"):
            db = 20 * np.log10(np.abs(L / (1 + L)))
        return kp, np.max(db, axis=1), np.min(db[:, self.droop_mask], axis=1)

    def accurate(self, phi: float) -> tuple[float, float, float] | None:
        """(K_p, resonance dB, droop dB) at one φ, peak and dip polished between grid points."""
        kp = float(self.gains(np.array([phi]))[0])
        if not math.isfinite(kp):
            return None
        t1, t2 = _lead_lag(phi, self.w_bw)
        L = kp * self.base * (1j * self.w * t1 + 1) / (1j * self.w * t2 + 1)
        db = 20 * np.log10(np.abs(L / (1 + L)))
        res, _ = polished_max(lambda w: self.closed_loop_db(phi, kp, w), self.w, db, 2, _POLISH_RTOL)
        low, dips = self.w[self.droop_mask], -db[self.droop_mask]
        dip, _ = polished_max(lambda w: -self.closed_loop_db(phi, kp, w), low, dips, 2, _POLISH_RTOL)
        return kp, res, -dip

    def stable(self, phi: float, kp: float) -> bool:
        t1, t2 = (float(t) for t in _lead_lag(phi, self.w_bw))
        lp = self.g.loop
        loop = RationalDelayLoop(
            np.concatenate([lp.zeros, self.dz, [-1 / t1]]),
            np.concatenate([lp.poles, self.dp, [-1 / t2]]),
            lp.gain * self.dg * kp * t1 / t2,
            lp.tau + self.exact,
        )
        c = crossings(loop)
        return c.unstable_poles == 0 and not c.degenerate


_PRUNE_DB = 1.0
"""A grid region whose sampled resonance is this far above the best pilot found is not refined
(the 2000-point frequency grid samples a peak to well within 0.1 dB)."""


def _search(loop: _Loop, droop_min: float) -> tuple[float, float, float, float] | None:
    """(resonance dB, φ, K_p, droop dB) of the best stable pilot meeting the droop, or None.

    On the φ grid the resonance and droop are sampled (module docstring). Each local minimum
    of the sampled resonance among the φ whose sampled droop meets the limit is refined by a
    bounded search of the accurate resonance between its neighbours, and each step of the
    grid where the droop crosses the limit by a root search of the accurate droop; regions
    are taken best sampled first and skipped once they cannot beat the best (``_PRUNE_DB``).
    """
    from scipy.optimize import brentq, minimize_scalar  # here: ~0.13 s to import

    phi = np.radians(PHASE_GRID_DEG)
    kp, res, droop = loop.sampled(phi)
    ok = np.isfinite(kp) & np.isfinite(res) & (droop >= droop_min)
    last = phi.size - 1
    best: tuple[float, float, float, float] | None = None

    def consider(x: float) -> None:
        nonlocal best
        r = loop.accurate(x)
        if r is None or r[2] < droop_min - 1e-9 or (best is not None and r[1] >= best[0]):
            return
        if loop.stable(x, r[0]):
            best = (r[1], x, r[0], r[2])

    def cost(x: float) -> float:
        r = loop.accurate(x)
        return math.inf if r is None else r[1] + 1e3 * max(0.0, droop_min - r[2])

    def excess(x: float) -> float:
        r = loop.accurate(x)
        return -1.0 if r is None else r[2] - droop_min

    feasible = np.flatnonzero(ok)
    for i in (int(k) for k in feasible[np.argsort(res[feasible])]):
        left, right = max(i - 1, 0), min(i + 1, last)
        if best is not None and np.nanmin(res[left : right + 1]) - _PRUNE_DB > best[0]:
            break
        if (res[i] <= res[left] or not ok[left]) and (res[i] <= res[right] or not ok[right]):
            found: _ScalarMinimum = minimize_scalar(
                cost, bounds=(phi[left], phi[right]), method="bounded", options={"xatol": 1e-7}
            )
            consider(float(phi[i]))
            consider(float(found.x))
        for j in (left, right):
            if j != i and not ok[j] and np.isfinite(kp[j]):
                a, b = float(phi[i]), float(phi[j])
                if excess(a) <= 0 and 0 <= 2 * i - j <= last and ok[2 * i - j]:
                    a, b = float(phi[2 * i - j]), a  # the sampled droop passed, the accurate one not
                if excess(a) > 0 > excess(b):
                    edge = float(brentq(excess, a, b, xtol=1e-12))
                    consider(edge if excess(edge) >= 0 else a)
    return best


def neal_smith(g: DelayedResponse, category: str = "A", pilot_delay: float | None = None) -> NealSmithResult:
    """The Neal-Smith pilot, its compensation and resonance, and the Level.

    Parameters
    ----------
    g : DelayedResponse
        θ/δ with its delay model (the pilot's delay uses the same model).
    category : str, optional
        Flight-phase category (:data:`pilots.hq.levels.CATEGORIES`): sets the bandwidth.
    pilot_delay : float, optional
        Pilot delay τ in s; None: :data:`pilots.hq.levels.NEAL_SMITH` ``pilot_delay_s``.
    """
    table = levels.NEAL_SMITH
    w_bw = table["bandwidth_rad_s"][levels.check_category(category)]
    tau = table["pilot_delay_s"] if pilot_delay is None else float(pilot_delay)
    droop_min = table["droop_db"]
    loop = _Loop(g, tau, w_bw)
    out: NealSmithResult = {
        "pilot_compensation_deg": None,
        "resonance_db": None,
        "level": None,
        "bandwidth_rad_s": w_bw,
    }
    best = _search(loop, droop_min)
    if best is not None:
        res, phi, kp, droop = best
        t1, t2 = (float(t) for t in _lead_lag(phi, w_bw))
        comp = math.degrees(phi)
        out["pilot_compensation_deg"], out["resonance_db"] = comp, res
        out["droop_db"], out["Kp"], out["T1_s"], out["T2_s"] = droop, kp, t1, t2
        out["level"] = levels.neal_smith_level(comp, res)
        return out
    out["note"] = (
        f"no lead-lag pilot with delay {tau:g} s reaches {w_bw:g} rad/s with a stable closed loop "
        f"and droop >= {droop_min:g} dB"
    )
    return out
