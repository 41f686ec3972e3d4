"""Discrete delay blocks: exact ring buffer and Padé-n state space."""

import functools

import mpmath
import numpy as np
import pytest
import scipy.linalg
from mp_reference import horner, polished_roots

from pilots import DelaySpec, ExactDelay, PadeApproximant, PadeDelay, exact_coefficients, scaled_poles
from pilots.delays import RingDelay, delay_samples
from pilots.errors import ConfigError

DT = 1 / 120


def test_exact_delay_shifts_by_whole_samples():
    rng = np.random.default_rng(1)
    u = rng.normal(size=500)
    d = ExactDelay(0.3, DT)
    assert (d.samples, d.fraction) == (36, 0.0)
    y = d.simulate(u)
    np.testing.assert_array_equal(y[36:], u[:-36])
    np.testing.assert_array_equal(y[:36], 0.0)


def test_exact_delay_interpolates_fractional_samples():
    d = ExactDelay(0.025, 0.01)  # 2.5 samples
    assert d.samples == 2 and d.fraction == pytest.approx(0.5)
    ramp = np.arange(10.0)
    y = d.simulate(ramp)
    # a ramp is delayed exactly by linear interpolation
    np.testing.assert_allclose(y[3:], ramp[3:] - 2.5)


def test_exact_delay_reset():
    d = ExactDelay(0.02, 0.01)
    d.simulate([1.0, 2.0, 3.0])
    d.reset()
    assert d.simulate([5.0, 6.0, 7.0]).tolist() == [0.0, 0.0, 5.0]


@functools.cache
def mp_step_response(order: int, tau: float, times: tuple) -> np.ndarray:
    """Continuous Padé step response by residues in high precision (independent of pitl's matrices)."""
    with mpmath.workdps(60 + 3 * order):
        c = [mpmath.mpf(x.numerator) / x.denominator for x in exact_coefficients(order)]
        den = [ck * mpmath.mpf(tau) ** k for k, ck in enumerate(c)][::-1]
        num = [ck * (-mpmath.mpf(tau)) ** k for k, ck in enumerate(c)][::-1]
        dden = [d * (len(den) - 1 - i) for i, d in enumerate(den[:-1])]
        poles = polished_roots(den, scaled_poles(order) / tau)
        # y(t) = P(0) + sum_k N(p_k)/(p_k D'(p_k)) e^{p_k t}
        weights = [horner(num, p) / (p * horner(dden, p)) for p in poles]
        out = [1 + sum(wk * mpmath.exp(p * t) for wk, p in zip(weights, poles, strict=True)) for t in times]
        return np.array([float(mpmath.re(v)) for v in out])


@pytest.mark.parametrize("order", [1, 2, 3, 5, 10, 20, 40])
def test_zoh_samples_equal_continuous_step_response(order):
    times = tuple(k * DT for k in range(180))
    y = PadeDelay(0.5, order, DT, "zoh").simulate(np.ones(180))
    np.testing.assert_allclose(y, mp_step_response(order, 0.5, times), atol=1e-10, rtol=0)


@pytest.mark.parametrize("order", [100, 200, 350, 500])
def test_zoh_samples_equal_continuous_step_response_high_order(order):
    # reference: the continuous system evaluated at each instant with its own expm
    A, B, C, D = PadeApproximant(0.5, order).state_space()
    y = PadeDelay(0.5, order, DT, "zoh").simulate(np.ones(121))
    # the first sample, the delay zone, either side of the delay (60 samples), the tail
    for k in (0, 1, 30, 59, 60, 61, 120) if order < 350 else (1, 59, 60, 61, 120):
        M = np.zeros((order + 1, order + 1))
        M[:order, :order], M[:order, order:] = A * k * DT, B * k * DT
        ref = (C @ scipy.linalg.expm(M)[:order, order:] + D)[0, 0]
        assert abs(y[k] - ref) <= 1e-10, k


@pytest.mark.parametrize("method", ["foh", "zoh", "tustin"])
@pytest.mark.parametrize("order", [1, 2, 9, 64, 200, 333, 500])
def test_discrete_block_is_stable(order, method):
    Ad = PadeDelay(0.5, order, DT, method).matrices[0]
    assert np.max(np.abs(np.linalg.eigvals(Ad))) < 1
    # the balanced realisation makes Ad a contraction: no transient growth either
    assert np.linalg.norm(Ad, 2) <= 1 + 1e-9


def test_delay_zone_sign_changes_equal_order():
    # The step response of P_n starts at (-1)^n and changes sign n times (counting the
    # final crossing to +1) before settling: n sign changes over the delay zone and just after.
    tau, dt = 0.5, 1e-4
    for order in (1, 2, 3, 4, 5, 6, 7):
        y = PadeDelay(tau, order, dt, "zoh").simulate(np.ones(int(2 * tau / dt)))
        s = np.sign(y[np.abs(y) > 1e-12])
        assert np.count_nonzero(np.diff(s)) == order, order
        # and it settles to the delayed input
        tail = PadeDelay(tau, order, 0.01, "zoh").simulate(np.ones(1000))[-1]
        assert abs(tail - 1.0) < 1e-12, order


@pytest.mark.parametrize("method", ["foh", "zoh", "tustin"])
def test_pade_delay_tracks_a_slow_sine_like_the_exact_delay(method):
    t = np.arange(2400) * DT
    u = np.sin(2 * t)
    exact = ExactDelay(0.3, DT).simulate(u)
    pade = PadeDelay(0.3, 20, DT, method).simulate(u)
    err = np.max(np.abs(pade[600:] - exact[600:]))
    limits = {"foh": 5e-5, "zoh": 2e-2, "tustin": 5e-3}
    assert err < limits[method]


def test_delay_spec_parse_and_build():
    assert DelaySpec.parse("exact", 0.3).build(DT).samples == 36
    assert isinstance(DelaySpec.parse("pade:4", 0.3).build(DT), PadeDelay)
    assert DelaySpec.parse("none", 0.3).build(DT) is None
    for bad in ("pade:0", "pade:x", "pade:501", "pade:2.5", "exact:2", "padé"):
        with pytest.raises(ValueError, match="pade"):
            DelaySpec.parse(bad, 0.3)


# -- the edges of the delay blocks' own rules (each found by mutation testing, docs/testing.md)
@pytest.mark.parametrize(
    "tau, dt, expected",
    [
        (0.7, 0.1, (7, 0.0)),  # 6.999999999999999 samples: rounding, counted as 7
        (0.3, 0.1, (3, 0.0)),  # 2.9999999999999996
        (1000.0000005, 1.0, (1000, 0.0)),  # 5e-10 relative: within 1e-9 of the ratio (not of 1)
    ],
)
def test_delay_samples_counts_a_ratio_within_1e9_relative_as_whole(tau, dt, expected):
    assert delay_samples(tau, dt) == expected


def test_delay_samples_keeps_a_fraction_beyond_the_tolerance():
    # 1.5e-9 above one sample: beyond 1e-9 × max(1, ratio) = 1e-9, so a fraction
    m, f = delay_samples(1.0 + 1.5e-9, 1.0)
    assert m == 1 and f == pytest.approx(1.5e-9, rel=1e-6)
    m, f = delay_samples(0.5 + 1.5e-9, 1.0)  # below one sample the tolerance is 1e-9 absolute
    assert m == 0 and f == pytest.approx(0.5 + 1.5e-9)
    assert delay_samples(2.0 + 1.5e-9, 1.0) == (2, 0.0)  # 7.5e-10 relative: whole


def test_ring_delay_initial_state_is_a_tuple_of_floats():
    ring = RingDelay(0, 0.25, [1, np.float64(2.0)])
    assert ring.x0 == (1.0, 2.0) and all(type(v) is float for v in ring.x0)
    assert hash(ring) == hash(RingDelay(0, 0.25, (1.0, 2.0)))  # frozen and hashable, as a plan's part
    assert ring.initial_buffer() == [2.0, 1.0]  # the ring at head 0: newest (x0[0]) at the end


def test_exact_delay_state_values_are_the_buffer_newest_first():
    d = ExactDelay(0.02, 0.01)
    assert d.state_values() == [0.0, 0.0, 0.0, 0.0]
    d.simulate([1.0, 2.0, 3.0, 4.0, 5.0])
    assert d.state_values() == [5.0, 4.0, 3.0, 2.0] == d.state.tolist()


def test_pade_delay_keeps_its_delay_and_method():
    d = PadeDelay(0.3, 4, DT, "zoh")
    assert (d.tau, d.method) == (0.3, "zoh")
    default = PadeDelay(0.3, 4, DT)
    assert default.method == "foh"
    np.testing.assert_array_equal(default.augmented_matrix, PadeDelay(0.3, 4, DT, "foh").augmented_matrix)
    assert not np.array_equal(default.augmented_matrix, d.augmented_matrix)  # the method matters


def test_delay_spec_none_ignores_its_delay_and_order():
    spec = DelaySpec("none", -1.0, 4)  # neither is checked nor kept for "none"
    assert (spec.kind, spec.order, spec.label, spec.build(DT)) == ("none", None, "none", None)


def test_delay_spec_normalises_tau_and_order():
    spec = DelaySpec("pade", np.float64(0.25), np.int64(3))
    assert type(spec.tau) is float and type(spec.order) is int
    assert (spec.tau, spec.order) == (0.25, 3)
    assert type(DelaySpec("exact", 1).tau) is float


@pytest.mark.parametrize(
    "make, message",
    [
        (
            lambda: DelaySpec("exact", 0.3, None, "euler"),
            "delay method must be one of foh, zoh, tustin, got 'euler'",
        ),
        (lambda: DelaySpec("pade", 0.3), "a 'pade' delay needs an order (1..500)"),
        (lambda: DelaySpec("exact", 0.0), "tau must be a number in [0.0001, 10] s, got 0.0"),
        (lambda: DelaySpec.parse("pade:4", 0.0), "tau must be a number in [0.0001, 10] s, got 0.0"),
        (lambda: ExactDelay(0.0, 0.01), "tau must be a number"),
        (lambda: ExactDelay(0.3, 0.0), "dt must be a number"),
    ],
)
def test_delay_messages_name_the_rule(make, message):
    with pytest.raises(ConfigError) as info:
        make()
    assert str(info.value).startswith(message)


@pytest.mark.parametrize("order, ok", [(0, False), (1, True), (500, True), (501, False)])
def test_delay_spec_parse_accepts_orders_1_to_500_inclusive(order, ok):
    if ok:
        assert DelaySpec.parse(f"pade:{order}", 0.3).order == order
    else:
        with pytest.raises(ConfigError, match=r"the Padé order must be an integer in 1\.\.500"):
            DelaySpec.parse(f"pade:{order}", 0.3)


@pytest.mark.parametrize("text", ["exact", "none", "pade:3"])
def test_delay_spec_parse_keeps_the_method(text):
    spec = DelaySpec.parse(text, 0.3, "tustin")
    assert spec.method == "tustin"
    if spec.kind == "pade":
        assert spec.build(DT).method == "tustin"


def test_delay_spec_to_control_is_the_pade_approximant_or_none():
    w = np.array([0.1, 1.0, 5.0])
    sys = DelaySpec("pade", 0.3, 4).to_control()
    np.testing.assert_allclose(
        sys(1j * w), PadeApproximant(0.3, 4).frequency_response(w), rtol=1e-10, atol=1e-12
    )
    assert abs(sys(1j * 0.1) - np.exp(-1j * 0.1 * 0.3)) < 1e-12  # a delay of 0.3 s at low ω
    assert DelaySpec("exact", 0.3).to_control() is None
    assert DelaySpec("none", 0.3).to_control() is None
