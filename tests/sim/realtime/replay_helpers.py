"""Shared by the realtime tests: a replay stick file, a person's RunSpec, the expected pilot output."""

from __future__ import annotations

import itertools
import json
from pathlib import Path

import numpy as np

from sim.engine.spec import RunSpec

STICK = [(0.0, 0.0), (0.3, 0.0), (0.4, 0.5), (0.8, 0.5), (0.9, -0.4), (1.5, 0.02)]


def write_replay(folder: Path, rows=STICK) -> Path:
    path = folder / "stick.csv"
    path.write_text("time,stick\n" + "".join(f"{t},{s}\n" for t, s in rows))
    return path


def human_spec(csv: Path, duration: float = 1.5, **mapping) -> RunSpec:
    extra = ['pilot.kind="human"', f'pilot.input.device="replay:{csv}"']
    extra += [f"pilot.input.{k}={json.dumps(v)}" for k, v in mapping.items()]
    return RunSpec.from_scenario("pitch_sum_of_sines", extra, duration=duration)


def expected_output(t: float, rows=STICK, invert=False, deadzone=0.05, gain=1.0) -> float:
    """Linear interpolation of the rows by hand, then the mapping's closed form."""
    for (t0, s0), (t1, s1) in itertools.pairwise(rows):
        if t0 <= t <= t1:
            raw = s0 + (s1 - s0) * (t - t0) / (t1 - t0)
            break
    else:
        raw = rows[0][1] if t < rows[0][0] else rows[-1][1]
    s = -raw if invert else raw
    if abs(s) <= deadzone:
        return 0.0
    return gain * np.sign(s) * (abs(s) - deadzone) / (1 - deadzone)


def wait_for_log(path: Path, ready, process=None, limit_s: float = 60.0):
    """Poll the log being written at ``path`` (its ``.partial``) until ``ready(log)``; return that log.

    The writer flushes a block about every simulated second; a read of the unfinished file keeps
    its complete blocks. Fails if ``process`` (the flight's, if given) ends first or ``limit_s`` pass.
    """
    import time
    import warnings

    from pilots.errors import PitlError
    from sim.logs.run_log import load_run

    partial = path.with_name(path.name + ".partial")
    deadline = time.monotonic() + limit_s
    seen = None
    while True:
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")  # a log cut at its last complete block says so
                seen = load_run(partial) if partial.exists() else None
        except (PitlError, OSError):
            seen = None  # not written far enough yet (or renamed into place just now)
        if seen is not None and seen.signals["time"].size and ready(seen):
            return seen
        assert process is None or process.poll() is None, (
            f"the flight ended (exit {process.returncode}) before its log was ready"
        )
        assert time.monotonic() < deadline, f"{partial}: not ready after {limit_s} s"
        time.sleep(0.05)
