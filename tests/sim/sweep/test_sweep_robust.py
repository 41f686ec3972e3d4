"""pitl sweep under abuse: huge ranges, bad schedulers, a busy folder, kill -9, foreign folders.

Real parts only: the `pitl` console script in subprocesses, a real Dask scheduler and worker,
a real TCP server that is not Dask, real SIGKILL, psutil to watch the worker processes.
"""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import threading
import time
from pathlib import Path

import psutil
import pytest

from pilots.errors import SweepError
from sim.sweep.grid import build_points, parse_grid
from sim.sweep.summary import SummaryWriter, columns, read_rows
from tests.conftest import PROCESS_WAIT_S

SHORT = ["pitch_step", "--orders", "1-2", "--taus", "0.2", "--duration", "0.2"]

SLOW_PILOT = """
import os, time
class Pilot:
    def __init__(self, dt, Kp=0.04, slow=0):
        self.Kp, self.slow = Kp, slow and os.environ.get("PITL_TEST_SLOW")
    def reset(self):
        pass
    def step(self, error):
        if self.slow:
            time.sleep(0.05)  # 240 steps of a 2-s run: 12 s
        return self.Kp * error
"""


# -- ranges are counted before they are expanded -----------------------------------------
@pytest.mark.parametrize(
    "extra, words",
    [
        (["--orders", "1", "--taus", "0.1:1e6:1e-6"], ["--taus", "999999900001", "100000"]),
        (["--orders", "1-1000000000", "--taus", "0.3"], ["--orders", "1000000000", "500"]),
        (
            ["--orders", "1", "--taus", "0.3", "--grid", "pilot.params.Kp=0:1e9:1"],
            ["argument --grid: pilot.params.Kp", "1000000001", "100000"],
        ),
        (
            [
                "--orders",
                "1",
                "--taus",
                "0.3",
                "--grid",
                "pilot.params.Kp=" + ",".join(map(str, range(400))),
                "--grid",
                "pilot.params.Td=" + ",".join(map(str, range(400))),
            ],
            ["--grid", "400 × 400 = 160000", "100000"],
        ),
    ],
)
@pytest.mark.jsbsim
def test_huge_ranges_refused_at_once(pitl, one_line_exit_2, tmp_path, extra, words):
    t0 = time.monotonic()
    res = pitl("sweep", "pitch_step", *extra, "--out", tmp_path / "sw", timeout=30)
    one_line_exit_2(res, *words)
    assert time.monotonic() - t0 < 10


def test_grid_ranges_expand_like_taus():
    assert parse_grid(["k=0.01:0.05:0.01"]) == {"k": ["0.01", "0.02", "0.03", "0.04", "0.05"]}
    assert parse_grid(['pilot.kind="m:C"']) == {"pilot.kind": ['"m:C"']}  # quoted: no range
    points = build_points(
        "pitch_step", [1], [0.2], parse_grid(["pilot.params.Kp=0.04:0.05:0.01"]), duration=0.2
    )
    assert sorted({p.grid["pilot.params.Kp"] for p in points}) == ["0.04", "0.05"]


# -- --scheduler addresses -----------------------------------------------------------------
class _NotDask:
    """A TCP server on a free port: ``http`` answers an HTTP response, ``silent`` never speaks."""

    def __init__(self, mode: str) -> None:
        self.sock = socket.socket()
        self.sock.bind(("127.0.0.1", 0))
        self.sock.listen()
        self.port = self.sock.getsockname()[1]
        self.mode, self.held = mode, []
        threading.Thread(target=self._serve, daemon=True).start()

    def _serve(self) -> None:
        while True:
            try:
                conn, _ = self.sock.accept()
            except OSError:
                return
            if self.mode == "http":
                conn.sendall(b"HTTP/1.0 200 OK\r\nContent-Length: 6\r\n\r\nhello\n")
            self.held.append(conn)

    def close(self) -> None:
        self.sock.close()
        for c in self.held:
            c.close()


@pytest.mark.parametrize(
    "address, words",
    [
        ("tcp://127.0.0.1", ["--scheduler", "has no port"]),
        ("127.0.0.1", ["--scheduler", "has no port"]),
        ("foo://127.0.0.1:8786", ["--scheduler", "unknown scheme 'foo'", "tcp"]),
        ("tcp://127.0.0.1:99999", ["--scheduler", "1..65535"]),
        ("http", ["--scheduler", "not a Dask scheduler"]),
        pytest.param(
            "silent", ["--scheduler", "did not answer as a Dask scheduler within 3 s"], marks=pytest.mark.slow
        ),
    ],
)
@pytest.mark.jsbsim
def test_bad_scheduler_is_one_line_exit_2_within_seconds(pitl, one_line_exit_2, tmp_path, address, words):
    """Refused without waiting for Dask's own connect timeout (30 s): the probe gives up after 3 s.

    A busy machine slows the process's start, so the wait is measured against the same command
    refused before any connection (an address without a port), started just before it.
    """
    import dask
    import distributed  # noqa: F401 - registers the distributed.* config

    server = None
    network = address in ("http", "silent")
    if network:
        server = _NotDask(address)
        address = f"tcp://127.0.0.1:{server.port}"
    try:
        t0 = time.monotonic()
        pitl("sweep", *SHORT, "--scheduler", "tcp://127.0.0.1", "--out", tmp_path / "sw0", timeout=60)
        baseline = time.monotonic() - t0
        t0 = time.monotonic()
        res = pitl("sweep", *SHORT, "--scheduler", address, "--out", tmp_path / "sw", timeout=60)
        elapsed = time.monotonic() - t0
    finally:
        if server:
            server.close()
    one_line_exit_2(res, *words)
    dask_wait = dask.utils.parse_timedelta(dask.config.get("distributed.comm.timeouts.connect"))
    allowed = 3.0 + 10.0 if network else 10.0  # the probe's 3 s, and slack for a busy machine
    assert allowed < dask_wait
    assert elapsed - baseline < allowed, (elapsed, baseline)


@pytest.mark.jsbsim
@pytest.mark.slow
def test_real_dask_scheduler_passes_the_probe(
    pitl, tmp_path, summary_rows, dask_cli, dask_scheduler, stop_processes
):
    # the fixture waited until sim.sweep.pool.probe_scheduler accepted the real scheduler
    quiet = {"stdout": subprocess.DEVNULL, "stderr": subprocess.DEVNULL}
    worker = subprocess.Popen(
        [dask_cli, "worker", dask_scheduler, "--nworkers", "1", "--nthreads", "1", "--no-dashboard"], **quiet
    )
    try:
        res = pitl("sweep", *SHORT, "--scheduler", dask_scheduler, "--out", tmp_path / "sw")
        assert res.returncode == 0, res.stderr
        assert len(summary_rows(tmp_path / "sw")) == 3
    finally:
        stop_processes(worker)


# -- busy folder, kill -9 of the parent, resume ------------------------------------------


@pytest.mark.jsbsim
@pytest.mark.slow
def test_locked_folder_kill9_parent_takes_workers_and_resume_runs_each_once(
    pitl, one_line_exit_2, tmp_path, summary_rows, pitl_script, user_module
):
    fast = user_module("slowmod", SLOW_PILOT)
    fast.pop("PITL_TEST_SLOW", None)
    slow = {**fast, "PITL_TEST_SLOW": "1"}
    out = tmp_path / "sw"
    args = [
        "sweep",
        "pitch_step",
        "--orders",
        "1-3",
        "--taus",
        "0.2",
        "--duration",
        "2",
        "--set",
        'pilot.kind="slowmod:Pilot"',
        "--grid",
        "pilot.params.slow=0,1",
        "--workers",
        "2",
        "--out",
        str(out),
    ]
    proc = subprocess.Popen(
        [str(pitl_script), *args],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
        env=slow,
    )
    try:
        parent = psutil.Process(proc.pid)
        deadline = time.monotonic() + 60
        while not ((out / "summary.csv").exists() and len(summary_rows(out)) >= 3):
            assert time.monotonic() < deadline and proc.poll() is None, "sweep made no progress"
            time.sleep(0.05)
        workers = parent.children(recursive=True)
        assert len(workers) >= 2
        # a second sweep on the folder is refused at once, with or without --resume
        for extra in ([], ["--resume"]):
            t0 = time.monotonic()
            one_line_exit_2(pitl(*args, *extra, env=fast), "another pitl sweep", f"pid {proc.pid}")
            assert time.monotonic() - t0 < 10
        before = len(summary_rows(out))
        assert before < 8  # the slow runs (slow=1) are still flying
        os.kill(proc.pid, signal.SIGKILL)  # the parent only: not its process group
        proc.wait(timeout=10)
        _, alive = psutil.wait_procs(workers, timeout=PROCESS_WAIT_S)
        assert not alive, [p.cmdline() for p in alive]
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    res = pitl(*args, "--resume", env=fast)
    assert res.returncode == 0, res.stderr
    ids = [r["run_id"] for r in summary_rows(out)]
    expected = {
        p.run_id
        for p in build_points(
            "pitch_step",
            [1, 2, 3],
            [0.2],
            {"pilot.params.slow": ["0", "1"]},
            overrides=['pilot.kind="slowmod:Pilot"'],
            duration=2.0,
        )
    }
    assert len(ids) == 8 and set(ids) == expected
    assert all(r["status"] == "completed" for r in summary_rows(out))
    assert not list((out / "runs").glob("*.partial"))


# -- --resume refuses another sweep's folder; a malformed last row is torn ----------------
@pytest.mark.parametrize(
    "change, word",
    [
        (["--orders", "1-3"], "orders"),
        (["--duration", "0.3"], "duration"),
        (["--set", "pilot.params.Kp=0.05"], "set"),
    ],
)
@pytest.mark.jsbsim
@pytest.mark.slow
def test_resume_refuses_a_folder_of_another_sweep(pitl, one_line_exit_2, tmp_path, change, word):
    out = tmp_path / "sw"
    assert pitl("sweep", *SHORT, "--workers", "1", "--out", out).returncode == 0
    before = (out / "summary.csv").read_bytes()
    args = list(SHORT)
    flag = change[0]
    if flag in args:
        args[args.index(flag) + 1] = change[1]
    else:
        args += change
    res = pitl("sweep", *args, "--workers", "1", "--out", out, "--resume")
    one_line_exit_2(res, "belongs to another sweep", word)
    assert (out / "summary.csv").read_bytes() == before


@pytest.mark.jsbsim
@pytest.mark.slow
def test_resume_without_record_refuses_foreign_rows(pitl, one_line_exit_2, tmp_path):
    out = tmp_path / "sw"
    assert pitl("sweep", *SHORT, "--workers", "1", "--out", out).returncode == 0
    (out / "sweep.json").unlink()  # a folder from before sweep.json: its rows still tell
    one_line_exit_2(
        pitl(
            "sweep",
            "pitch_step",
            "--orders",
            "3",
            "--taus",
            "0.2",
            "--duration",
            "0.2",
            "--workers",
            "1",
            "--out",
            out,
            "--resume",
        ),
        "runs of another sweep",
    )


@pytest.mark.jsbsim
@pytest.mark.slow
def test_malformed_last_row_is_dropped_and_run_again(pitl, tmp_path, summary_rows):
    out = tmp_path / "sw"
    assert pitl("sweep", *SHORT, "--workers", "1", "--out", out).returncode == 0
    summary = out / "summary.csv"
    lines = summary.read_text().splitlines(keepends=True)
    last_id = lines[-1].split(",")[0]
    summary.write_text("".join(lines[:-1]) + f"{last_id},pade:2,2,0.2,compl\n")  # torn + newline
    res = pitl("sweep", *SHORT, "--workers", "1", "--out", out, "--resume")
    assert res.returncode == 0, res.stderr
    assert "1/1 done" in res.stderr
    rows = summary_rows(out)
    assert sorted(r["run_id"] for r in rows) == sorted({r["run_id"] for r in rows})
    assert len(rows) == 3 and all(r["status"] == "completed" for r in rows)
    assert rows[-1]["run_id"] == last_id and Path(rows[-1]["log"]).exists()


def test_malformed_row_before_the_last_is_an_error(tmp_path):
    path = tmp_path / "summary.csv"
    w = SummaryWriter(path, columns([]))
    w.append({"run_id": "a", "status": "completed"})
    w.close()
    with open(path, "a") as f:
        f.write("b,pade:1\n")
    w = SummaryWriter(path, columns([]))
    w.append({"run_id": "c", "status": "completed"})
    w.close()
    with pytest.raises(SweepError, match="row 3 is malformed"):
        read_rows(path)


@pytest.mark.jsbsim  # the marker check counts every `pitl sweep` as flying; this one is refused first
def test_two_grid_values_of_one_run_are_refused(pitl_main, one_line_exit_2, tmp_path):
    """``Kp=0.04,0.040`` is one run twice: two workers would write one log (a race on its file)."""
    out = tmp_path / "sw"
    res = pitl_main(
        "sweep", "pitch_step", "--orders", "1", "--taus", "0.3,0.2",
        "--grid", "pilot.params.Kp=0.04,0.03,0.040", "--out", out,
    )  # fmt: skip
    one_line_exit_2(
        res,
        "--grid pilot.params.Kp=0.04 --taus 0.2 and --grid pilot.params.Kp=0.040 --taus 0.2",  # τ sorted
        "are the same run",
    )
    assert not out.exists()  # refused before the folder is made
