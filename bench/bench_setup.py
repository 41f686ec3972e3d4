"""Fixed set-up cost of a run, per catalogue aircraft: spec -> first step, fresh and in a sweep.

Fresh: model load (``JSBSimAircraft``: a fresh ``FGFDMExec`` and ``load_model``), initial
condition and trim, and a whole run of one step with an MCAP recorder (load, trim,
turbulence, the plan and its blocks, the recorder's open, one step, the finish) -- the
cost every run pays before it flies. A loaded FDM reset to its initial condition is not
used: it flies 3e-14 (c172p) to 4e-9 (f16) away from a fresh one (docs/engine.md).

In a sweep (``sim.sweep.reuse``): a local worker's set-up process has loaded and trimmed
the aircraft once and forks a child per run, which is bit-identical to a fresh run. Its
per-run set-up is measured as the difference of two one-step logged sweep tasks
(``sim.sweep.worker.execute``, the deviation and the log included), both from an aircraft
trimmed beforehand: flown in a forked child through ``SetupReuse.execute`` (fork, the task
and row through pipes, the copy-on-write faults, the child's end) less flown in this
process (``sim.engine.setup.hold``, then ``execute``). A fresh set-up is the same task
flown fresh less the held one in this process. The three alternate within each round; the
ratio is taken per round (median, and its range over the rounds), wall time, with this
2-core machine shared. What bounds it: a bare ``os.fork`` of this process (numpy, JSBSim,
mcap loaded, an FDM held), whose child only exits, waited for. The same in CPU time, which
a busy host disturbs less: this process's and its ended children's CPU (``getrusage``);
a forked run's is that of a set-up process started, given n + 1 runs and ended, less the
same with one run, over n.
"""

from __future__ import annotations

import os
import resource
import statistics
import tempfile
import time
from pathlib import Path

import aircraft as catalogue
from bench.common import table
from sim.engine.jsbsim_aircraft import JSBSimAircraft
from sim.engine.run import run
from sim.engine.setup import fresh_trimmed_aircraft, hold, setup_key
from sim.engine.spec import RunSpec
from sim.engine.tasks import make_task
from sim.logs.recorder import McapRecorder
from sim.sweep.reuse import SetupReuse
from sim.sweep.worker import execute
from sim.sweep.worker import make_task as sweep_task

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


REUSE_ROUNDS = 15


def reuse(name: str, rounds: int = REUSE_ROUNDS) -> dict[str, float | list[float]]:
    """Median ms of a one-step sweep task fresh, from a held aircraft, and forked; per-round ratios."""
    one_step = RunSpec.from_scenario("pitch_step", aircraft=name, delay="pade:4", duration=1 / 120)
    key = setup_key(one_step)
    times: dict[str, list[float]] = {"fresh": [], "held": [], "forked": [], "fork": []}
    with tempfile.TemporaryDirectory(prefix="pitl-bench-") as out:
        pool = SetupReuse()
        try:

            def task(label: str, i: int):
                return sweep_task(one_step.to_dict(), f"{label}{i}", out, is_baseline=True)

            for warm in ("fresh", "forked"):  # imports, and the set-up process
                (execute if warm == "fresh" else pool.execute)(task(f"warm-{warm}", 0))
            for i in range(rounds):
                hold(key, fresh_trimmed_aircraft(one_step, out))
                for label, fly in (("held", execute), ("fresh", execute), ("forked", pool.execute)):
                    t0 = time.perf_counter()
                    row = fly(task(label, i))
                    times[label].append(time.perf_counter() - t0)
                    assert row["status"] == "completed", row
                t0 = time.perf_counter()
                if (pid := os.fork()) == 0:  # the floor: a child of this process that does nothing
                    os._exit(0)
                os.waitpid(pid, 0)
                times["fork"].append(time.perf_counter() - t0)
            assert pool.forked == rounds + 1 and pool.set_up == 1
        finally:
            pool.close()
    fresh = [f - h for f, h in zip(times["fresh"], times["held"], strict=True)]
    forked = [f - h for f, h in zip(times["forked"], times["held"], strict=True)]
    ratios = sorted(r / f for r, f in zip(forked, fresh, strict=True))
    floor = sorted(k / f for k, f in zip(times["fork"], fresh, strict=True))
    return {
        "fork": statistics.median(times["fork"]) * 1e3,
        "floor": floor,
        "fresh": statistics.median(fresh) * 1e3,
        "forked": statistics.median(forked) * 1e3,
        "held": statistics.median(times["held"]) * 1e3,
        "ratios": ratios,
    }


CPU_ROUNDS, CPU_RUNS = 5, 10


def _cpu() -> float:
    """CPU s of this process and of its children that ended and were waited for."""
    me, children = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return me.ru_utime + me.ru_stime + children.ru_utime + children.ru_stime


def reuse_cpu(name: str, rounds: int = CPU_ROUNDS, runs: int = CPU_RUNS) -> dict[str, list[float]]:
    """Per round, CPU ms per one-step sweep task: fresh, from a held aircraft, forked (all processes)."""
    one_step = RunSpec.from_scenario("pitch_step", aircraft=name, delay="pade:4", duration=1 / 120)
    key = setup_key(one_step)
    out: dict[str, list[float]] = {"fresh": [], "held": [], "forked": []}
    with tempfile.TemporaryDirectory(prefix="pitl-bench-") as folder:

        def task(label: str, i: int):
            return sweep_task(one_step.to_dict(), f"{label}{i}", folder, is_baseline=True)

        def forked(n: int) -> float:  # a set-up process started, n + 1 runs, ended: all its CPU
            c0 = _cpu()
            pool = SetupReuse()
            try:
                for i in range(n + 1):
                    assert pool.execute(task("forked", i))["status"] == "completed"
            finally:
                pool.close()
            return _cpu() - c0

        execute(task("warm", 0))
        for _ in range(rounds):
            c0 = _cpu()
            for i in range(runs):
                execute(task("fresh", i))
            out["fresh"].append((_cpu() - c0) / runs * 1e3)
            held = 0.0
            for i in range(runs):
                hold(key, fresh_trimmed_aircraft(one_step, folder))
                c0 = _cpu()
                execute(task("held", i))
                held += _cpu() - c0
            out["held"].append(held / runs * 1e3)
            out["forked"].append((forked(runs) - forked(0)) / runs * 1e3)
    return out


def _spread(values: list[float]) -> str:
    values = sorted(values)
    return f"{statistics.median(values):.2f} ({values[0]:.2f} to {values[-1]:.2f})"


def main() -> str:
    rows, wall, cpu = [], [], []
    for name in catalogue.names():
        m = measure(name)
        rows.append([name, f"{m['load']:.1f}", f"{m['trim']:.1f}", f"{m['run']:.1f}"])
        r = reuse(name)
        ratios, floor = r["ratios"], r["floor"]
        assert isinstance(ratios, list) and isinstance(floor, list)
        wall.append(
            [
                name,
                f"{r['held']:.1f}",
                f"{r['fresh']:.1f}",
                f"{r['forked']:.1f}",
                _spread(ratios),
                f"{r['fork']:.1f}",
                f"{statistics.median(floor):.2f}",
            ]
        )
        c = reuse_cpu(name)
        fresh = [f - h for f, h in zip(c["fresh"], c["held"], strict=True)]
        forked = [f - h for f, h in zip(c["forked"], c["held"], strict=True)]
        cpu.append(
            [
                name,
                f"{statistics.median(c['held']):.1f}",
                f"{statistics.median(fresh):.1f}",
                f"{statistics.median(forked):.1f}",
                _spread([k / f for k, f in zip(forked, fresh, strict=True)]),
            ]
        )
    return (
        f"### Set-up cost per run, fresh FDM (pitch_step, Padé-4, median of {ROUNDS}; ms)\n\n"
        + table(["aircraft", "model load", "IC + trim", "one-step logged run (all set-up)"], rows)
        + f"\n\n### Per-run set-up in a sweep, forked from a held set-up: wall (median of {REUSE_ROUNDS}; ms)\n\n"
        + table(
            [
                "aircraft",
                "one-step sweep task, held aircraft",
                "fresh set-up",
                "set-up in a sweep (fork)",
                "sweep / fresh (target <= 0.30)",
                "bare fork + exit + wait",
                "bare fork / fresh (the floor)",
            ],
            wall,
        )
        + f"\n\n### The same in CPU time, every process counted ({CPU_ROUNDS} rounds of {CPU_RUNS} runs; ms/run)\n\n"
        + table(
            [
                "aircraft",
                "one-step sweep task, held aircraft",
                "fresh set-up",
                "set-up in a sweep (fork)",
                "sweep / fresh (target <= 0.30)",
            ],
            cpu,
        )
    )


if __name__ == "__main__":
    print(main())
