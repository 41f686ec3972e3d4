"""Closed-loop runs with real JSBSim: tracking, Padé convergence, PIO, glide path, determinism."""

import textwrap

import numpy as np
import pytest

import aircraft as catalogue
from pilots.errors import ConfigError, RunError
from sim.engine.metrics import deviation
from sim.engine.run import run
from sim.engine.spec import RunSpec

pytestmark = pytest.mark.jsbsim


@pytest.mark.parametrize("name", [n for n in catalogue.names() if n != "c172x"])
def test_pitch_step_meets_the_aircraft_targets(name, tmp_path):
    result = run(RunSpec.from_scenario("pitch_step", aircraft=name), tmp_path)
    targets = catalogue.load(name).targets
    m = result.metrics
    assert result.status == "completed", result.reason
    assert m["overshoot_pct"] <= targets["max_overshoot_pct"]
    assert m["settling_time_s"] is not None and m["settling_time_s"] <= targets["max_settling_time_s"]
    assert m["final_value_deg"] > 0.5  # it moved towards the 2 deg command
    assert not m["pio"]["detected"]


def test_deviation_from_exact_shrinks_with_pade_order(tmp_path):
    spec = RunSpec.from_scenario("pitch_step")
    exact = run(spec, tmp_path)
    devs = [
        deviation(run(RunSpec.from_scenario("pitch_step", delay=f"pade:{n}"), tmp_path), exact)[
            "max_abs_dtheta_deg"
        ]
        for n in (1, 2, 4, 8)
    ]
    assert devs[0] > devs[1] > devs[2] > devs[3] > 0
    assert devs[3] < 0.01


def test_gain_above_critical_ends_in_pio_or_divergence(tmp_path):
    # c172p critical gain with tau = 0.3 s is ~0.07/deg; 0.09 is well above it
    result = run(RunSpec.from_scenario("pitch_step", ["pilot.params.Kp=0.09"], duration=30), tmp_path)
    assert result.status == "diverged" and "envelope exceeded" in result.reason, result.reason
    assert result.metrics["pio"]["detected"]
    assert 0.9 < result.metrics["pio"]["period_s"] < 1.7


def test_gain_below_critical_has_no_pio(tmp_path):
    result = run(RunSpec.from_scenario("pitch_step", ["pilot.params.Kp=0.05"], duration=30), tmp_path)
    assert result.status == "completed" and not result.metrics["pio"]["detected"]


def test_glide_path_c172p_stays_on_the_beam(tmp_path):
    result = run(RunSpec.from_scenario("glide_path_c172p"), tmp_path)
    assert result.status == "completed", result.reason
    assert "100 ft AGL" in result.reason
    m = result.metrics
    assert m["glide_dev_max_abs_ft_1000_200"] <= 15.0
    assert set(m["glide_dev_ft_at_agl"]) == {"1000", "500", "200", "100"}
    assert m["airspeed_error_max_kt"] < 10
    s = result.signals
    assert s["gs_dev_ft"][0] == pytest.approx(100.0, abs=1.0)  # starts 100 ft above the beam
    assert s["agl"][0] == pytest.approx(5 * 6076.1 * np.tan(np.radians(3)) + 100 + 22, abs=5)


def test_runs_are_bit_identical(tmp_path):
    spec = RunSpec.from_scenario("pitch_sum_of_sines", delay="pade:6", duration=10)
    a, b = run(spec, tmp_path / "a"), run(spec, tmp_path / "b")
    for name in a.signals:
        np.testing.assert_array_equal(a.signals[name], b.signals[name])
    assert a.spec.run_id == b.spec.run_id


def test_pilot_at_a_multiple_of_the_jsbsim_rate(tmp_path):
    result = run(RunSpec.from_scenario("pitch_step", ["pilot_divisor=4"], duration=5), tmp_path)
    out = result.signals["pilot_output"]
    assert result.status == "completed"
    # the output changes only every 4th frame
    changes = np.nonzero(np.diff(out))[0] + 1
    assert changes.size > 10 and np.all(changes % 4 == 0)


def test_saturation_is_counted(tmp_path):
    result = run(
        RunSpec.from_scenario("pitch_step", ["task.command.amplitude_deg=40.0"], duration=3), tmp_path
    )
    assert result.metrics["saturation_fraction"] > 0
    assert np.max(np.abs(result.signals["elevator_cmd"])) <= 1.0


def test_a_user_pilot_class_flies(tmp_path, user_module):
    user_module(
        "my_pilots",
        textwrap.dedent("""
        class DelayedGain:
            def __init__(self, dt, gain, delay_steps):
                self.dt, self.gain, self.n = dt, gain, int(delay_steps)
                self.reset()
            def reset(self):
                self.buffer = [0.0] * self.n
            def step(self, error):
                self.buffer.append(self.gain * error)
                return self.buffer.pop(0)
    """),
    )
    spec = RunSpec.from_scenario(
        "pitch_step", ['pilot.kind="my_pilots:DelayedGain"', "pilot.params={gain=0.04, delay_steps=36}"]
    )
    custom = run(spec, tmp_path)
    builtin = run(RunSpec.from_scenario("pitch_step"), tmp_path)
    assert custom.status == "completed"
    # a 36-sample delayed gain is exactly the built-in P-TD with the exact 0.3 s delay
    np.testing.assert_allclose(custom.signals["theta"], builtin.signals["theta"], atol=1e-9)


def test_pio_detector_separates_decaying_from_sustained_oscillation(tmp_path):
    # around the c172p critical gain (~0.067-0.070/deg nonlinear): 0.9x decays, 1.0x grows
    decaying = run(RunSpec.from_scenario("pitch_step", ["pilot.params.Kp=0.0626"], duration=30), tmp_path)
    growing = run(RunSpec.from_scenario("pitch_step", ["pilot.params.Kp=0.0695"], duration=30), tmp_path)
    assert not decaying.metrics["pio"]["detected"]
    assert decaying.metrics["pio"]["growth_rate_per_s"] < -0.05
    assert growing.metrics["pio"]["detected"]
    assert growing.metrics["pio"]["growth_rate_per_s"] > 0


def test_turbulence_is_seeded(tmp_path):
    def fly(seed):
        spec = RunSpec.from_scenario("pitch_sum_of_sines_turbulence", [f"seed={seed}"], duration=10)
        return run(spec, tmp_path)

    a, b, c = fly(1), fly(1), fly(2)
    calm = run(RunSpec.from_scenario("pitch_sum_of_sines", duration=10), tmp_path)
    assert a.status == "completed"
    np.testing.assert_array_equal(a.signals["theta"], b.signals["theta"])
    assert np.max(np.abs(a.signals["theta"] - c.signals["theta"])) > 0.05
    assert np.max(np.abs(a.signals["theta"] - calm.signals["theta"])) > 0.05


def test_flying_into_the_ground_is_a_crash(tmp_path):
    # a 10 deg dive from 300 ft: the gear touches with the CG still ~4 ft above ground
    dive = ["trim_overrides.altitude_ft=300.0", "task.command.amplitude_deg=-10.0"]
    result = run(RunSpec.from_scenario("pitch_step", dive, duration=60), tmp_path)
    assert result.status == "crashed", result.reason
    assert "hard ground contact" in result.reason and result.t_end < 30


def test_below_decision_height_off_the_beam_is_a_crash(tmp_path):
    lazy = ["task.outer_pilot.params.Kp=0.005", "task.outer_pilot.ki=0.0", "task.max_dev_below_dh_ft=5.0"]
    result = run(RunSpec.from_scenario("glide_path_c172p", lazy), tmp_path)
    assert result.status == "crashed", result.reason
    assert "below decision height" in result.reason
    assert result.signals["agl"][-1] < 200


BAD_PILOTS = textwrap.dedent("""
    import numpy as np

    class Bad:
        '''A gain that misbehaves from its call number ``after`` on (0-based: the step index).'''
        def __init__(self, dt, after, how):
            self.after, self.how = int(after), how
            self.reset()
        def reset(self):
            self.k = 0
        def step(self, error):
            self.k += 1
            if self.k <= self.after:
                return 0.04 * error
            if self.how == "raise":
                raise ZeroDivisionError("the pilot fainted")
            return {"nan": float("nan"), "inf": float("-inf"), "array": np.array([0.1, 0.2]),
                    "text": "up", "none": None}[self.how]
""")


@pytest.fixture
def bad_pilots(user_module, tmp_path):
    user_module("bad_pilots", BAD_PILOTS)
    return tmp_path


@pytest.mark.parametrize(
    "how, shown",
    [
        ("raise", "ZeroDivisionError: the pilot fainted"),
        ("nan", "returned nan"),
        ("inf", "returned -inf"),
        ("array", "returned an array of shape (2,)"),
        ("text", "returned 'up' (str)"),
        ("none", "returned None (NoneType)"),
    ],
)
def test_a_user_pilot_that_raises_or_returns_garbage_ends_the_run_as_error(bad_pilots, how, shown):
    from sim.logs.recorder import run_logged
    from sim.logs.run_log import load_run

    spec = RunSpec.from_scenario(
        "pitch_step", ['pilot.kind="bad_pilots:Bad"', f'pilot.params={{after=120, how="{how}"}}'], duration=5
    )
    result = run_logged(spec, bad_pilots / "logs", output_dir=bad_pilots)
    assert result.status == "error" and shown in result.reason, result.reason
    # the step with index 120 (t = 1 s) failed: the rows before it are the run
    assert result.t_end == pytest.approx(119 * spec.dt, abs=1e-12)
    assert result.signals["time"].size == 120
    assert isinstance(result.error, ZeroDivisionError if how == "raise" else RunError)
    log = load_run(result.log_path)
    assert log.complete and log.status == "error" and log.reason == result.reason.split(" at t = ")[0]
    assert log.signals["time"].size == 120


def test_a_built_in_pilot_gain_is_refused_up_front_or_ends_through_the_envelope(tmp_path):
    # a gain that would overflow the pilot's output is outside the stated range: refused
    # before anything is flown, naming the key and the value
    with pytest.raises(ConfigError, match=r"Kp must be a number in \[-10000, 10000\], got 1e\+308"):
        RunSpec.from_scenario("pitch_step", ["pilot.params.Kp=1e308"], delay="pade:2", duration=5)
    # the largest allowed gain drives the loop out of its envelope: both engines end the
    # run the same way, through the checks (not as a pilot error), with finite rows
    spec = RunSpec.from_scenario("pitch_step", ["pilot.params.Kp=1e4"], delay="pade:2", duration=5)
    compiled, python = run(spec, tmp_path), run(spec, tmp_path, engine="python")
    assert (compiled.engine, python.engine) == ("compiled", "python")
    for result in (compiled, python):
        assert result.status in ("diverged", "crashed"), (result.status, result.reason)
    assert (compiled.status, compiled.reason) == (python.status, python.reason)
    assert 0 < compiled.t_end == python.t_end < 5
    np.testing.assert_array_equal(compiled.signals["theta"], python.signals["theta"])
    assert np.all(np.isfinite(compiled.signals["pilot_output"]))


@pytest.mark.filterwarnings("ignore:overflow:RuntimeWarning")
def test_a_built_in_pilot_gone_infinite_is_an_error_in_both_engines(tmp_path, monkeypatch):
    # no valid gain overflows (Kp is at most 1e4): give the plan's pilot block a gain of 1e308
    import dataclasses

    import sim.engine.run as run_module
    from sim.engine.plan import LinearStage

    def huge_gain(*args, **kwargs):
        plan = make_plan(*args, **kwargs)
        pitch = plan.pitch
        stage = pitch.chain[0]
        matrix = stage.matrix.copy()
        matrix[-1, -1] = 1e308
        chain = (LinearStage(matrix, stage.x0), *pitch.chain[1:])
        return dataclasses.replace(plan, channels=(dataclasses.replace(pitch, chain=chain),))

    make_plan = run_module.plan
    monkeypatch.setattr(run_module, "plan", huge_gain)
    spec = RunSpec.from_scenario("pitch_step", delay="pade:2", duration=5)
    compiled, python = run(spec, tmp_path), run(spec, tmp_path, engine="python")
    assert (compiled.engine, python.engine) == ("compiled", "python")
    for result in (compiled, python):
        assert result.status == "error" and "pilot 'P-TD' returned -inf" in result.reason, result.reason
    assert 0 < compiled.t_end == python.t_end < 5
    np.testing.assert_array_equal(compiled.signals["theta"], python.signals["theta"])
    assert np.all(np.isfinite(compiled.signals["pilot_output"]))
