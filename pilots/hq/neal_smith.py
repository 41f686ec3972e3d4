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
when g lies in the third quadrant). Of all φ on a 1° grid in (−85°, 85°), refined by a
bounded scalar search, the one with the smallest resonance (on the grid; the reported
peak is then refined between the grid's neighbours)
:math:`\max_\omega |\theta/\theta_c|` is taken among those whose closed loop is stable
(Nyquist count of :mod:`pilots.margins`) and whose droop
:math:`\min_{\omega \le \omega_{BW}} |\theta/\theta_c|` is at least −3 dB. Frequencies:
:data:`GRID_POINTS` log-spaced over [0.1, 10 ω_BW] rad/s (the droop from 0.1 rad/s up,
so that the phugoid does not count).

Reported: ``pilot_compensation_deg`` = φ, ``resonance_db``, the droop, K_p, T_1, T_2 and
the Level of the (rectangular, unverified) chart in :mod:`pilots.hq.levels`.
"""

from __future__ import annotations

import math
from typing import NotRequired, Protocol, TypedDict

import numpy as np
from numpy.typing import NDArray

from pilots.margins import RationalDelayLoop, crossings

from . import levels
from .system import DelayedResponse, delay_factor

GRID_POINTS = 300
PHASE_GRID_DEG = np.arange(-85.0, 85.5, 1.0)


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


def _lead_lag(phi: float, w_bw: float) -> tuple[float, float]:
    a = (1 + math.sin(phi)) / (1 - math.sin(phi))
    return math.sqrt(a) / w_bw, 1.0 / (math.sqrt(a) * w_bw)


class _Loop:
    """L/Kp = e^{-τs}(T1 s + 1)/(T2 s + 1) G on the grid, for any φ."""

    def __init__(self, g: DelayedResponse, pilot_delay: float, w_bw: float) -> None:
        self.g, self.w_bw = g, w_bw
        self.dz, self.dp, self.dg, self.exact = delay_factor(pilot_delay, g.order)
        self.w = np.geomspace(0.1, 10 * w_bw, GRID_POINTS)
        self.w = np.unique(np.concatenate([self.w, [w_bw]]))
        ww = np.concatenate([self.w, [w_bw]])
        delay = np.exp(-1j * ww * self.exact)
        if self.dz.size:
            jw = 1j * ww[:, None]
            delay = delay * self.dg * np.prod((jw - self.dz) / (jw - self.dp), axis=-1)
        self.base = g.frequency_response(ww) * delay
        self.droop_mask = self.w <= w_bw * (1 + 1e-12)

    def shape(self, phi: float) -> NDArray[np.complex128]:
        t1, t2 = _lead_lag(phi, self.w_bw)
        jw = 1j * np.concatenate([self.w, [self.w_bw]])
        return self.base * (t1 * jw + 1) / (t2 * jw + 1)

    def evaluate(self, phi: float) -> tuple[float, float, float] | None:
        """(Kp, resonance dB, droop dB) or None when no Kp gives −90° at ω_BW."""
        h = self.shape(phi)
        g = h[-1]
        if not (g.real < 0 and g.imag < 0):
            return None
        kp = float(-g.real / abs(g) ** 2)
        cl = np.abs(kp * h[:-1] / (1 + kp * h[:-1]))
        db = 20 * np.log10(cl)
        return kp, float(np.max(db)), float(np.min(db[self.droop_mask]))

    def closed_loop_db(self, phi: float, kp: float, w: float) -> float:
        """|θ/θc| in dB at one frequency."""
        t1, t2 = _lead_lag(phi, self.w_bw)
        jw = 1j * w
        delay = np.exp(-jw * self.exact)
        if self.dz.size:
            delay = delay * self.dg * np.prod((jw - self.dz) / (jw - self.dp))
        L = kp * delay * (t1 * jw + 1) / (t2 * jw + 1) * complex(self.g.frequency_response(w))
        return float(20 * np.log10(abs(L / (1 + L))))

    def resonance(self, phi: float, kp: float) -> float:
        """The grid's largest |θ/θc| refined by a bounded search between its neighbours."""
        h = self.shape(phi)[:-1]
        db = 20 * np.log10(np.abs(kp * h / (1 + kp * h)))
        k = int(np.argmax(db))
        lo, hi = np.log(self.w[max(k - 1, 0)]), np.log(self.w[min(k + 1, self.w.size - 1)])
        from scipy.optimize import minimize_scalar  # here: ~0.13 s to import, the CLI's start needs none

        best: _ScalarMinimum = minimize_scalar(
            lambda u: -self.closed_loop_db(phi, kp, math.exp(u)),
            bounds=(lo, hi),
            method="bounded",
            options={"xatol": 1e-9},
        )
        return max(float(db[k]), -float(best.fun))

    def stable(self, phi: float, kp: float) -> bool:
        t1, t2 = _lead_lag(phi, self.w_bw)
        lp = self.g.loop
        loop = RationalDelayLoop(
            np.concatenate([lp.zeros, self.dz, [-1 / t1]]),
            np.concatenate([lp.poles, self.dp, [-1 / t2]]),
            lp.gain * self.dg * kp * t1 / t2,
            lp.tau + self.exact,
        )
        c = crossings(loop)
        return c.unstable_poles == 0 and not c.degenerate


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

    def cost(phi: float) -> float:
        r = loop.evaluate(phi)
        if r is None:
            return math.inf
        _, res, droop = r
        return res + max(0.0, droop_min - droop) * 1e3

    values = [cost(math.radians(p)) for p in PHASE_GRID_DEG]
    order = np.argsort(values)
    out: NealSmithResult = {
        "pilot_compensation_deg": None,
        "resonance_db": None,
        "level": None,
        "bandwidth_rad_s": w_bw,
    }
    for i in order[:5]:
        if not math.isfinite(values[i]):
            break
        lo = math.radians(PHASE_GRID_DEG[max(i - 1, 0)])
        hi = math.radians(PHASE_GRID_DEG[min(i + 1, PHASE_GRID_DEG.size - 1)])
        from scipy.optimize import minimize_scalar

        best: _ScalarMinimum = minimize_scalar(
            cost, bounds=(lo, hi), method="bounded", options={"xatol": 1e-7}
        )
        phi = float(best.x) if best.fun <= values[i] else math.radians(PHASE_GRID_DEG[i])
        found = loop.evaluate(phi)
        assert found is not None  # cost(phi) <= values[i] is finite
        kp, res, droop = found
        if droop < droop_min - 1e-9 or not loop.stable(phi, kp):
            continue
        t1, t2 = _lead_lag(phi, w_bw)
        comp = math.degrees(phi)
        res = loop.resonance(phi, kp)
        out["pilot_compensation_deg"], out["resonance_db"] = comp, res
        out["droop_db"], out["Kp"], out["T1_s"], out["T2_s"] = droop, kp, t1, t2
        out["level"] = levels.neal_smith_level(comp, res)
        return out
    out["note"] = (
        f"no lead-lag pilot with delay {tau:g} s reaches {w_bw:g} rad/s with a stable closed loop "
        f"and droop >= {droop_min:g} dB"
    )
    return out
