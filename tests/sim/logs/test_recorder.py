"""McapRecorder: real JSBSim runs, real MCAP files, checked with mcap's and rerun's readers."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
import time
import warnings
from pathlib import Path

import numpy as np
import pytest
from google.protobuf import descriptor_pb2, descriptor_pool, message_factory
from mcap.reader import make_reader

from sim.engine.spec import RunSpec
from sim.logs.encoding import (
    POSE_TOPIC,
    SIGNALS_TOPIC,
    attitude_quaternions,
    decode_rows,
    local_frame,
    local_positions,
)
from sim.logs.recorder import McapRecorder, run_logged
from sim.logs.run_log import TruncatedLogWarning, load_run
from tests.conftest import PROCESS_WAIT_S


@pytest.fixture(scope="module")
def logged(tmp_path_factory):
    spec = RunSpec.from_scenario("pitch_step", delay="pade:4", duration=3.0)
    return run_logged(spec, tmp_path_factory.mktemp("rec"))


def _message_class(schema):
    pool = descriptor_pool.DescriptorPool()
    for proto in descriptor_pb2.FileDescriptorSet.FromString(schema.data).file:
        pool.Add(proto)
    return message_factory.GetMessageClass(pool.FindMessageTypeByName(schema.name))


def _payloads(path: Path, topic: str) -> list[bytes]:
    with open(path, "rb") as f:
        return [m.data for _, ch, m in make_reader(f).iter_messages(topics=[topic])]


@pytest.mark.jsbsim
def test_round_trip_is_bit_identical(logged):
    log = load_run(logged.log_path)
    assert log.complete and log.status == "completed"
    assert list(log.signals) == list(logged.signals)
    for name, values in logged.signals.items():
        got = log.signals[name]
        assert got.dtype == values.dtype and got.shape == values.shape
        assert got.tobytes() == values.tobytes(), name  # bit-identical, NaN included


@pytest.mark.jsbsim
def test_mcap_reader_summary_schema_and_protobuf_decoding(logged):
    rows = logged.signals["time"].size
    with open(logged.log_path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        topics = {ch.id: ch.topic for ch in summary.channels.values()}
        counts = {topics[k]: v for k, v in summary.statistics.channel_message_counts.items()}
        assert counts[SIGNALS_TOPIC] == rows
        assert 0 < counts[POSE_TOPIC] < rows
        assert summary.statistics.message_end_time == round(logged.signals["time"][-1] * 1e9)
        assert all(c.compression == "zstd" for c in summary.chunk_indexes)
        assert len(summary.chunk_indexes) == 4  # one chunk per simulated second (+ the rest)
        meta = {m.name: m.metadata for m in reader.iter_metadata()}
        attachments = {a.name: a.data for a in reader.iter_attachments()}
        decoded = {}
        for schema, channel, message in reader.iter_messages(log_time_order=True):
            decoded.setdefault(channel.topic, []).append(_message_class(schema).FromString(message.data))
            decoded.setdefault(channel.topic + ":schema", schema)
    facts = meta["pitl"]
    assert facts["scenario"] == "pitch_step" and facts["aircraft"] == "c172p"
    assert facts["delay"] == "pade:4" and facts["delay_order"] == "4"
    assert float(facts["delay_tau"]) == logged.spec.delay.tau and facts["seed"] == "0"
    assert meta["pitl.end"]["status"] == "completed"
    assert meta["pitl.units"]["theta"] == "deg"
    assert json.loads(attachments["spec.json"]) == json.loads(logged.spec.to_json())
    assert json.loads(attachments["metrics.json"]).keys() == logged.metrics.keys()
    sig = decoded[SIGNALS_TOPIC]
    assert decoded[SIGNALS_TOPIC + ":schema"].name == "pitl.RunSignals"
    assert [f.name for f in sig[0].DESCRIPTOR.fields] == list(logged.signals)
    for i in (0, 100, rows - 1):
        assert [getattr(sig[i], n) for n in ("time", "theta", "elevator_cmd")] == [
            logged.signals[n][i] for n in ("time", "theta", "elevator_cmd")
        ]
    assert decoded[POSE_TOPIC + ":schema"].name == "foxglove.FrameTransform"
    pose = decoded[POSE_TOPIC][10]
    assert (pose.parent_frame_id, pose.child_frame_id) == ("local", "aircraft")
    k = round((pose.timestamp.seconds + pose.timestamp.nanos * 1e-9) / logged.spec.dt)
    s = logged.signals
    frame, heading = local_frame(logged.spec.config)
    xyz = local_positions(frame, s["lat"][k : k + 1], s["lon"][k : k + 1], s["altitude"][k : k + 1])[0]
    quat = attitude_quaternions(s["theta"][k : k + 1], s["phi"][k : k + 1], s["psi"][k : k + 1], heading)[0]
    t = pose.translation
    np.testing.assert_allclose([t.x, t.y, t.z], xyz, rtol=1e-9, atol=1e-6)
    r = pose.rotation
    np.testing.assert_allclose([r.x, r.y, r.z, r.w], quat, atol=1e-12)
    assert abs(xyz[2] - (s["agl"][k] * 0.3048)) < 2.0  # z is height above the start's ground


@pytest.mark.jsbsim
def test_rerun_mcap_check_passes(logged, rerun_cli):
    out = subprocess.run(
        [str(rerun_cli), "mcap", "check", str(logged.log_path)],
        capture_output=True,
        text=True,
        timeout=120,
        env={**os.environ, "RERUN_ANALYTICS": "0"},
    )
    assert out.returncode == 0, out.stderr
    lines = [ln for ln in out.stdout.splitlines() if ln.strip().startswith("ok ")]
    assert len(lines) == 2, out.stdout


@pytest.mark.jsbsim
def test_identical_runs_give_identical_payloads(tmp_path):
    spec = RunSpec.from_scenario("pitch_step", delay="pade:2", duration=2.0)
    a = run_logged(spec, tmp_path / "a").log_path
    b = run_logged(spec, tmp_path / "b").log_path
    for topic in (SIGNALS_TOPIC, POSE_TOPIC):
        assert _payloads(a, topic) == _payloads(b, topic)
    assert a.read_bytes() == b.read_bytes()  # no wall-clock anywhere: the files are identical


@pytest.mark.jsbsim
def test_partial_name_until_finished(tmp_path):
    seen = []

    class Probe(McapRecorder):
        def write(self, rows):
            super().write(rows)
            seen.append((self.partial_path.exists(), self.path.exists()))

    spec = RunSpec.from_scenario("pitch_step", duration=2.0)
    from sim.engine.run import run

    rec = Probe(tmp_path / "x.mcap")
    run(spec, tmp_path, rec)
    assert seen and all(seen_partial and not seen_final for seen_partial, seen_final in seen)
    assert rec.path.exists() and not rec.partial_path.exists()


def test_decode_rows_handles_field_numbers_beyond_15():
    from sim.logs.encoding import encode_rows, row_template

    table = np.random.default_rng(1).normal(size=(7, 40))
    table[2, 30] = np.nan
    data = encode_rows(table, row_template(40)).tobytes()
    assert np.array_equal(decode_rows(data, 40), table, equal_nan=True)


SCRIPT = textwrap.dedent("""
    import sys, time
    from sim.logs.recorder import McapRecorder
    from sim.engine.run import run
    from sim.engine.interrupts import interrupts_as_keyboard_interrupt
    from sim.engine.spec import RunSpec

    class Slow(McapRecorder):  # ~20 simulated seconds per wall second
        def write(self, rows):
            super().write(rows)
            print(f"flushed {float(rows[-1][0])!r}", flush=True)
            time.sleep(0.05)

    spec = RunSpec.from_scenario("pitch_step", duration=300.0)
    with interrupts_as_keyboard_interrupt():
        result = run(spec, sys.argv[2], Slow(sys.argv[1]))
    print("status", result.status, flush=True)
""")


def _start(tmp_path: Path, cwd: Path) -> tuple[subprocess.Popen, Path]:
    script = tmp_path / "slow_run.py"
    script.write_text(SCRIPT)
    path = tmp_path / "run.mcap"
    proc = subprocess.Popen(
        [sys.executable, str(script), str(path), str(tmp_path)], stdout=subprocess.PIPE, text=True, cwd=cwd
    )
    return proc, path


def _read_until(proc: subprocess.Popen, t_min: float) -> float:
    for line in proc.stdout:
        if line.startswith("flushed") and float(line.split()[1]) >= t_min:
            return float(line.split()[1])
    raise AssertionError("the run ended before the signal")


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
@pytest.mark.jsbsim
def test_signal_ends_run_as_interrupted_with_finished_file(tmp_path, sig, repo_root):
    proc, path = _start(tmp_path, repo_root)
    try:
        _read_until(proc, 15.0)  # about a second after start
        proc.send_signal(sig)
        rest = proc.communicate(timeout=60)[0]
    finally:
        proc.kill()
        proc.stdout.close()
    assert "status interrupted" in rest and proc.returncode == 0
    assert path.exists() and not path.with_name(path.name + ".partial").exists()
    with warnings.catch_warnings():
        warnings.simplefilter("error", TruncatedLogWarning)
        log = load_run(path)
    assert log.complete and log.status == "interrupted"
    assert 15.0 <= log.t_end < 300.0


@pytest.mark.jsbsim
def test_sigkill_loses_at_most_a_second(tmp_path, pitl, repo_root):
    proc, path = _start(tmp_path, repo_root)
    try:
        last = _read_until(proc, 10.0)
        time.sleep(0.02)
        proc.kill()
        proc.wait(timeout=PROCESS_WAIT_S)
    finally:
        proc.kill()
        proc.stdout.close()
    partial = path.with_name(path.name + ".partial")
    assert partial.exists() and not path.exists()
    with pytest.warns(TruncatedLogWarning):
        log = load_run(partial)
    assert not log.complete and log.status == "incomplete"
    # everything flushed before the kill is there; the run was at most ~1 s further
    assert log.t_end >= last and log.t_end - last <= 1.0 + 1e-9
    assert np.all(np.diff(log.signals["time"]) > 0)
    out = pitl("review", str(tmp_path), "-o", str(tmp_path / "r.rrd"))
    assert out.returncode == 0, out.stderr
    assert "truncated" in out.stderr and (tmp_path / "r.rrd").stat().st_size > 0
