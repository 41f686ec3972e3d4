"""Bandwidth and phase delay against closed forms (Hoh's definitions, pilots.hq.bandwidth)."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from pilots.errors import ConfigError
from pilots.hq.bandwidth import bandwidth
from pilots.hq.system import delayed_response

INTEGRATOR = ([2.0], [1.0, 0.0])  # K/s, K = 2


@pytest.mark.parametrize("tau", [0.05, 0.1, 0.3, 1.0])
def test_delayed_integrator_closed_form(tau):
    """K e^{-tau s}/s: w_BW = pi/(4 tau) from both definitions, w_180 = pi/(2 tau), tau_p = tau/2."""
    r = bandwidth(delayed_response(INTEGRATOR, tau))
    assert r["w_bw_phase_rad_s"] == pytest.approx(math.pi / (4 * tau), rel=1e-12)
    assert r["w_bw_gain_rad_s"] == pytest.approx(math.pi / (4 * tau), rel=1e-12)
    assert r["w_bw_rad_s"] == pytest.approx(math.pi / (4 * tau), rel=1e-12)
    assert r["w_180_rad_s"] == pytest.approx(math.pi / (2 * tau), rel=1e-12)
    assert r["tau_p_s"] == pytest.approx(tau / 2, rel=1e-12)
    assert "note" not in r


def test_pade_1_closed_form():
    """P_1 = (1 - s tau/2)/(1 + s tau/2): phase -pi/2 - 2 atan(w tau/2), |G| = K/w.

    w_180 = 2/tau, w_BW,phase = (2/tau) tan(pi/8), w_BW,gain = w_180/2 = 1/tau,
    tau_p = -(phi(2 w_180) + pi)/(2 w_180) with phi(4/tau) = -pi/2 - 2 atan(2).
    """
    tau = 0.3
    r = bandwidth(delayed_response(INTEGRATOR, tau, 1))
    assert r["w_180_rad_s"] == pytest.approx(2 / tau, rel=1e-12)
    assert r["w_bw_phase_rad_s"] == pytest.approx(2 / tau * math.tan(math.pi / 8), rel=1e-12)
    assert r["w_bw_gain_rad_s"] == pytest.approx(1 / tau, rel=1e-12)
    tau_p = -(-math.pi / 2 - 2 * math.atan(2.0) + math.pi) / (4 / tau)
    assert r["tau_p_s"] == pytest.approx(tau_p, rel=1e-12)


def test_pade_converges_to_exact():
    """The error of every number shrinks with the Padé order and is below 1e-9 at n = 12."""
    tau = 0.2
    exact = bandwidth(delayed_response(INTEGRATOR, tau))
    keys = ("w_bw_rad_s", "w_180_rad_s", "tau_p_s")
    errors = []
    for n in (1, 2, 3, 4, 6, 8, 12):
        r = bandwidth(delayed_response(INTEGRATOR, tau, n))
        errors.append(max(abs(r[k] / exact[k] - 1) for k in keys))
    assert all(b < a for a, b in itertools.pairwise(errors)), errors
    assert errors[-1] < 1e-9


def test_short_period_against_a_grid_and_brentq():
    """A delayed short-period response: the crossings match scipy's freqs, bracketed on a grid
    and solved by brentq (the phase unwrapped along the grid)."""
    from scipy.optimize import brentq
    from scipy.signal import freqs

    num, den = [3.0 * 0.8, 3.0], np.polymul([1.0, 0.0], [1.0, 2 * 0.5 * 3.0, 9.0])
    tau = 0.08
    r = bandwidth(delayed_response((num, den), tau))
    w = np.geomspace(0.1, 100, 20_001)
    _, h = freqs(num, den, w)
    phase = np.unwrap(np.angle(h)) - w * tau
    phase -= 2 * np.pi * np.round((phase[0] + np.pi / 2) / (2 * np.pi))

    def response(x: float) -> complex:
        return complex(freqs(num, den, [x])[1][0])

    def continuous_phase(x: float) -> float:
        """The phase at x on the branch of the unwrapped grid phase next to it."""
        p = np.angle(response(x)) - x * tau
        return float(p + 2 * np.pi * np.round((np.interp(x, w, phase) - p) / (2 * np.pi)))

    def solve(f, i: int) -> float:
        return brentq(f, w[i], w[i + 1], xtol=1e-15, rtol=1e-14)

    i180 = int(np.argmax(phase <= -np.pi)) - 1
    w180 = solve(lambda x: continuous_phase(x) + np.pi, i180)
    assert r["w_180_rad_s"] == pytest.approx(w180, rel=1e-10)
    i135 = np.nonzero(phase[: i180 + 1] >= -0.75 * np.pi)[0][-1]
    assert r["w_bw_phase_rad_s"] == pytest.approx(
        solve(lambda x: continuous_phase(x) + 0.75 * np.pi, i135), rel=1e-10
    )
    target = 2 * abs(response(w180))
    igain = np.nonzero(np.abs(h[: i180 + 1]) >= target)[0][-1]
    assert r["w_bw_gain_rad_s"] == pytest.approx(solve(lambda x: abs(response(x)) - target, igain), rel=1e-10)
    tau_p = -(continuous_phase(2 * w180) + np.pi) / (2 * w180)
    assert r["tau_p_s"] == pytest.approx(tau_p, rel=1e-10)


def test_no_delay_no_phase_delay():
    """Without a delay a short-period response never reaches -180 deg: null with a note."""
    r = bandwidth(delayed_response(([2.4, 3.0], np.polymul([1.0, 0.0], [1.0, 3.0, 9.0]))))
    assert r["w_180_rad_s"] is None and r["tau_p_s"] is None and r["w_bw_gain_rad_s"] is None
    assert r["w_bw_rad_s"] == r["w_bw_phase_rad_s"] is not None
    assert "-180" in r["note"]


def test_levels_of_the_table():
    """tau = 0.1: (7.85 rad/s, 0.05 s) Level 1 in A; tau = 0.2: (3.93, 0.10) Level 3 in A,
    Level 1 in C; tau = 0.3: (2.62, 0.15) Level 2 in C (tau_p above 0.12); B: no table."""
    assert bandwidth(delayed_response(INTEGRATOR, 0.1), "A")["level"] == 1
    assert bandwidth(delayed_response(INTEGRATOR, 0.2), "A")["level"] == 3
    assert bandwidth(delayed_response(INTEGRATOR, 0.2), "C")["level"] == 1
    assert bandwidth(delayed_response(INTEGRATOR, 0.3), "C")["level"] == 2
    assert bandwidth(delayed_response(INTEGRATOR, 0.3), "B")["level"] is None


def test_bad_input():
    with pytest.raises(ConfigError, match="stable"):
        delayed_response(([1.0], [1.0, -1.0]))
    with pytest.raises(ConfigError, match="improper"):
        delayed_response(([1.0, 0.0, 0.0], [1.0, 1.0]))
    with pytest.raises(ConfigError, match=">= 0"):
        delayed_response(INTEGRATOR, -0.1)
    with pytest.raises(ConfigError, match="category"):
        bandwidth(delayed_response(INTEGRATOR, 0.1), "D")


def test_nose_down_sign_is_flipped():
    """The JSBSim sign (nose-down positive) gives the same criteria, flagged as flipped."""
    g = delayed_response(([-2.0], [1.0, 0.0]), 0.1)
    assert g.flipped
    assert bandwidth(g)["w_bw_rad_s"] == pytest.approx(math.pi / 0.4, rel=1e-12)


def test_state_space_matrices_give_the_same_plant():
    """(A, B, C, D) (the JSBSim path, no python-control) and (num, den) agree."""
    from scipy.signal import tf2ss

    num, den = [2.4, 3.0], np.polymul([1.0, 0.0], [1.0, 3.0, 9.0])
    a = bandwidth(delayed_response(tf2ss(num, den), 0.1))
    b = bandwidth(delayed_response((num, den), 0.1))
    for key in ("w_bw_rad_s", "w_180_rad_s", "tau_p_s"):
        assert a[key] == pytest.approx(b[key], rel=1e-9)
    with pytest.raises(ConfigError, match="SISO"):
        delayed_response((np.eye(2), np.ones((2, 2)), np.ones((1, 2)), np.zeros((1, 2))))


def test_slow_divergence_and_right_half_plane_zero():
    """A trimmed airframe's slow speed/altitude mode (pole +4e-4 next to a zero +3.97e-4, as
    JSBSim gives for the c172p on approach) leaves the criteria of the plant without them;
    a divergence with time to double below 55 s is bad input."""
    num, den = [2.4, 3.0], np.polymul([1.0, 0.0], [1.0, 3.0, 9.0])
    base = bandwidth(delayed_response((num, den), 0.1))
    num2, den2 = np.polymul(num, [1.0, -3.97e-4]), np.polymul(den, [1.0, -4.0e-4])
    g = delayed_response((num2, den2), 0.1)
    assert g.reflected == pytest.approx((4.0e-4,)) and not g.flipped
    r = bandwidth(g)
    for key in ("w_bw_rad_s", "w_180_rad_s", "tau_p_s"):  # the pair's phase: ~8e-4/w rad
        assert r[key] == pytest.approx(base[key], rel=1e-3)
    with pytest.raises(ConfigError, match="55 s"):
        delayed_response((num, np.polymul(den, [1.0, -0.02])))
