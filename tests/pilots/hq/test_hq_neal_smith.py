"""The Neal-Smith pilot (pilots.hq.neal_smith) against its definition, checked here to far
below the brute force's 0.01 dB: the lead-lag centred at ω_BW with phase φ there, K_p putting
θ/θc at -90 deg (K_p = -Re g/|g|², derived: K g/(1 + K g) is negative imaginary iff
K Re g + K²|g|² = 0), the droop and resonance as the extremes of |θ/θc| over their bands
(a fine grid polished by a bounded search), the optimum's neighbours no better; and the
note where no lead-lag can reach the bandwidth (closed form)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import minimize_scalar

from pilots.hq.neal_smith import neal_smith
from pilots.hq.system import delayed_response

NUM, DEN = [9 * 0.8, 9.0], [1.0, 3.0, 9.0, 0.0]  # 9(0.8 s + 1)/(s(s² + 3 s + 9)), issue 23's


def closed_loop(phi, w_bw, tau, pilot_delay):
    """(K_p, |θ/θc| dB as a function of ω) of the pilot with lead-lag phase φ (rad) at ω_BW."""
    r = math.sqrt((1 + math.sin(phi)) / (1 - math.sin(phi)))
    t1, t2 = r / w_bw, 1 / (r * w_bw)

    def open_loop(w):
        s = 1j * np.asarray(w, dtype=float)
        return (
            np.polyval(NUM, s)
            / np.polyval(DEN, s)
            * np.exp(-s * (tau + pilot_delay))
            * (t1 * s + 1)
            / (t2 * s + 1)
        )

    g = complex(open_loop(w_bw))
    kp = -g.real / abs(g) ** 2

    def db(w):
        L = kp * open_loop(w)
        return 20 * np.log10(np.abs(L / (1 + L)))

    return kp, t1, t2, db


def extreme(f, lo, hi, sign):
    """sign · max of sign · f over [lo, hi]: a 200 001-point log grid, then a bounded search."""
    w = np.geomspace(lo, hi, 200_001)
    y = sign * f(w)
    i = int(np.argmax(y))
    a, b = w[max(i - 1, 0)], w[min(i + 1, w.size - 1)]
    best = minimize_scalar(
        lambda x: -sign * float(f(x)), bounds=(a, b), method="bounded", options={"xatol": 1e-12}
    )
    return sign * max(float(y[i]), -float(best.fun))


@pytest.mark.parametrize("tau, category, pilot_delay", [(0.08, "A", None), (0.05, "C", 0.25)])
def test_the_pilot_meets_its_definition(tau, category, pilot_delay):
    w_bw = {"A": 3.5, "C": 2.5}[category]
    delay = 0.3 if pilot_delay is None else pilot_delay
    r = neal_smith(delayed_response((NUM, DEN), tau), category, pilot_delay)
    assert r["bandwidth_rad_s"] == w_bw
    phi = math.radians(r["pilot_compensation_deg"])
    kp, t1, t2, db = closed_loop(phi, w_bw, tau, delay)
    assert r["T1_s"] * r["T2_s"] == pytest.approx(1 / w_bw**2, rel=1e-12)
    assert r["T1_s"] == pytest.approx(t1, rel=1e-12) and r["T2_s"] == pytest.approx(t2, rel=1e-12)
    assert r["Kp"] == pytest.approx(kp, rel=1e-10)
    res = extreme(db, 0.1, 10 * w_bw, 1)
    droop = extreme(db, 0.1, w_bw, -1)
    assert r["resonance_db"] == pytest.approx(res, abs=1e-7)
    assert r["droop_db"] == pytest.approx(droop, abs=1e-7)
    assert droop >= -3.0 - 1e-7
    # the neighbours 0.01 deg either side: the droop below -3 dB, or a higher resonance
    for step in (-0.01, 0.01):
        _, _, _, f = closed_loop(phi + math.radians(step), w_bw, tau, delay)
        assert extreme(f, 0.1, w_bw, -1) < -3.0 or extreme(f, 0.1, 10 * w_bw, 1) > res, step


def test_no_lead_lag_reaches_the_bandwidth():
    """K e^{-0.8 s}/s with the 0.3 s pilot: at 3.5 rad/s the open loop's phase is
    -90 - 3.5 · 1.1 · 180/π + φ = -310.6 ± 85 deg, never in the third quadrant (-180..-90 mod
    360) where a gain can put θ/θc at -90 deg: no pilot, and the note says so."""
    phase = -90 - math.degrees(3.5 * 1.1)
    assert -450 < phase - 85 and phase + 85 < -180
    r = neal_smith(delayed_response(([2.0], [1.0, 0.0]), 0.8))
    assert r == {
        "pilot_compensation_deg": None,
        "resonance_db": None,
        "level": None,
        "bandwidth_rad_s": 3.5,
        "note": "no lead-lag pilot with delay 0.3 s reaches 3.5 rad/s with a stable closed loop "
        "and droop >= -3 dB",
    }
    # category B, 2.5 rad/s, pilot delay 0.35 s: -90 - 2.5 · 1.5 · 180/π = -304.9 ± 85 deg
    assert -450 < -90 - math.degrees(2.5 * 1.5) - 85 and -90 - math.degrees(2.5 * 1.5) + 85 < -180
    r = neal_smith(delayed_response(([2.0], [1.0, 0.0]), 1.15), "B", 0.35)
    assert r["note"] == (
        "no lead-lag pilot with delay 0.35 s reaches 2.5 rad/s with a stable closed loop and droop >= -3 dB"
    )


def pade(n, tau, s):
    """The [n/n] Padé form of e^{-sτ}: Σ c_k (-sτ)^k / Σ c_k (sτ)^k, c_k = (2n - k)! n!/(k!(n - k)!)."""
    c = [
        math.factorial(2 * n - k) * math.factorial(n) / (math.factorial(k) * math.factorial(n - k))
        for k in range(n + 1)
    ]
    return sum(ck * (-s * tau) ** k for k, ck in enumerate(c)) / sum(
        ck * (s * tau) ** k for k, ck in enumerate(c)
    )


@pytest.mark.parametrize("order", [1, 3])
def test_with_pade_delays_the_pilot_meets_its_definition(order):
    """With Padé-n standing in for the delays, the pilot's delay is Padé-n too: K_p, the
    droop and the resonance of the loop with both [n/n] forms written out."""
    tau, w_bw = 0.08, 3.5
    r = neal_smith(delayed_response((NUM, DEN), tau, order))
    phi = math.radians(r["pilot_compensation_deg"])
    q = math.sqrt((1 + math.sin(phi)) / (1 - math.sin(phi)))
    t1, t2 = q / w_bw, 1 / (q * w_bw)

    def open_loop(w):
        s = 1j * np.asarray(w, dtype=float)
        plant = np.polyval(NUM, s) / np.polyval(DEN, s) * pade(order, tau, s)
        return plant * pade(order, 0.3, s) * (t1 * s + 1) / (t2 * s + 1)

    g = complex(open_loop(w_bw))
    kp = -g.real / abs(g) ** 2
    assert r["Kp"] == pytest.approx(kp, rel=1e-9)

    def db(w):
        L = kp * open_loop(w)
        return 20 * np.log10(np.abs(L / (1 + L)))

    assert r["resonance_db"] == pytest.approx(extreme(db, 0.1, 10 * w_bw, 1), abs=1e-7)
    assert r["droop_db"] == pytest.approx(extreme(db, 0.1, w_bw, -1), abs=1e-7)
