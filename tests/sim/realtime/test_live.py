"""The live view: a paced replay streamed to a real Rerun gRPC server that saves what it receives.

The sink is the ``rerun`` CLI itself (``rerun --port P --save FILE``: a gRPC server writing the
incoming stream to an .rrd); the test reads that file back with ``rerun.chunk.RrdReader`` and
checks the entities, the values against the MCAP log, and the flying blueprint.
"""

from __future__ import annotations

import itertools
import signal
import socket
import subprocess
import threading
import time
import warnings
from pathlib import Path

import numpy as np
import pytest
from os_sockets import listening_sockets
from replay_helpers import human_spec, write_replay

from pilots.errors import ConfigError
from sim.engine.run import run
from sim.logs.recorder import McapRecorder
from sim.logs.run_log import load_run
from sim.realtime.live import LIVE_FLUSH_S, LiveRecorder, LiveStream, open_stream, parse_live
from sim.realtime.pilot import stick_builder
from sim.realtime.session import fly
from tests.conftest import PROCESS_WAIT_S


@pytest.fixture
def grpc_sink(tmp_path: Path, rerun_cli, free_port, listening):
    """A ``rerun`` gRPC server saving what it receives; yields (url, finish() -> rrd path, process)."""
    port, rrd = free_port(), tmp_path / "received.rrd"
    proc = subprocess.Popen(
        [rerun_cli, "--port", str(port), "--save", rrd],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    listening(port, proc)

    def finish() -> Path:
        wait_until_written(rrd)
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(timeout=PROCESS_WAIT_S)
        except subprocess.TimeoutExpired:  # seen only under full load: what it saved is read as is
            proc.kill()
            proc.wait()
        return rrd

    yield f"rerun+http://127.0.0.1:{port}/proxy", finish, proc
    if proc.poll() is None:
        proc.kill()
        proc.wait()


def wait_until_written(path: Path, quiet_s: float = 1.0, limit_s: float = 60.0) -> None:
    """Return once ``path`` exists and has not grown for ``quiet_s`` (the sink has written what it got)."""
    deadline = time.monotonic() + limit_s
    size, since = -1, time.monotonic()
    while time.monotonic() < deadline:
        now = path.stat().st_size if path.exists() else -1
        if now != size:
            size, since = now, time.monotonic()
        elif size > 0 and time.monotonic() - since >= quiet_s:
            return
        time.sleep(0.05)
    raise AssertionError(f"{path} still growing (or missing: size {size}) after {limit_s} s")


def read_rrd(path: Path):
    """(recording chunks by entity, every string found in the blueprint, application ids)."""
    import rerun.chunk as rc

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # a streamed .rrd has no footer
        reader = rc.RrdReader(path)
        recordings, blueprints = reader.recordings(), reader.blueprints()
        entities: dict[str, list] = {}
        for chunk in reader.stream(store=recordings[0]):
            entities.setdefault(chunk.entity_path, []).append(chunk)
        texts = []
        for chunk in reader.stream(store=blueprints[0]):
            for column in chunk.to_record_batch().columns:
                try:
                    texts.append(str(column.to_pylist()))
                except (ValueError, TypeError, OverflowError):
                    pass
    apps = {s.application_id for s in [*recordings, *blueprints]}
    return entities, " ".join(texts), apps


def series(chunks) -> tuple[np.ndarray, np.ndarray]:
    """(sim_time s, value) of a scalar entity's temporal chunks."""
    t, v = [], []
    for chunk in chunks:
        if chunk.is_static:
            continue
        batch = chunk.to_record_batch()
        names = batch.schema.names
        t += [x.value / 1e9 for x in batch.column(names.index("sim_time"))]
        v += [row[0] for row in batch.column(names.index("Scalars:scalars")).to_pylist()]
    order = np.argsort(t, kind="stable")
    return np.asarray(t)[order], np.asarray(v)[order]


@pytest.mark.jsbsim
def test_live_stream_reaches_a_grpc_sink_with_entities_values_and_blueprint(
    tmp_path: Path, grpc_sink
) -> None:
    url, finish, _ = grpc_sink
    spec = human_spec(write_replay(tmp_path), duration=1.5)
    live = open_stream(f"connect:{url}")
    stream, where, viewer = live.stream, live.url, live.viewer
    assert viewer is None and live.server is None
    assert where == url
    result = fly(spec, tmp_path, stream=stream)
    stream.flush()
    stream.disconnect()
    assert result.status == "completed"
    view = result.metrics["live_view"]
    assert view["rows"] == 181 and view["rows_sent"] > 0
    entities, blueprint, apps = read_rrd(finish())
    assert apps == {"pitl_live"}
    name = "pitch_sum_of_sines_c172p_human"
    for signal_path in ("attitude/theta", "command/command", "command/error", "elevator/pilot_output"):
        assert f"/run/{name}/{signal_path}" in entities, sorted(entities)
    assert f"/run/{name}/pose" in entities and f"/run/{name}/trajectory" in entities
    log = load_run(result.log_path)
    t, theta = series(entities[f"/run/{name}/attitude/theta"])
    assert t.size == view["rows_sent"]  # everything sent arrived (all rows, unless the machine was busy)
    at = np.round(t / spec.dt).astype(int)
    np.testing.assert_allclose(t, log.signals["time"][at], atol=1e-9)
    np.testing.assert_array_equal(theta, log.signals["theta"][at])  # the view got the logged values
    _, stick = series(entities[f"/run/{name}/elevator/pilot_output"])
    np.testing.assert_array_equal(stick, log.signals["pilot_output"][at])
    for title in ("pitch attitude θ and command", "tracking error", "stick", "3D"):
        assert title in blueprint, title
    assert "completed" in str(entities[f"/run/{name}/status"][0].to_record_batch().columns[-1])


class SlowClock:
    """A wall clock on which every view send seems to take ``per_call`` s (a viewer that cannot keep up)."""

    def __init__(self, per_call: float) -> None:
        self._t = itertools.count()
        self.per_call = per_call

    def __call__(self) -> float:
        return next(self._t) * self.per_call


@pytest.mark.jsbsim
def test_a_slow_view_is_decimated_but_the_log_is_not(tmp_path: Path) -> None:
    import rerun as rr

    spec = human_spec(write_replay(tmp_path), duration=2.0)
    stream = rr.RecordingStream("pitl_live")
    stream.memory_recording()
    mcap = McapRecorder(tmp_path / "slow.mcap")
    live = LiveRecorder(
        mcap, stream, "slow", clock=SlowClock(per_call=LIVE_FLUSH_S)
    )  # sends take a whole block
    result = run(spec, recorder=live, flush_every_s=LIVE_FLUSH_S, user_pilot=stick_builder(spec))
    assert result.status == "completed"
    steps = round(2.0 / spec.dt) + 1
    assert load_run(tmp_path / "slow.mcap").signals["time"].size == steps  # the log has every row
    stats = result.metrics["live_view"]
    assert stats["rows"] == steps and stats["max_stride"] >= 8
    assert stats["rows_sent"] < steps / 4  # the view got a decimation


def test_live_modes() -> None:
    assert parse_live("connect:rerun+http://h:1/proxy") == ("connect", "rerun+http://h:1/proxy")
    assert parse_live("connect") == ("connect", None) and parse_live("serve") == ("serve", None)
    assert parse_live("serve:9877") == ("serve", "9877")
    assert open_stream("none") == LiveStream(None, None, None, None)
    for bad in ("browser", "spawn:1", "serve:http", "serve:65535", "serve:0", "serve:٣", "none:x"):
        with pytest.raises(ConfigError, match="--live"):
            parse_live(bad)


def free_pair(free_port) -> int:
    """A port P with P + 1 free too (gRPC and web viewer of ``--live serve:P``), from ``free_port``."""
    for _ in range(50):
        port = free_port()
        with socket.socket() as s:
            try:
                s.bind(("127.0.0.1", port + 1))
            except OSError:
                continue
        return port
    raise AssertionError("no two free ports in a row")


@pytest.mark.jsbsim
def test_live_serve_hosts_grpc_and_the_web_viewer(
    tmp_path: Path, pitl_script, rerun_cli, free_port, listening
) -> None:
    import urllib.request

    csv = write_replay(tmp_path)
    port = free_pair(free_port)
    flight = subprocess.Popen(
        [pitl_script, "fly", "pitch_sum_of_sines", "--input", f"replay:{csv}", "--duration", "2.5",
         "--live", f"serve:{port}", "--out", tmp_path],
        stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    try:
        for p in (port, port + 1):  # gRPC, then the web viewer
            listening(p, flight)
        held = listening_sockets(flight.pid)  # the operating system's list: this machine only
        assert {(a, p) for a, p in held if p in (port, port + 1)} == {
            ("127.0.0.1", port),
            ("127.0.0.1", port + 1),
        }
        with urllib.request.urlopen(f"http://127.0.0.1:{port + 1}/", timeout=10) as page:
            assert page.status == 200 and b"rerun" in page.read().lower()  # the web viewer
        rrd = tmp_path / "pulled.rrd"
        pull = subprocess.run(
            [rerun_cli, f"rerun+http://127.0.0.1:{port}/proxy", "--save", rrd, "--port", str(free_port())],
            capture_output=True, timeout=60,
        )  # fmt: skip
        assert pull.returncode == 0, pull.stderr[-500:]
    finally:
        _, err = flight.communicate(timeout=60)
    assert flight.returncode == 0, err
    assert f"http://127.0.0.1:{port + 1}/?url=rerun%2Bhttp%3A%2F%2F127.0.0.1%3A{port}%2Fproxy" in err
    entities, blueprint, apps = read_rrd(rrd)
    assert apps == {"pitl_live"} and "pitch attitude θ and command" in blueprint
    assert "/run/pitch_sum_of_sines_c172p_human/attitude/theta" in entities


@pytest.mark.jsbsim
def test_closing_the_viewer_ends_the_run_interrupted_with_every_row_logged(tmp_path: Path, grpc_sink) -> None:
    from sim.realtime.pacing import Pacer
    from sim.realtime.recorder import PacedMcapRecorder

    url, _, viewer = grpc_sink  # a real Rerun process stands for the viewer window
    live = open_stream(f"connect:{url}")
    spec = human_spec(write_replay(tmp_path), duration=20.0)
    pacer = Pacer(spec.dt)
    recorder = LiveRecorder(
        PacedMcapRecorder(tmp_path / "closed.mcap", pacer), live.stream, "closed", pacer, viewer=viewer
    )

    def close_after_half_a_second() -> None:  # the person closes the viewer, once it has flown 0.5 s
        deadline = time.monotonic() + 60
        while recorder.rows_seen * spec.dt < 0.5 and time.monotonic() < deadline:
            time.sleep(0.01)
        viewer.terminate()

    closer = threading.Thread(target=close_after_half_a_second, daemon=True)
    closer.start()
    result = run(
        spec, tmp_path, recorder, pacer=pacer, flush_every_s=LIVE_FLUSH_S, user_pilot=stick_builder(spec)
    )
    closer.join(timeout=60)
    assert result.status == "interrupted" and "viewer was closed" in result.reason, result.reason
    log = load_run(tmp_path / "closed.mcap")
    assert log.complete and log.status == "interrupted" and 0.5 <= log.t_end < 5.0
    t = log.signals["time"]
    np.testing.assert_allclose(np.diff(t), result.spec.dt, rtol=1e-9)  # every row once, in order
    assert t.size == result.signals["time"].size
