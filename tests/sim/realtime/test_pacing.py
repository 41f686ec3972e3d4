"""The pacer alone: absolute deadlines (no cumulative drift), lateness and overruns, on the real clock.

The paced object is a stepper whose ``step()`` really takes time (``time.sleep``) at chosen
steps; the truth is the wall clock read around the loop and the deadlines ``t0 + k dt``.
"""

from __future__ import annotations

import time

import numpy as np
import pytest

from sim.realtime.pacing import Pacer


class Stepper:
    """Something with a ``step()`` that takes ``slow_s`` at the steps in ``slow_at``."""

    def __init__(self, slow_at: set[int], slow_s: float) -> None:
        self.k, self.slow_at, self.slow_s = 0, slow_at, slow_s

    def step(self) -> bool:
        self.k += 1
        if self.k in self.slow_at:
            time.sleep(self.slow_s)
        return True


def test_a_slow_step_is_an_overrun_and_the_schedule_catches_up() -> None:
    dt, n = 0.005, 100
    pacer = Pacer(dt)
    ac = pacer.wrap(Stepper({30}, 4 * dt))  # step 30 takes four steps' time
    start = time.perf_counter()
    for _ in range(n):
        ac.step()
    wall = time.perf_counter() - start
    pacer.finish()
    late = pacer.lateness()
    assert late.size == n + 1 and late[0] == 0.0
    # step 31 starts >= 3 steps late (step 30 slept 4), step 32 >= 2: two overruns at least
    assert late[31] > 2.5 * dt and late[32] > 1.5 * dt
    assert pacer.overruns >= 2
    assert wall >= n * dt  # nothing steps before its deadline
    # the absolute schedule catches up instead of shifting: a shifted one is ~3 steps late from
    # step 31 on; a loaded machine's wake-ups delay single steps, not the median
    assert np.median(late[40:]) < dt
    stats = pacer.stats()
    assert stats["paced_steps"] == n and stats["overruns"] == pacer.overruns
    assert stats["drift_s"] == pytest.approx(late[-1])
    assert stats["lateness_max_ms"] == pytest.approx(late.max() * 1e3)
    if pacer.scheduling.startswith("SCHED_FIFO"):  # with real-time scheduling, to the step
        assert late[40:].max() < dt and stats["drift_s"] < dt
        assert abs(wall - n * dt) < 2 * dt  # the schedule's total, not n·dt + the slow step's 4·dt


def test_no_cumulative_drift_over_many_steps() -> None:
    dt, n = 0.002, 300
    pacer = Pacer(dt)
    ac = pacer.wrap(Stepper(set(), 0.0))
    for _ in range(n):
        ac.step()
    elapsed = pacer.elapsed()
    pacer.finish()
    assert n * dt <= elapsed < n * dt + dt  # 0.6 s of steps: never behind by a step at the end
    assert np.percentile(pacer.lateness()[1:], 50) < 1e-3
    assert pacer.stats()["scheduling"].startswith(("SCHED_FIFO", "normal"))
