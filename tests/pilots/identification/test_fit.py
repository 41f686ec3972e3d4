"""Fitting pilot models to describing functions, and the time-domain check.

Truth: describing functions computed here from the models' formulas (python-control
transfer functions written in this file, the delay as e^{-jωτ}), noise of known size, and
python-control's own time response for the prediction.
"""

from __future__ import annotations

import re

import control
import numpy as np
import pytest

from pilots.errors import ConfigError
from pilots.identification import DescribingFunction, PilotModel, Window, fit, predict, vaf

W = 2 * np.pi / 40.0 * np.array([2, 5, 9, 15, 26, 41, 63, 97])  # 0.3 .. 15 rad/s


def nms(wn, zeta):
    return control.tf([wn**2], [1.0, 2 * zeta * wn, wn**2])


TRUTHS = {
    "P-TD": (control.tf([0.04], [1.0]), {"Kp": 0.04}),
    "P-1O-TD": (control.tf([2.0], [0.3, 1.0]), {"Kp": 2.0, "T1": 0.3}),
    "PD-1O-TD": (control.tf([0.02 * 0.5, 0.02], [0.1, 1.0]), {"Kp": 0.02, "Tp": 0.5, "T1": 0.1}),
    "PD-1O-TD+nms": (
        control.tf([0.02 * 0.5, 0.02], [0.1, 1.0]) * nms(12.0, 0.3),
        {"Kp": 0.02, "Tp": 0.5, "T1": 0.1, "wnm": 12.0, "zetanm": 0.3},
    ),
    "PD-2O-TD": (
        control.tf([0.5 * 64 * 0.8, 0.5 * 64], [1.0, 2 * 0.4 * 8, 64]),
        {"Kp": 0.5, "Tp": 0.8, "wn": 8.0, "zeta": 0.4},
    ),
}


def measured(system, tau, sigma=None, seed=0):
    h = np.array([complex(system(1j * w)) for w in W]) * np.exp(-1j * W * tau)
    variance = np.zeros(W.size) if sigma is None else (sigma * np.abs(h)) ** 2
    if sigma is not None:
        rng = np.random.default_rng(seed)
        h = h + np.sqrt(variance / 2) * (rng.standard_normal(W.size) + 1j * rng.standard_normal(W.size))
    return DescribingFunction(
        W, h, variance, np.ones(W.size), ("target",) * W.size, Window(0, 4000, 4000, 0.01), 1, variance
    )


@pytest.mark.parametrize("model", list(TRUTHS))
def test_fit_recovers_every_parameter(model):
    system, params = TRUTHS[model]
    df = measured(system, 0.27)
    result = fit(df, PilotModel.parse(model))
    assert set(result.model.free) == {*params, "tau"}
    for name, value in params.items():
        assert result.params[name] == pytest.approx(value, rel=1e-5), name
    assert result.params["tau"] == pytest.approx(0.27, abs=1e-6)


def test_parameters_with_defaults_stay_fixed_unless_free():
    system = control.tf([0.03 * 0.6, 0.03], [0.05, 1.0])  # PD-TD with Tf = 0.05, not the default 0.01
    df = measured(system, 0.2)
    fixed = fit(df, PilotModel.parse("PD-TD"))
    assert fixed.params["Tf"] == 0.01 and "Tf" not in fixed.stderr
    assert abs(fixed.params["tau"] - 0.2) > 1e-3  # the wrong Tf biases the fit
    free = fit(df, PilotModel.parse("PD-TD", free=["Tf"]))
    assert free.params["Tf"] == pytest.approx(0.05, rel=1e-5)
    assert free.params["tau"] == pytest.approx(0.2, abs=1e-6)
    held = fit(df, PilotModel.parse("PD-TD", fixed={"Tf": 0.05, "tau": 0.2}))
    assert held.model.free == ("Kp", "Tp") and held.params["Tp"] == pytest.approx(0.6, rel=1e-6)


def test_crossover_needs_its_element_and_fits_with_it():
    system = control.tf([1.5, 0.0], [0.01, 1.0])  # acceleration: Kp s/(1 + Tf s)
    df = measured(system, 0.3)
    with pytest.raises(ConfigError, match="element"):
        PilotModel.parse("crossover")
    result = fit(df, PilotModel.parse("crossover", fixed={"element": "acceleration"}))
    assert result.params["Kp"] == pytest.approx(1.5, rel=1e-6)
    assert result.params["tau"] == pytest.approx(0.3, abs=1e-6)


@pytest.mark.parametrize(
    "model, name, value, shown",
    [
        ("P-TD", "tau", float("inf"), "[0, 2]"),
        ("P-TD", "tau", float("nan"), "[0, 2]"),
        ("P-TD", "tau", -0.1, "[0, 2]"),
        ("P-TD", "tau", "0.2", "real number"),
        ("P-TD+nms", "wnm", 1e400, "[1, 100]"),
        ("P-TD+nms", "zetanm", 0.0, "[0.01, 2]"),
    ],
)
def test_a_fixed_delay_or_neuromuscular_value_is_checked(model, name, value, shown):
    """The delay and the neuromuscular mode are not the equaliser's: their fixed values are
    checked against the fit's bounds (a fixed τ = inf reached the optimiser as non-finite residuals)."""
    with pytest.raises(ConfigError, match=f"model {re.escape(model)} parameter {name}.*{re.escape(shown)}"):
        PilotModel.parse(model, fixed={name: value})
    assert PilotModel.parse(model, fixed={name: 1.0}).fixed[name] == 1.0


def test_standard_errors_cover_the_truth():
    """Noise of 3 % on every line: the 2σ interval holds the truth in about 95 % of fits."""
    system, params = TRUTHS["P-1O-TD"]
    inside = {"Kp": 0, "T1": 0, "tau": 0}
    trials = 60
    for seed in range(trials):
        result = fit(measured(system, 0.3, sigma=0.03, seed=seed), PilotModel.parse("P-1O-TD"), n_starts=1)
        truth = params | {"tau": 0.3}
        for name in inside:
            inside[name] += abs(result.params[name] - truth[name]) <= 2 * result.stderr[name]
    for name, count in inside.items():
        assert count >= 0.85 * trials, (name, count)


def test_bad_models_are_refused():
    df = measured(*TRUTHS["P-TD"][:1], 0.3)
    with pytest.raises(ConfigError, match="must be a pilot kind"):
        PilotModel.parse("PID")
    with pytest.raises(ConfigError, match="has no parameter 'wnm'"):
        PilotModel.parse("P-TD", free=["wnm"])
    small = DescribingFunction(
        W[:3],
        df.values[:3],
        df.variance[:3],
        df.coherence[:3],
        ("target",) * 3,
        df.window,
        1,
        df.variance[:3],
    )
    with pytest.raises(ConfigError, match=r"6 free parameters .* only 3 forcing lines"):
        fit(small, PilotModel.parse("PD-1O-TD+nms"))


def test_prediction_matches_python_control_and_gives_the_vaf():
    system, params = TRUTHS["PD-1O-TD+nms"]
    t = np.arange(6000) * 0.01
    e = np.sin(0.7 * t) + 0.5 * np.sin(3.1 * t + 1.0)
    delayed = np.where(t >= 0.3, np.interp(t - 0.3, t, e), 0.0)  # 0.3 s = 30 samples
    reference = control.forced_response(system, t, delayed).outputs
    model = PilotModel.parse("PD-1O-TD+nms")
    u = predict(model, params | {"tau": 0.3}, t, e)
    np.testing.assert_allclose(u, reference, atol=2e-6 * np.max(np.abs(reference)))
    assert vaf(reference, u) > 99.999
    assert vaf(reference, np.zeros_like(u)) == pytest.approx(0.0, abs=1e-12)
    assert vaf(reference, 0.5 * reference) == pytest.approx(75.0)
