"""The LOES's parts (pilots.hq.loes): the model's response against the complex value written
out, the plant's fixed phugoid part F chosen as the module docstring says (and refused where
it says), and F's response against scipy's freqs."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.signal import freqs

from pilots.analysis import Plant
from pilots.hq.loes import fit_loes, loes_response, low_frequency_part, low_frequency_response
from pilots.hq.system import delayed_response

PHUGOID = [1.0, 0.05, 0.06]  # ω_ph = 0.245 rad/s, ζ 0.1
SHORT = [1.0, 4.8, 16.0]  # ω_sp 4, ζ 0.6


def test_loes_response_is_the_model_written_out():
    """K(T s + 1)e^{-τ s}/(s(s² + 2ζω s + ω²)): |·| in dB from the complex value; the phase
    continuous (-90 + atan Tω - the short-period angle from 0 through 90 at ω_sp to 180 - ωτ)."""
    K, T, zeta, wsp, tau = 3.0, 0.8, 0.4, 4.0, 0.1
    w = np.array([0.1, 1.0, 4.0, 9.0, 40.0])
    s = 1j * w
    g = K * (T * s + 1) / (s * (s * s + 2 * zeta * wsp * s + wsp * wsp))
    db, deg = loes_response(w, K, T, zeta, wsp, tau)
    np.testing.assert_allclose(db, 20 * np.log10(np.abs(g)), rtol=1e-12)
    sp_angle = np.unwrap(np.angle(s * s + 2 * zeta * wsp * s + wsp * wsp))
    want = np.degrees(-math.pi / 2 + np.arctan(T * w) - sp_angle - w * tau)
    np.testing.assert_allclose(deg, want, rtol=1e-12)
    assert deg[2] == pytest.approx(-90 + math.degrees(math.atan(3.2)) - 90 - math.degrees(0.4), rel=1e-12)
    # with a fixed low-frequency part (dB, deg) instead of 1/s: added as given
    low = (np.full(w.size, 6.0), np.full(w.size, -100.0))
    db2, deg2 = loes_response(list(w), K, T, zeta, wsp, tau, low)
    np.testing.assert_allclose(db2, db + 20 * np.log10(w) + 6.0, rtol=1e-12)
    np.testing.assert_allclose(deg2, deg + 90.0 - 100.0, rtol=1e-12)


def test_the_phugoid_part_is_its_poles_and_the_slowest_zero():
    """θ/δ = K(T s + 1)(s + 0.08)/((s² + 0.05 s + 0.06)(s² + 4.8 s + 16)): F = (s + 0.08)/
    (s² + 0.05 s + 0.06), the phugoid's poles below 2 ω_ph and the one slowest zero."""
    num = np.polymul([2.4, 3.0], [1.0, 0.08])
    g = delayed_response((num, np.polymul(PHUGOID, SHORT)), 0.1)
    zl, pl = low_frequency_part(g)
    np.testing.assert_allclose(zl, [-0.08], rtol=1e-12)
    np.testing.assert_allclose(np.sort_complex(pl), np.sort_complex(np.roots(PHUGOID)), rtol=1e-12)
    w = np.geomspace(0.01, 30.0, 50)
    db, deg = low_frequency_response((zl, pl), w)
    _, h = freqs([1.0, 0.08], PHUGOID, w)
    np.testing.assert_allclose(db, 20 * np.log10(np.abs(h)), rtol=1e-10, atol=1e-12)
    # continuous, and on the branch of 1/s above the phugoid: 0 at low frequency, -90 above
    np.testing.assert_allclose(deg, np.degrees(np.unwrap(np.angle(h))), rtol=1e-10, atol=1e-10)
    assert deg[-1] == pytest.approx(-90.0, abs=0.5)
    # the fit with F fixed: every short-period parameter and the gain exact
    r = fit_loes(g)
    assert r["low_frequency"] == "phugoid of the plant"
    for key, want in (
        ("K", 3.0),
        ("T_theta2_s", 0.8),
        ("zeta_sp", 0.6),
        ("w_sp_rad_s", 4.0),
        ("tau_e_s", 0.1),
    ):
        assert r[key] == pytest.approx(want, rel=1e-6), key


@pytest.mark.parametrize(
    "num, den, why",
    [
        ([2.4, 3.0], np.polymul([1.0, 0.0], SHORT), "an integrator: 1/s"),
        (
            np.polymul([2.4, 3.0], [1.0, 0.08]),
            np.polymul([1.0, 0.0], np.polymul(PHUGOID, SHORT)),
            "an integrator, even with a phugoid",
        ),
        ([1.0], [1.0, 11.0, 10.0], "no complex pair"),
        (
            np.polymul([1.0, 1.0], [1.0, 2.0]),
            np.polymul([1.0, 1.0, 1.0], [1.0, 1.8, 3.24]),
            "the slow pair (1 rad/s) is not below half the fastest pole (1.8 rad/s)",
        ),
        ([10.0], np.polymul(PHUGOID, SHORT), "no zero to go with the phugoid's two poles"),
        ([1.0, 100.0], np.polymul(PHUGOID, SHORT), "the slowest zero (100 rad/s) above every pole"),
    ],
    ids=lambda x: x if isinstance(x, str) else "",
)
def test_no_phugoid_part(num, den, why):
    g = delayed_response((num, den))
    assert low_frequency_part(g) is None, why


def test_the_pair_just_below_half_the_fastest_pole_is_a_phugoid():
    """A pair at exactly half the fastest pole's magnitude is not slower than half (no
    phugoid part); one a hair slower is. The poles are scaled copies (-0.6 ± 0.8j and twice
    it), so the half is exact."""
    slow = np.array([-0.6 + 0.8j, -0.6 - 0.8j])
    zeros = np.array([-1.0, -3.0])
    none = (np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), np.zeros((1, 1)))
    tie = Plant(zeros, np.concatenate([slow, 2 * slow]), 1.0, none)
    assert low_frequency_part(delayed_response(tie)) is None
    below = Plant(zeros, np.concatenate([slow * (1 - 1e-12), 2 * slow]), 1.0, none)
    part = low_frequency_part(delayed_response(below))
    assert part is not None
    np.testing.assert_allclose(part[0], [-1.0], rtol=1e-12)
    np.testing.assert_allclose(part[1], slow * (1 - 1e-12), rtol=1e-12)


NONE = (np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), np.zeros((1, 1)))
PH = np.array([-0.06 + 0.08j, -0.06 - 0.08j])  # |p| 0.1: the phugoid
SP = np.array([-2.4 + 3.2j, -2.4 - 3.2j])  # |p| 4: the short period


def part_of(zeros, poles):
    return low_frequency_part(
        delayed_response(Plant(np.asarray(zeros, complex), np.asarray(poles, complex), 1.0, NONE))
    )


def test_the_phugoid_part_takes_every_pole_below_twice_the_phugoid():
    """A real pole slower than the phugoid (an altitude mode at 0.02 rad/s) is one of F's
    poles (ω_L = 2|p_ph| from the slowest complex pair, not from the slowest pole), with one
    more zero; a pole at exactly 2|p_ph| is not below it."""
    zl, pl = part_of([-0.03, -0.08, -1.25], [-0.02, *PH, *SP])
    np.testing.assert_allclose(np.sort(zl.real), [-0.08, -0.03], rtol=1e-12)
    np.testing.assert_allclose(np.sort_complex(pl), np.sort_complex([-0.02, *PH]), rtol=1e-12)
    edge = -2 * float(np.abs(PH[0]))  # exactly 2|p_ph|
    zl, pl = part_of([-0.08, -1.25, -3.0], [edge, *PH, *SP])
    np.testing.assert_allclose(np.sort_complex(pl), np.sort_complex(PH), rtol=1e-12)
    np.testing.assert_allclose(zl, [-0.08], rtol=1e-12)


def test_the_phugoid_part_with_exactly_one_zero_fewer():
    """As many zeros as F needs (one fewer than its poles) and no more: F is found."""
    zl, pl = part_of([-0.08], [*PH, *SP])
    np.testing.assert_allclose(zl, [-0.08], rtol=1e-12)
    assert pl.size == 2


def test_a_zero_as_fast_as_the_fastest_pole_is_no_phugoid_zero():
    """The slowest zero at exactly the largest pole magnitude: refused (≥), a hair slower: F."""
    fastest = float(np.abs(SP[0]))
    assert part_of([-fastest], [*PH, *SP]) is None
    zl, _ = part_of([-fastest * (1 - 1e-12)], [*PH, *SP])
    np.testing.assert_allclose(zl, [-fastest * (1 - 1e-12)], rtol=1e-15)


def standard_mismatch(num, den, tau):
    """M(K, T, ζ, ω, τ_e) = (20/n) Σ [ΔdB² + 0.01745 Δdeg²] against num/den e^{-sτ} at the n = 40
    log-spaced frequencies over 0.1-10 rad/s, both phases continuous (the plant's from
    numpy's values unwrapped on a fine grid from -90 deg)."""
    grid = np.geomspace(1e-3, 10.0, 400_001)
    phase = np.unwrap(np.angle(np.polyval(num, 1j * grid) / np.polyval(den, 1j * grid))) - grid * tau
    phase -= 2 * math.pi * round((phase[0] + math.pi / 2) / (2 * math.pi))
    w = np.geomspace(0.1, 10.0, 40)
    g_db = 20 * np.log10(np.abs(np.polyval(num, 1j * w) / np.polyval(den, 1j * w)))
    exact = np.angle(np.polyval(num, 1j * w) / np.polyval(den, 1j * w)) - w * tau  # on the grid's branch:
    g_deg = np.degrees(exact + 2 * math.pi * np.round((np.interp(w, grid, phase) - exact) / (2 * math.pi)))

    def mismatch(K, T, zeta, wsp, tau_e):
        s = 1j * w
        sp = s * s + 2 * zeta * wsp * s + wsp * wsp
        db = 20 * np.log10(np.abs(K * (T * s + 1) / (s * sp)))
        deg = np.degrees(-math.pi / 2 + np.arctan(T * w) - np.unwrap(np.angle(sp)) - w * tau_e)
        return 20 / w.size * np.sum((db - g_db) ** 2 + 0.01745 * (deg - g_deg) ** 2)

    return mismatch


def fitted(r):
    return [r["K"], r["T_theta2_s"], r["zeta_sp"], r["w_sp_rad_s"], r["tau_e_s"]]


# plants the LOES cannot match: an actuator lag 1/(s/15 + 1) on the short period (τ 0.05 s);
# an actuator 20/(s + 20), a structural mode (14 rad/s, ζ 0.7) and a slow, well-damped short
# period (1.5 rad/s, ζ 0.7; τ 0.1 s)
UNMATCHED = [
    ([2.4 * 15, 3.0 * 15], np.polymul([1.0, 15.0], [1.0, 4.8, 16.0, 0.0]), 0.05),
    ([200.0, 400.0], np.polymul(np.polymul([1.0, 20.0], [1.0, 28.0, 400.0]), [1.0, 2.1, 2.25, 0.0]), 0.1),
]


@pytest.mark.parametrize("num, den, tau", UNMATCHED)
def test_mismatch_is_the_standard_sum_and_the_fit_its_minimum(num, den, tau):
    """The reported mismatch is M recomputed here from the fitted parameters, and the fit is
    M's minimum to the solver's tolerance: each derivative x ∂M/∂x (central differences of
    1e-6 of x) is below 2e-6 (the fit's 1e-12 tolerances leave at most 3e-7 on these plants,
    scipy's default 1e-8 up to 1.5e-5), and moving any parameter by 1e-4 of itself makes
    M larger."""
    r = fit_loes(delayed_response((num, den), tau))
    mismatch = standard_mismatch(num, den, tau)
    x = fitted(r)
    m = mismatch(*x)
    assert 0.01 < m < 10  # a real equivalent-system mismatch, not 0
    assert r["mismatch"] == pytest.approx(m, rel=1e-6)
    for i in range(5):
        for sign in (-1, 1):
            y = list(x)
            y[i] *= 1 + sign * 1e-4
            assert mismatch(*y) > m, (i, sign)
        up, down = list(x), list(x)
        up[i] *= 1 + 1e-6
        down[i] *= 1 - 1e-6
        assert abs(mismatch(*up) - mismatch(*down)) / 2e-6 < 2e-6, i


def test_the_equivalent_delay_stays_at_its_bound():
    """More phase lead than the LOES has (a lead (s/5 + 1)/(s/50 + 1) on it): a negative τ_e
    would fit better (M is lower at τ_e = -0.01 s), but τ_e is bounded at 0 (BOUNDS)."""
    num, den = np.polymul([2.4, 3.0], [0.2, 1.0]), np.polymul([0.02, 1.0], [1.0, 4.8, 16.0, 0.0])
    r = fit_loes(delayed_response((num, den)))
    assert 0.0 <= r["tau_e_s"] < 1e-9
    assert r["low_frequency"] == "1/s"
    mismatch = standard_mismatch(num, den, 0.0)
    x = fitted(r)
    assert r["mismatch"] == pytest.approx(mismatch(*x), rel=1e-6)
    assert mismatch(*x[:4], -0.01) < mismatch(*x)


def test_the_starting_frequencies():
    """The fit's starts (module docstring: "the plant's own short-period-like poles and a
    fixed set of frequencies"): the magnitudes of the plant's complex poles within
    0.1-30 rad/s (3 × the band's top, both ends included), fastest first, at most two, then
    1, 3 and 8 rad/s unless already there; and how many are the plant's own."""
    from pilots.hq.loes import _starts

    def starts(poles):
        return _starts(delayed_response(Plant(np.zeros(0, complex), np.asarray(poles, complex), 1.0, NONE)))

    pair = lambda w: [w * (-0.6 + 0.8j), w * (-0.6 - 0.8j)]  # noqa: E731  (|p| = w)
    assert starts([-0.5, -40.0]) == ([1.0, 3.0, 8.0], 0)  # real poles are no start
    got, n = starts([*pair(0.1), *pair(30.0), -2.0])
    assert n == 2 and got[2:] == [1.0, 3.0, 8.0]
    np.testing.assert_allclose(got[:2], [30.0, 0.1], rtol=1e-15)  # both ends of the range
    got, n = starts([*pair(0.1 * (1 - 1e-9)), *pair(30.0 * (1 + 1e-9))])
    assert (got, n) == ([1.0, 3.0, 8.0], 0)
    got, n = starts([*pair(2.0), *pair(5.0), *pair(20.0)])  # the two fastest
    assert n == 2
    np.testing.assert_allclose(got, [20.0, 5.0, 1.0, 3.0, 8.0], rtol=1e-15)
    got, n = starts([*pair(3.0), -1.0])  # a spread frequency already there: not twice
    assert n == 1
    np.testing.assert_allclose(got, [3.0, 1.0, 8.0], rtol=1e-15)
