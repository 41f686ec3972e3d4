"""Sweeps on Dask workers that share no disk with the client, and the checks on connect.

Real parts: a `dask scheduler` process, Dask workers in their own processes (one running
as another Unix user who cannot read or write the sweep folder), the `pitl` console script.
"""

from __future__ import annotations

import os
import pwd
import shutil
import subprocess
import sys
import time
from pathlib import Path

import psutil
import pytest

from sim.engine.metrics import deviation
from sim.logs.run_log import load_run

FOREIGN_USER = "pitlsweep"
HERE = Path(__file__).resolve().parent
QUIET = {"stdout": subprocess.DEVNULL, "stderr": subprocess.DEVNULL}


def _wait_workers(address: str, n: int, timeout: float = 60.0) -> None:
    from distributed import Client

    deadline = time.monotonic() + timeout
    while True:
        try:
            with Client(address, timeout=5) as client:
                client.wait_for_workers(n, timeout=max(1.0, deadline - time.monotonic()))
                return
        except (OSError, TimeoutError):
            assert time.monotonic() < deadline, "Dask workers did not come up"
            time.sleep(0.3)


def _foreign_user() -> pwd.struct_passwd:
    """The test's own Unix user (created once, no home, no login)."""
    if os.geteuid() != 0 or shutil.which("useradd") is None:
        pytest.skip("this machine lets the test create no second Unix user (needs root and useradd)")
    try:
        return pwd.getpwnam(FOREIGN_USER)
    except KeyError:
        subprocess.run(
            ["useradd", "--system", "--no-create-home", "--shell", "/usr/sbin/nologin", FOREIGN_USER],
            check=True,
        )
        return pwd.getpwnam(FOREIGN_USER)


@pytest.mark.jsbsim
@pytest.mark.slow
def test_worker_of_another_user_returns_every_log(
    pitl, tmp_path, summary_rows, dask_scheduler, stop_processes
):
    account = _foreign_user()
    out = tmp_path / "private" / "sw"
    out.parent.mkdir(mode=0o700)
    worker = subprocess.Popen(
        [sys.executable, str(HERE / "foreign_worker.py"), FOREIGN_USER, dask_scheduler], **QUIET
    )
    try:
        _wait_workers(dask_scheduler, 1)
        assert psutil.Process(worker.pid).uids().real == account.pw_uid
        from distributed import Client

        with Client(dask_scheduler, timeout=5) as client:  # the worker cannot see the sweep folder
            assert list(client.run(os.access, str(out.parent), os.R_OK).values()) == [False]
            assert list(client.run(os.access, str(out.parent), os.W_OK).values()) == [False]
        res = pitl(
            "sweep", "pitch_step", "--orders", "1-3", "--taus", "0.2,0.3", "--duration", "0.5",
            "--scheduler", dask_scheduler, "--out", out, timeout=120,
        )  # fmt: skip
    finally:
        stop_processes(worker)
    assert res.returncode == 0, res.stderr
    rows = summary_rows(out)
    assert len(rows) == 8 and len({r["run_id"] for r in rows}) == 8
    assert sorted(p.name for p in (out / "runs").iterdir()) == sorted(f"{r['run_id']}.mcap" for r in rows)
    by_id = {r["run_id"]: r for r in rows}
    for r in rows:
        assert r["status"] == "completed" and Path(r["log"]) == out / "runs" / f"{r['run_id']}.mcap"
        log = load_run(r["log"])
        assert log.metadata.get("run_id") == r["run_id"] and log.signals["time"].size > 0
        if r["order"]:  # the deviation the worker computed is the one of the two logs on the client
            truth = deviation(log, load_run(by_id[r["baseline_id"]]["log"]))
            assert float(r["max_abs_dtheta_deg"]) == pytest.approx(truth["max_abs_dtheta_deg"], rel=1e-12)
            assert truth["max_abs_dtheta_deg"] > 0


@pytest.mark.jsbsim
@pytest.mark.slow
def test_worker_of_another_pitl_version_is_named(
    pitl, one_line_exit_2, tmp_path, dask_scheduler, dask_cli, stop_processes
):
    """A worker whose installed pitl says another version is refused by address and version."""
    fake = tmp_path / "site"
    dist = fake / "pitl-9.9.9.dist-info"
    dist.mkdir(parents=True)
    (dist / "METADATA").write_text("Metadata-Version: 2.1\nName: pitl\nVersion: 9.9.9\n")
    env = {**os.environ, "PYTHONPATH": str(fake)}
    worker = subprocess.Popen(
        [dask_cli, "worker", dask_scheduler, "--nworkers", "1", "--nthreads", "1", "--no-dashboard"],
        env=env,
        **QUIET,
    )
    res = _sweep_with(pitl, dask_scheduler, worker, tmp_path / "sw", stop_processes)
    one_line_exit_2(res, "pitl 9.9.9", "tcp://")
    assert not (tmp_path / "sw" / "summary.csv").exists()


def _sweep_with(pitl, scheduler: str, worker: subprocess.Popen, out: Path, stop_processes):
    """A one-run sweep on ``scheduler`` once ``worker`` has joined it; the worker is stopped after."""
    try:
        _wait_workers(scheduler, 1)
        return pitl(
            "sweep", "pitch_step", "--orders", "1", "--taus", "0.2", "--duration", "0.1",
            "--scheduler", scheduler, "--out", out, timeout=60,
        )  # fmt: skip
    finally:
        stop_processes(worker)


def _site_without_pitl(folder: Path) -> Path:
    """A folder linking every entry of this venv's site-packages except pitl's (and the .pth files)."""
    import sysconfig

    folder.mkdir()
    for entry in Path(sysconfig.get_paths()["purelib"]).iterdir():
        if "pitl" not in entry.name and entry.suffix != ".pth":
            (folder / entry.name).symlink_to(entry)
    return folder


@pytest.mark.jsbsim
@pytest.mark.slow
def test_worker_without_pitl_is_named(pitl, one_line_exit_2, tmp_path, dask_scheduler, stop_processes):
    """A real worker process whose Python has Dask but no pitl (no site-packages of its own)."""
    site = _site_without_pitl(tmp_path / "site")
    env = {**os.environ, "PYTHONPATH": str(site)}
    probe = subprocess.run(
        [sys.executable, "-S", "-c", "import distributed, importlib.util as u; print(u.find_spec('sim'))"],
        env=env, cwd=tmp_path, capture_output=True, text=True, check=True,
    )  # fmt: skip
    assert probe.stdout.strip() == "None"
    worker = subprocess.Popen(
        [sys.executable, "-S", "-m", "distributed.cli.dask_worker", dask_scheduler, "--nthreads", "1", "--no-dashboard"],
        env=env, cwd=tmp_path, **QUIET,
    )  # fmt: skip
    res = _sweep_with(pitl, dask_scheduler, worker, tmp_path / "sw", stop_processes)
    one_line_exit_2(res, "pitl is not installed", "tcp://")


@pytest.mark.jsbsim
def test_scheduler_without_workers_is_one_line(pitl, one_line_exit_2, tmp_path, dask_scheduler):
    # the fixture's scheduler answers (sim.sweep.pool.probe_scheduler) and has no workers
    res = pitl(
        "sweep", "pitch_step", "--orders", "1", "--taus", "0.2", "--duration", "0.1",
        "--scheduler", dask_scheduler, "--out", tmp_path / "sw", timeout=60,
    )  # fmt: skip
    one_line_exit_2(res, "has no Dask workers")


@pytest.mark.jsbsim
@pytest.mark.slow
def test_dask_batch_with_a_killer_run_loses_only_that_run(crash_pilot, monkeypatch):
    from sim.sweep.grid import build_points
    from sim.sweep.pool import DaskPool
    from sim.sweep.worker import make_task

    monkeypatch.setenv("PYTHONPATH", crash_pilot["PYTHONPATH"])  # the LocalCluster's workers import it
    points = build_points(
        "pitch_step",
        [1],
        [0.2],
        {"pilot.params.die": ["0", "1", "2"]},
        overrides=['pilot.kind="crashmod:Pilot"'],
        duration=0.1,
    )
    baselines = [p for p in points if p.is_baseline]  # die=0, die=1 (it dies), die=2 (it flies)
    tasks = [make_task(p.spec.to_dict(), p.run_id, None, is_baseline=True) for p in baselines]
    pool = DaskPool(local_workers=1)
    try:
        pool.submit(tasks)  # one batch of three; the second run kills its worker
        rows = []
        deadline = time.monotonic() + 120
        while len(rows) < 3:
            assert time.monotonic() < deadline, rows
            rows += pool.poll(1.0)
    finally:
        pool.close()
    by_id = {r["run_id"]: r for r in rows}
    assert len(rows) == 3 and set(by_id) == {p.run_id for p in baselines}
    assert by_id[baselines[1].run_id]["status"] == "worker_died"
    for p in (baselines[0], baselines[2]):
        assert by_id[p.run_id]["status"] == "completed" and by_id[p.run_id]["log_bytes"]
