"""sim.studies.linear with real JSBSim: modes, sign, linear vs nonlinear step, predicted vs flown PIO."""

import itertools
import math

import numpy as np
import pytest

from pilots.analysis import analyze
from sim.engine.run import run
from sim.engine.spec import RunSpec
from sim.studies.linear import fly_linear, linearise

pytestmark = pytest.mark.jsbsim


@pytest.fixture(scope="module")
def c172p(tmp_path_factory):
    spec = RunSpec.from_scenario("pitch_step")
    return spec, linearise(spec, tmp_path_factory.mktemp("lin"))


@pytest.fixture(scope="module")
def prediction(c172p):
    spec, model = c172p
    return analyze(spec.pilot_spec(), model.loop_plant(), orders=[8])


def growth_rate(signals, after=5.0):
    """Slope (1/s) of log |peak| of the tracking error between zero crossings: < 0 decays."""
    t, e = signals["time"], signals["theta"] - signals["command"]
    keep = t > after
    t, x = t[keep], e[keep] - np.mean(e[keep])
    c = np.nonzero(np.diff(np.signbit(x)))[0]
    peaks = np.array([np.max(np.abs(x[a : b + 1])) for a, b in itertools.pairwise(c)])
    times = np.array([t[a + np.argmax(np.abs(x[a : b + 1]))] for a, b in itertools.pairwise(c)])
    return float(np.polyfit(times, np.log(peaks), 1)[0])


def test_modes_match_the_known_c172p_values(c172p):
    _, model = c172p
    assert model.state_names == ("Vt", "Alpha", "Theta", "Q", "Rpm0", "Alt")
    poles = model.poles
    short = poles[np.argmax(np.abs(poles.imag))]
    phugoid = poles[np.argmin(np.where(np.abs(poles.imag) > 0, np.abs(poles), np.inf))]
    assert short.real == pytest.approx(-4.33, abs=0.05) and abs(short.imag) == pytest.approx(5.53, abs=0.05)
    assert phugoid.real == pytest.approx(-0.028, abs=0.003) and abs(phugoid.imag) == pytest.approx(
        0.245, abs=0.005
    )


def test_sign_positive_elevator_pitches_the_nose_down(c172p):
    _, model = c172p
    assert model.elevator_sign == -1.0
    w = 1.0  # well inside the pitch-attitude band: phase ~ -90° for θ/δe = K/s-like with K < 0
    g = (model.C @ np.linalg.solve(1j * w * np.eye(model.A.shape[0]) - model.A, model.B))[0, 0]
    assert g.imag > 0  # -|K|/(jw) has a positive imaginary part
    yc = model.loop_plant()
    assert (yc.C @ np.linalg.solve(1j * w * np.eye(yc.nstates) - yc.A, yc.B))[0, 0].imag < 0


def test_small_step_from_the_linear_model_matches_jsbsim(c172p, tmp_path):
    amplitude = 0.5
    spec = RunSpec.from_scenario("pitch_step", [f"task.command.amplitude_deg={amplitude}"], duration=10)
    lin = fly_linear(c172p[1], spec)
    flown = run(spec, tmp_path)
    assert flown.status == lin.status == "completed" and lin.engine == "compiled"
    linear = lin.signals
    n = min(linear["time"].size, flown.signals["time"].size)
    dtheta = (
        flown.signals["theta"][:n] - flown.signals["theta"][0] - (linear["theta"][:n] - linear["theta"][0])
    )
    rms = float(np.sqrt(np.mean(dtheta**2)))
    assert rms < 0.01 * amplitude, rms  # measured: 0.9 % of the step
    assert np.max(linear["theta"] - linear["theta"][0]) > 0.9 * amplitude


def test_a_saturating_linear_run_clips_the_elevator_in_both_executors(c172p):
    _, model = c172p
    spec = RunSpec.from_scenario("pitch_step", ["task.command.amplitude_deg=40.0"], duration=3)
    compiled, python = fly_linear(model, spec), fly_linear(model, spec, engine="python")
    assert (compiled.engine, python.engine) == ("compiled", "python")
    for name, values in compiled.signals.items():
        np.testing.assert_allclose(python.signals[name], values, rtol=0, atol=1e-12, err_msg=name)
    s = compiled.signals
    # the pilot asks for more than full travel; the elevator command (trim + change) stops at ±1
    assert np.max(np.abs(model.elevator_trim + model.elevator_sign * s["pilot_output"])) > 1.2
    assert np.max(np.abs(s["elevator_cmd"])) == pytest.approx(1.0, abs=1e-12)
    assert np.all(np.abs(s["elevator_cmd"]) <= 1.0 + 1e-12) and s["saturated"].any()


def test_discrete_linear_loop_goes_unstable_at_the_predicted_gain(c172p, prediction):
    _, model = c172p
    kc = prediction.exact.critical_gain
    rates = [
        growth_rate(
            fly_linear(
                model, RunSpec.from_scenario("pitch_step", [f"pilot.params.Kp={f * kc}"], duration=30)
            ).signals
        )
        for f in (0.97, 1.03)
    ]
    assert rates[0] < 0 < rates[1]


def test_predicted_critical_gain_brackets_the_nonlinear_pio(prediction, tmp_path):
    kc = prediction.exact.critical_gain
    assert 0.06 < kc < 0.08  # measured by flying: ~0.07/deg
    assert prediction.orders[8].margins.critical_gain == pytest.approx(kc, rel=1e-6)
    below = run(RunSpec.from_scenario("pitch_step", [f"pilot.params.Kp={0.9 * kc}"], duration=30), tmp_path)
    above = run(RunSpec.from_scenario("pitch_step", [f"pilot.params.Kp={1.1 * kc}"], duration=30), tmp_path)
    assert below.status == "completed" and not below.metrics["pio"]["detected"]
    assert growth_rate(below.signals) < 0
    assert above.status == "diverged" and "envelope exceeded" in above.reason, above.reason
    assert above.metrics["pio"]["detected"]
    assert growth_rate(above.signals) > 0
    period = 2 * math.pi / prediction.exact.pio_freq_rad_s
    assert above.metrics["pio"]["period_s"] == pytest.approx(period, rel=0.1)


def test_a_remnant_ratio_on_the_linear_loop_is_that_of_the_jsbsim_run(tmp_path):
    """A ``[pilot.remnant]`` ratio scales the remnant to the JSBSim run's pilot output, as run() does.

    The same linear run with the ratio, and with the RMS that an ordinary JSBSim run without
    remnant gives (sqrt(ratio) * RMS(pilot_output), computed here), flies the same samples.
    """
    remnant = ["pilot.remnant.Tn=0.1"]
    spec = RunSpec.from_scenario("pitch_sum_of_sines", ["pilot.remnant.ratio=0.2", *remnant], duration=5)
    reference = run(RunSpec.from_scenario("pitch_sum_of_sines", duration=5), tmp_path / "ref")
    rms = math.sqrt(0.2) * float(np.sqrt(np.mean(np.square(reference.signals["pilot_output"]))))
    given = RunSpec.from_scenario("pitch_sum_of_sines", [f"pilot.remnant.rms={rms!r}", *remnant], duration=5)
    model = linearise(spec, tmp_path / "lin")
    with_ratio, with_rms = fly_linear(model, spec), fly_linear(model, given)
    assert with_ratio.status == with_rms.status == "completed"
    assert np.any(with_ratio.signals["remnant"] != 0)
    for name, values in with_rms.signals.items():
        np.testing.assert_allclose(with_ratio.signals[name], values, rtol=1e-12, atol=1e-15, err_msg=name)
