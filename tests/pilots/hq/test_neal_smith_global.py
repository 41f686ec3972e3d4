r"""The Neal-Smith search finds the global optimum: pitl against a brute-force search.

Criterion (Neal and Smith, AFFDL-TR-70-74, 1970; MIL-STD-1797A App. A 4.2.1.2), as
pilots/hq/neal_smith.py states it: pilot :math:`K_p e^{-0.3 s}(T_1 s + 1)/(T_2 s + 1)` with
the lead-lag's largest phase at the bandwidth ω_BW (:math:`T_1 T_2 = 1/\omega_{BW}^2`,
compensation φ = its phase at ω_BW in [−85°, 85°]); K_p such that the closed-loop phase of
θ/θc = L/(1 + L) is −90° at ω_BW (3.5 rad/s in category A, 2.5 in B and C); among the pilots
whose droop min |θ/θc| over [0.1, ω_BW] rad/s is ≥ −3 dB and whose closed loop is stable, the
one with the smallest resonance max |θ/θc| over [0.1, 10 ω_BW] rad/s.

The reference below is written from that definition alone (numpy and scipy; nothing of
pitl's search): a grid over the lead time constant T1 (T2 = 1/(ω_BW² T1)); for each, the
gain from a log grid of K_p bracketing the −90° phase, bisected; |θ/θc| on a dense
frequency grid; stability from the closed-loop poles with a [8/8] Padé delay; then the
best region's T1 bracket and the peak's frequency band are gridded again, finer, five
times. Plants: the LOES form θ/δ = K(T s + 1)e^{−τ s}/(s(s² + 2ζω s + ω²)) (T = T_θ2),
K = ω², the issue-23 case (ω 3 rad/s, ζ 0.5, T 0.8 s, τ 0.08 s: pitl gave 27.10°/30.12 dB,
the optimum is 28.17°/27.94 dB) among them.
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest
from scipy.interpolate import pade

from pilots.hq.neal_smith import neal_smith
from pilots.hq.system import delayed_response

PILOT_DELAY = 0.3
BANDWIDTH = {"A": 3.5, "B": 2.5, "C": 2.5}
PHI_MAX = math.radians(85.0)
RES_TOL_DB = 0.01
"""pitl's resonance against the brute force's (they agree to ~5e-4 dB on these plants)."""
COMP_TOL_DEG = 0.01

# (ω rad/s, ζ, T s, τ s, category); the first is issue 23's
PLANTS = [
    (3.0, 0.5, 0.8, 0.08, "A"),
    (2.0, 0.7, 1.2, 0.05, "A"),
    (4.0, 0.35, 0.5, 0.10, "A"),
    (6.0, 0.6, 0.3, 0.0, "A"),
    (1.5, 0.6, 1.5, 0.10, "C"),
    (2.5, 0.45, 1.0, 0.10, "B"),
    (1.0, 0.8, 2.0, 0.05, "C"),
    (4.0, 0.2, 0.3, 0.0, "A"),  # the old search: -4.60 deg / 42.43 dB, 8 dB above the optimum
    (1.0, 0.2, 3.0, 0.10, "A"),
    (1.0, 0.9, 0.3, 0.0, "A"),  # the optimum at the family's edge, 85 deg, droop not binding
]


def _plant(w0: float, zeta: float, T: float, tau: float, s: np.ndarray) -> np.ndarray:
    return w0**2 * (T * s + 1) * np.exp(-tau * s) / (s * (s * s + 2 * zeta * w0 * s + w0**2))


def _gains(h_bw: np.ndarray) -> np.ndarray:
    """K_p with arg(K h/(1 + K h)) = −90° at ω_BW: a log grid of gains, then bisection (NaN: none)."""
    k = np.geomspace(1e-4, 1e4, 801)
    cl = k[None, :] * h_bw[:, None] / (1 + k[None, :] * h_bw[:, None])
    f = np.angle(cl) + math.pi / 2  # zero at the gain sought; rises through it as K grows
    cross = (f[:, :-1] < 0) & (f[:, 1:] >= 0) & (np.abs(f[:, :-1] - f[:, 1:]) < math.pi)
    has = cross.any(axis=1)
    j = np.argmax(cross, axis=1)
    lo, hi = np.log(k[j]), np.log(k[np.minimum(j + 1, k.size - 1)])
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        km = np.exp(mid)
        above = np.angle(km * h_bw / (1 + km * h_bw)) + math.pi / 2 > 0
        lo, hi = np.where(above, lo, mid), np.where(above, mid, hi)
    return np.where(has, np.exp(0.5 * (lo + hi)), np.nan)


def _stable(case: tuple, kp: float, t1: float, t2: float) -> bool:
    """All closed-loop poles in the left half-plane, the delays as one [8/8] Padé."""
    w0, zeta, T, tau, _ = case
    taylor = [(-(PILOT_DELAY + tau)) ** n / math.factorial(n) for n in range(17)]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # scipy's pade solves a Hankel system: ill-conditioned warning
        p, q = pade(taylor, 8)
    num = np.polymul(np.polymul([kp * w0**2 * T, kp * w0**2], [t1, 1.0]), p.coeffs)
    den = np.polymul(np.polymul([1.0, 2 * zeta * w0, w0**2, 0.0], [t2, 1.0]), q.coeffs)
    return bool(np.all(np.roots(np.polyadd(den, num)).real < 0))


def _evaluate(case: tuple, t1: np.ndarray, w_res: np.ndarray, w_droop: np.ndarray) -> tuple:
    """(K_p, resonance dB, droop dB, peak ω, dip ω) for each T1 (T2 = 1/(ω_BW² T1))."""
    w0, zeta, T, tau, cat = case
    wb = BANDWIDTH[cat]
    t2 = 1.0 / (wb**2 * t1)

    def loop(w: np.ndarray) -> np.ndarray:
        s = 1j * w
        lead_lag = (t1[:, None] * s + 1) / (t2[:, None] * s + 1)
        return _plant(w0, zeta, T, tau, s) * np.exp(-PILOT_DELAY * s) * lead_lag

    kp = _gains(loop(np.array([wb]))[:, 0])

    def closed_db(w: np.ndarray) -> np.ndarray:
        L = kp[:, None] * loop(w)
        return 20 * np.log10(np.abs(L / (1 + L)))

    with np.errstate(invalid="ignore"):
        high, low = closed_db(w_res), closed_db(w_droop)
    return kp, high.max(axis=1), low.min(axis=1), w_res[high.argmax(axis=1)], w_droop[low.argmin(axis=1)]


def _band(w: np.ndarray, centre: float, lo: float, hi: float) -> np.ndarray:
    """``w`` with a dense band of ±5 % around ``centre`` added, kept in [lo, hi]."""
    w = np.concatenate([w, np.geomspace(centre / 1.05, centre * 1.05, 2001)])
    return np.unique(w[(w >= lo) & (w <= hi)])


def brute_force(case: tuple) -> tuple[float, float]:
    """(compensation deg, resonance dB) of the best pilot by grid search."""
    wb = BANDWIDTH[case[4]]
    t_lo = math.sqrt((1 - math.sin(PHI_MAX)) / (1 + math.sin(PHI_MAX))) / wb
    t1 = np.geomspace(t_lo, 1.0 / (wb**2 * t_lo), 501)
    w_res = np.geomspace(0.1, 10 * wb, 2000)
    w_droop = np.concatenate([np.geomspace(0.1, wb, 2000), [wb]])
    best = (math.inf, math.nan)
    for _ in range(6):
        kp, res, droop, w_peak, w_dip = _evaluate(case, t1, w_res, w_droop)
        ok = np.isfinite(kp) & (droop >= -3.0)
        for i in np.argsort(np.where(ok, res, np.inf))[:20]:
            if not ok[i]:
                break
            if _stable(case, kp[i], t1[i], 1.0 / (wb**2 * t1[i])):
                if res[i] < best[0]:
                    best = (float(res[i]), float(t1[i]))
                # the next pass: the best T1's bracket, and bands around its peak and dip, finer
                k = int(i)
                w_res = _band(w_res, w_peak[k], 0.1, 10 * wb)
                w_droop = _band(w_droop, w_dip[k], 0.1, wb)
                t1 = np.geomspace(t1[max(k - 2, 0)], t1[min(k + 2, t1.size - 1)], 101)
                break
    t2 = 1.0 / (wb**2 * best[1])
    comp = math.degrees(math.atan(wb * best[1]) - math.atan(wb * t2))
    return comp, best[0]


@pytest.mark.parametrize("case", PLANTS, ids=[f"w{c[0]}-z{c[1]}-T{c[2]}-tau{c[3]}-{c[4]}" for c in PLANTS])
def test_neal_smith_agrees_with_brute_force(case):
    w0, zeta, T, tau, cat = case
    r = neal_smith(delayed_response(([w0**2 * T, w0**2], [1.0, 2 * zeta * w0, w0**2, 0.0]), tau), cat)
    comp, res = brute_force(case)
    assert r["resonance_db"] is not None and r["pilot_compensation_deg"] is not None
    assert r["resonance_db"] == pytest.approx(res, abs=RES_TOL_DB)
    assert r["pilot_compensation_deg"] == pytest.approx(comp, abs=COMP_TOL_DEG)


def test_the_issue_plant_is_the_optimum_not_the_old_local_one():
    r = neal_smith(delayed_response(([9 * 0.8, 9.0], [1.0, 3.0, 9.0, 0.0]), 0.08), "A")
    assert r["pilot_compensation_deg"] == pytest.approx(28.17, abs=0.01)
    assert r["resonance_db"] == pytest.approx(27.94, abs=0.01)  # was 27.10 deg / 30.12 dB
    assert r["droop_db"] == pytest.approx(-3.0, abs=1e-6)  # the optimum is on the droop limit
