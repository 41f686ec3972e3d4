"""The paper's state-space forms (3.10)-(3.11), (3.15)-(3.16), (3.20)-(3.21) equal their TFs."""

import math
import re

import control
import numpy as np
import pytest

from pilots import DelaySpec, PilotSpec
from pilots.errors import ConfigError
from pilots.paper_forms import pd_1o_td_pade1, pd_1o_td_pade1_proper, pd_2o, pd_2o_td_pade1

W = np.array([0.0, 0.3, 1.0, 4.0, 15.0, 60.0])


def freq(A, B, C, D, w):
    n = A.shape[0]
    return np.array([(C @ np.linalg.solve(1j * wi * np.eye(n) - A, B) + D)[0, 0] for wi in w])


def test_pd_1o_td_with_input_derivative_form():
    A, B, B1, C = pd_1o_td_pade1(10.0, 1.0, 0.4, 0.5)
    # x_out/x_in = C (sI - A)^{-1} (B + s B1)
    got = np.array([(C @ np.linalg.solve(1j * w * np.eye(2) - A, B + 1j * w * B1))[0, 0] for w in W])
    ref = PilotSpec("PD-1O-TD", {"Kp": 10, "Tp": 1, "T1": 0.4}, DelaySpec("pade", 0.5, 1))
    np.testing.assert_allclose(got, ref.frequency_response(W), rtol=1e-12)


def test_pd_1o_td_proper_form():
    ref = PilotSpec("PD-1O-TD", {"Kp": 10, "Tp": 1, "T1": 0.4}, DelaySpec("pade", 0.5, 1))
    np.testing.assert_allclose(
        freq(*pd_1o_td_pade1_proper(10.0, 1.0, 0.4, 0.5), W), ref.frequency_response(W), rtol=1e-12
    )


def test_pd_2o_equaliser_form():
    ref = PilotSpec("PD-2O-TD", {"Kp": 2, "Tp": 0.5, "wn": 8, "zeta": 0.6}, DelaySpec("none"))
    np.testing.assert_allclose(freq(*pd_2o(2.0, 0.5, 8.0, 0.6), W), ref.frequency_response(W), rtol=1e-12)


def test_pd_2o_td_pade1_form():
    ref = PilotSpec("PD-2O-TD", {"Kp": 2, "Tp": 0.5, "wn": 8, "zeta": 0.6}, DelaySpec("pade", 0.3, 1))
    sys = pd_2o_td_pade1(2.0, 0.5, 8.0, 0.6, 0.3)
    np.testing.assert_allclose(freq(*sys, W), ref.frequency_response(W), rtol=1e-12)
    assert abs(control.ss(*sys).dcgain() - 2.0) < 1e-12


def _pd_1o_pade1(w, Kp, Tp, T1, tau):
    """Kp (Tp s + 1)/(T1 s + 1) · (1 - sτ/2)/(1 + sτ/2) at s = jω (closed form)."""
    s = 1j * np.asarray(w)
    return Kp * (Tp * s + 1) / (T1 * s + 1) * (1 - s * tau / 2) / (1 + s * tau / 2)


def test_pd_1o_td_forms_with_a_lead_other_than_one_second():
    Kp, Tp, T1, tau = 2.5, 0.3, 0.4, 0.5
    A, B, B1, C = pd_1o_td_pade1(Kp, Tp, T1, tau)
    got = np.array([(C @ np.linalg.solve(1j * w * np.eye(2) - A, B + 1j * w * B1))[0, 0] for w in W])
    np.testing.assert_allclose(got, _pd_1o_pade1(W, Kp, Tp, T1, tau), rtol=1e-12)
    np.testing.assert_allclose(
        freq(*pd_1o_td_pade1_proper(Kp, Tp, T1, tau), W), _pd_1o_pade1(W, Kp, Tp, T1, tau), rtol=1e-12
    )


def test_strictly_proper_forms_have_a_1x1_zero_feedthrough():
    for D in (pd_2o(2.0, 0.5, 8.0, 0.6)[3], pd_2o_td_pade1(2.0, 0.5, 8.0, 0.6, 0.3)[3]):
        assert D.shape == (1, 1) and D[0, 0] == 0.0


@pytest.mark.parametrize(
    "call, message",
    [
        (lambda: pd_1o_td_pade1(math.inf, 1.0, 0.4, 0.5), "Kp must be a finite number, got inf"),
        (lambda: pd_1o_td_pade1(1.0, 0.0, 0.4, 0.5), "Tp must be a finite number > 0, got 0.0"),
        (lambda: pd_1o_td_pade1(1.0, 1.0, 0.0, 0.5), "T1 must be a finite number > 0, got 0.0"),
        (lambda: pd_1o_td_pade1(1.0, 1.0, 0.4, 0.0), "tau must be a finite number > 0, got 0.0"),
        (lambda: pd_2o(math.nan, 0.5, 8.0, 0.6), "Kp must be a finite number, got nan"),
        (lambda: pd_2o(2.0, 0.0, 8.0, 0.6), "Tp must be a finite number > 0, got 0.0"),
        (lambda: pd_2o(2.0, 0.5, 0.0, 0.6), "wn must be a finite number > 0, got 0.0"),
        (lambda: pd_2o(2.0, 0.5, 8.0, 0.0), "zeta must be a finite number > 0, got 0.0"),
        (lambda: pd_2o_td_pade1(2.0, 0.5, 8.0, 0.6, 0.0), "tau must be a finite number > 0, got 0.0"),
    ],
)
def test_bad_parameters_are_named(call, message):
    with pytest.raises(ConfigError, match="^" + re.escape(message) + "$"):
        call()
