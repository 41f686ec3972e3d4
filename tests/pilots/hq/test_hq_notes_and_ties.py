"""What the criteria say where a quantity does not exist (their notes, in their words), and
the documented comparisons at their ties: CAP without n_α, Smith-Geddes at ω_c ≤ 0 and its
slope at SLOPE_POINTS frequencies, the PIO flag's strict "below", the bandwidth's notes."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pilots.hq import levels as lv
from pilots.hq.bandwidth import bandwidth, bandwidth_numbers
from pilots.hq.loes import cap
from pilots.hq.smith_geddes import SLOPE_POINTS, smith_geddes
from pilots.hq.system import delayed_response

LOG2_DB = 20 * math.log10(2)  # dB per octave of one integrator


def loes_result(w_sp=4.0, t2=0.8):
    """The two entries of a LOES fit that cap() reads."""
    return {"w_sp_rad_s": w_sp, "T_theta2_s": t2}


# -- CAP -------------------------------------------------------------------------------------


def test_cap_without_n_alpha_or_with_t_theta2_zero():
    assert cap(loes_result(), "A") == {
        "cap": None,
        "n_alpha": None,
        "level": None,
        "note": "no airspeed or n_alpha given",
    }
    # T_θ2 = 0 is the fit's lower bound: n_α = V/(g T_θ2) is undefined there (not a division by 0)
    assert cap(loes_result(t2=0.0), "A", airspeed_ft_s=400.0) == {
        "cap": None,
        "n_alpha": None,
        "level": None,
        "note": "T_theta2 = 0: n_alpha undefined",
    }
    # a given n_α needs no T_θ2
    assert cap(loes_result(t2=0.0), "A", n_alpha=20.0)["cap"] == pytest.approx(0.8, rel=1e-12)


def test_cap_default_category_is_a():
    """CAP 0.2 (ω_sp 4): Level 2 in A (0.16-10, not 0.28-3.6), Level 1 in C (0.16-3.6)."""
    assert cap(loes_result(), n_alpha=80.0) == {
        "cap": pytest.approx(0.2, rel=1e-12),
        "n_alpha": 80.0,
        "level": 2,
    }
    assert cap(loes_result(), "C", n_alpha=80.0)["level"] == 1
    # ω_sp below A's Level 1 minimum (1.0 rad/s) with CAP 0.81 inside its band: Level 2
    assert cap(loes_result(w_sp=0.9), n_alpha=1.0)["level"] == 2


# -- Smith-Geddes ----------------------------------------------------------------------------


def test_smith_geddes_slope_is_the_least_squares_slope_at_its_points():
    """A curved |G| (a short-period response): S is the least-squares slope of |G| dB against
    log2 ω at SLOPE_POINTS (25) log-spaced points over 1-6 rad/s, written out here
    (Σ(x - x̄)(y - ȳ)/Σ(x - x̄)²) from numpy's polynomial values."""
    assert SLOPE_POINTS == 25
    num, den = [2.4, 3.0], [1.0, 3.0, 9.0, 0.0]
    r = smith_geddes(delayed_response((num, den), 0.1))
    w = 6.0 ** (np.arange(25) / 24)
    x = np.log2(w)
    y = 20 * np.log10(np.abs(np.polyval(num, 1j * w) / np.polyval(den, 1j * w)))
    slope = np.sum((x - x.mean()) * (y - y.mean())) / np.sum((x - x.mean()) ** 2)
    assert r["slope_db_oct"] == pytest.approx(slope, rel=1e-12)
    w_c = 6 + 0.24 * slope
    assert r["w_c_rad_s"] == pytest.approx(w_c, rel=1e-12)
    g = np.polyval(num, 1j * w_c) / np.polyval(den, 1j * w_c)
    assert r["phase_deg"] == pytest.approx(math.degrees(np.angle(g)) - math.degrees(0.1 * w_c), rel=1e-12)


def test_smith_geddes_low_criterion_frequency():
    """K/s⁴ falls 4 · 6.02 dB/octave: ω_c = 6 - 0.24 · 24.08 = 0.22 rad/s (> 0, evaluated), the
    phase -360 deg (four integrators, on the continuous branch): Level 3, PIO-prone. K/s⁵:
    ω_c = -1.22 rad/s, so no criterion frequency and the note says why."""
    r = smith_geddes(delayed_response(([2.0], [1.0, 0.0, 0.0, 0.0, 0.0])))
    assert r["slope_db_oct"] == pytest.approx(-4 * LOG2_DB, rel=1e-12)
    assert r["w_c_rad_s"] == pytest.approx(6 - 0.24 * 4 * LOG2_DB, rel=1e-12)
    assert r["phase_deg"] == pytest.approx(-360.0, abs=1e-9)
    assert (r["level"], r["pio_prone"]) == (3, True)
    r = smith_geddes(delayed_response(([2.0], [1.0, 0.0, 0.0, 0.0, 0.0, 0.0])))
    assert r == {
        "w_c_rad_s": None,
        "phase_deg": None,
        "slope_db_oct": pytest.approx(-5 * LOG2_DB, rel=1e-12),
        "level": None,
        "pio_prone": None,
        "note": "the slope -30.1 dB/octave gives a criterion frequency <= 0",
    }


def test_smith_geddes_criterion_frequency_zero_is_refused(monkeypatch):
    """ω_c ≤ 0 at its tie: with ω_c = 0 + 0 · S (a table that makes it 0 exactly) there is no
    criterion frequency; the table's own ω_c = 6 + 0.24 S is evaluated."""
    g = delayed_response(([2.0], [1.0, 0.0]), 0.1)
    monkeypatch.setitem(lv.SMITH_GEDDES, "w_c", (0.0, 0.0))
    r = smith_geddes(g)
    assert r["w_c_rad_s"] is None
    assert r["note"] == "the slope -6.02 dB/octave gives a criterion frequency <= 0"
    monkeypatch.setitem(lv.SMITH_GEDDES, "w_c", (1e-300, 0.0))
    assert smith_geddes(g)["w_c_rad_s"] == 1e-300


def test_smith_geddes_pio_flag_is_strict_with_every_level(monkeypatch):
    """ "PIO-prone below this phase" at its tie, also where the tie falls in Level 3 (a
    table whose PIO phase is below the last Level boundary)."""
    lowest = min(phase for _, phase in lv.SMITH_GEDDES["levels_deg"])
    monkeypatch.setitem(lv.SMITH_GEDDES, "pio_below_deg", lowest - 20.0)
    edge = lowest - 20.0
    assert lv.smith_geddes_level(edge) == (3, False)
    assert lv.smith_geddes_level(math.nextafter(edge, -math.inf)) == (3, True)
    assert lv.smith_geddes_level(lowest - 10.0) == (3, False)


# -- bandwidth -------------------------------------------------------------------------------


def test_bandwidth_of_a_bare_integrator_has_neither_crossing():
    """K/s: the phase is -90 deg at every ω, never -135 nor -180: every quantity None, both
    notes, and no Level (no ω_BW) without the category note."""
    r = bandwidth(delayed_response(([2.0], [1.0, 0.0])), "A")
    assert r == {
        "w_bw_rad_s": None,
        "w_bw_phase_rad_s": None,
        "w_bw_gain_rad_s": None,
        "w_180_rad_s": None,
        "tau_p_s": None,
        "level": None,
        "note": "the phase never reaches -135 deg: no phase bandwidth; "
        "the phase never reaches -180 deg: no gain bandwidth and no phase delay",
    }
    assert np.isnan(bandwidth_numbers(r)).all() and bandwidth_numbers(r).shape == (5,)


def test_bandwidth_without_a_gain_bandwidth():
    """1/(0.01 s + 1) e^{-0.1 s}: ω_180 ≈ 30 rad/s where |G| = 0.96 > 1/2 of |G(0)| = 1, so |G|
    is never twice |G(ω_180)| below it: the phase bandwidth alone (phase -atan(0.01ω) - 0.1ω
    = -3π/4, solved here), and the note."""
    from scipy.optimize import brentq

    r = bandwidth(delayed_response(([1.0], [0.01, 1.0]), 0.1), "C")
    w180 = brentq(lambda w: -math.atan(0.01 * w) - 0.1 * w + math.pi, 1.0, 100.0, xtol=1e-14)
    w135 = brentq(lambda w: -math.atan(0.01 * w) - 0.1 * w + 0.75 * math.pi, 1.0, 100.0, xtol=1e-14)
    assert r["w_180_rad_s"] == pytest.approx(w180, rel=1e-10)
    assert r["w_bw_phase_rad_s"] == r["w_bw_rad_s"] == pytest.approx(w135, rel=1e-10)
    assert r["w_bw_gain_rad_s"] is None
    tau_p = -(-math.atan(0.02 * w180) - 0.2 * w180 + math.pi) / (2 * w180)
    assert r["tau_p_s"] == pytest.approx(tau_p, rel=1e-10)
    assert r["note"] == "|G| is never twice |G(w_180)| below w_180: no gain bandwidth"
    assert r["level"] == 1  # ω_BW 22.9 ≥ 2.5, τ_p 0.05 ≤ 0.12 (category C)


def test_bandwidth_numbers_in_their_order():
    """(ω_BW, ω_BW,phase, ω_BW,gain, ω_180, τ_p) of K e^{-τ s}/s: π/(4τ), π/(4τ), π/(4τ),
    π/(2τ), τ/2; a missing one is NaN."""
    tau = 0.2
    r = bandwidth(delayed_response(([2.0], [1.0, 0.0]), tau))
    q = math.pi / (4 * tau)
    np.testing.assert_allclose(bandwidth_numbers(r), [q, q, q, 2 * q, tau / 2], rtol=1e-12)
    assert bandwidth_numbers(r).dtype == np.float64
    part = {**r, "w_bw_gain_rad_s": None, "tau_p_s": None}
    got = bandwidth_numbers(part)
    np.testing.assert_array_equal(np.isnan(got), [False, False, True, False, True])
    np.testing.assert_allclose(got[[0, 1, 3]], [q, q, 2 * q], rtol=1e-12)


def crossings_of(num, den, tau, target_deg, lo, hi):
    """Every ω in [lo, hi] where the continuous phase of num/den e^{-sτ} (numpy's values
    unwrapped on a fine grid from its low-frequency branch, 0 or -90 deg) is target_deg,
    bracketed on the grid and solved by brentq."""
    from scipy.optimize import brentq

    w = np.geomspace(lo, hi, 200_001)
    ph = np.degrees(np.unwrap(np.angle(np.polyval(num, 1j * w) / np.polyval(den, 1j * w))) - tau * w)
    shift = 360 * round(ph[0] / 360) if abs(ph[0]) < 45 else 360 * round((ph[0] + 90) / 360)

    def f(x):
        p = math.degrees(np.angle(np.polyval(num, 1j * x) / np.polyval(den, 1j * x))) - math.degrees(tau * x)
        return p + 360 * round((np.interp(x, w, ph) - shift - p) / 360) - target_deg

    idx = np.nonzero(np.diff(np.sign(ph - shift - target_deg)))[0]
    return [brentq(f, w[i], w[i + 1], xtol=1e-15, rtol=1e-14) for i in idx]


def test_the_phase_bandwidth_is_the_highest_crossing_below_w_180():
    """A phugoid (ζ 0.1, 0.25 rad/s) before the zero at 1 rad/s: the phase passes -135 deg at
    0.33 and 0.54 rad/s (the phugoid) and again at 2.6 rad/s (the short period) before
    -180 deg at 4.3 rad/s: ω_BW,phase is the last of these, not the phugoid's."""
    num = np.polymul([0.8 * 9, 9.0], [1.0, 1.0])
    den = np.polymul([1.0, 0.05, 0.0625], [1.0, 3.0, 9.0])
    c135 = crossings_of(num, den, 0.1, -135.0, 0.01, 30.0)
    c180 = crossings_of(num, den, 0.1, -180.0, 0.01, 30.0)
    assert len(c135) == 3 and c135[2] < c180[0]
    r = bandwidth(delayed_response((num, den), 0.1), "A")
    assert r["w_180_rad_s"] == pytest.approx(c180[0], rel=1e-10)
    assert r["w_bw_phase_rad_s"] == pytest.approx(c135[2], rel=1e-10)


def test_the_phase_bandwidth_is_below_w_180_without_a_delay():
    """(s/4 + 1)²/(s(4 s + 1)²): the phase dips to -213.8 deg and comes back to -90, so -135 deg
    is crossed at 0.11 rad/s, -180 at 0.29, and both again above 3 rad/s: ω_BW,phase is the
    -135 crossing below ω_180 (the lowest -180 crossing), not the higher one."""
    num = np.polymul([0.25, 1.0], [0.25, 1.0])
    den = np.polymul([1.0, 0.0], np.polymul([4.0, 1.0], [4.0, 1.0]))
    c135 = crossings_of(num, den, 0.0, -135.0, 0.001, 1000.0)
    c180 = crossings_of(num, den, 0.0, -180.0, 0.001, 1000.0)
    assert len(c135) == len(c180) == 2
    r = bandwidth(delayed_response((num, den)))
    assert r["w_180_rad_s"] == pytest.approx(c180[0], rel=1e-10)
    assert r["w_bw_phase_rad_s"] == pytest.approx(c135[0], rel=1e-10)
    assert r["w_bw_gain_rad_s"] < c180[0]


def test_the_gain_bandwidth_is_below_w_180_even_with_a_resonance_above():
    """K e^{-0.1 s}/s with a structural mode at 30 rad/s (ζ 0.02): |G| climbs back through
    2|G(jω_180)| on the mode's flank, between ω_180 and 2ω_180; the gain bandwidth is the
    crossing below ω_180 (solved here on |G| from numpy's values)."""
    from scipy.optimize import brentq

    num = [2.0 * 900.0]
    den = np.polymul([1.0, 0.0], [1.0, 2 * 0.02 * 30.0, 900.0])
    (w180,) = crossings_of(num, den, 0.1, -180.0, 0.01, 25.0)

    def mag(x):
        return abs(np.polyval(num, 1j * x) / np.polyval(den, 1j * x))

    target = 2 * mag(w180)
    above = np.geomspace(w180, 2 * w180, 20001)
    assert np.max([mag(x) for x in above]) > target  # a crossing of 2|G(ω_180)| above ω_180
    w_gain = brentq(lambda x: mag(x) - target, 0.01, w180, xtol=1e-15, rtol=1e-14)
    r = bandwidth(delayed_response((num, den), 0.1))
    assert r["w_180_rad_s"] == pytest.approx(w180, rel=1e-10)
    assert r["w_bw_gain_rad_s"] == pytest.approx(w_gain, rel=1e-10)


def test_the_category_is_read_case_and_space_free():
    assert [lv.check_category(c) for c in ("a", " B ", "c\n", "A")] == ["A", "B", "C", "A"]
    from pilots.errors import ConfigError

    for bad, shown in (("D", "'D'"), ("", "''"), (3, "3"), ("AB", "'AB'")):
        with pytest.raises(ConfigError) as e:
            lv.check_category(bad)
        assert str(e.value) == f"category must be one of A, B, C, got {shown}"
