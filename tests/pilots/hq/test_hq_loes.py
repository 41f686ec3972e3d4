"""LOES fit, CAP, dropback, Smith-Geddes and Neal-Smith (pilots.hq), against truths built here."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.signal import residue

from pilots.hq.dropback import dropback
from pilots.hq.evaluate import evaluate, min_orders
from pilots.hq.loes import G0_FT_S2, cap, fit_loes
from pilots.hq.neal_smith import neal_smith
from pilots.hq.smith_geddes import smith_geddes
from pilots.hq.system import delayed_response

K, T2, ZETA, WSP = 3.0, 0.8, 0.6, 4.0


def loes_plant(k=K, t2=T2, zeta=ZETA, w=WSP):
    return [k * t2, k], np.polymul([1.0, 0.0], [1.0, 2 * zeta * w, w * w])


@pytest.mark.parametrize(
    "params", [(3.0, 0.8, 0.6, 4.0, 0.08), (0.5, 1.6, 0.3, 2.0, 0.0), (10.0, 0.4, 1.1, 6.0, 0.15)]
)
def test_loes_recovers_its_own_parameters(params):
    k, t2, zeta, w, tau = params
    r = fit_loes(delayed_response(loes_plant(k, t2, zeta, w), tau))
    assert r["mismatch"] < 1e-8  # a typical "equivalent" fit has M of order 1-10
    for key, want in (("K", k), ("T_theta2_s", t2), ("zeta_sp", zeta), ("w_sp_rad_s", w)):
        assert r[key] == pytest.approx(want, rel=1e-5), key
    assert r["tau_e_s"] == pytest.approx(tau, abs=1e-6)


def test_loes_with_a_phugoid_fixed_from_the_plant():
    """theta/delta with a phugoid and 1/T_theta1: the fixed low-frequency part leaves the
    short-period parameters exact."""
    num = np.polymul([K * T2, K], [1.0, 0.08])
    den = np.polymul([1.0, 0.05, 0.06], [1.0, 2 * ZETA * WSP, WSP * WSP])
    r = fit_loes(delayed_response((num, den), 0.1))
    assert r["low_frequency"] == "phugoid of the plant"
    assert r["mismatch"] < 1e-10
    assert r["w_sp_rad_s"] == pytest.approx(WSP, rel=1e-6)
    assert r["zeta_sp"] == pytest.approx(ZETA, rel=1e-6)
    assert r["tau_e_s"] == pytest.approx(0.1, abs=1e-7)


def test_loes_levels():
    """zeta 0.6 and tau_e 0.08 Level 1; tau_e 0.15 Level 2; zeta 0.2 Level 3 (Category A)."""
    assert fit_loes(delayed_response(loes_plant(), 0.08))["level"] == 1
    assert fit_loes(delayed_response(loes_plant(), 0.15))["level"] == 2
    assert fit_loes(delayed_response(loes_plant(zeta=0.2), 0.05))["level"] == 3


def test_cap_from_airspeed():
    lo = fit_loes(delayed_response(loes_plant(), 0.0))
    r = cap(lo, "A", airspeed_ft_s=400.0)
    n_alpha = 400.0 / (G0_FT_S2 * T2)
    assert r["n_alpha"] == pytest.approx(n_alpha, rel=1e-6)
    assert r["cap"] == pytest.approx(WSP**2 / n_alpha, rel=1e-6)
    assert r["level"] == 1  # 1.03 within 0.28-3.6, w_sp 4 >= 1
    assert cap(lo, "A", n_alpha=80.0)["level"] == 2  # CAP 0.2: in 0.16-10, not in 0.28-3.6
    assert cap(lo, "A", n_alpha=200.0)["level"] == 3  # CAP 0.08: below 0.16
    assert cap(lo, "A")["cap"] is None


@pytest.mark.parametrize("t2, zeta, w", [(0.8, 0.6, 4.0), (0.3, 1.6, 2.0), (1.5, 0.25, 3.0)])
def test_dropback_formula_and_peak(t2, zeta, w):
    """DB/q_ss = T_theta2 - 2 zeta/w (Gibson, short-period approximation); q_pk/q_ss against
    the step response on a fine grid, summed from scipy's partial fractions of q(s)/s."""
    r = dropback(t2, zeta, w)
    assert r["db_qss_s"] == pytest.approx(t2 - 2 * zeta / w, abs=1e-9)
    t = np.linspace(0, 12 / min(zeta * w, w * (zeta - math.sqrt(max(zeta**2 - 1, 0)))), 200_001)
    residues, poles, _ = residue([t2 * w * w, w * w], [1.0, 2 * zeta * w, w * w, 0.0])  # distinct poles
    q = (residues[None, :] * np.exp(poles[None, :] * t[:, None])).sum(axis=1).real
    assert q[0] == pytest.approx(0.0, abs=1e-12) and q[-1] == pytest.approx(1.0, rel=1e-4)
    assert r["qpk_qss"] == pytest.approx(max(q.max(), 1.0), rel=1e-6)


def test_smith_geddes_on_a_delayed_integrator():
    """|K/s| falls 20 log10(2) dB per octave: w_c = 6 - 0.24 * 6.0206, phase -90 - w_c tau."""
    tau = 0.1
    r = smith_geddes(delayed_response(([2.0], [1.0, 0.0]), tau))
    slope = -20 * math.log10(2)
    assert r["slope_db_oct"] == pytest.approx(slope, rel=1e-12)
    w_c = 6 + 0.24 * slope
    assert r["w_c_rad_s"] == pytest.approx(w_c, rel=1e-12)
    assert r["phase_deg"] == pytest.approx(-90 - math.degrees(w_c * tau), rel=1e-12)
    assert r["level"] == 1 and r["pio_prone"] is False  # -116 deg
    slow = smith_geddes(delayed_response(([2.0], [1.0, 0.0]), 0.3))  # -168 deg
    assert slow["level"] == 3 and slow["pio_prone"] is True


def test_neal_smith_meets_its_own_conditions():
    """The tuned pilot puts the closed-loop phase at -90 deg at 3.5 rad/s, the droop at or
    above -3 dB, and its resonance is the largest |theta/theta_c| on a fine grid."""
    g = delayed_response(loes_plant(), 0.05)
    r = neal_smith(g)
    w = np.geomspace(0.1, 35.0, 200_001)
    pilot = r["Kp"] * np.exp(-0.3j * w) * (1j * w * r["T1_s"] + 1) / (1j * w * r["T2_s"] + 1)
    L = pilot * g.frequency_response(w)
    cl = L / (1 + L)
    i = np.argmin(abs(w - 3.5))
    assert math.degrees(np.angle(cl[i])) == pytest.approx(-90.0, abs=0.01)
    assert 20 * np.log10(np.abs(cl[w <= 3.5]).min()) >= -3.0 - 1e-3
    assert r["resonance_db"] == pytest.approx(20 * np.log10(np.abs(cl).max()), abs=0.02)
    phase = math.degrees(np.angle((3.5j * r["T1_s"] + 1) / (3.5j * r["T2_s"] + 1)))
    assert r["pilot_compensation_deg"] == pytest.approx(phase, abs=1e-9)


def test_evaluate_schema_and_min_order():
    r = evaluate(loes_plant(), orders=[1, 2, 4, 8], fcs_delay=0.1, airspeed_ft_s=400.0)
    assert set(r) >= {"exact", "orders", "min_order"}
    assert set(r["orders"]) == {"1", "2", "4", "8"}
    for block in [r["exact"], *r["orders"].values()]:
        assert set(block["bandwidth"]) >= {
            "w_bw_rad_s",
            "w_bw_phase_rad_s",
            "w_bw_gain_rad_s",
            "w_180_rad_s",
            "tau_p_s",
            "level",
        }
        assert set(block["loes"]) >= {"w_sp_rad_s", "zeta_sp", "T_theta2_s", "tau_e_s", "mismatch", "level"}
        assert set(block["cap"]) >= {"cap", "n_alpha", "level"}
        assert set(block["dropback"]) >= {"db_qss_s", "qpk_qss", "level"}
        assert set(block["neal_smith"]) >= {"pilot_compensation_deg", "resonance_db", "level"}
        assert set(block["smith_geddes"]) >= {"w_c_rad_s", "phase_deg", "level", "pio_prone"}
    # Padé-1 misses tau_e = 0.1 by 2.5 %: the LOES needs more than order 1
    assert r["min_order"]["loes"] > 1
    exact_tau = r["exact"]["loes"]["tau_e_s"]
    n = r["min_order"]["loes"]
    assert abs(r["orders"][str(n)]["loes"]["tau_e_s"] / exact_tau - 1) <= 0.01


def test_min_order_needs_every_larger_order_to_agree():
    exact = {"smith_geddes": {"w_c_rad_s": 1.0, "phase_deg": -100.0, "level": 1}}
    good = {"smith_geddes": {"w_c_rad_s": 1.001, "phase_deg": -100.0, "level": 1}}
    bad = {"smith_geddes": {"w_c_rad_s": 1.001, "phase_deg": -100.0, "level": 2}}
    assert min_orders(exact, {1: good, 2: bad, 4: good})[0]["smith_geddes"] == 4
    assert min_orders(exact, {1: good, 2: good})[0]["smith_geddes"] == 1
    assert min_orders(exact, {1: good, 2: bad})[0]["smith_geddes"] is None
