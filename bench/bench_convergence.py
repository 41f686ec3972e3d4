"""Convergence study (`pitl convergence`): the default study on ``pitch_step``.

The wall time of :func:`sim.studies.convergence.convergence_study` on ``pitch_step`` with
its defaults (one τ = 0.3 s, the 19 log-spaced orders 1..500, FOH, 120 Hz): the exact run
and 19 Padé runs on JSBSim, the linearisation and 20 linearised runs, the open-loop delay
error, the prediction and the fits; one call after a warm-up run (imports and the Padé
poles cached), target ≤ 10 s. Plus the ``pitl convergence pitch_step --no-plots``
subprocess, once (process start and imports included).
"""

from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

from bench.common import once, table

PITL = Path(sys.executable).with_name("pitl")


def study() -> float:
    from sim.engine.spec import RunSpec
    from sim.studies.convergence import convergence_study

    spec = RunSpec.from_scenario("pitch_step")
    convergence_study(spec, orders=(1, 2), linear=True)  # warm-up: imports, JSBSim's first load
    t, _ = once(lambda: convergence_study(spec))
    return t


def command() -> float:
    start = time.perf_counter()
    subprocess.run([str(PITL), "convergence", "pitch_step", "--no-plots"], check=True, capture_output=True)
    return time.perf_counter() - start


def main() -> str:
    rows = [
        ["`convergence_study(pitch_step)`, defaults (s)", f"{study():.2f}"],
        ["`pitl convergence pitch_step --no-plots` (s)", f"{command():.2f}"],
    ]
    return table(["what", "time"], rows)


if __name__ == "__main__":
    print(main())
