"""A person's run flown from a replay file: pacing, the log, the metrics, bit-identity, the CLI.

Truth written here: the stick mapping's closed form, linear interpolation of the CSV by
hand, the wall clock measured around the run, and the aircraft's elevator sign applied to
the mapped stick.
"""

from __future__ import annotations

import json
import signal
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader
from replay_helpers import expected_output, human_spec, wait_for_log, write_replay

from pilots.errors import ConfigError
from sim.engine.run import run
from sim.engine.spec import RunSpec
from sim.logs.run_log import load_run
from sim.realtime.devices import ReplayDevice, apply_keys, parse_device
from sim.realtime.pilot import StickMapping, stick_builder
from sim.realtime.recorder import REALTIME_TOPIC, read_lateness
from sim.realtime.session import fly
from tests.conftest import PROCESS_WAIT_S


def test_stick_mapping_closed_form() -> None:
    m = StickMapping(invert=True, deadzone=0.2, stick_gain=2.0)
    assert m(0.1) == 0.0 and m(-0.2) == 0.0
    assert m(1.0) == pytest.approx(-2.0)  # full stick stays full (times the gain), inverted
    assert m(-0.6) == pytest.approx(2.0 * 0.4 / 0.8)
    assert m(-0.2000001) == pytest.approx(0.0, abs=1e-5)  # continuous at the dead zone's edge


def test_replay_interpolates_and_holds(tmp_path: Path) -> None:
    dev = ReplayDevice(write_replay(tmp_path))
    assert dev.read(0.35) == pytest.approx(0.25)
    assert dev.read(0.85) == pytest.approx(0.05)
    assert dev.read(-1.0) == 0.0 and dev.read(99.0) == pytest.approx(0.02)


@pytest.mark.parametrize(
    ("text", "needle"),
    [
        ("time,stick\n0,0\n0,0.1\n", "increase"),
        ("time,stick\n0,1.5\n", "within [-1, 1]"),
        ("t,s\n0,0\n", "header time,stick"),
        ("time,stick\n0,abc\n", "number"),
    ],
)
def test_bad_replay_file_is_a_config_error(tmp_path: Path, text: str, needle: str) -> None:
    path = tmp_path / "bad.csv"
    path.write_text(text)
    with pytest.raises(ConfigError, match=needle.replace("[", r"\[").replace("]", r"\]")):
        ReplayDevice(path)


def test_device_names_and_keys() -> None:
    assert parse_device("joystick:3") == ("joystick", "3")
    assert parse_device("replay:a:b.csv") == ("replay", "a:b.csv")
    for bad in ("mouse", "joystick:x", "replay:", "keyboard:1"):
        with pytest.raises(ConfigError):
            parse_device(bad)
    assert apply_keys(0.0, b"\x1b[B\x1b[Bs") == pytest.approx(0.3)  # down arrow x2 + s: pulled back
    assert apply_keys(0.3, b"w ") == 0.0  # push, then centre
    assert apply_keys(0.95, b"sss") == 1.0


@pytest.mark.jsbsim
def test_paced_replay_run_follows_the_clock_and_logs_the_stick(tmp_path: Path) -> None:
    csv = write_replay(tmp_path)
    spec = human_spec(csv, deadzone=0.1, stick_gain=0.5)
    assert spec.pilot_spec() is None and spec.config["pilot"]["delay"]["kind"] == "none"
    t0 = time.perf_counter()
    result = fly(spec, tmp_path)
    wall = time.perf_counter() - t0
    assert result.status == "completed" and result.engine == "python"
    steps = round(1.5 / spec.dt)
    rt = result.metrics["realtime"]
    assert rt["paced_steps"] == steps
    assert wall >= 1.5 - spec.dt  # it did wait for the clock (an unpaced run takes ~0.05 s)
    assert 0 <= rt["drift_s"] <= spec.dt  # no cumulative drift: the last step is within one step
    assert rt["lateness_p50_ms"] < 1.0

    log = load_run(result.log_path)
    assert log.status == "completed" and log.metadata["pilot_kind"] == "human"
    assert log.spec["pilot"]["input"] == {
        "device": f"replay:{csv}",
        "axis": 1,
        "invert": False,
        "deadzone": 0.1,
        "stick_gain": 0.5,
    }
    assert log.metrics["realtime"]["paced_steps"] == steps
    s = log.signals
    want = np.array([expected_output(t, deadzone=0.1, gain=0.5) for t in s["time"]])
    np.testing.assert_allclose(s["pilot_output"], want, atol=1e-12)
    assert np.abs(s["pilot_output"]).max() > 0.2  # the stick did move the elevator
    trim = s["elevator_cmd"][0]
    np.testing.assert_allclose(s["elevator_cmd"], trim - want, atol=1e-12)  # c172p: + elevator is nose down
    raw = np.array([expected_output(t, deadzone=0.0) for t in s["time"]])
    np.testing.assert_allclose(s["pilot_state_0"], raw, atol=1e-12)  # the raw stick is the pilot state

    times, late = read_lateness(result.log_path)
    np.testing.assert_array_equal(times, s["time"])  # one lateness per logged step
    assert late[0] == 0.0 and np.all(late >= 0.0)
    assert late.max() == pytest.approx(rt["lateness_max_ms"])
    with open(result.log_path, "rb") as f:
        reader = make_reader(f)
        meta = {m.name: m.metadata for m in reader.iter_metadata()}
        topics = {c.topic for c in reader.get_summary().channels.values()}
    assert REALTIME_TOPIC in topics
    assert meta["pitl.input"]["deadzone"] == "0.1"
    assert int(meta["pitl.realtime"]["paced_steps"]) == steps


@pytest.mark.jsbsim
def test_two_replays_are_bit_identical_paced_or_not(tmp_path: Path) -> None:
    spec = human_spec(write_replay(tmp_path), duration=1.0)
    paced = fly(spec, tmp_path / "a")
    fast = fly(spec, tmp_path / "b", realtime=False)
    plain = run(spec, user_pilot=stick_builder(spec))  # the ordinary engine, the stick handed in
    assert "realtime" not in fast.metrics
    for name, values in paced.signals.items():
        np.testing.assert_array_equal(values, fast.signals[name], err_msg=name)
        if name in plain.signals:
            np.testing.assert_array_equal(values, plain.signals[name], err_msg=name)
    a, b = load_run(paced.log_path).signals, load_run(fast.log_path).signals
    for name in a:
        np.testing.assert_array_equal(a[name], b[name], err_msg=name)


@pytest.mark.jsbsim
def test_cli_fly_replay_and_a_missing_device(tmp_path: Path, pitl) -> None:
    csv = write_replay(tmp_path)
    res = pitl(
        "fly", "pitch_sum_of_sines", "--input", f"replay:{csv}", "--duration", "0.5", "--invert",
        "--out", tmp_path, "--json",
    )  # fmt: skip
    assert res.returncode == 0, res.stderr
    data = json.loads(res.stdout)
    assert data["spec"]["pilot"]["kind"] == "human" and data["spec"]["pilot"]["input"]["invert"] is True
    assert data["metrics"]["realtime"]["paced_steps"] == 60
    log = load_run(data["log"])
    assert Path(data["log"]).name == "pitch_sum_of_sines_c172p_human.mcap"
    want = [expected_output(t, invert=True) for t in log.signals["time"]]
    np.testing.assert_allclose(log.signals["pilot_output"], want, atol=1e-12)

    res = pitl("fly", "pitch_sum_of_sines", "--input", "joystick:7", "--out", tmp_path)
    assert res.returncode == 2
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and "joystick:7" in lines[0] and "devices found" in lines[0], res.stderr
    res = pitl("fly", "pitch_sum_of_sines", "--input", "joystick", "--no-realtime", "--out", tmp_path)
    assert res.returncode == 2 and "--no-realtime" in res.stderr


@pytest.mark.jsbsim
def test_sigint_ends_a_paced_flight_interrupted_with_a_finished_log(tmp_path: Path, pitl_script) -> None:
    csv = write_replay(tmp_path)
    proc = subprocess.Popen(
        [pitl_script, "fly", "pitch_sum_of_sines", "--input", f"replay:{csv}", "--duration", "30",
         "--out", tmp_path, "--json"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    log_path = tmp_path / "pitch_sum_of_sines_c172p_human.mcap"
    wait_for_log(log_path, lambda log: log.signals["time"][-1] >= 0.5, proc)  # half a second flown
    proc.send_signal(signal.SIGINT)
    _out, err = proc.communicate(timeout=PROCESS_WAIT_S)
    assert proc.returncode == 130, err
    log = load_run(log_path)
    assert log.complete and log.status == "interrupted"
    assert 0.5 <= log.t_end < 10.0  # it flew in real time: stopped after a second or two, not 30 s
    times, _ = read_lateness(log_path)
    assert times.size == log.signals["time"].size


@pytest.mark.jsbsim
def test_run_realtime_paces_a_model_pilot(tmp_path: Path, pitl) -> None:
    t0 = time.perf_counter()
    res = pitl("run", "pitch_step", "--realtime", "--duration", "1.0", "--out", tmp_path, "--json")
    wall = time.perf_counter() - t0
    assert res.returncode == 0, res.stderr
    data = json.loads(res.stdout)
    assert data["engine"] == "python" and data["metrics"]["realtime"]["paced_steps"] == 120
    assert wall >= 1.0
    times, _late = read_lateness(data["log"])
    assert times.size == 121


@pytest.mark.jsbsim
def test_a_replay_of_a_model_pilots_output_flies_the_models_run_bit_for_bit(tmp_path: Path) -> None:
    model = run(RunSpec.from_scenario("pitch_sum_of_sines", duration=1.0))
    s = model.signals
    assert np.abs(s["pilot_output"]).max() < 1.0 and np.abs(s["pilot_output"]).max() > 0.01
    csv = tmp_path / "model.csv"
    csv.write_text(
        "time,stick\n"
        + "".join(
            f"{t!r},{u!r}\n" for t, u in zip(s["time"].tolist(), s["pilot_output"].tolist(), strict=True)
        )
    )
    person = fly(human_spec(csv, duration=1.0, deadzone=0.0), None, realtime=False)
    for name in ("pilot_output", "elevator_cmd", "theta", "q", "alpha", "altitude"):
        np.testing.assert_array_equal(person.signals[name], s[name], err_msg=name)
