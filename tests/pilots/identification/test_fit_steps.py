"""The fit's steps against values worked out here: standard errors, the linear gain, the starts.

Truth: the covariance s²(JᵀJ)⁻¹ of a diagonal Jacobian, written out by hand; the least-squares
gain solved by ``numpy.linalg.lstsq`` on the stacked real and imaginary parts; describing
functions computed from the models' formulas in this file.
"""

from __future__ import annotations

import numpy as np
import pytest

from pilots.identification import DescribingFunction, PilotModel, Window, predict, vaf
from pilots.identification.fitting import _linear_gain, _stderr

W = 2 * np.pi / 40.0 * np.array([2, 5, 9, 15, 26])
JAC = np.array([[2.0, 0.0], [0.0, 4.0], [0.0, 0.0], [0.0, 0.0]])  # JᵀJ = diag(4, 16)


def described(values, variance=None):
    values = np.asarray(values, dtype=complex)
    variance = np.zeros(values.size) if variance is None else np.asarray(variance, dtype=float)
    n = values.size
    return DescribingFunction(
        W[:n], values, variance, np.ones(n), ("target",) * n, Window(0, 4000, 4000, 0.01), 1, variance
    )


@pytest.mark.parametrize(
    "cost, n_residuals, s2",
    [
        (3.0, 4, 3.0),  # 2·3/(4 - 2): the residual variance
        (0.1, 4, 0.5),  # 0.1 is below the remnant's 1/2: the floor
        (0.5, 4, 0.5),  # the tie: both 1/2
        (0.6, 4, 0.6),
        (3.0, 3, 6.0),  # one degree of freedom
        (3.0, 2, 6.0),  # none: counted as one
        (3.0, 1, 6.0),
    ],
)
def test_standard_errors_are_the_square_roots_of_the_scaled_inverse_normal_matrix(cost, n_residuals, s2):
    np.testing.assert_allclose(
        _stderr(JAC, cost, n_residuals), [np.sqrt(s2 / 4), np.sqrt(s2 / 16)], rtol=1e-14, atol=0
    )


def test_a_parameter_the_residuals_do_not_see_has_a_standard_error_of_zero():
    jac = np.array([[2.0, 0.0], [0.0, 0.0], [0.0, 0.0]])  # the second column is zero: pinv, not inv
    np.testing.assert_allclose(
        _stderr(jac, 2.0, 3), [np.sqrt(4.0 / 4), 0.0], rtol=1e-14, atol=0
    )  # s² = 2·2/1


def test_the_linear_gain_is_the_real_least_squares_gain():
    model = PilotModel.parse("P-1O-TD")
    others = {"T1": 0.4, "tau": 0.15}
    g = model.response(W, others | {"Kp": 1.0})
    weights = np.array([1.0, 2.0, 0.5, 3.0, 1.5])
    rng = np.random.default_rng(4)
    h = 0.7 * g + 0.05 * (rng.standard_normal(W.size) + 1j * rng.standard_normal(W.size))
    # the real Kp minimising Σ w²|Kp·g − h|²: lstsq on the real and imaginary parts, stacked
    a = np.concatenate([(weights * g).real, (weights * g).imag])[:, None]
    b = np.concatenate([(weights * h).real, (weights * h).imag])
    want = np.linalg.lstsq(a, b, rcond=None)[0][0]
    assert _linear_gain(model, described(h), weights, others) == pytest.approx(want, rel=1e-12)
    assert _linear_gain(model, described(0.7 * g), weights, others) == pytest.approx(0.7, rel=1e-12)
    assert _linear_gain(model, described(-0.7 * g), weights, others) == pytest.approx(-0.7, rel=1e-12)
    assert _linear_gain(model, described(h), np.zeros(W.size), others) == 1.0  # nothing weighed: 1


def test_a_prediction_from_float32_samples_is_computed_in_double_precision():
    # u(t) = Kp e(t - τ) for e = 2t: on float32 sample times, computed in double precision, it
    # is the closed form at those times to 1e-15; in single precision t - τ is off by ~1e-8
    t = np.arange(0.0, 3.0, 0.01).astype(np.float32)
    u = predict(PilotModel.parse("P-TD"), {"Kp": 0.04, "tau": 0.3}, t, 2.0 * t)
    t64 = t.astype(float)
    want = np.where(t64 >= 0.3, 0.04 * 2.0 * (t64 - 0.3), 0.0)
    np.testing.assert_allclose(u, want, rtol=0, atol=1e-15)


def test_the_vaf_of_float32_samples_is_computed_in_double_precision():
    # u alternates between a and b (float32 values near 1): var(u) = ((a - b)/2)²; the residual
    # alternates by a quarter of the swing, var (a - b)²/16: VAF 75 %. In single precision the mean
    # (a + b)/2 rounds by ~1e-8, and var(u) by ~1e-8 of itself: VAF 74.9999996
    u = np.array([1.0003, 0.9998] * 4, dtype=np.float32)
    a, b = float(u[0]), float(u[1])
    residual = (a - b) / 4 * np.array([1.0, -1.0] * 4)
    assert vaf(u, u.astype(float) - residual) == pytest.approx(75.0, rel=1e-12)
