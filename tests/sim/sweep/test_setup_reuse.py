"""Set-up reuse (sim.sweep.reuse): runs forked from a held, trimmed aircraft are fresh runs, bit for bit.

The truth is a fresh run of the same spec in this process (``sim.engine.run.run``, which
builds a new FDM, sets its initial condition and trims it): every logged signal is compared
exactly, and so are status, reason and metrics. Every catalogue aircraft, with and without
turbulence; the second run of a set-up is forked from the same set-up process as the first.
"""

from __future__ import annotations

import os
import pickle
import select
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import psutil
import pytest

import aircraft as catalogue
from pilots.errors import TrimError
from sim.engine import setup
from sim.engine.run import run
from sim.engine.spec import RunSpec
from sim.logs.recorder import run_logged
from sim.logs.run_log import RunLog, load_run
from sim.sweep.reuse import SetupReuse
from sim.sweep.worker import make_task

pytestmark = pytest.mark.jsbsim

TURBULENCE = ["turbulence.type='milspec'", "turbulence.severity=4", "turbulence.wind_20ft_kts=30.0"]


def _spec(name: str, overrides: list[str], **kw) -> RunSpec:
    return RunSpec.from_scenario("pitch_step", overrides, aircraft=name, duration=1.0, **kw)


def _same_as_fresh(row: dict, spec: RunSpec, folder: Path) -> RunLog:
    """The forked run's row and log against a fresh logged run of ``spec``; the fresh log."""
    fresh = run_logged(spec, folder / "fresh", name=f"{spec.run_id}-{len(list(folder.glob('fresh/*')))}")
    ours, truth = load_run(row["log"]), load_run(fresh.log_path)
    assert set(ours.signals) == set(truth.signals) and len(truth.signals["time"]) > 1
    for k, v in truth.signals.items():
        assert np.array_equal(ours.signals[k], v, equal_nan=True), (spec.aircraft.model, k)
    assert (row["status"], row["reason"]) == (fresh.status, fresh.reason)
    assert row["metrics"] == fresh.metrics
    return truth


@pytest.mark.parametrize("name", catalogue.names())
def test_forked_runs_are_fresh_runs_bit_for_bit_with_and_without_turbulence(name, tmp_path):
    reuse = SetupReuse()
    try:
        thetas = {}
        for label, overrides in (("still", []), ("turbulent", TURBULENCE)):
            specs = [_spec(name, [*overrides, f"seed={seed}"], delay="pade:3") for seed in (1, 2)]
            assert setup.setup_key(specs[0]) == setup.setup_key(specs[1])  # one set-up for both
            rows = [
                reuse.execute(make_task(s.to_dict(), s.run_id, str(tmp_path), is_baseline=True))
                for s in specs
            ]
            thetas[label] = [
                _same_as_fresh(row, s, tmp_path).signals["theta"] for row, s in zip(rows, specs, strict=True)
            ]
        assert reuse.forked == 4 and reuse.set_up == 1  # still and turbulent air share the trimmed state
    finally:
        reuse.close()
    assert np.array_equal(thetas["still"][0], thetas["still"][1])  # the seed matters only in turbulence
    assert not np.array_equal(thetas["turbulent"][0], thetas["still"][0])
    assert not np.array_equal(thetas["turbulent"][0], thetas["turbulent"][1])


def test_a_new_initial_condition_gets_its_own_set_up(tmp_path):
    reuse = SetupReuse(max_setups=1)
    try:
        cruise = _spec("c172p", [], delay="exact")
        approach = _spec("c172p", ["trim='approach'"], delay="exact")
        specs = [cruise, cruise, approach, approach, cruise]  # one kept: cruise is set up again
        for i, s in enumerate(specs):
            row = reuse.execute(make_task(s.to_dict(), f"{s.run_id}-{i}", str(tmp_path), is_baseline=True))
            _same_as_fresh(row, s, tmp_path)
        assert reuse.set_up == 3 and reuse.forked == 5
    finally:
        reuse.close()


def test_model_output_files_are_written_in_the_runs_own_folder(tmp_path):
    """c172x writes JSBout172B.csv: a forked run's file is the fresh run's, byte for byte, in its folder."""
    spec = RunSpec.from_scenario("pitch_step", aircraft="c172x", duration=0.5)
    held_dir, forked_dir, fresh_dir = tmp_path / "held", tmp_path / "forked", tmp_path / "fresh"
    aircraft = setup.fresh_trimmed_aircraft(spec, held_dir)
    (held_file,) = held_dir.iterdir()
    before = held_file.read_bytes()
    pid = os.fork()
    if pid == 0:
        code = 1
        try:
            setup.hold(setup.setup_key(spec), aircraft)
            del aircraft
            code = 0 if run(spec, forked_dir).ok else 2
        finally:
            os._exit(code)
    _, status = os.waitpid(pid, 0)
    assert os.waitstatus_to_exitcode(status) == 0
    del aircraft
    assert run(spec, fresh_dir).ok
    assert [p.name for p in forked_dir.iterdir()] == [held_file.name]
    fresh = (fresh_dir / held_file.name).read_bytes()
    assert (forked_dir / held_file.name).read_bytes() == fresh
    assert len(fresh) > len(before) and held_file.read_bytes() == before  # the held one's file is left alone


KILL_PILOT = (
    "import os, signal\n"
    "class Pilot:\n"
    "    def __init__(self, dt, Kp=0.04, how=0):\n        self.Kp, self.how = Kp, how\n"
    "    def reset(self):\n        pass\n"
    "    def step(self, error):\n"
    "        if self.how == 1:\n            os._exit(3)\n"
    "        if self.how == 2:\n            os.kill(os.getpid(), signal.SIGKILL)\n"
    "        return self.Kp * error\n"
)


def test_a_run_whose_process_dies_is_its_row_and_the_set_up_goes_on(tmp_path, user_module):
    user_module("killmod", KILL_PILOT)
    reuse = SetupReuse()
    try:
        rows = []
        for how in (0, 1, 2, 0):
            s = _spec("c172p", ['pilot.kind="killmod:Pilot"', f"pilot.params.how={how}"], delay="none")
            rows.append(
                (
                    s,
                    reuse.execute(
                        make_task(s.to_dict(), f"run{how}-{len(rows)}", str(tmp_path), is_baseline=True)
                    ),
                )
            )
        assert [r["status"] for _, r in rows] == ["completed", "worker_died", "worker_died", "completed"]
        assert (
            "exit code 3" in rows[1][1]["reason"] and f"exit code -{signal.SIGKILL}" in rows[2][1]["reason"]
        )
        assert reuse.set_up == 1 and reuse.forked == 4
        _same_as_fresh(rows[3][1], rows[3][0], tmp_path)
    finally:
        reuse.close()


def test_a_set_up_that_fails_is_the_fresh_runs_error(tmp_path):
    """An initial condition JSBSim cannot trim: the row is the fresh path's, and later runs of it are fresh."""
    spec = _spec("c172p", ["trim_overrides.speed_kts=400.0"], delay="exact")  # far beyond what a 172 flies
    with pytest.raises(TrimError) as fresh:
        run(spec)
    reuse = SetupReuse()
    try:
        for i in range(2):
            row = reuse.execute(make_task(spec.to_dict(), f"r{i}", str(tmp_path), is_baseline=True))
            assert row["status"] == "error" and str(fresh.value).splitlines()[0] in row["reason"], row
        assert reuse.set_up == 0 and reuse.forked == 0  # tried once, then fresh
    finally:
        reuse.close()


SWEEP_WITH_REUSE = """
import sys
from pathlib import Path

from sim.sweep.grid import build_points
from sim.sweep.pool import LocalPool
from sim.sweep.runner import run_sweep

if __name__ == "__main__":
    points = build_points("pitch_step", range(1, 21), [0.1 + 0.01 * i for i in range(21)], duration=1.0)
    run_sweep(points, Path(sys.argv[1]), LocalPool(2, reuse_setups=True))
"""


@pytest.mark.slow
def test_kill9_of_a_sweep_leaves_no_worker_or_forked_run(tmp_path):
    script, out = tmp_path / "sweep_with_reuse.py", tmp_path / "sw"
    script.write_text(SWEEP_WITH_REUSE)
    sweep = subprocess.Popen(
        [sys.executable, str(script), str(out)], stderr=subprocess.DEVNULL, env=os.environ.copy()
    )
    try:
        deadline = time.monotonic() + 120
        forked: list[psutil.Process] = []
        family: list[psutil.Process] = []
        while time.monotonic() < deadline and not forked:  # a run forked by a worker
            family = psutil.Process(sweep.pid).children(recursive=True)
            workers = {p.pid for p in psutil.Process(sweep.pid).children()}
            forked = [p for p in family if p.pid not in workers]
            time.sleep(0.02)
        assert forked, family
        sweep.kill()
        sweep.wait(30)
        _, alive = psutil.wait_procs(family, timeout=30)
        assert not alive, alive
    finally:
        if sweep.poll() is None:
            sweep.kill()


def test_a_row_larger_than_a_pipe_write_comes_back_whole(tmp_path):
    """A 5-s baseline's row carries its signals (14 kB): it travels through a file, not one pipe write."""
    spec = RunSpec.from_scenario("pitch_step", duration=5.0, delay="exact")
    reuse = SetupReuse()
    try:
        row = reuse.execute(make_task(spec.to_dict(), "big", str(tmp_path), is_baseline=True))
        assert reuse.forked == 1
    finally:
        reuse.close()
    assert len(pickle.dumps(row)) > 3 * select.PIPE_BUF
    truth = _same_as_fresh(row, spec, tmp_path)
    for k, v in row["baseline_signals"].items():
        assert np.array_equal(v, truth.signals[k])
