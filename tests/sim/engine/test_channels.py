"""A pilot is a tuple of channels in the run plan: every shipped scenario on both executors,
bit for bit; the glide path as a channel graph; the roll channel of ``roll_step``.

The "same logs as before channels" proof cannot reach the old code from a test: it was made
once, against the commit before the channel plan (see the report of issue 25, deliverable 1),
and is kept here as what can be checked now: both executors give the same bits, the pitch-only
and glide-path column sets are the ones old logs have, and each channel's output is its
closed form (gain times the error delayed by the exact number of samples).
"""

import numpy as np
import pytest

import scenarios
from pilots.delays import delay_samples
from pilots.errors import ConfigError
from sim.engine.plan import GLIDE_PATH_CHANNEL, LOG_NONE, LOG_PITCH, PITCH_CHANNEL
from sim.engine.run import run
from sim.engine.spec import RunSpec

# The logged columns of a pitch or glide-path run without remnant, as logs had them before
# channels (written out here, not read from the plan), then pilot_state_<i>.
OLD_COLUMNS = (
    "time command tracked error pilot_output elevator_cmd elevator_pos theta q alpha airspeed altitude "
    "agl hdot phi psi lat lon throttle gs_dev_ft gs_dev_deg saturated"
).split()


def exact(both_executors, spec, tmp_path, logged=True):
    """Both executors' runs: every signal the same bits (NaN where NaN), metrics equal."""
    compiled, python = both_executors(spec, tmp_path, logged=logged, atol=0.0)
    for name, values in compiled.signals.items():
        assert values.tobytes() == python.signals[name].tobytes(), name
    assert compiled.metrics == python.metrics
    return compiled, python


def delayed(signal, tau, dt, gain):
    """``gain * signal`` through an exact delay of ``tau`` from rest (f = 0 cases only)."""
    m, f = delay_samples(tau, dt)
    assert f == 0.0
    return gain * np.concatenate([np.zeros(m), signal])[: signal.size]


@pytest.mark.jsbsim
@pytest.mark.parametrize("name", scenarios.names())
def test_every_shipped_scenario_is_bit_identical_on_both_executors(both_executors, tmp_path, name):
    spec = RunSpec.from_scenario(name, duration=6.0)
    compiled, _ = exact(both_executors, spec, tmp_path)
    assert compiled.status == "completed", compiled.reason
    extra = spec.config["task"].get("channels") or {}
    columns = [
        c for c in compiled.signals if not c.startswith(tuple(f"{ch}_state_" for ch in ("pilot", *extra)))
    ]
    assert columns[: len(OLD_COLUMNS)] == OLD_COLUMNS
    beams = ["loc_dev_deg", "loc_dots", "gs_dots"] if spec.config["task"].get("localizer") else []
    assert columns[len(OLD_COLUMNS) :] == beams + [
        f"{ch}_{what}"
        for ch, cfg in extra.items()
        for what in (
            "command",
            "error",
            "pilot_output",
            f"{cfg['effector']}_change" if cfg.get("effector") else "output",
        )
    ]
    # the pitch channel's output is its gain times its error, delayed (the scenarios' delays are whole samples)
    pilot = spec.config["pilot"]
    if pilot["kind"] == "P-TD" and pilot["delay"]["kind"] == "exact":
        s = compiled.signals
        expect = delayed(s["error"], pilot["delay"]["tau"], spec.dt, pilot["params"]["Kp"])
        np.testing.assert_allclose(s["pilot_output"], expect, rtol=0, atol=1e-15)


@pytest.mark.jsbsim
@pytest.mark.parametrize("name", ["glide_path_c172p", "glide_path_737"])
def test_a_whole_approach_is_bit_identical_on_both_executors(both_executors, tmp_path, name):
    compiled, _ = exact(both_executors, RunSpec.from_scenario(name), tmp_path, logged=False)
    assert compiled.status == "completed" and "AGL" in compiled.reason, compiled.reason


def plan_of(spec):
    """The plan of ``spec`` on its trimmed aircraft (as sim.engine.run builds it)."""
    import sim.engine.run as run_module

    plans = []
    make = run_module.plan

    def keep(*args, **kwargs):
        plans.append(make(*args, **kwargs))
        return plans[-1]

    run_module.plan = keep
    try:
        run(spec)
    finally:
        run_module.plan = make
    return plans[0]


@pytest.mark.jsbsim
def test_the_glide_path_is_a_channel_graph():
    spec = RunSpec.from_scenario("glide_path_c172p", duration=1.0)
    the_plan = plan_of(spec)
    outer, pitch = the_plan.channels
    assert (outer.name, pitch.name) == (GLIDE_PATH_CHANNEL, PITCH_CHANNEL)
    assert (outer.measured, outer.effector, outer.log) == ("gs_dev_ft", None, LOG_NONE)
    assert (pitch.measured, pitch.source, pitch.command, pitch.log) == (
        "theta",
        GLIDE_PATH_CHANNEL,
        None,
        LOG_PITCH,
    )
    assert pitch.effector.name == "elevator" and pitch.effector.offset == 0.0
    assert outer.bias == the_plan.trim.theta and outer.ki == spec.config["task"]["outer_pilot"]["ki"]
    assert not np.any(outer.command)  # the beam's centre: the error is 0 - deviation
    assert the_plan.approach is not None and the_plan.autothrottle.enabled
    pitch_only = plan_of(RunSpec.from_scenario("pitch_step", duration=1.0))
    assert [ch.name for ch in pitch_only.channels] == [PITCH_CHANNEL]
    assert pitch_only.approach is None and pitch_only.autothrottle is None


@pytest.mark.jsbsim
def test_the_glide_path_channel_is_its_closed_form(tmp_path):
    # command = (θtrim + outer(e)) + ki ∫e, e = -deviation, outer = Kp (1 + T1 s)^-1 ... here a P-TD
    spec = RunSpec.from_scenario(
        "glide_path_c172p",
        ['task.outer_pilot.kind="P-TD"', "task.outer_pilot.params={Kp=0.08}"],
        duration=20.0,
    )
    result = run(spec, tmp_path)
    s, cfg = result.signals, spec.config["task"]["outer_pilot"]
    dev = s["gs_dev_ft"]
    e = 0.0 - dev
    theta_trim = s["theta"][0]  # the trimmed attitude the run starts at
    integral = np.cumsum(e * spec.pilot_dt)
    expect = (theta_trim + delayed(e, cfg["delay"]["tau"], spec.dt, cfg["params"]["Kp"])) + cfg[
        "ki"
    ] * integral
    np.testing.assert_allclose(s["command"], expect, rtol=0, atol=1e-9)


@pytest.mark.jsbsim
def test_roll_step_tracks_the_bank_on_both_executors(both_executors, tmp_path):
    spec = RunSpec.from_scenario("roll_step")
    compiled, _ = exact(both_executors, spec, tmp_path)
    s = compiled.signals
    assert compiled.status == "completed", compiled.reason
    roll = spec.config["task"]["channels"]["roll"]
    t = s["time"]
    settled = t >= 8.0
    # P on bank: the steady bank error is the aileron change over the gain, and small
    assert np.all(np.abs(s["phi"][settled] - 20.0) < 1.0)
    assert np.all(s["phi"][t < 1.0 + roll["delay"]["tau"]] < 0.1)  # nothing moves before the delayed step
    np.testing.assert_array_equal(s["roll_command"], np.where(t >= 1.0, 20.0, 0.0))
    np.testing.assert_array_equal(s["roll_error"], s["roll_command"] - s["phi"])
    expect = delayed(s["roll_error"], roll["delay"]["tau"], spec.dt, roll["params"]["Kp"])
    np.testing.assert_allclose(s["roll_pilot_output"], expect, rtol=0, atol=1e-15)
    np.testing.assert_array_equal(s["roll_aileron_change"], np.clip(s["roll_pilot_output"], -1.0, 1.0))
    # pitch is held by its own channel (its own 0.3-s delay) within a degree of trim
    assert np.all(np.abs(s["theta"] - s["command"]) < 1.0)
    m, _ = delay_samples(roll["delay"]["tau"], spec.dt)
    # its ring buffer holds m + 2 samples (pitch_step's 0.3 s: pilot_state_0 .. pilot_state_37)
    assert [n for n in s if n.startswith("roll_state_")] == [f"roll_state_{i}" for i in range(m + 2)]
    # the roll chain's state is its ring buffer, newest first: the gain times the last errors
    k = 500
    np.testing.assert_array_equal(s["roll_state_0"][k], roll["params"]["Kp"] * s["roll_error"][k])


ROLL_USER = """
from collections import deque
class Delayed:
    '''k * error, m pilot steps late, written here without the engine's blocks.'''
    def __init__(self, dt, k=0.025, m=24):
        self.k, self.m = k, int(m)
    def reset(self):
        self.past = deque([0.0] * self.m)
    def step(self, e):
        self.past.append(self.k * e)
        return self.past.popleft()
"""


@pytest.mark.jsbsim
def test_a_user_class_can_take_the_roll_channel(user_module, tmp_path):
    user_module("roll_user", ROLL_USER)
    builtin = RunSpec.from_scenario("roll_step", duration=6.0)
    user = RunSpec.from_scenario(
        "roll_step",
        ['task.channels.roll.kind="roll_user:Delayed"', "task.channels.roll.params={k=0.025, m=24}"],
        duration=6.0,
    )
    mine, theirs = run(user, tmp_path), run(builtin, tmp_path)
    assert (mine.engine, theirs.engine) == ("python", "compiled")  # a user class flies in Python
    assert mine.status == theirs.status == "completed"
    for name in theirs.signals:
        assert mine.signals[name].tobytes() == theirs.signals[name].tobytes(), name


@pytest.mark.jsbsim
def test_a_channel_at_its_own_rate(both_executors, tmp_path):
    spec = RunSpec.from_scenario("roll_step", ["task.channels.roll.pilot_divisor=3"], duration=4.0)
    compiled, _ = exact(both_executors, spec, tmp_path)
    out = compiled.signals["roll_pilot_output"]
    held = out.reshape(-1)[: (out.size // 3) * 3].reshape(-1, 3)
    assert np.all(held == held[:, :1])  # updated at k = 0, 3, 6, ... and held in between
    assert np.any(np.diff(held[:, 0]) != 0.0)


@pytest.mark.parametrize(
    "override, words",
    [
        (
            'task.channels.pitch={measured="phi", effector="aileron", command={type="step"}, kind="P-TD"}',
            "[pilot]",
        ),
        ('task.channels.roll.measured="gs_dev_ft"', "measured"),
        ('task.channels.roll.effector="elevator"', "effector"),
        ("task.channels.roll.delay.tau=11.0", "tau"),
        ('task.channels.roll.kind="P-XX"', "task.channels.roll"),
        ("task.channels.roll.command.amplitude_deg=120.0", "amplitude_deg"),
        (
            'task.channels.Roll={measured="phi", effector="aileron", command={type="step"}, kind="P-TD"}',
            "lower-case",
        ),
        ("task.channels.roll.flavour=1", "unknown key"),
        (
            'task.channels.roll2={measured="p", effector="aileron", command={type="step"}, kind="P-TD", params={Kp=0.01}}',
            "driven by channel 'roll' already",
        ),
    ],
)
def test_a_bad_channel_is_a_one_line_config_error(override, words):
    with pytest.raises(ConfigError) as caught:
        RunSpec.from_scenario("roll_step", [override])
    assert words in str(caught.value) and "\n" not in str(caught.value)


def test_channel_tables_stay_out_of_the_run_id_of_a_scenario_without_them():
    spec = RunSpec.from_scenario("pitch_step")
    assert "channels" not in spec.config["task"]
    assert "channels" in RunSpec.from_scenario("roll_step").config["task"]


@pytest.mark.jsbsim
def test_a_channel_has_its_own_metrics(tmp_path):
    spec = RunSpec.from_scenario("roll_step", duration=12.0)
    result = run(spec, tmp_path)
    s, m = result.signals, result.metrics["channels"]["roll"]
    assert m["rms_error"] == pytest.approx(np.sqrt(np.mean(s["roll_error"] ** 2)), rel=1e-12)
    assert m["max_abs_error"] == np.max(np.abs(s["roll_error"]))
    assert 19.9 < m["max_abs_error"] <= 20.0 + abs(s["phi"][0])  # at the step, before the bank moves
    assert m["effector_rms"] == pytest.approx(np.sqrt(np.mean(s["roll_aileron_change"] ** 2)), rel=1e-12)
    after = s["time"] >= 1.0
    peak = np.max(s["phi"][after])
    assert m["final_value_deg"] == pytest.approx(np.mean(s["phi"][s["time"] >= 11.0]), rel=1e-12)
    assert m["overshoot_pct"] == pytest.approx(max(0.0, 100 * (peak - 20.0) / 20.0), abs=1e-9)
    assert "channels" not in run(RunSpec.from_scenario("pitch_step", duration=2.0), tmp_path).metrics


@pytest.mark.jsbsim
def test_a_pade_delay_on_the_roll_channel_is_bit_identical(both_executors, tmp_path):
    overrides = ['task.channels.roll.delay={kind="pade", order=6, tau=0.25}']
    spec = RunSpec.from_scenario("roll_step", overrides, delay="pade:3", duration=5.0)
    compiled, _ = exact(both_executors, spec, tmp_path)
    assert compiled.status == "completed", compiled.reason
    # a Padé chain's states: the roll channel's 6 and the pitch channel's 3
    assert sum(n.startswith("roll_state_") for n in compiled.signals) == 6
    assert sum(n.startswith("pilot_state_") for n in compiled.signals) == 3


@pytest.mark.jsbsim
def test_a_throttle_channel_writes_every_engine(both_executors, tmp_path):
    # the 737's two throttles from one airspeed channel: change = clip(sign y) within [-trim, 1 - trim]
    trim = RunSpec.from_scenario("pitch_step", aircraft="737").trim_point
    speed = (
        "task.channels.speed={measured='airspeed', effector='throttle', kind='P-TD', params={Kp=0.05}, "
        f"command={{type='step', amplitude_deg=-10.0, start_s=1.0}}, command_offset={trim.speed_kts}, "
        "delay={kind='exact', tau=0.5}}"
    )
    spec = RunSpec.from_scenario("pitch_step", [speed], aircraft="737", duration=6.0)
    compiled, _ = exact(both_executors, spec, tmp_path)
    s = compiled.signals
    assert compiled.status == "completed", compiled.reason
    change = s["speed_throttle_change"]
    assert np.any(change != 0.0)
    throttle_trim = s["throttle"][0]  # no autothrottle: the logged throttle stays the trim's
    assert np.all(s["throttle"] == throttle_trim)
    np.testing.assert_array_equal(
        change, np.clip(s["speed_pilot_output"], -throttle_trim, 1.0 - throttle_trim)
    )
    # and the engines got it: less thrust, slower than the same run without the channel
    plain = run(RunSpec.from_scenario("pitch_step", aircraft="737", duration=6.0), tmp_path)
    late = s["time"] >= 4.0
    assert np.all(s["airspeed"][late] < plain.signals["airspeed"][late])
