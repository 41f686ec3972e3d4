"""Closed-loop runs (no logging) on both executors vs a bare JSBSim loop, side by side.

Every built-in run kind: pitch with an exact delay, Padé-10, Padé-200 and turbulence,
glide path c172p (exact delay) and 737 (Padé-4). The bare loop does the same set-up
(load, initial condition, trim) and, per step, the same property reads and writes as the
run's plan (13 reads, the elevator write, the check's weight-on-wheels read and the
wings leveller's aileron write at their rates, the autothrottle's throttle writes at the
pilot rate) for as many steps as the run flew; nothing else. The closed loop adds the
plan, the pilot blocks, the checks and the raw rows. Bare, compiled and Python runs
alternate; the ratio bare/closed is taken per round and reported as its median with a
distribution-free ~90 % interval (order statistics).
"""

from __future__ import annotations

import statistics
import tempfile
import time

from bench.common import table
from sim.engine.jsbsim_aircraft import JSBSimAircraft
from sim.engine.loop import COMPILED_AVAILABLE
from sim.engine.plan import (
    AILERON_CMD,
    CHECK_DIVISOR,
    ELEVATOR_CMD,
    LEVELLER_DIVISOR,
    READS,
    WEIGHT_ON_WHEELS,
    throttle_property,
)
from sim.engine.run import run
from sim.engine.spec import RunSpec
from sim.engine.tasks import make_task

DURATION = 60.0
REPEAT = 9
CASES: tuple[tuple[str, str, str, str | None, tuple[str, ...]], ...] = (
    ("pitch exact", "pitch_step", "c172p", "exact", ()),
    ("pitch exact", "pitch_step", "c172x", "exact", ()),
    ("pitch exact", "pitch_step", "737", "exact", ()),
    ("pitch Padé-10", "pitch_step", "c172p", "pade:10", ()),
    ("pitch Padé-10", "pitch_step", "c172x", "pade:10", ()),
    ("pitch Padé-10", "pitch_step", "737", "pade:10", ()),
    ("pitch Padé-200", "pitch_step", "c172p", "pade:200", ()),
    ("pitch turbulence", "pitch_sum_of_sines_turbulence", "c172p", "exact", ()),
    ("glide path exact", "glide_path_c172p", "c172p", "exact", ()),
    ("glide path Padé-4", "glide_path_737", "737", "pade:4", ()),
)


def bare_loop(spec: RunSpec, out: str, steps: int) -> float:
    """Load, trim, then ``steps`` steps with exactly the plan's property reads and writes.

    Returns the time of the steps alone (s), without the set-up.
    """
    cfg = spec.config
    task = make_task(cfg["task"], spec.trim_point, cfg["duration_s"], spec.dt)
    ac = JSBSimAircraft(spec.aircraft.model, out, spec.dt)
    ac.set_initial_condition(task.initial_condition())
    ac.trim("bench")
    r0, r1, r2, r3, r4, r5, r6, r7, r8, r9, r10, r11, r12 = (ac.reader(name) for name in READS.values())
    elevator, aileron, wow = ac.writer(ELEVATOR_CMD), ac.writer(AILERON_CMD), ac.reader(WEIGHT_ON_WHEELS)
    glide = task.has_glide_path
    check_div = 1 if glide else CHECK_DIVISOR
    throttles = (
        [ac.writer(throttle_property(i)) for i in range(ac.engine_count)]
        if glide and cfg["task"]["autothrottle"]["enabled"]
        else []
    )
    divisor = cfg["pilot_divisor"]
    step = ac.step
    start = time.perf_counter()
    for k in range(steps):
        r0()
        r1()
        r2()
        r3()
        r4()
        r5()
        r6()
        r7()
        r8()
        r9()
        r10()
        r11()
        if k % check_div == 0:
            wow()
        if k % divisor == 0:
            for w in throttles:
                w(0.5)
        r12()
        elevator(0.0)
        if k % LEVELLER_DIVISOR == 0:
            aileron(0.0)
        step()
    return time.perf_counter() - start


def _interval(values: list[float]) -> tuple[float, float]:
    """~90 % distribution-free interval of the median (ranks 2 and n-1 of 9)."""
    s = sorted(values)
    return s[1], s[-2]


def measure(scenario: str, aircraft: str, delay: str | None) -> tuple[int, dict[str, list[float]]]:
    """(steps, per-round ratios bare/closed for the compiled and Python executors)."""
    duration = DURATION if scenario.startswith("pitch") else None
    spec = RunSpec.from_scenario(scenario, aircraft=aircraft, delay=delay, duration=duration)
    ratios: dict[str, list[float]] = {"compiled": [], "python": []}
    with tempfile.TemporaryDirectory() as out:
        first = run(spec, out)  # warm-up (Padé poles are cached) and the number of steps flown
        assert first.status == "completed", first.reason
        steps = first.signals["time"].size - 1
        for _ in range(REPEAT):
            t0 = time.perf_counter()
            bare_loop(spec, out, steps)
            bare = time.perf_counter() - t0  # set-up included, as in the runs
            for engine, name in (("auto", "compiled"), ("python", "python")):
                t0 = time.perf_counter()
                result = run(spec, out, engine=engine)
                ratios[name].append(bare / (time.perf_counter() - t0))
                assert result.engine == name and result.status == "completed", result.reason
    return steps, ratios


PADE_ORDER = 200
TARGET = 0.92


def pade_ceiling(rounds: int = REPEAT) -> dict[str, float]:
    """Why Padé-200 stays below the target: per-step times (µs) of the bare loop, the closed
    loop, the compiled Padé-200 block alone, a BLAS matrix-vector product of the same size
    alone, and the block's multiply-adds at the rate of a matrix-matrix product.

    A matrix-vector product reads every entry of the matrix once per step (201×201 doubles,
    320 kB, half of them nonzero here), so its floor is memory traffic, not arithmetic: the
    BLAS ``dgemv`` timed alone (minus the call overhead of a 2×2 one) is that floor; the
    matrix-matrix rate (201×201 times 201×2048, each entry reused 2048 times) is what the
    arithmetic alone would take.
    """
    import numpy as np
    from scipy.linalg.blas import dgemv

    from pilots.delays import PadeDelay
    from sim.engine._fastloop import chain_step_seconds
    from sim.engine.blas_threads import one_blas_thread
    from sim.engine.plan import chain_of

    spec = RunSpec.from_scenario("pitch_step", delay=f"pade:{PADE_ORDER}", duration=DURATION)
    chain = chain_of(PadeDelay(spec.delay.tau, PADE_ORDER, spec.pilot_dt, spec.delay.method))
    assert chain is not None
    matrix = np.asfortranarray(chain[0].matrix)
    vector = np.random.default_rng(0).standard_normal(matrix.shape[1])
    columns = np.random.default_rng(1).standard_normal((matrix.shape[1], 2048))
    small, pair = np.asfortranarray(np.eye(2)), np.ones(2)
    samples: dict[str, list[float]] = {k: [] for k in ("bare", "closed", "block", "dgemv", "gemm")}

    def per_call(func, number: int = 2000) -> float:
        start = time.perf_counter()
        for _ in range(number):
            func()
        return (time.perf_counter() - start) / number

    with tempfile.TemporaryDirectory() as out, one_blas_thread():
        steps = run(spec, out).signals["time"].size - 1
        for _ in range(rounds):
            samples["bare"].append(bare_loop(spec, out, steps) / steps)
            t0 = time.perf_counter()
            run(spec, out)
            samples["closed"].append((time.perf_counter() - t0) / steps)
            samples["block"].append(chain_step_seconds(chain, 20_000))
            full = per_call(lambda: dgemv(1.0, matrix, vector))
            samples["dgemv"].append(full - per_call(lambda: dgemv(1.0, small, pair)))
            t0 = time.perf_counter()
            matrix @ columns
            samples["gemm"].append((time.perf_counter() - t0) / columns.shape[1])
    m = {k: statistics.median(v) * 1e6 for k, v in samples.items()}
    m["nonzero_share"] = np.count_nonzero(matrix) / matrix.size
    m["gemm"] *= m["nonzero_share"]  # only the nonzero multiply-adds
    m["budget"] = m["bare"] * (1 / TARGET - 1)
    m["best_ratio"] = m["bare"] / (m["bare"] + min(m["block"], m["dgemv"]))
    return m


def ceiling_table() -> str:
    """The Padé-200 ceiling as a table (see :func:`pade_ceiling`)."""
    if not COMPILED_AVAILABLE:
        return ""
    m = pade_ceiling()
    verdict = "blocked" if m["best_ratio"] < TARGET else "reachable"
    return (
        f"\n\n### Padé-{PADE_ORDER}, pitch c172p: the ceiling ({verdict} at {TARGET:.2f}x bare)\n\n"
        "Per step, µs (medians of paired rounds): the bare JSBSim loop (steps only); what a run may "
        f"add to it at {TARGET:.2f}x; the compiled closed loop (set-up included); the compiled "
        f"Padé-{PADE_ORDER} block alone, warm (its matrix is block lower triangular, "
        f"{m['nonzero_share']:.0%} nonzero, and only those entries are used); a BLAS dgemv of the "
        "same 201×201 matrix alone (the memory-traffic floor of one matrix-vector product); the "
        "nonzero multiply-adds at this CPU's matrix-matrix rate (arithmetic only); and the best "
        "ratio bare/(bare + the faster of block and dgemv).\n\n"
        + table(
            [
                "bare step",
                f"budget at {TARGET:.2f}",
                "closed step",
                "block alone",
                "dgemv alone",
                "arithmetic only",
                "best ratio",
            ],
            [
                [
                    f"{m['bare']:.2f}",
                    f"{m['budget']:.2f}",
                    f"{m['closed']:.2f}",
                    f"{m['block']:.2f}",
                    f"{m['dgemv']:.2f}",
                    f"{m['gemm']:.2f}",
                    f"{m['best_ratio']:.2f}",
                ]
            ],
        )
    )


def main() -> str:
    rows = []
    for label, scenario, aircraft, delay in ((c[0], c[1], c[2], c[3]) for c in CASES):
        steps, ratios = measure(scenario, aircraft, delay)
        for name in ("compiled", "python"):
            lo, hi = _interval(ratios[name])
            rows.append(
                [
                    label,
                    aircraft,
                    name,
                    str(steps),
                    f"{statistics.median(ratios[name]):.2f}",
                    f"{lo:.2f}-{hi:.2f}",
                ]
            )
    built = "built" if COMPILED_AVAILABLE else "NOT built: the compiled rows fall back to Python"
    return (
        f"### Closed loop vs bare JSBSim loop (no logging, 120 Hz, set-up included; "
        f"sim.engine._fastloop {built}; median of {REPEAT} paired rounds)\n\n"
        + table(["run", "aircraft", "executor", "steps", "ratio bare/closed", "~90 % interval"], rows)
        + ceiling_table()
    )


if __name__ == "__main__":
    print(main())
