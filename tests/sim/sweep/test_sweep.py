"""pitl sweep: grid parsing, row counts, failure isolation, dead workers, kill -9 + resume, Dask."""

from __future__ import annotations

import csv
import os
import signal
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest

from sim.logs.run_log import load_run
from sim.sweep.grid import build_points, parse_grid, parse_orders, parse_taus
from sim.sweep.summary import SummaryWriter, columns, read_rows


def test_parse_ranges_and_lists():
    assert parse_orders("1-10") == list(range(1, 11))
    assert parse_orders("1,2,4") == [1, 2, 4]
    assert parse_taus("0.1:0.5:0.05") == [0.1, 0.15, 0.2, 0.25, 0.3, 0.35, 0.4, 0.45, 0.5]
    assert parse_taus("0.2,0.3") == [0.2, 0.3]
    assert parse_grid(['pilot.kind="a:b","c:d"']) == {"pilot.kind": ['"a:b"', '"c:d"']}
    for bad in ("0", "", "3-1", "x"):
        with pytest.raises(ValueError):
            parse_orders(bad)
    for bad in ("-1", "", "0.1:0.5:0", "0.5:0.1:0.1"):
        with pytest.raises(ValueError):
            parse_taus(bad)


def test_ids_stable_and_baselines():
    a = build_points("pitch_step", [1, 2], [0.2, 0.3], {"pilot.params.Kp": ["0.04", "0.05"]}, duration=5)
    b = build_points("pitch_step", [1, 2], [0.2, 0.3], {"pilot.params.Kp": ["0.04", "0.05"]}, duration=5)
    assert [p.run_id for p in a] == [p.run_id for p in b]
    assert len(a) == 2 * 2 * 3 and len({p.run_id for p in a}) == len(a)
    ids = {p.run_id: p for p in a}
    for p in a:
        if not p.is_baseline:
            base = ids[p.baseline_id]
            assert base.is_baseline and base.tau == p.tau and base.grid == p.grid


def test_summary_torn_last_line_ignored(tmp_path):
    path = tmp_path / "summary.csv"
    w = SummaryWriter(path, columns([]))
    w.append({"run_id": "a", "status": "completed"})
    w.close()
    with open(path, "ab") as f:
        f.write(b"b,pade:1,1,0.2,compl")
    header, rows = read_rows(path)
    assert header == columns([]) and [r["run_id"] for r in rows] == ["a"]
    assert path.read_bytes().endswith(b"\n")


@pytest.mark.jsbsim
@pytest.mark.slow
def test_grid_rows_and_failing_point(pitl, tmp_path, summary_rows):
    out = tmp_path / "sw"
    res = pitl(
        "sweep",
        "pitch_step",
        "--orders",
        "1-2",
        "--taus",
        "0.3",
        "--duration",
        "30",
        "--grid",
        "pilot.params.Kp=0.04,0.12",
        "--workers",
        "2",
        "--out",
        out,
    )
    assert res.returncode == 1, res.stderr
    rows = summary_rows(out)
    assert len(rows) == 2 * 3 and len({r["run_id"] for r in rows}) == 6
    for r in rows:
        assert Path(r["log"]).exists()
        if r["pilot.params.Kp"] == "0.04":
            assert r["status"] == "completed"
        else:
            assert r["status"] == "diverged" and r["reason"].startswith("envelope exceeded: "), r["reason"]
    pade = {
        int(r["order"]): float(r["max_abs_dtheta_deg"])
        for r in rows
        if r["order"] and r["pilot.params.Kp"] == "0.04"
    }
    assert sorted(pade) == [1, 2] and pade[1] > pade[2] > 0  # Padé-2 is closer to the exact delay
    for name in ("heatmap.png", "deviation.png", "min_order.csv"):
        assert (out / name).stat().st_size > 0
    with open(out / "min_order.csv", newline="") as f:
        table = list(csv.DictReader(f))
    assert {float(r["tolerance_deg"]) for r in table} == {0.1, 0.01, 0.001}
    assert "sweep: 6/6 done, 3 failed" in res.stderr  # the three Kp = 0.12 runs diverged


@pytest.mark.jsbsim
@pytest.mark.slow
def test_dead_worker_survived(pitl, tmp_path, summary_rows, crash_pilot):
    out = tmp_path / "sw"
    res = pitl(
        "sweep",
        "pitch_step",
        "--orders",
        "1-2",
        "--taus",
        "0.3,0.2",
        "--duration",
        "5",
        "--set",
        'pilot.kind="crashmod:Pilot"',
        "--grid",
        "pilot.params.die=0,1",
        "--workers",
        "2",
        "--out",
        out,
        env=crash_pilot,
    )
    assert res.returncode == 1, res.stderr
    rows = summary_rows(out)
    assert len(rows) == 12 and len({r["run_id"] for r in rows}) == 12
    died = [r for r in rows if r["pilot.params.die"] == "1"]
    alive = [r for r in rows if r["pilot.params.die"] != "1"]
    assert len(died) == 6 and all(r["status"] == "worker_died" for r in died)
    assert "exit code 3" in died[0]["reason"]
    assert len(alive) == 6 and all(r["status"] == "completed" for r in alive)


@pytest.mark.jsbsim
@pytest.mark.slow
def test_kill9_then_resume_runs_each_once(pitl, tmp_path, summary_rows, pitl_script):
    out = tmp_path / "sw"
    args = [
        "sweep",
        "pitch_step",
        "--orders",
        "1-6",
        "--taus",
        "0.2,0.3",
        "--duration",
        "5",
        "--workers",
        "1",
        "--out",
        str(out),
    ]
    proc = subprocess.Popen(
        [str(pitl_script), *args],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    )
    summary = out / "summary.csv"
    deadline = time.monotonic() + 30
    while time.monotonic() < deadline:
        if summary.exists() and summary.read_text().count("\n") >= 4:
            break
        time.sleep(0.02)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    before = len(summary_rows(out))
    assert 3 <= before < 14
    res = pitl(*args, "--resume")
    assert res.returncode == 0, res.stderr
    rows = summary_rows(out)
    ids = [r["run_id"] for r in rows]
    expected = {p.run_id for p in build_points("pitch_step", range(1, 7), [0.2, 0.3], duration=5)}
    assert len(ids) == 14 and set(ids) == expected
    assert f"{14 - before}/{14 - before} done" in res.stderr
    assert all(r["status"] == "completed" for r in rows)
    assert not list((out / "runs").glob("*.partial"))


@pytest.mark.jsbsim
@pytest.mark.slow
def test_dask_local_matches_local_processes(pitl, tmp_path, summary_rows):
    args = ["sweep", "pitch_step", "--orders", "2", "--taus", "0.25", "--duration", "5"]
    res_a = pitl(*args, "--dask-local", "2", "--out", tmp_path / "dask")
    res_b = pitl(*args, "--workers", "1", "--out", tmp_path / "local")
    assert res_a.returncode == 0 and res_b.returncode == 0, res_a.stderr + res_b.stderr
    a = {r["run_id"]: r for r in summary_rows(tmp_path / "dask")}
    b = {r["run_id"]: r for r in summary_rows(tmp_path / "local")}
    assert set(a) == set(b) and len(a) == 2
    for rid in a:
        assert a[rid]["max_abs_dtheta_deg"] == b[rid]["max_abs_dtheta_deg"]
        sa, sb = load_run(a[rid]["log"]).signals, load_run(b[rid]["log"]).signals
        assert all(np.array_equal(sa[k], sb[k], equal_nan=True) for k in sa)


@pytest.mark.parametrize(
    "extra, message",
    [
        (["--orders", "0", "--taus", "0.3"], "order must be >= 1"),
        (["--orders", "1", "--taus", "-1"], "delay must be > 0"),
        (["--orders", "", "--taus", "0.3"], "empty order list"),
        (["--orders", "1", "--taus", "0.3", "--grid", "pilot.params.Kp="], "empty value list"),
        (
            ["--orders", "1", "--taus", "0.3", "--workers", "2", "--scheduler", "tcp://127.0.0.1:1"],
            "not allowed with",
        ),
        (["--orders", "1", "--taus", "0.3", "--scheduler", "tcp://127.0.0.1:1"], "cannot reach"),
    ],
)
@pytest.mark.jsbsim
def test_bad_input_one_line_exit_2(pitl, tmp_path, extra, message):
    res = pitl("sweep", "pitch_step", *extra, "--out", tmp_path / "sw")
    assert res.returncode == 2
    assert message in res.stderr and len(res.stderr.strip().splitlines()) == 1, res.stderr


@pytest.mark.jsbsim
@pytest.mark.slow
def test_sweep_file(pitl, tmp_path, summary_rows):
    sweep = tmp_path / "sweep.toml"
    sweep.write_text(
        '[sweep]\nscenario = "pitch_step"\norders = [1, 3]\ntaus = "0.2"\n'
        "duration_s = 2.0\ntolerances = [0.5]\n"
        '[sweep.grid]\n"pilot.params.Kp" = [0.04, 0.05]\n'
    )
    res = pitl("sweep", sweep, "--workers", "2", "--out", tmp_path / "sw")
    assert res.returncode == 0, res.stderr
    rows = summary_rows(tmp_path / "sw")
    assert len(rows) == 2 * 3
    assert {r["pilot.params.Kp"] for r in rows} == {"0.04", "0.05"}
    with open(tmp_path / "sw" / "min_order.csv", newline="") as f:
        table = list(csv.DictReader(f))
    assert len(table) == 2 and all(r["tolerance_deg"] == "0.5" for r in table)
    missing = pitl("sweep", "pitch_step", "--taus", "0.2", "--out", tmp_path / "sw2")
    assert missing.returncode == 2 and "--orders is required" in missing.stderr


@pytest.mark.jsbsim
@pytest.mark.slow
def test_dask_dead_worker_recorded(pitl, tmp_path, summary_rows, crash_pilot):
    res = pitl(
        "sweep",
        "pitch_step",
        "--orders",
        "1",
        "--taus",
        "0.3",
        "--duration",
        "2",
        "--set",
        'pilot.kind="crashmod:Pilot"',
        "--grid",
        "pilot.params.die=0,1",
        "--dask-local",
        "2",
        "--out",
        tmp_path / "sw",
        env=crash_pilot,
    )
    assert res.returncode == 1, res.stderr
    rows = summary_rows(tmp_path / "sw")
    assert len(rows) == 4
    assert {r["status"] for r in rows if r["pilot.params.die"] == "1"} == {"worker_died"}
    assert {r["status"] for r in rows if r["pilot.params.die"] == "0"} == {"completed"}


@pytest.mark.jsbsim
def test_worker_compares_against_the_baseline_it_flew_as_against_its_log(tmp_path):
    from sim.engine.metrics import deviation
    from sim.sweep.worker import DEVIATION_KEYS, baseline_signals, execute, make_task

    base, pade = build_points("pitch_step", [3], [0.25], duration=3.0)
    runs = tmp_path / "runs"
    runs.mkdir()
    flown = execute(make_task(base.spec.to_dict(), base.run_id, str(runs), is_baseline=True))
    assert flown["status"] == "completed" and set(flown["baseline_signals"]) == {
        "time",
        "theta",
        "elevator_cmd",
    }
    from_log = baseline_signals(load_run(runs / f"{base.run_id}.mcap").signals)
    rows = [
        execute(make_task(pade.spec.to_dict(), pade.run_id, folder, is_baseline=False, baseline=signals))
        for folder, signals in ((str(runs), flown["baseline_signals"]), (None, from_log))
    ]
    assert all(rows[0][k] is not None and rows[0][k] > 0 for k in DEVIATION_KEYS)
    assert [rows[0][k] for k in DEVIATION_KEYS] == [rows[1][k] for k in DEVIATION_KEYS]
    # no runs_dir: the log comes back as bytes, the same log the worker would have written
    assert "log_bytes" not in rows[0] and rows[1]["log"] == ""
    (tmp_path / "back.mcap").write_bytes(rows[1]["log_bytes"])
    a, b = load_run(rows[0]["log"]), load_run(tmp_path / "back.mcap")
    assert all(np.array_equal(a.signals[k], b.signals[k], equal_nan=True) for k in a.signals)
    # the deviation is the one computed from both logs
    truth = deviation(a, load_run(runs / f"{base.run_id}.mcap"))
    assert [rows[0][k] for k in DEVIATION_KEYS] == [truth[k] for k in DEVIATION_KEYS]
    no_base = execute(make_task(pade.spec.to_dict(), pade.run_id, None, is_baseline=False, baseline_note="x"))
    assert no_base["max_abs_dtheta_deg"] is None and "no deviation: x" in no_base["reason"]


CRASH_ONCE_PILOT = """
import os
class Pilot:
    def __init__(self, dt, Kp=0.04):
        self.Kp = Kp
    def reset(self):
        flag = os.environ["PITL_TEST_FLAG"]
        if not os.path.exists(flag):  # the first run to start, anywhere, kills its worker
            open(flag, "w").close()
            os._exit(3)
    def step(self, error):
        return self.Kp * error
"""


@pytest.mark.jsbsim
@pytest.mark.slow
def test_pade_runs_of_a_failed_baseline_say_so_and_are_not_retried(pitl, tmp_path, summary_rows, user_module):
    env = {**user_module("oncemod", CRASH_ONCE_PILOT), "PITL_TEST_FLAG": str(tmp_path / "died")}
    out = tmp_path / "sw"
    args = ["sweep", "pitch_step", "--orders", "1-3", "--taus", "0.2", "--duration", "0.5"]
    args += ["--set", 'pilot.kind="oncemod:Pilot"', "--workers", "2", "--out", out]
    res = pitl(*args, env=env)
    assert res.returncode == 1, res.stderr
    rows = summary_rows(out)
    assert len(rows) == 4
    base = [r for r in rows if r["delay"] == "exact"]
    pade = [r for r in rows if r["delay"] != "exact"]
    # baselines first: the run that died was the baseline, its Padé runs flew after it
    assert len(base) == 1 and base[0]["status"] == "worker_died"
    assert rows[0]["run_id"] == base[0]["run_id"]
    for r in pade:
        assert r["status"] == "completed" and r["max_abs_dtheta_deg"] == ""
        assert f"no deviation: baseline {base[0]['run_id']} worker_died" in r["reason"], r["reason"]
    again = pitl(*args, "--resume", env=env)
    assert again.returncode == 1 and "0/0 done" in again.stderr, again.stderr
    assert summary_rows(out) == rows


@pytest.mark.jsbsim
def test_short_runs_travel_in_batches_each_row_once(tmp_path):
    from sim.sweep.pool import LocalPool
    from sim.sweep.runner import run_sweep

    points = build_points("pitch_step", range(1, 9), [0.1, 0.2, 0.3, 0.4], duration=0.05)
    pool = LocalPool(2)
    try:
        rows = run_sweep(points, tmp_path / "sw", pool)
    finally:
        pool.close()
    assert len(rows) == 36 and {r["run_id"] for r in rows} == {p.run_id for p in points}
    assert all(r["status"] == "completed" for r in rows)
    # several runs per task once the run time is known; how many tasks depends on when each
    # baseline's row comes back (its Padé runs are released then, spread over the free slots),
    # so only "fewer tasks than runs" is certain: one run per task would be 36
    assert pool.batches < len(points)
    _, written = read_rows(tmp_path / "sw" / "summary.csv")
    assert [r["run_id"] for r in written] == [r["run_id"] for r in rows]
    pos = {r["run_id"]: i for i, r in enumerate(written)}
    assert all(pos[p.baseline_id] < pos[p.run_id] for p in points if p.baseline_id)
