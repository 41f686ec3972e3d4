"""``pilots.hq.system``: the delayed response G = Y D against numpy's own polynomial values,
the Padé form written out, and the stability rule of its docstring at its ties."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pilots.analysis import Plant
from pilots.errors import ConfigError
from pilots.hq.system import SLOW_DIVERGENCE_T2_S, check_stable, delay_factor, delayed_response

NO_MATRICES = (np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), np.zeros((1, 1)))


def plant(poles, zeros=(), gain=1.0):
    return Plant(np.asarray(zeros, complex), np.asarray(poles, complex), gain, NO_MATRICES)


def response(num, den, tau, w):
    """G(jω) = num/den e^{-jωτ} from the coefficients (numpy), and its phase unwrapped from
    a low-frequency start on a fine grid up to each ω."""
    w = np.atleast_1d(np.asarray(w, dtype=float))
    g = np.polyval(num, 1j * w) / np.polyval(den, 1j * w) * np.exp(-1j * w * tau)
    return g


def unwrapped_phase(num, den, tau, w, start):
    """The continuous phase of num/den e^{-sτ} at ω, unwrapped on a fine grid from 1e-4 rad/s,
    its low-frequency value put on the branch ``start`` (rad)."""
    grid = np.concatenate([np.geomspace(1e-4, w, 200_001)])
    p = np.unwrap(np.angle(np.polyval(num, 1j * grid) / np.polyval(den, 1j * grid))) - grid * tau
    return float(p[-1] - 2 * math.pi * round((p[0] - start) / (2 * math.pi)))


# -- check_stable: its rule at every tie ------------------------------------------------------

A_SLOW = math.log(2) / SLOW_DIVERGENCE_T2_S  # the slowest divergence still allowed: T2 = 55 s


def test_slow_divergence_at_its_tie_and_past_it():
    """A real pole a > 0 with time to double ln 2/a ≥ 55 s is a slow divergence (returned);
    just faster is an error naming the pole (6 significant digits)."""
    assert SLOW_DIVERGENCE_T2_S == 55.0  # MIL-F-8785C 3.2.1.2: Level 3 phugoid, T2 >= 55 s
    np.testing.assert_array_equal(check_stable(plant([-2.0, A_SLOW])), [A_SLOW])
    np.testing.assert_array_equal(check_stable(plant([-2.0, 0.5 * A_SLOW, A_SLOW])), [0.5 * A_SLOW, A_SLOW])
    faster = math.nextafter(A_SLOW, 1.0)
    with pytest.raises(ConfigError) as e:
        check_stable(plant([-2.0, faster]), "theta/delta")
    assert str(e.value) == (
        "theta/delta must be stable (poles in the left half-plane or at 0, or a real divergence "
        "with time to double >= 55 s), got a pole at 0.0126027+0j"
    )


def test_the_default_name_and_the_worst_pole_named():
    """Of several bad poles the message names the one furthest right; the default name is
    'plant'; a complex pair in the right half-plane is never a slow divergence."""
    with pytest.raises(ConfigError) as e:
        check_stable(plant([0.25, 1e-3 + 2j, 1e-3 - 2j, 3.0]))
    assert str(e.value).startswith("plant must be stable")
    assert str(e.value).endswith("got a pole at 3+0j")
    with pytest.raises(ConfigError, match=r"got a pole at 0\.001\+2j$"):
        check_stable(plant([-1.0, 1e-3 + 2j, 1e-3 - 2j]))


def test_poles_on_the_axis():
    """Poles at the origin (to 1e-12 of the largest) are integrators; any other pole with
    Re p ≥ -1e-9 |p| (on the imaginary axis, or a hair left of it) is unstable."""
    assert check_stable(plant([0.0, 0.0, -3.0])).size == 0
    assert check_stable(plant([1e-10, -10.0])).size == 1  # not the origin (1e-11): a slow divergence
    assert check_stable(plant([0.9e-11, -10.0])).size == 0  # the origin, to 1e-12 of 10
    with pytest.raises(ConfigError, match=r"0\+1j$"):
        check_stable(plant([1j, -1j, -1.0]))
    edge = -1e-9 * abs(complex(-0.999e-9, 1.0))  # Re p just right of -1e-9 |p|
    with pytest.raises(ConfigError):
        check_stable(plant([complex(-0.999e-9, 1.0), complex(-0.999e-9, -1.0)]))
    assert edge < 0
    assert check_stable(plant([complex(-1.001e-9, 1.0), complex(-1.001e-9, -1.0)])).size == 0
    assert check_stable(plant([])).size == 0  # a pure gain


# -- delay_factor ---------------------------------------------------------------------------


def test_delay_factor_none_exact_and_pade():
    z, p, k, exact = delay_factor(0.0, 4)
    assert (z.size, p.size, k, exact) == (0, 0, 1.0, 0.0)
    z, p, k, exact = delay_factor(0.2, None)
    assert (z.size, p.size, k, exact) == (0, 0, 1.0, 0.2)
    # Padé [3/3] of e^{-sτ}: (1 - x/2 + x²/10 - x³/120)/(1 + x/2 + x²/10 + x³/120), x = sτ
    tau = 0.2
    z, p, k, exact = delay_factor(tau, 3)
    assert exact == 0.0 and k == -1.0 and z.size == p.size == 3
    for w in (0.5, 4.0, 30.0):
        x = 1j * w * tau
        want = (1 - x / 2 + x**2 / 10 - x**3 / 120) / (1 + x / 2 + x**2 / 10 + x**3 / 120)
        got = k * np.prod((1j * w - z) / (1j * w - p))
        assert got == pytest.approx(want, rel=1e-12)


# -- DelayedResponse: values against numpy ----------------------------------------------------

NUM, DEN = [2.4, 3.0], [1.0, 3.0, 9.0, 0.0]  # 3(0.8 s + 1)/(s(s² + 3 s + 9))


@pytest.mark.parametrize("order", [None, 2, 5])
def test_magnitude_phase_and_response_against_numpy(order):
    """|G| in ln and dB, the phase in rad and deg (continuous, from -90 deg, past -360 deg)
    and G(jω) itself; Padé-n against the [n/n] form through numpy's polynomial values."""
    tau = 0.3
    g = delayed_response((NUM, DEN), tau, order)
    w = np.array([0.2, 1.0, 3.0, 12.0, 25.0])
    if order is None:
        want = response(NUM, DEN, tau, w)
    else:
        c = [
            math.factorial(2 * order - k)
            * math.factorial(order)
            / (math.factorial(k) * math.factorial(order - k))
            for k in range(order + 1)
        ]
        num_p = np.array([c[k] * (-tau) ** k for k in range(order + 1)])[::-1]
        den_p = np.array([c[k] * tau**k for k in range(order + 1)])[::-1]
        want = response(np.polymul(NUM, num_p), np.polymul(DEN, den_p), 0.0, w)
    np.testing.assert_allclose(g.frequency_response(w), want, rtol=1e-10)
    np.testing.assert_allclose(g.log_magnitude(w), np.log(np.abs(want)), rtol=1e-10)
    np.testing.assert_allclose(g.magnitude_db(w), 20 * np.log10(np.abs(want)), rtol=1e-10)
    if order is None:
        phases = [unwrapped_phase(NUM, DEN, tau, x, -math.pi / 2) for x in w]
        np.testing.assert_allclose(g.phase(w), phases, rtol=1e-9)
        np.testing.assert_allclose(g.phase_deg(w), np.degrees(phases), rtol=1e-9)
        assert g.phase_deg(25.0) < -360.0  # not folded back


def test_with_gain_scales_the_loop():
    g = delayed_response((NUM, DEN), 0.1)
    scaled = g.with_gain(4.0)
    w = np.array([0.5, 2.0, 7.0])
    np.testing.assert_allclose(
        np.exp(scaled.log_magnitude(w)), 4 * np.abs(response(NUM, DEN, 0.1, w)), rtol=1e-12
    )
    assert scaled.tau == 0.1
    np.testing.assert_allclose(scaled.phase(w) - g.branch, g.phase(w), rtol=1e-12)


def test_phase_crossing_lowest_highest_and_below():
    """G = (s/4 + 1)²/(s(4 s + 1)²): the phase -90 - 2 atan(4ω) + 2 atan(ω/4) dips to -213.8
    deg at 1 rad/s and comes back to -90: it passes -135 deg twice and -180 deg twice; a
    crossing of -135 - 360 deg is not one of -135 deg."""
    from scipy.optimize import brentq

    num = np.polymul([0.25, 1.0], [0.25, 1.0])
    den = np.polymul([1.0, 0.0], np.polymul([4.0, 1.0], [4.0, 1.0]))
    g = delayed_response((num, den))

    def phase(x, target):
        return -math.pi / 2 - 2 * math.atan(4 * x) + 2 * math.atan(x / 4) - target

    t135, t180 = -0.75 * math.pi, -math.pi
    low135, high135 = (
        brentq(phase, 0.01, 1.0, args=(t135,), xtol=1e-15),
        brentq(phase, 1.0, 100.0, args=(t135,), xtol=1e-14),
    )
    low180, high180 = (
        brentq(phase, 0.01, 1.0, args=(t180,), xtol=1e-15),
        brentq(phase, 1.0, 100.0, args=(t180,), xtol=1e-14),
    )
    assert g.phase_crossing(t135) == pytest.approx(low135, rel=1e-10)
    assert g.phase_crossing(t135, last=True) == pytest.approx(high135, rel=1e-10)
    assert g.phase_crossing(t180) == pytest.approx(low180, rel=1e-10)
    assert g.phase_crossing(t180, last=True) == pytest.approx(high180, rel=1e-10)
    assert g.phase_crossing(t135, below=high135 * 0.999, last=True) == pytest.approx(low135, rel=1e-10)
    assert g.phase_crossing(t135, below=low135 * 0.999) is None
    assert g.phase_crossing(t135, below=g.phase_crossing(t135)) is None  # strictly below
    assert g.phase_crossing(t135 - 2 * math.pi) is None  # mod 2π the same target, not on the branch
    assert g.phase_crossing(-0.25 * math.pi) is None


def test_a_delayed_integrator_crosses_each_branch_once():
    """K e^{-τ s}/s: phase -π/2 - ωτ equals -π/2 - θ at exactly ω = θ/τ, on every branch."""
    tau = 0.2
    g = delayed_response(([2.0], [1.0, 0.0]), tau)
    for target in (-math.pi, -3 * math.pi, -7.5 * math.pi):
        assert g.phase_crossing(target) == pytest.approx((-math.pi / 2 - target) / tau, rel=1e-11)


# -- delayed_response: sign, branch, delays and refusals --------------------------------------


def test_sign_and_branch_with_a_right_half_plane_zero():
    """The sign is read above the plant's right-half-plane zeros (as for the slow pair
    zero/pole of a trimmed airframe, where the low-frequency sign is the pair's): (s - 2)/(s(s + 1))
    tends to +1/s there and is not flipped, its phase from +90 deg (the zero's factor at π)
    down to -90 deg; (2 - s)/(s(s + 1)) is flipped to it. A [3/3] Padé delay (three
    right-half-plane zeros of its own) keeps the branch. A type-0 plant: the same rule."""
    num, den = [1.0, -2.0], [1.0, 1.0, 0.0]
    g = delayed_response((num, den), 0.1)
    assert not g.flipped
    w = np.array([1e-3, 0.5, 2.0, 10.0, 100.0])
    want = [unwrapped_phase(num, den, 0.1, x, math.pi / 2) for x in w]
    np.testing.assert_allclose(g.phase(w), want, rtol=1e-9)
    assert g.phase(1e-3) == pytest.approx(math.pi / 2 - 1e-3 * (0.5 + 1 + 0.1), abs=1e-8)
    neg = delayed_response(([-1.0, 2.0], den), 0.1)
    assert neg.flipped
    np.testing.assert_allclose(neg.frequency_response(w), g.frequency_response(w), rtol=1e-12)
    np.testing.assert_allclose(neg.phase(w), g.phase(w), rtol=1e-12)
    pade = delayed_response((num, den), 0.1, 3)
    assert not pade.flipped
    assert pade.phase(1e-3) == pytest.approx(math.pi / 2 - 1e-3 * 1.6, abs=1e-8)
    type0 = delayed_response(([1.0, -2.0], [1.0, 1.0]))  # (s - 2)/(s + 1): from 180 deg to 0
    assert not type0.flipped and type0.phase(1e-4) == pytest.approx(math.pi - 1.5e-4, rel=1e-6)
    assert delayed_response(([-1.0, 2.0], [1.0, 1.0])).flipped


def test_slow_divergence_is_reflected():
    """The pole +a is used as -a: |G| the same as with -a, the loop's poles hold -a, the
    plant keeps the rest."""
    a = 0.5 * A_SLOW
    den = np.polymul([1.0, 3.0, 9.0], [1.0, -a])
    g = delayed_response(([9.0], den), 0.05)
    assert g.reflected == pytest.approx((a,), rel=1e-9)
    assert np.min(np.abs(g.loop.poles + a)) < 1e-9 and np.min(np.abs(g.loop.poles - a)) > a
    mirror = delayed_response(([9.0], np.polymul([1.0, 3.0, 9.0], [1.0, a])), 0.05)
    w = np.array([0.001, 0.1, 3.0])
    np.testing.assert_allclose(g.log_magnitude(w), mirror.log_magnitude(w), rtol=1e-9)
    assert delayed_response(([9.0], [1.0, 3.0, 9.0])).reflected == ()


def test_delays_accepted_and_refused():
    g = delayed_response(([2.0], [1.0, 0.0]), 1)  # an int is a number of seconds
    assert g.tau == 1.0 and isinstance(g.tau, float) and g.order is None and g.loop.tau == 1.0
    assert delayed_response(([2.0], [1.0, 0.0])).tau == 0.0
    p = delayed_response(([2.0], [1.0, 0.0]), 0.2, 4)
    assert (p.order, p.loop.tau, p.loop.poles.size) == (4, 0.0, 5)
    for bad in (-0.1, math.inf, math.nan, "0.1", None):
        with pytest.raises(ConfigError) as e:
            delayed_response(([2.0], [1.0, 0.0]), bad)
        assert str(e.value) == f"delay must be a finite number >= 0 s, got {bad!r}"


def test_coefficients_outside_the_workable_range_are_refused():
    with pytest.raises(ConfigError, match="plant"):
        delayed_response([[1.0], [1e-320, 1.0]])  # a subnormal coefficient
    g = delayed_response([[0.0, 2.0], [1.0, 0.0]])  # a list pair; a leading zero is trimmed
    assert g.frequency_response(1.0) == pytest.approx(-2j, rel=1e-12)


def test_only_a_pair_is_coefficients():
    """A 3-tuple is no plant (as_plant's refusal), not (num, den, strictly_proper)."""
    from pilots.errors import ConfigTypeError

    with pytest.raises(
        ConfigTypeError, match=r"^plant must be a python-control system or a \(num, den\) pair"
    ):
        delayed_response(([1.0], [1.0, 1.0], True))


def test_the_reflected_plant_keeps_its_realisation():
    """Reflecting a slow divergence changes the poles only: the state-space realisation
    (A, B, C, D) is the plant's as given (its A has the +a eigenvalue)."""
    a = 0.5 * A_SLOW
    den = np.polymul([1.0, 3.0, 9.0], [1.0, -a])
    g = delayed_response(([9.0], den))
    A, B, C, D = g.plant.matrices
    assert A.shape == (3, 3) and B.shape == (3, 1) and C.shape == (1, 3) and D.shape == (1, 1)
    assert np.min(np.abs(np.linalg.eigvals(A) - a)) < 1e-9


def test_the_origin_and_the_axis_at_their_ties():
    """|p| ≤ 1e-12 · max(1, max |p|) is the origin, at the tie included (1e-12 with |p| ≤ 1;
    1.5e-12 is a slow divergence); Re p ≥ -1e-9 |p| is unstable, at the tie included
    (-1e-9 ± 1j, |p| = 1 exactly in floating point), and the margin scales with |p|
    (-5e-9 ± 10j is within 1e-9 · 10)."""
    assert check_stable(plant([1e-12, -1.0])).size == 0
    np.testing.assert_array_equal(check_stable(plant([1.5e-12, -1.0])), [1.5e-12])
    tie = complex(-1e-9, 1.0)
    assert abs(tie) == 1.0
    with pytest.raises(ConfigError):
        check_stable(plant([tie, tie.conjugate()]))
    with pytest.raises(ConfigError):
        check_stable(plant([complex(-5e-9, 10.0), complex(-5e-9, -10.0)]))
    assert check_stable(plant([complex(-1.1e-8, 10.0), complex(-1.1e-8, -10.0)])).size == 0


@pytest.mark.parametrize("integrators", [1, 2, 3, 4, 7])
def test_the_sign_of_a_multiple_integrator(integrators):
    """K/s^m with K > 0 is nose-up for every m (its phase -90 m deg, on that branch: m = 7 is
    -630 deg, not -270), with K < 0 flipped."""
    den = [1.0] + [0.0] * integrators
    up, down = delayed_response(([2.0], den)), delayed_response(([-2.0], den))
    assert not up.flipped and down.flipped
    assert up.phase(0.5) == pytest.approx(-integrators * math.pi / 2, abs=1e-12)
    assert down.phase(0.5) == pytest.approx(-integrators * math.pi / 2, abs=1e-12)


def test_a_zero_at_the_origin_is_no_right_half_plane_zero():
    """s/((s + 1)(s + 2)) (a washout): nose-up, its phase from +90 deg; negated, flipped."""
    den = [1.0, 3.0, 2.0]
    g = delayed_response(([1.0, 0.0], den))
    assert not g.flipped and delayed_response(([-1.0, 0.0], den)).flipped
    assert g.phase(1e-4) == pytest.approx(math.pi / 2 - 1.5e-4, rel=1e-6)
