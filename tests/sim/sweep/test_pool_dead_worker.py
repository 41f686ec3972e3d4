"""A worker that died before the client noticed: the next batch sent to it is not an error.

The batch stays with the dead worker's runs; ``poll`` sees the death, reports the run it held
as ``worker_died`` and hands the rest to its replacement (a real process, killed for real).
"""

from __future__ import annotations

import os
import signal
import time

import pytest

from sim.engine.spec import RunSpec
from sim.sweep.pool import LocalPool
from sim.sweep.worker import make_task

pytestmark = pytest.mark.jsbsim


def test_a_batch_sent_to_a_worker_that_just_died_is_flown_by_its_replacement(tmp_path):
    config = RunSpec.from_scenario("pitch_step", duration=0.05).to_dict()
    tasks = [make_task(config, f"run{i}", str(tmp_path), is_baseline=True) for i in range(2)]
    pool = LocalPool(1)
    try:
        (worker,) = pool._workers
        os.kill(worker.process.pid, signal.SIGKILL)
        worker.process.join(30)
        assert not worker.process.is_alive()
        pool.submit(tasks)  # its pipe is broken: raised BrokenPipeError, exit 3 from pitl sweep
        rows: list[dict] = []
        deadline = time.monotonic() + 120
        while len(rows) < 2 and time.monotonic() < deadline:
            rows += pool.poll(1.0)
        assert [r["run_id"] for r in rows] == ["run0", "run1"], rows
        assert rows[0]["status"] == "worker_died" and rows[1]["status"] == "completed", rows
        assert pool.restarts == 1
    finally:
        pool.close()
