"""Fixed set-up cost of a run, per catalogue aircraft: spec -> first step, on a fresh FDM.

Rows: model load (``JSBSimAircraft``: a fresh ``FGFDMExec`` and ``load_model``), initial
condition and trim, and a whole run of one step with an MCAP recorder (load, trim,
turbulence, the plan and its blocks, the recorder's open, one step, the finish) -- the
cost every run pays before it flies. Set-up reuse (a loaded FDM reset to its initial
condition) is not used: a reset FDM flies 3e-14 (c172p) to 4e-9 (f16) away from a fresh one
(docs/engine.md), so these are the fresh-FDM numbers. Median of the rounds.
"""

from __future__ import annotations

import statistics
import tempfile
import time
from pathlib import Path

import aircraft as catalogue
from bench.common import table
from sim.engine.jsbsim_aircraft import JSBSimAircraft
from sim.engine.run import run
from sim.engine.spec import RunSpec
from sim.engine.tasks import make_task
from sim.logs.recorder import McapRecorder

ROUNDS = 7


def measure(name: str, rounds: int = ROUNDS) -> dict[str, float]:
    """Median ms of model load, IC + trim, and a logged one-step run of ``pitch_step`` on ``name``."""
    spec = RunSpec.from_scenario("pitch_step", aircraft=name, delay="pade:4")
    one_step = RunSpec.from_scenario("pitch_step", aircraft=name, delay="pade:4", duration=spec.dt)
    cfg, trim = spec.config, spec.trim_point
    times: dict[str, list[float]] = {"load": [], "trim": [], "run": []}
    with tempfile.TemporaryDirectory(prefix="pitl-bench-") as out:
        run(one_step, out)  # warm-up: imports, file cache, Padé poles
        for _ in range(rounds):
            t0 = time.perf_counter()
            ac = JSBSimAircraft(spec.aircraft.model, out, spec.dt)
            t1 = time.perf_counter()
            ac.set_initial_condition(
                make_task(cfg["task"], trim, cfg["duration_s"], spec.dt).initial_condition()
            )
            ac.trim("bench")
            t2 = time.perf_counter()
            run(one_step, out, McapRecorder(Path(out) / "one.mcap"))
            t3 = time.perf_counter()
            times["load"].append(t1 - t0)
            times["trim"].append(t2 - t1)
            times["run"].append(t3 - t2)
    return {k: statistics.median(v) * 1e3 for k, v in times.items()}


def main() -> str:
    rows = []
    for name in catalogue.names():
        m = measure(name)
        rows.append([name, f"{m['load']:.1f}", f"{m['trim']:.1f}", f"{m['run']:.1f}"])
    return f"### Set-up cost per run, fresh FDM (pitch_step, Padé-4, median of {ROUNDS}; ms)\n\n" + table(
        ["aircraft", "model load", "IC + trim", "one-step logged run (all set-up)"], rows
    )


if __name__ == "__main__":
    print(main())
