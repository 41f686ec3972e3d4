"""The two executors of a RunPlan (Python reference, compiled) fly the same runs.

Every built-in combination runs on the compiled executor (``RunResult.engine`` says so, so
a silent fallback to Python fails these tests) and agrees with the Python executor to
1e-12 on every signal; the exact delay is checked against its closed form.
"""

import numpy as np
import pytest

from pilots.delays import delay_samples
from sim.engine.loop import COMPILED_AVAILABLE
from sim.engine.run import run
from sim.engine.spec import RunSpec
from sim.logs.recorder import McapRecorder
from sim.logs.run_log import load_run

pytestmark = pytest.mark.jsbsim


def test_the_compiled_executor_is_built():
    # `make test` installs the project, which compiles it; a silent fallback would hide a regression
    assert COMPILED_AVAILABLE


def same_runs(both_executors, spec, tmp_path, logged=False):
    """Both executors' runs of ``spec`` (signals within 1e-12: ``both_executors``), metrics equal."""
    compiled, python = both_executors(spec, tmp_path, logged=logged)
    assert compiled.metrics == python.metrics
    return compiled, python


PITCH_CASES = {
    "exact": ([], "exact", 20),
    "pade-1": ([], "pade:1", 20),
    "pade-200": ([], "pade:200", 4),
    "no delay": ([], "none", 20),
    "fractional exact delay": (["pilot.delay.tau=0.3037"], "exact", 10),
    "pilot divisor 3": (["pilot_divisor=3"], "exact", 10),
    "PIO divergence": (["pilot.params.Kp=0.09"], "exact", 30),
    "crash": (["trim_overrides.altitude_ft=300.0", "task.command.amplitude_deg=-10.0"], "exact", 30),
    "saturation": (["task.command.amplitude_deg=40.0"], "exact", 4),
}


@pytest.mark.parametrize("case", PITCH_CASES)
def test_pitch_runs_agree(both_executors, tmp_path, case):
    overrides, delay, duration = PITCH_CASES[case]
    compiled, _ = same_runs(
        both_executors,
        RunSpec.from_scenario("pitch_step", overrides, delay=delay, duration=duration),
        tmp_path,
    )
    expected = {"PIO divergence": "diverged", "crash": "crashed"}.get(case, "completed")
    assert compiled.status == expected, compiled.reason
    if case == "saturation":
        assert compiled.metrics["saturation_fraction"] > 0


PILOTS = {
    "P-TD": "{Kp=0.04}",
    "PD-TD": "{Kp=0.02, Tp=0.5}",
    "PD-1O-TD": "{Kp=0.02, Tp=0.5, T1=0.1}",
    "P-1O-TD": "{Kp=0.04, T1=0.1}",
    "PD-2O-TD": "{Kp=0.02, Tp=0.5, wn=15.0, zeta=0.7}",
    "crossover": '{Kp=0.04, element="rate"}',
    "crossover-gain": '{Kp=0.05, element="gain"}',
    "precision": "{Kp=0.03, TL=0.5, TI=0.2, TN=0.1, wn=15.0, zeta=0.7}",
}


@pytest.mark.parametrize("kind", PILOTS)
def test_every_pilot_kind_agrees_with_logged_states(both_executors, tmp_path, kind):
    overrides = [f'pilot.kind="{kind.split("-gain")[0]}"', f"pilot.params={PILOTS[kind]}"]
    spec = RunSpec.from_scenario("pitch_step", overrides, delay="exact", duration=3)
    compiled, _ = same_runs(both_executors, spec, tmp_path, logged=True)
    assert "pilot_state_37" in compiled.signals  # the ring buffer (38 samples) is logged, both ways


@pytest.mark.parametrize("scenario, delay", [("glide_path_c172p", None), ("glide_path_737", "pade:4")])
def test_glide_path_runs_agree_down_to_100_ft(both_executors, tmp_path, scenario, delay):
    compiled, _ = same_runs(both_executors, RunSpec.from_scenario(scenario, delay=delay), tmp_path)
    assert compiled.status == "completed" and "100 ft AGL" in compiled.reason, compiled.reason


def test_glide_path_below_decision_height_agrees(both_executors, tmp_path):
    lazy = ["task.outer_pilot.params.Kp=0.005", "task.outer_pilot.ki=0.0", "task.max_dev_below_dh_ft=5.0"]
    spec = RunSpec.from_scenario("glide_path_c172p", lazy, delay="pade:3")
    compiled, _ = same_runs(both_executors, spec, tmp_path)
    assert compiled.status == "crashed" and "below decision height" in compiled.reason


def test_turbulence_runs_agree_logged(both_executors, tmp_path):
    spec = RunSpec.from_scenario("pitch_sum_of_sines_turbulence", delay="pade:5", duration=8)
    compiled, _ = same_runs(both_executors, spec, tmp_path, logged=True)
    assert "pilot_state_4" in compiled.signals


# m = 36 samples at 120 Hz, fractions 0 and three where the weights (1 - f, f) differ
EXACT_DELAY_FRACTIONS = {0.0: 0.3, 0.1: 36.1 / 120, 0.3: 36.3 / 120, 0.77: 36.77 / 120}


@pytest.mark.parametrize("engine", ["auto", "python"])
@pytest.mark.parametrize("fraction", EXACT_DELAY_FRACTIONS)
def test_the_exact_delay_in_a_run_is_the_closed_form(tmp_path, engine, fraction):
    # P-TD with an exact delay: y_k = Kp [(1 - f) e_{k-m} + f e_{k-m-1}], e = command - theta
    tau = EXACT_DELAY_FRACTIONS[fraction]
    spec = RunSpec.from_scenario("pitch_step", [f"pilot.delay.tau={tau}"], delay="exact", duration=3)
    result = run(spec, tmp_path, McapRecorder(tmp_path / "run.mcap"), engine=engine)
    assert result.engine == {"auto": "compiled"}.get(engine, engine)
    m, f = delay_samples(tau, spec.dt)
    assert m == 36 and f == pytest.approx(fraction, abs=1e-9)
    gain = 0.04  # pitch_step's P-TD gain
    assert spec.config["pilot"]["params"]["Kp"] == gain
    e = gain * np.concatenate([np.zeros(m + 1), result.signals["error"]])
    n = result.signals["time"].size
    expected = (1.0 - f) * e[1 : n + 1] + f * e[:n]
    np.testing.assert_allclose(result.signals["pilot_output"], expected, rtol=0, atol=1e-15)
    assert np.max(np.abs(expected)) > 0.01
    if f:  # f and 1 - f swapped would be seen: the swapped output is far from the logged one
        swapped = f * e[1 : n + 1] + (1.0 - f) * e[:n]
        assert np.max(np.abs(swapped - result.signals["pilot_output"])) > 1e-6
    # the logged ring buffer is newest first: its first entry is this step's input
    np.testing.assert_array_equal(result.signals["pilot_state_0"], gain * result.signals["error"])


def test_a_user_pilot_class_runs_on_the_python_executor(tmp_path, gain_pilot):
    spec = RunSpec.from_scenario("pitch_step", gain_pilot, duration=2)
    user = run(spec, tmp_path)
    builtin = run(RunSpec.from_scenario("pitch_step", delay="none", duration=2), tmp_path)
    assert (user.engine, builtin.engine) == ("python", "compiled")
    np.testing.assert_array_equal(user.signals["theta"], builtin.signals["theta"])


@pytest.mark.parametrize("engine, name", [("auto", "compiled"), ("python", "python")])
def test_the_engine_is_in_the_log_metadata(tmp_path, engine, name):
    spec = RunSpec.from_scenario("pitch_step", delay="exact", duration=1)
    result = run(spec, tmp_path, McapRecorder(tmp_path / "run.mcap"), engine=engine)
    assert result.engine == name
    assert load_run(tmp_path / "run.mcap").metadata["engine"] == name


def test_engine_is_checked():
    with pytest.raises(ValueError, match="engine must be 'auto' or 'python', got 'c'"):
        run(RunSpec.from_scenario("pitch_step", duration=1), engine="c")


def test_pitl_run_json_names_the_engine(tmp_path, pitl):
    import json

    out = pitl("run", "pitch_step", "--duration", "1", "--out", tmp_path, "--json")
    assert out.returncode == 0, out.stderr
    assert json.loads(out.stdout)["engine"] == "compiled"
