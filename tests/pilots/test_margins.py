"""pilots.margins: every crossing of any rational loop times e^{-sτ}, against brute force and closed forms."""

import functools
import math

import control
import numpy as np
import pytest
from scipy.optimize import brentq

from pilots import DelaySpec, PilotSpec
from pilots.analysis import OpenLoop, analyze, closed_loop_poles, margins
from pilots.margins import RationalDelayLoop, crossings


# -- a slow integrator with a small delay, a high crossover with a tiny one ----------------
def test_slow_integrator_with_a_small_delay(p_td):
    m = margins(OpenLoop(p_td(0.5, 0.01), ([1.0], [1.0, 0.0])))  # 0.5 e^{-0.01 s}/s
    assert m.crossover_rad_s == pytest.approx(0.5, rel=1e-12)
    assert m.phase_margin_deg == pytest.approx(90.0 - math.degrees(0.5 * 0.01), abs=1e-9)  # 89.7135
    assert m.gain_margin == pytest.approx(math.pi / (2 * 0.5 * 0.01), rel=1e-12)
    assert m.closed_loop_stable


def test_high_crossover_without_and_with_a_tiny_delay(p_td):
    m = margins(OpenLoop(PilotSpec("P-TD", {"Kp": 150.0}, DelaySpec("none", 0.3)), ([1.0], [1.0, 1.0])))
    wc = math.sqrt(150.0**2 - 1.0)  # the old grid stopped at 100 rad/s
    assert m.crossover_rad_s == pytest.approx(wc, rel=1e-12)
    assert m.phase_margin_deg == pytest.approx(180.0 - math.degrees(math.atan(wc)), abs=1e-9)
    assert m.gain_margin is None and m.closed_loop_stable
    # and with a tiny delay
    tau = 1e-4
    m = margins(OpenLoop(p_td(150.0, tau), ([1.0], [1.0, 1.0])))  # 150 e^{-sτ}/(s+1)
    wc = math.sqrt(150.0**2 - 1.0)
    assert m.crossover_rad_s == pytest.approx(wc, rel=1e-12)
    assert m.phase_margin_deg == pytest.approx(180.0 - math.degrees(math.atan(wc) + wc * tau), abs=1e-9)
    w180 = brentq(lambda w: math.atan(w) + w * tau - math.pi, 1.0, 1e6, xtol=1e-12)
    assert m.pio_freq_rad_s == pytest.approx(w180, rel=1e-10)
    assert m.gain_margin == pytest.approx(math.hypot(1.0, w180) / 150.0, rel=1e-10)


# -- random family against brute force ----------------------------------------------------
def _roots(rng, n):
    out = []
    while len(out) < n:
        r = 10 ** rng.uniform(-3, 3)
        sign = rng.choice([-1.0, 1.0], p=[0.7, 0.3])  # 30 % in the right half-plane
        if n - len(out) >= 2 and rng.random() < 0.5:
            zeta = 10 ** rng.uniform(-2.5, 0)
            a, b = sign * zeta * r, r * math.sqrt(1 - zeta**2)
            out += [complex(-a, b), complex(-a, -b)]
        else:
            out.append(complex(-sign * r, 0))
    return np.array(out, dtype=complex)


def _response(z, p, k, tau, w):
    """L(jω) as a plain product of complex factors (not pitl's sum of logs and angles)."""
    jw = 1j * np.asarray(w, dtype=float)
    value = np.full(jw.shape, k, dtype=complex)
    for c in z:
        value = value * (jw - c)
    for c in p:
        value = value / (jw - c)
    return value * np.exp(-jw * tau)


def _family(seed):
    """Random loop; redrawn until |L| < 1 above 1e4 rad/s (so ωτ stays below 2e4 there)."""
    rng = np.random.default_rng(seed)
    while True:
        n_p = int(rng.integers(1, 6))
        z, p = _roots(rng, int(rng.integers(0, n_p + 1))), _roots(rng, n_p)
        if rng.random() < 0.25:  # an integrator
            p = np.append(p, 0j)
        tau = float(rng.uniform(0, 2)) if rng.random() < 0.8 else 0.0
        w0, g = 10 ** rng.uniform(-3, 3), 10 ** rng.uniform(-3, 3)
        k = g / abs(_response(z, p, 1.0, 0.0, [w0])[0]) * rng.choice([-1.0, 1.0])
        if np.all(np.abs(_response(z, p, k, 0.0, np.geomspace(1e4, 1e8, 50))) < 1):
            return z, p, float(k), tau


def _refine(f, a, b):
    """Plain vectorised bisection of f's sign change on each [a, b] to rounding."""
    fa = f(a)
    for _ in range(60):
        m = 0.5 * (a + b)
        fm = f(m)
        same = np.sign(fm) == np.sign(fa)
        a, fa, b = np.where(same, m, a), np.where(same, fm, fa), np.where(same, b, m)
    return 0.5 * (a + b)


def _sign_changes(f, w, values, mask=None):
    i = np.nonzero(values[:-1] * values[1:] < 0)[0]
    if mask is not None:
        i = i[mask[i] & mask[i + 1]]
    return _refine(f, w[i], w[i + 1])


def _brute_force(z, p, k, tau, top):
    corners = np.abs(np.concatenate([z, p]))
    lo = 1e-4 * corners[corners > 0].min()
    linear = int(min(60_000, 16 * tau * top))  # >= 100 points per period of e^{-jωτ}
    w = np.unique(np.concatenate([np.geomspace(lo, top, 20_000), np.linspace(lo, top, linear)]))
    L = _response(z, p, k, tau, w)
    gains = _sign_changes(lambda x: np.log(np.abs(_response(z, p, k, tau, x))), w, np.log(np.abs(L)))
    # phase crossing: Im L changes sign where Re L < 0 (the wrapped angle passes +-180 deg)
    phases = _sign_changes(lambda x: _response(z, p, k, tau, x).imag, w, L.imag, L.real < 0)
    return gains, phases, lo


@pytest.mark.parametrize("block", range(4))
def test_every_crossing_of_random_loops_matches_brute_force(block):
    checked = 0
    for seed in range(50 * block, 50 * block + 50):
        z, p, k, tau = _family(seed)
        c = crossings(RationalDelayLoop(z, p, k, tau))
        top = max(c.phase_limit, c.gain[-1] if c.gain.size else 0.0)
        if tau > 0:  # beyond ωτ = 4000 the brute-force grid would not resolve the delay's phase
            top = min(top, 4e3 / tau)
        top *= 1 + 1e-9
        gains, phases, lo = _brute_force(z, p, k, tau, top)
        # assert_allclose, not pytest.approx: approx compares arrays one Python scalar at a time
        close = functools.partial(np.testing.assert_allclose, rtol=1e-9, atol=0, err_msg=f"seed {seed}")
        close(c.gain[(c.gain >= lo) & (c.gain <= top)], np.sort(gains))
        inside = (c.phase >= lo) & (c.phase <= top)
        close(c.phase[inside], np.sort(phases))
        # the margin at every crossing
        L = _response(z, p, k, tau, c.phase[inside])
        close(c.gain_margins[inside], 1 / np.abs(L))
        pm = np.degrees(np.angle(-_response(z, p, k, tau, c.gain)))
        assert np.all(np.abs(np.mod(c.phase_margins_deg - pm + 180, 360) - 180) < 1e-7)
        checked += c.gain.size + inside.sum()
    assert checked > 1000  # crossings compared in this block


# -- closed-loop stability: closed forms, Padé poles, characteristic polynomials ------------
@pytest.mark.parametrize(
    "k_tau, unstable", [(0.5, 0), (1.5, 0), (1.6, 2), (3.0, 2), (7.8, 2), (7.9, 4), (14.1, 4), (14.2, 6)]
)
def test_integrator_with_delay_is_stable_iff_k_tau_below_half_pi(p_td, k_tau, unstable):
    # s + K e^{-sτ} = 0 gains a right-half-plane pair each time Kτ passes π/2 + 2πj
    tau = 0.25
    m = margins(OpenLoop(p_td(k_tau / tau, tau), ([1.0], [1.0, 0.0])))
    assert m.unstable_closed_loop_poles == unstable
    assert m.closed_loop_stable is (unstable == 0)
    assert (m.gain_margin is None) is (unstable != 0)
    assert bool(m.warnings) is (unstable != 0)


@pytest.mark.parametrize("tau", [0.05, 0.3, 2.0])
def test_first_order_lag_with_delay_has_the_closed_form_critical_gain(p_td, tau):
    w180 = brentq(lambda w: math.atan(w) + w * tau - math.pi, 1e-9, 1e9, xtol=1e-14)
    k_crit = math.hypot(1.0, w180)  # |K/(jω+1)| = 1 at the phase crossing
    plant = ([1.0], [1.0, 1.0])
    below = margins(OpenLoop(p_td(0.99 * k_crit, tau), plant))
    above = margins(OpenLoop(p_td(1.01 * k_crit, tau), plant))
    assert below.closed_loop_stable and not above.closed_loop_stable
    assert below.critical_gain == pytest.approx(k_crit, rel=1e-10)
    assert below.pio_freq_rad_s == pytest.approx(w180, rel=1e-10)
    assert above.unstable_closed_loop_poles == 2


def _characteristic_stable(num, den, k):
    return bool(np.all(np.roots(np.polyadd(den, k * np.asarray(num))).real < 0))


def _stable_range_by_scan(num, den):
    """(lower, upper) gain multipliers around 1 where den + k·num is Hurwitz, by bisection."""
    assert _characteristic_stable(num, den, 1.0)

    def edge(a, b):  # a stable, b unstable
        for _ in range(100):
            m = math.sqrt(a * b)
            a, b = (m, b) if _characteristic_stable(num, den, m) else (a, m)
        return a

    grid = np.geomspace(1.0, 1e6, 600)
    up = next((g for g in grid if not _characteristic_stable(num, den, g)), None)
    down = next((g for g in 1 / grid if not _characteristic_stable(num, den, g)), None)
    return (None if down is None else edge(1.0, down), None if up is None else edge(1.0, up))


@pytest.mark.parametrize(
    "num, den",
    [
        ([1.0, 2.0, 1.0], [1.0, 0.0, 0.0, 0.0]),  # K(s+1)²/s³: stable iff K > 1/2
        ([40.0, 80.0, 40.0], [0.1, 1.0, 0.0, 0.0, 0.0]),  # conditionally stable, both limits
        ([3.0], [1.0, -1.0]),  # open-loop unstable, stable for K > 1
        ([2.0, 1.0], [1.0, 3.0, 5.0, 1.0]),  # no limit at all
        ([1.0, -0.5], [1.0, 2.0, 2.0, 1.0]),  # right-half-plane zero
        ([-0.5], [1.0, 1.0]),  # L(0) < 0: omega = 0 crossing
        ([50.0, 5.0, 60.0], [1.0, 1.2, 101.0, 0.0]),  # lightly damped pair and integrator
    ],
)
def test_gain_margins_bound_the_stable_gain_range_of_rational_loops(num, den):
    lower, upper = _stable_range_by_scan(num, den)
    m = margins(OpenLoop(PilotSpec("P-TD", {"Kp": 1.0}, DelaySpec("none", 0.3)), (num, den)))
    assert m.closed_loop_stable
    assert (m.gain_margin is None) is (upper is None)
    assert (m.gain_margin_lower is None) is (lower is None)
    if upper is not None:
        assert m.gain_margin == pytest.approx(upper, rel=1e-8)
        assert m.critical_gain == pytest.approx(upper, rel=1e-8)
    if lower is not None:
        assert m.gain_margin_lower == pytest.approx(lower, rel=1e-8)
        assert m.critical_gain_lower == pytest.approx(lower, rel=1e-8)
    for k in (0.5, 2.0):  # stability at other gains follows the same Nyquist count
        other = margins(OpenLoop(PilotSpec("P-TD", {"Kp": k}, DelaySpec("none", 0.3)), (num, den)))
        assert other.closed_loop_stable is _characteristic_stable(num, den, k)


@pytest.mark.parametrize("seed", range(12))
def test_nyquist_count_agrees_with_pade_closed_loop_poles(p_td, seed):
    rng = np.random.default_rng(1000 + seed)
    n = int(rng.integers(1, 4))
    poles = -(10 ** rng.uniform(-1, 1, n)) * rng.choice([1.0, -0.2], n, p=[0.8, 0.2])
    zeros = -(10 ** rng.uniform(-1, 1, int(rng.integers(0, n))))
    plant = (np.real(np.poly(zeros)), np.real(np.poly(poles)))
    tau = float(rng.uniform(0.05, 0.5))
    for kp in 10 ** rng.uniform(-1.5, 1.5, 4) * rng.choice([1.0, -1.0], 4, p=[0.8, 0.2]):
        spec = p_td(float(kp), tau)
        for order in (2, 6):  # the rational Padé loop: Nyquist count == eigenvalues, exactly
            loop = analyze(spec, plant, orders=[order]).orders[order]
            rhp = int(np.sum(loop.closed_loop_poles.real > 0))
            assert loop.margins.unstable_closed_loop_poles == rhp, (seed, kp, order)
        exact = margins(OpenLoop(spec, plant))
        pade = closed_loop_poles(spec, plant, 30)  # accurate to ωτ ~ 30 in phase
        fast = pade[np.abs(pade.imag) * tau < 20]
        assert exact.unstable_closed_loop_poles == int(np.sum(fast.real > 0)), (seed, kp)


def test_negative_pilot_gain_is_flagged(p_td):
    plant = ([1.0], [1.0, 1.0])
    weak = margins(OpenLoop(p_td(-0.5, 0.1), plant))  # L(0) = -0.5: stable, GM 2 at ω = 0
    assert weak.closed_loop_stable and any("Kp = -0.5 < 0" in w for w in weak.warnings)
    assert weak.gain_margin == pytest.approx(2.0, rel=1e-12) and weak.pio_freq_rad_s == 0.0
    assert weak.critical_gain == pytest.approx(-1.0, rel=1e-12)
    strong = margins(OpenLoop(p_td(-2.0, 0.1), plant))  # s + 1 - 2 e^{-0.1 s} has a positive root
    assert not strong.closed_loop_stable and strong.unstable_closed_loop_poles == 1
    assert strong.gain_margin is None and strong.phase_margin_deg is None


# -- python-control's conventions ------------------------------------------------------------
@pytest.mark.parametrize(
    "num, den",
    [
        ([1.0], [1.0, 3.0, 3.0, 1.0]),
        ([10.0, 10.0], [1.0, 1.0, 4.0, 0.0, 0.0]),
        ([-0.5], [1.0, 1.0]),
        ([40.0, 80.0, 40.0], [0.1, 1.0, 0.0, 0.0, 0.0]),
        ([1.0, -0.5], [1.0, 2.0, 2.0, 1.0]),
        ([4.0, 2.0], [1.0, 3.0, 5.0, 1.0]),
    ],
)
def test_every_crossing_matches_python_control_returnall(num, den):
    gm, pm, _, w180, wc, _ = control.stability_margins(control.tf(num, den), returnall=True)
    m = margins(OpenLoop(PilotSpec("P-TD", {"Kp": 1.0}, DelaySpec("none", 0.3)), (num, den)))
    assert [w for w, _ in m.gain_crossings] == pytest.approx(np.sort(wc), rel=1e-8)
    assert [p for _, p in m.gain_crossings] == pytest.approx(np.asarray(pm)[np.argsort(wc)], abs=1e-6)
    finite = [(w, g) for w, g in m.phase_crossings if math.isfinite(g)]
    keep = np.isfinite(gm)
    assert [w for w, _ in finite] == pytest.approx(np.sort(w180[keep]), rel=1e-8, abs=1e-12)
    assert [g for _, g in finite] == pytest.approx(gm[keep][np.argsort(w180[keep])], rel=1e-8)
    # headline PM: both take the crossing with the smallest |PM|; pitl withholds it when the
    # closed loop is unstable (here 10(s+1)/(s²(s²+s+4)), by its characteristic polynomial)
    assert m.closed_loop_stable is _characteristic_stable(num, den, 1.0)
    if m.closed_loop_stable and len(wc):
        assert m.phase_margin_deg == pytest.approx(
            control.stability_margins(control.tf(num, den))[1], abs=1e-6
        )
    elif not m.closed_loop_stable:
        assert m.phase_margin_deg is None and m.gain_margin is None


def test_mathworks_allmargin_example():
    # https://mathworks.com/help/control/ref/dynamicsystem.allmargin.html, L = 25/(s³+10s²+10s+10):
    # GainMargin 3.6000 at 3.1623 rad/s, PhaseMargin 29.1104 deg at 1.7844 rad/s, Stable 1
    m = margins(
        OpenLoop(PilotSpec("P-TD", {"Kp": 1.0}, DelaySpec("none", 0.3)), ([25.0], [1.0, 10.0, 10.0, 10.0]))
    )
    assert m.phase_crossings == (pytest.approx((3.1623, 3.6), abs=5e-5),)
    assert m.gain_crossings == (pytest.approx((1.7844, 29.1104), abs=5e-5),)
    assert m.closed_loop_stable and m.gain_margin == pytest.approx(3.6, rel=1e-12)
    assert m.pio_freq_rad_s == pytest.approx(math.sqrt(10.0), rel=1e-12)
