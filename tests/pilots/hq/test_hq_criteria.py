"""``pilots.hq.evaluate.criteria`` and ``evaluate``: each setting reaches its criterion, checked
against the criterion's definition worked out here (closed forms, the pilot's own conditions).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from pilots.hq.evaluate import COMPARED, agrees, criteria, evaluate, min_orders

# standard gravity 9.80665 m/s² (CGPM 1901) in ft/s² (1 ft = 0.3048 m exactly): 32.17405;
# the library's 32.174 is it to 5 digits (1.5e-6 relative)
G0 = 9.80665 / 0.3048
KEYS = {"bandwidth", "loes", "dropback", "neal_smith", "smith_geddes"}


def loes_plant(k=3.0, t2=0.8, zeta=0.6, w=4.0):
    """K(T s + 1)/(s(s² + 2ζω s + ω²)): the LOES form, so the fit is exact."""
    return [k * t2, k], np.polymul([1.0, 0.0], [1.0, 2 * zeta * w, w * w])


def closed_loop_phase_deg(ns: dict, g_jw: complex, w: float, pilot_delay: float) -> float:
    """arg θ/θc at ω of the Neal-Smith pilot K_p e^{-τ s}(T1 s + 1)/(T2 s + 1) on G."""
    pilot = ns["Kp"] * np.exp(-1j * w * pilot_delay) * (1j * w * ns["T1_s"] + 1) / (1j * w * ns["T2_s"] + 1)
    L = pilot * g_jw
    return math.degrees(np.angle(L / (1 + L)))


def test_defaults_are_category_a_no_fcs_delay_and_no_cap():
    """Without settings: category A (Neal-Smith at 3.5 rad/s), no aircraft-side delay (the
    short-period form never reaches -180 deg, τ_e 0), and no CAP entry at all."""
    r = criteria(loes_plant())
    assert set(r) == KEYS
    assert r["neal_smith"]["bandwidth_rad_s"] == 3.5
    assert r["bandwidth"]["w_180_rad_s"] is None
    assert r["loes"]["tau_e_s"] == pytest.approx(0.0, abs=1e-9)
    # ζ 0.6 in A's Level 1 band, τ_e 0: Level 1; the bandwidth Level of A (not None as in B)
    assert r["loes"]["level"] == 1 and r["bandwidth"]["level"] is not None


def test_category_b_reaches_every_criterion():
    """Category B: ζ 1.5 is Level 1 in B (0.30-2.00) but 2 in A (0.35-1.30); no bandwidth
    table in B; Neal-Smith at 2.5 rad/s; CAP 0.32 Level 1 in B (0.085-3.6) without an ω_sp
    minimum. The pilot's delay 0.2 s (not the default 0.3) puts θ/θc at -90 deg at 2.5 rad/s."""
    plant = loes_plant(zeta=1.5)
    r = criteria(plant, category="b", fcs_delay=0.05, pilot_delay=0.2, n_alpha=50.0)
    assert set(r) == KEYS | {"cap"}
    assert r["loes"]["zeta_sp"] == pytest.approx(1.5, rel=1e-6)
    assert r["loes"]["tau_e_s"] == pytest.approx(0.05, abs=1e-6)
    assert r["loes"]["level"] == 1
    assert r["bandwidth"]["level"] is None
    assert r["bandwidth"]["note"] == "no bandwidth boundaries stored for category B"
    assert r["cap"] == {"cap": pytest.approx(16.0 / 50.0, rel=1e-6), "n_alpha": 50.0, "level": 1}
    ns = r["neal_smith"]
    assert ns["bandwidth_rad_s"] == 2.5
    num, den = plant
    g = np.polyval(num, 2.5j) / np.polyval(den, 2.5j) * np.exp(-2.5j * 0.05)
    assert closed_loop_phase_deg(ns, g, 2.5, 0.2) == pytest.approx(-90.0, abs=1e-6)
    assert abs(closed_loop_phase_deg(ns, g, 2.5, 0.3) + 90.0) > 5.0  # the delay matters
    # ω_180 of the delayed plant: the phase of G reaches -180 deg there
    w180 = r["bandwidth"]["w_180_rad_s"]
    phase = np.angle(np.polyval(num, 1j * w180) / np.polyval(den, 1j * w180)) - w180 * 0.05
    assert math.remainder(phase + math.pi, 2 * math.pi) == pytest.approx(0.0, abs=1e-9)


def test_category_c_bandwidth_level():
    """K e^{-0.2 s}/s: ω_BW = π/0.8 = 3.93 rad/s, τ_p = 0.1 s: Level 1 in C (≥ 2.5, ≤ 0.12),
    Level 3 in A (below 4.5)."""
    c = criteria(([2.0], [1.0, 0.0]), category="C", fcs_delay=0.2)
    a = criteria(([2.0], [1.0, 0.0]), category="A", fcs_delay=0.2)
    assert c["bandwidth"]["w_bw_rad_s"] == pytest.approx(math.pi / 0.8, rel=1e-9)
    assert (c["bandwidth"]["level"], a["bandwidth"]["level"]) == (1, 3)


def test_cap_from_the_airspeed_and_n_alpha_overriding_it():
    """n_α = V/(g T_θ2) with g the standard 9.80665 m/s²; a given n_α wins over V."""
    from_v = criteria(loes_plant(), airspeed_ft_s=400.0)["cap"]
    n_alpha = 400.0 / (G0 * 0.8)
    assert from_v["n_alpha"] == pytest.approx(n_alpha, rel=1e-5)
    assert from_v["cap"] == pytest.approx(16.0 / n_alpha, rel=1e-5)
    given = criteria(loes_plant(), airspeed_ft_s=400.0, n_alpha=80.0)["cap"]
    assert given == {"cap": pytest.approx(0.2, rel=1e-6), "n_alpha": 80.0, "level": 2}


def test_evaluate_passes_every_setting_on():
    """evaluate's exact block is criteria's with the same settings; the orders are sorted,
    deduplicated and keyed by their string."""
    kw = {"category": "C", "fcs_delay": 0.1, "pilot_delay": 0.25, "n_alpha": 40.0}
    r = evaluate(loes_plant(), orders=[4, 2, 4], **kw)
    assert list(r["orders"]) == ["2", "4"]
    direct = criteria(loes_plant(), **kw)
    for name in ("bandwidth", "loes", "cap", "dropback", "smith_geddes", "neal_smith"):
        assert r["exact"][name] == direct[name], name
    assert r["exact"]["neal_smith"]["bandwidth_rad_s"] == 2.5
    assert r["orders"]["4"]["cap"]["n_alpha"] == 40.0
    assert r["orders"]["2"]["loes"]["tau_e_s"] == pytest.approx(0.1, rel=0.05)
    assert r["orders"]["4"] == criteria(loes_plant(), order=4, **kw)
    assert set(r["min_order"]) == set(direct)


def test_min_order_notes_and_agreement():
    """The note names the orders tried; one None is different, two agree; 1 % is the tie."""
    exact = {"cap": {"cap": 100.0, "n_alpha": None, "level": 1}}
    near = {"cap": {"cap": 101.0, "n_alpha": None, "level": 1}}  # 0.01 · 100 is 1.0 exactly: the tie
    far = {"cap": {"cap": math.nextafter(101.0, 102.0), "n_alpha": None, "level": 1}}
    one_none = {"cap": {"cap": None, "n_alpha": None, "level": 1}}
    assert agrees(near["cap"], exact["cap"], "cap")
    assert not agrees(far["cap"], exact["cap"], "cap")
    assert not agrees(one_none["cap"], exact["cap"], "cap")
    mins, notes = min_orders(exact, {2: near, 1: far})
    assert mins == {"cap": 2} and notes == {}
    mins, notes = min_orders(exact, {8: far, 4: near})
    assert mins == {"cap": None}
    assert notes == {"cap": "no order in [4, 8] keeps the Level and every number within 1 %"}
    assert set(COMPARED) == KEYS | {"cap"}


def agree(a, b):
    """agrees() on one compared number (the Level the same)."""
    return agrees({"cap": a, "n_alpha": None, "level": 1}, {"cap": b, "n_alpha": None, "level": 1}, "cap")


def test_agreement_of_none_and_of_numbers_near_zero():
    """Both None agree, one None does not (either side); within 1 % of the exact value;
    numbers below 1e-9 in magnitude on both sides agree (strictly below: 1e-9 itself is not)."""
    assert agree(None, None)
    assert not agree(None, 1.0) and not agree(1.0, None)
    assert not agree(0.0, 1.0)
    assert not agree(1e-10, 0.5) and not agree(0.5, 0.0)
    assert agree(1e-10, 0.0) and agree(-5e-10, 9.9e-10)
    assert not agree(5e-10, 1e-9) and not agree(1e-9, 0.0)
    assert not agrees(
        {"cap": 1.0, "n_alpha": None, "level": 2}, {"cap": 1.0, "n_alpha": None, "level": 1}, "cap"
    )
    with pytest.raises(TypeError) as e:
        agree("1.0", 1.0)
    assert str(e.value) == "not a number: '1.0'"


def test_evaluate_defaults_and_its_note():
    """Default: category A, no FCS delay (the short-period form never reaches -180 deg), no
    CAP, orders 1, 2, 4, 8. An order list that is never enough gets its note under
    min_order_note; one that is, none."""
    r = evaluate(loes_plant())
    assert list(r["orders"]) == ["1", "2", "4", "8"]
    assert r["exact"]["bandwidth"]["w_180_rad_s"] is None
    assert r["exact"]["neal_smith"]["bandwidth_rad_s"] == 3.5
    assert "cap" not in r["exact"] and "min_order_note" not in r
    # Padé-1 misses τ_e = 0.1 by 2.5 % (the [1/1] phase lag, 2 atan(ωτ/2) < ωτ)
    r = evaluate(loes_plant(), orders=[1], fcs_delay=0.1)
    assert r["min_order"]["loes"] is None
    assert r["min_order_note"]["loes"] == "no order in [1] keeps the Level and every number within 1 %"
