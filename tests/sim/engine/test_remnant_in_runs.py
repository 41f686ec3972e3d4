"""The pilot remnant in a run: where it enters, what is logged, how a ratio is resolved.

The remnant is added to the pilot's output after the delay and before sign and clip; the
logged ``remnant`` column is :func:`pilots.remnant.remnant_sequence` held over a pilot
period; both executors agree; a ``ratio`` becomes ``sqrt(ratio) * RMS(pilot_output)`` of
the same run flown without remnant (flown here again, independently).
"""

import numpy as np
import pytest

from pilots.delays import delay_samples
from pilots.remnant import remnant_sequence
from sim.engine.run import run
from sim.engine.spec import RunSpec
from sim.logs.recorder import McapRecorder
from sim.logs.run_log import load_run

pytestmark = pytest.mark.jsbsim

GAIN = 0.04  # pitch_step's P-TD gain


def spec_with(remnant, *overrides, scenario="pitch_step", delay="exact", duration=3):
    return RunSpec.from_scenario(
        scenario, [f"pilot.remnant={remnant}", *overrides], delay=delay, duration=duration
    )


@pytest.mark.parametrize("tau", [0.3, 0.3037])
def test_the_remnant_is_added_after_the_delay(both_executors, tmp_path, tau):
    spec = spec_with("{rms=0.01, Tn=0.1}", f"pilot.delay.tau={tau}", "seed=5")
    result, _ = both_executors(spec, tmp_path, logged=True)
    m, f = delay_samples(tau, spec.dt)
    e = GAIN * np.concatenate([np.zeros(m + 1), result.signals["error"]])
    n = result.signals["time"].size
    delayed = (1.0 - f) * e[1 : n + 1] + f * e[:n]
    remnant = remnant_sequence(n, spec.dt, 0.1, 0.01, 5)
    np.testing.assert_array_equal(result.signals["remnant"], remnant)
    np.testing.assert_allclose(result.signals["pilot_output"], delayed + remnant, rtol=0, atol=1e-15)
    assert np.std(remnant) > 0.005
    # sign and clip come after: the elevator command is trim + sign * (delayed output + remnant)
    about_trim = result.signals["elevator_cmd"] - spec.aircraft.elevator_sign * result.signals["pilot_output"]
    assert np.ptp(about_trim) < 1e-15


def test_it_is_held_over_a_pilot_period_and_logged(both_executors, tmp_path):
    spec = spec_with("{rms=0.02, Tn=0.2}", "pilot_divisor=3", "seed=11")
    result, _ = both_executors(spec, tmp_path, logged=True)
    n = result.signals["time"].size
    held = np.repeat(remnant_sequence(3 * 40 + 1, spec.pilot_dt, 0.2, 0.02, 11), 3)[:n]
    np.testing.assert_array_equal(result.signals["remnant"], held)
    log = load_run(tmp_path / "compiled.mcap")
    np.testing.assert_array_equal(log.signals["remnant"], held)
    assert log.metadata["remnant_rms"] == repr(0.02) and log.metadata["remnant_Tn"] == repr(0.2)
    assert RunSpec.from_config(log.spec).config["pilot"]["remnant"] == {"rms": 0.02, "Tn": 0.2}


def test_a_glide_path_with_remnant_agrees(both_executors, tmp_path):
    spec = spec_with("{rms=0.005, Tn=0.1}", scenario="glide_path_c172p", delay="pade:4", duration=20)
    result, _ = both_executors(spec, tmp_path, logged=True)
    assert np.std(result.signals["remnant"]) > 0.002


def test_a_ratio_is_resolved_by_a_run_without_remnant(tmp_path):
    spec = spec_with("{ratio=0.2, Tn=0.1}", scenario="pitch_sum_of_sines", delay="pade:2", duration=10)
    result = run(spec, tmp_path, McapRecorder(tmp_path / "run.mcap"))
    plain = run(RunSpec.from_scenario("pitch_sum_of_sines", delay="pade:2", duration=10), tmp_path)
    assert "remnant" not in plain.signals
    rms = np.sqrt(0.2) * np.sqrt(np.mean(plain.signals["pilot_output"] ** 2))
    n = result.signals["time"].size
    np.testing.assert_allclose(
        result.signals["remnant"], remnant_sequence(n, spec.dt, 0.1, rms, 0), rtol=1e-13
    )
    assert float(load_run(tmp_path / "run.mcap").metadata["remnant_rms"]) == pytest.approx(rms, rel=1e-13)
    # the remnant changes the run, and the same spec flies the same bits again
    assert not np.array_equal(result.signals["theta"], plain.signals["theta"])
    again = run(spec, tmp_path, engine="python")
    np.testing.assert_array_equal(again.signals["pilot_output"], result.signals["pilot_output"])


def test_a_zero_ratio_is_no_remnant(tmp_path):
    zero = run(spec_with("{ratio=0.0}", duration=1), tmp_path)
    plain = run(RunSpec.from_scenario("pitch_step", duration=1), tmp_path)
    assert not np.any(zero.signals["remnant"])
    np.testing.assert_array_equal(zero.signals["pilot_output"], plain.signals["pilot_output"])


def test_the_seed_picks_the_remnant(tmp_path):
    one = run(spec_with("{rms=0.01}", "seed=1", duration=1), tmp_path)
    two = run(spec_with("{rms=0.01}", "seed=2", duration=1), tmp_path)
    assert not np.array_equal(one.signals["remnant"], two.signals["remnant"])


def test_a_user_pilot_class_gets_the_remnant_too(tmp_path, gain_pilot):
    user = run(spec_with("{rms=0.01}", *gain_pilot, duration=2), tmp_path)
    builtin = run(spec_with("{rms=0.01}", delay="none", duration=2), tmp_path)
    assert (user.engine, builtin.engine) == ("python", "compiled")
    np.testing.assert_array_equal(user.signals["pilot_output"], builtin.signals["pilot_output"])
    np.testing.assert_allclose(
        user.signals["pilot_output"],
        GAIN * user.signals["error"] + user.signals["remnant"],
        rtol=0,
        atol=1e-15,
    )


def test_no_remnant_no_column(tmp_path):
    result = run(
        RunSpec.from_scenario("pitch_step", duration=1), tmp_path, McapRecorder(tmp_path / "run.mcap")
    )
    assert "remnant" not in result.signals
    assert "remnant_rms" not in load_run(tmp_path / "run.mcap").metadata
