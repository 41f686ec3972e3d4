"""Properties that hold for every input (hypothesis; the ``pitl`` profile of tests/conftest.py is
derandomised, so every run tries the same examples).

- a Padé approximant is all-pass, |P_n(jω)| = 1, for every order and τ (the product form and the
  balanced state space the executors discretise);
- the exact delay of a ramp is the same ramp, shifted by τ (whole and fractional delays: linear
  interpolation is exact on a ramp);
- scaling the loop gain by k divides every gain margin by k and leaves the phase-crossover
  frequencies alone;
- a better value never gives a worse Level, in each criterion of ``pilots.hq.levels``;
- at a fixed ω the Padé phase error φ_n(ω) + ωτ is >= 0 and shrinks as n grows, and so does
  |e^{-jωτ} - P_n(jω)| while the phase error is below π, down to the rounding floor.
"""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from pilots.delays import ExactDelay, RingDelay
from pilots.hq import levels as lv
from pilots.margins import RationalDelayLoop, crossings
from pilots.order import delay_error
from pilots.pade import PadeApproximant, pade_phase

EPS = np.finfo(float).eps
taus = st.floats(1e-4, 10.0)
omegas_tau = st.floats(1e-3, 50.0)  # ωτ


@settings(max_examples=15)  # a new high order costs its pole solve (~0.2 s at n = 500)
@given(order=st.integers(1, 500), tau=taus, wt=st.lists(st.floats(0.0, 1e4), min_size=1, max_size=8))
def test_pade_is_all_pass(order, tau, wt):
    omega = np.array(wt) / tau
    g = PadeApproximant(tau, order).frequency_response(omega)
    np.testing.assert_allclose(np.abs(g), 1.0, rtol=0, atol=1e-12)


@settings(max_examples=25)
@given(order=st.integers(1, 40), tau=taus, wt=st.floats(1e-3, 100.0))
def test_pade_state_space_is_all_pass(order, tau, wt):
    a, b, c, d = PadeApproximant(tau, order).state_space()
    jw = 1j * wt / tau
    g = (c @ np.linalg.solve(jw * np.eye(order) - a, b) + d).item()
    assert abs(abs(g) - 1.0) < 1e-10 * order


@given(
    samples=st.integers(0, 40),
    fraction=st.sampled_from([0.0, 0.1, 0.3, 0.5, 0.77]) | st.floats(0.0, 0.999),
    offset=st.floats(-100.0, 100.0),
    slope=st.floats(-10.0, 10.0),
)
def test_the_exact_delay_of_a_ramp_is_the_shifted_ramp(samples, fraction, offset, slope):
    # from the ramp's own past (x0), the output is the ramp delayed by m + f samples from step 0
    shift = samples + fraction
    past = [offset - slope * i for i in range(1, samples + 3)]  # u_{-1}, u_{-2}, ... newest first
    ring = RingDelay(samples, fraction, past)
    buffer, head = ring.initial_buffer(), 0
    for k in range(3 * samples + 5):
        y, head = ring.step(buffer, head, offset + slope * k)
        expected = offset + slope * (k - shift)
        assert abs(y - expected) <= 1e-12 * (abs(offset) + abs(slope) * (k + shift + 1)), (k, y, expected)


@given(m=st.integers(0, 30), f=st.floats(0.01, 0.99), slope=st.floats(0.1, 10.0))
def test_exact_delay_from_rest_is_the_shifted_ramp_once_the_ramp_has_filled_it(m, f, slope):
    dt = 0.01
    d = ExactDelay((m + f) * dt, dt)
    shift = d.samples + d.fraction
    u = slope * np.arange(4 * (m + 3), dtype=float)
    y = d.simulate(u)
    k = np.arange(u.size)
    full = k >= d.samples + 1  # both interpolated samples are ramp samples (not the zeros before)
    np.testing.assert_allclose(y[full], slope * (k[full] - shift), rtol=0, atol=1e-12 * slope * u.size)


stable_poles = st.lists(st.floats(-20.0, -0.2), min_size=1, max_size=3)


@settings(max_examples=30)
@given(poles=stable_poles, gain=st.floats(0.5, 20.0), tau=st.floats(0.02, 1.0), k=st.floats(0.2, 5.0))
def test_scaling_the_loop_gain_divides_the_gain_margins(poles, gain, tau, k):
    one = crossings(RationalDelayLoop([], poles, gain, tau))
    scaled = crossings(RationalDelayLoop([], poles, k * gain, tau))
    # the phase crossings do not depend on the gain: compare those both lists are complete to
    top = min(one.phase_limit, scaled.phase_limit)
    a, b = one.phase <= top, scaled.phase <= top
    np.testing.assert_allclose(scaled.phase[b], one.phase[a], rtol=1e-9, atol=0)
    assert a.sum() >= 1  # a lag times a delay always reaches -180°
    np.testing.assert_allclose(scaled.gain_margins[b], one.gain_margins[a] / k, rtol=1e-9)


@given(a=st.floats(0.0, 20.0), b=st.floats(0.0, 20.0), tp=st.floats(0.0, 0.5))
def test_bandwidth_more_bandwidth_or_less_delay_is_never_worse(a, b, tp):
    lo, hi = sorted((a, b))
    for category in lv.BANDWIDTH:
        assert lv.bandwidth_level(hi, tp, category) <= lv.bandwidth_level(lo, tp, category)
        assert lv.bandwidth_level(hi, min(a, b) / 40, category) <= lv.bandwidth_level(
            hi, max(a, b) / 40, category
        )


@given(a=st.floats(0.0, 2.0), b=st.floats(0.0, 2.0))
def test_tau_e_less_delay_is_never_worse(a, b):
    lo, hi = sorted((a, b))
    assert lv.tau_e_level(lo) <= lv.tau_e_level(hi)


def toward(center, a, b):
    """(nearer, farther) of a and b, both on one side of center: nearer is between it and farther."""
    if (a - center) * (b - center) < 0:
        b = center + abs(b - center) * math.copysign(1.0, a - center)
    return (a, b) if abs(a - center) <= abs(b - center) else (b, a)


@given(a=st.floats(0.0, 5.0), b=st.floats(0.0, 5.0))
def test_zeta_closer_to_the_level_1_band_is_never_worse(a, b):
    for category, rows in lv.ZETA_SP.items():
        center = 0.5 * (rows[0][1] + rows[0][2])
        near, far = toward(center, a, b)
        assert lv.zeta_level(near, category) <= lv.zeta_level(far, category)


@given(a=st.floats(0.001, 50.0), b=st.floats(0.001, 50.0), w1=st.floats(0.0, 5.0), w2=st.floats(0.0, 5.0))
def test_cap_closer_to_the_level_1_band_and_faster_is_never_worse(a, b, w1, w2):
    for category, rows in lv.CAP.items():
        center = math.sqrt(rows[0][1] * rows[0][2])  # CAP charts are logarithmic
        near, far = toward(center, a, b)
        slow, fast = sorted((w1, w2))
        assert lv.cap_level(near, fast, category) <= lv.cap_level(far, slow, category)


@given(a=st.floats(-1.0, 2.0), b=st.floats(-1.0, 2.0), q1=st.floats(0.0, 6.0), q2=st.floats(0.0, 6.0))
def test_dropback_inside_the_box_is_never_worse(a, b, q1, q2):
    lo, hi = lv.DROPBACK["db_qss_s"]
    near, far = toward(0.5 * (lo + hi), a, b)
    low, high = sorted((q1, q2))
    assert lv.dropback_level(near, low) <= lv.dropback_level(far, high)


@given(a=st.floats(-360.0, 0.0), b=st.floats(-360.0, 0.0))
def test_smith_geddes_more_phase_is_never_worse(a, b):
    lo, hi = sorted((a, b))
    (level_hi, pio_hi), (level_lo, pio_lo) = lv.smith_geddes_level(hi), lv.smith_geddes_level(lo)
    assert level_hi <= level_lo
    assert pio_hi <= pio_lo  # never PIO-prone where less phase is not


@given(
    c1=st.floats(-90.0, 120.0), c2=st.floats(-90.0, 120.0), r1=st.floats(-5.0, 20.0), r2=st.floats(-5.0, 20.0)
)
def test_neal_smith_less_resonance_and_compensation_nearer_the_box_is_never_worse(c1, c2, r1, r2):
    _, _, lo, hi = lv.NEAL_SMITH["levels"][0]
    near, far = toward(0.5 * (lo + hi), c1, c2)
    low, high = sorted((r1, r2))
    assert lv.neal_smith_level(near, low) <= lv.neal_smith_level(far, high)


@given(tau=taus, wt=omegas_tau, n=st.integers(1, 120))
def test_pade_error_shrinks_with_the_order_down_to_the_rounding_floor(tau, wt, n):
    omega = wt / tau
    floor = 16 * EPS * (1.0 + wt)  # the phase ~ωτ is summed from arctangents: rounding ~eps·(1 + ωτ)
    lag_n = float(pade_phase(omega, tau, n)) + wt
    lag_next = float(pade_phase(omega, tau, n + 1)) + wt
    assert lag_n >= -floor and lag_next <= lag_n + floor  # P_n lags less than the delay, less so with n
    if lag_n <= math.pi:
        e_n, e_next = abs(delay_error(omega, tau, n)), abs(delay_error(omega, tau, n + 1))
        assert e_next <= e_n + floor
        assert abs(e_n - 2 * abs(math.sin(0.5 * lag_n))) <= floor  # |e^{-jωτ} - P_n| = 2 sin(Δφ/2)
