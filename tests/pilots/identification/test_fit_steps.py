"""The fit's steps against values worked out here: standard errors, the linear gain, the starts.

Truth: the covariance s²(JᵀJ)⁻¹ of a diagonal Jacobian, written out by hand; the least-squares
gain solved by ``numpy.linalg.lstsq`` on the stacked real and imaginary parts; describing
functions computed from the models' formulas in this file.
"""

from __future__ import annotations

import numpy as np
import pytest

from pilots.errors import ConfigError
from pilots.identification import FIT_BOUNDS, DescribingFunction, PilotModel, Window, fit, predict, vaf
from pilots.identification.fitting import SCREENED, _linear_gain, _starts, _stderr
from pilots.identification.model import START_RANGES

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


def test_the_linear_gain_does_not_depend_on_the_scale_of_the_weights():
    model = PilotModel.parse("P-1O-TD")
    others = {"T1": 0.4, "tau": 0.15}
    g = model.response(W, others | {"Kp": 1.0})
    weights = np.full(W.size, 0.01)  # Σ|w g|² well below 1
    assert _linear_gain(model, described(0.7 * g), weights, others) == pytest.approx(0.7, rel=1e-12)


def middle(name):
    a, b = START_RANGES[name]
    return float(np.sqrt(a * b))  # the middle of the range on a log scale


def test_the_first_candidate_start_is_the_middle_of_the_ranges_with_its_least_squares_gain():
    model = PilotModel.parse("P-1O-TD")
    truth = {"Kp": 0.7, "T1": middle("T1"), "tau": middle("tau")}
    df = described(model.response(W, truth))
    (start,) = _starts(model, df, np.ones(W.size), 1, 0)  # the middle has cost 0: the best
    np.testing.assert_allclose(start, [0.7, truth["T1"], truth["tau"]], rtol=1e-12)


def test_candidate_starts_are_clipped_to_the_bounds():
    model = PilotModel.parse("P-1O-TD")
    lo, hi = FIT_BOUNDS["Kp"]
    for kp, want in [(3 * hi, hi), (3 * lo, lo)]:
        df = described(model.response(W, {"Kp": kp, "T1": middle("T1"), "tau": middle("tau")}))
        starts = _starts(model, df, np.ones(W.size), 4, 0)
        assert all(s[0] == want for s in starts)  # every linear gain is beyond the bound


def test_the_starts_are_the_lowest_cost_candidates_in_order_and_depend_on_the_seed_only():
    # a truth far from the middle of the ranges: some of the 63 draws are nearer than the middle
    model = PilotModel.parse("P-1O-TD")
    df = described(model.response(W, {"Kp": 0.7, "T1": 2.5, "tau": 0.55}))
    weights = np.linspace(0.5, 2.0, W.size)

    def cost(x):
        return float(np.sum(np.abs(weights * (model.response(W, model.values(x)) - df.values)) ** 2))

    starts = _starts(model, df, weights, 4, 3)
    costs = [cost(x) for x in starts]
    assert costs == sorted(costs) and len(set(costs)) == 4
    the_middle = [_linear_gain(model, df, weights, {"T1": middle("T1"), "tau": middle("tau")})]
    assert costs[0] < cost(np.array([*the_middle, middle("T1"), middle("tau")]))
    for again in (_starts(model, df, weights, 4, 3), _starts(model, df, weights, 4, 3)):
        assert all(np.array_equal(a, b) for a, b in zip(starts, again, strict=True))
    other = _starts(model, df, weights, 4, 4)
    assert not all(np.array_equal(a, b) for a, b in zip(starts, other, strict=True))
    assert len(_starts(model, df, weights, SCREENED + 6, 3)) == SCREENED + 6  # more than screened


@pytest.mark.parametrize(
    "n_starts, shown",
    [(0, "n_starts must be an integer >= 1, got 0"), (1.5, "n_starts must be an integer >= 1, got 1.5")],
)
def test_a_fit_needs_a_whole_number_of_starts(n_starts, shown):
    model = PilotModel.parse("P-TD")
    df = described(model.response(W, {"Kp": 0.5, "tau": 0.2}))
    with pytest.raises(ConfigError) as caught:
        fit(df, model, n_starts=n_starts)
    assert str(caught.value) == shown


def test_a_fit_with_more_parameters_than_lines_is_refused_in_its_words():
    model = PilotModel.parse("P-1O-TD")
    df = described(model.response(W[:2], {"Kp": 0.5, "T1": 0.3, "tau": 0.2}))
    with pytest.raises(ConfigError) as caught:
        fit(df, model)
    assert str(caught.value) == (
        "model P-1O-TD has 3 free parameters (Kp, T1, tau) but the record has only 2 forcing lines; "
        "fix some (--fix NAME=VALUE) or add lines"
    )


def test_the_fit_cost_is_the_weighted_error_at_the_optimum():
    # J = ½ Σ w²|H(θ) − Ĥ|², w = (var + (1e-3 |Ĥ|)²)^(-1/2); a line without a remnant estimate (NaN)
    # is weighed by the floor alone
    model = PilotModel.parse("P-1O-TD")
    rng = np.random.default_rng(6)
    h = model.response(W, {"Kp": 0.7, "T1": 0.3, "tau": 0.2})
    h = h * (1 + 0.02 * (rng.standard_normal(W.size) + 1j * rng.standard_normal(W.size)))
    variance = (0.02 * np.abs(h)) ** 2
    variance[2] = np.nan
    result = fit(described(h, variance), model)
    w = 1 / np.sqrt(np.where(np.isnan(variance), 0.0, variance) + (1e-3 * np.abs(h)) ** 2)
    want = 0.5 * np.sum(w**2 * np.abs(result.response(W) - h) ** 2)
    assert result.cost == pytest.approx(want, rel=1e-9)
    assert want > 1.0  # the noise is seen: the cost is not the rounding of a perfect fit


def test_the_fit_stays_inside_the_bounds():
    # a pilot of gain 3e4, beyond the fit's 1e4: the fitted gain stops at the bound
    model = PilotModel.parse("P-TD")
    result = fit(described(model.response(W, {"Kp": 3e4, "tau": 0.2})), model)
    assert FIT_BOUNDS["Kp"][1] == 1e4
    assert result.params["Kp"] <= 1e4 and result.params["Kp"] == pytest.approx(1e4, rel=1e-9)
    assert result.params["tau"] == pytest.approx(0.2, abs=1e-4)


def test_the_default_seed_is_0():
    model = PilotModel.parse("P-1O-TD")
    rng = np.random.default_rng(6)
    h = model.response(W, {"Kp": 0.7, "T1": 0.3, "tau": 0.2}) + 0.01 * rng.standard_normal(W.size)
    df = described(h, np.full(W.size, 1e-4))
    default, zero = fit(df, model, n_starts=1), fit(df, model, n_starts=1, seed=0)
    assert default.params == zero.params and default.cost == zero.cost


def test_a_model_response_at_float32_frequencies_is_computed_in_double_precision():
    # the response of K e^{-jωτ}/(T1 jω + 1) at float32 ω, written out, to 1e-15
    model = PilotModel.parse("P-1O-TD")
    w = np.array([0.3, 1.7, 9.1], dtype=np.float32)
    w64 = w.astype(float)
    want = 0.7 * np.exp(-1j * w64 * 0.2) / (0.3j * w64 + 1)
    got = model.response(w, {"Kp": 0.7, "T1": 0.3, "tau": 0.2})
    np.testing.assert_allclose(got, want, rtol=1e-15)


def test_values_need_one_number_per_free_parameter():
    model = PilotModel.parse("P-TD")
    assert model.values([0.5, 0.2]) == {"Kp": 0.5, "tau": 0.2}
    with pytest.raises(ValueError):
        model.values([0.5])


def test_a_model_names_its_numeric_parameters_when_refusing_one_and_its_spec_has_no_delay():
    with pytest.raises(ConfigError) as caught:
        PilotModel.parse("crossover", free=["wnm"], fixed={"element": "rate"})
    assert str(caught.value) == "model crossover has no parameter 'wnm'; parameters: Kp, TI, Tf, tau"
    with pytest.raises(ConfigError) as caught:
        PilotModel.parse(3)  # type: ignore[arg-type]
    assert str(caught.value) == "--model must be a pilot kind name, got 3"
    spec = PilotModel.parse("P-1O-TD").spec({"Kp": 0.5, "T1": 0.3, "tau": 0.2})
    assert spec.delay.kind == "none" and dict(spec.params) == {"Kp": 0.5, "T1": 0.3}


def test_with_every_candidate_equally_good_the_first_start_is_the_middle():
    # no weight: every candidate costs 0, so they stay in draw order, and the gain is 1 (nothing
    # to solve for); the first is the middle of the ranges
    model = PilotModel.parse("P-1O-TD")
    df = described(model.response(W, {"Kp": 0.7, "T1": 2.5, "tau": 0.55}))
    starts = _starts(model, df, np.zeros(W.size), 3, 5)
    np.testing.assert_allclose(starts[0], [1.0, middle("T1"), middle("tau")], rtol=1e-12)
    assert not np.allclose(starts[1], starts[0])


def test_every_candidate_start_is_ranked_by_its_weighted_square_error():
    model = PilotModel.parse("P-1O-TD")
    df = described(model.response(W, {"Kp": 0.7, "T1": 2.5, "tau": 0.55}))
    weights = np.linspace(0.5, 2.0, W.size)
    every = _starts(model, df, weights, SCREENED, 3)
    costs = [
        float(np.sum(weights**2 * np.abs(model.response(W, model.values(x)) - df.values) ** 2)) for x in every
    ]
    assert costs == sorted(costs)


def test_the_standard_error_of_a_gain_alone_is_its_closed_form():
    # H = Kp e^{-jωτ} with τ fixed: the weighted residuals are linear in Kp, J = [w cos ωτ; -w sin ωτ],
    # JᵀJ = Σ w², so se(Kp) = sqrt(s²/Σ w²) with s² = max(2·cost/(2K - 1), 1/2); the variance
    # given is a fifth of the noise's, so the residual variance is the larger
    model = PilotModel.parse("P-TD", fixed={"tau": 0.2})
    assert model.free == ("Kp",)
    rng = np.random.default_rng(9)
    h = (
        0.5
        * np.exp(-1j * W * 0.2)
        * (1 + 0.05 * (rng.standard_normal(W.size) + 1j * rng.standard_normal(W.size)))
    )
    variance = (0.01 * np.abs(h)) ** 2
    result = fit(described(h, variance), model)
    w2 = 1 / (variance + (1e-3 * np.abs(h)) ** 2)
    s2 = max(2 * result.cost / (2 * W.size - 1), 0.5)
    assert s2 > 0.5
    assert result.stderr["Kp"] == pytest.approx(np.sqrt(s2 / np.sum(w2)), rel=1e-9)
