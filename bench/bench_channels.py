"""Channel plans (one, two and more loops) on the compiled executor vs a bare JSBSim loop.

Each run's plan is taken from the run itself; the bare loop does the same set-up (load,
initial condition, trim) and, per step, exactly that plan's property I/O: the 13 reads, the
weight-on-wheels read at the check rate, every channel's effector write, the wings
leveller's aileron write at its rate when it is on, the autothrottle's throttle writes at
the pilot rate, for as many steps as the run flew; nothing else. Cases: pitch alone (one
channel), the glide path (an outer channel feeding the pitch channel, plus the
autothrottle), roll_step (pitch and roll channels, each with its own exact delay; with a
Padé-10 pitch delay too) and roll_step with its roll channel at a third of the rate. Bare,
compiled and Python runs alternate; the ratio bare/closed is taken per round and reported
as its median with a distribution-free ~90 % interval (order statistics). Target: compiled
>= 0.92.
"""

from __future__ import annotations

import statistics
import tempfile
import time

from bench.common import table
from sim.engine import run as run_module
from sim.engine.jsbsim_aircraft import JSBSimAircraft
from sim.engine.loop import COMPILED_AVAILABLE
from sim.engine.plan import AILERON_CMD, WEIGHT_ON_WHEELS, RunPlan
from sim.engine.run import run
from sim.engine.spec import RunSpec
from sim.engine.tasks import make_task

DURATION = 60.0
REPEAT = 9
TARGET = 0.92
CASES: tuple[tuple[str, str, tuple[str, ...], str | None], ...] = (
    ("pitch (1 channel)", "pitch_step", (), None),
    ("glide path (2 channels + autothrottle)", "glide_path_c172p", (), None),
    ("roll_step (2 channels)", "roll_step", (), None),
    ("roll_step, pitch Padé-10", "roll_step", (), "pade:10"),
    ("roll_step, roll at 40 Hz", "roll_step", ("task.channels.roll.pilot_divisor=3",), None),
)


def flown_plan(spec: RunSpec, out: str) -> tuple[RunPlan, int]:
    """(the plan a run of ``spec`` builds, the number of steps it flew)."""
    plans: list[RunPlan] = []
    make = run_module.plan

    def keep(*args, **kwargs):  # type: ignore[no-untyped-def]
        plans.append(make(*args, **kwargs))
        return plans[-1]

    run_module.plan = keep  # type: ignore[assignment]
    try:
        first = run(spec, out)
    finally:
        run_module.plan = make
    assert first.status == "completed", first.reason
    return plans[0], first.signals["time"].size - 1


def bare_loop(spec: RunSpec, the_plan: RunPlan, out: str, steps: int) -> None:
    """Load, trim, then ``steps`` steps with exactly ``the_plan``'s property reads and writes."""
    cfg = spec.config
    task = make_task(cfg["task"], spec.trim_point, cfg["duration_s"], spec.dt)
    ac = JSBSimAircraft(spec.aircraft.model, out, spec.dt)
    ac.set_initial_condition(task.initial_condition())
    ac.trim("bench")
    r0, r1, r2, r3, r4, r5, r6, r7, r8, r9, r10, r11, r12 = (ac.reader(name) for name in the_plan.reads)
    wow = ac.reader(WEIGHT_ON_WHEELS)
    writes = [
        (ac.writer(name), ch.effector.offset)
        for ch in the_plan.channels
        if ch.effector is not None
        for name in ch.effector.properties
    ]
    aileron = ac.writer(AILERON_CMD) if the_plan.leveller.enabled else None
    at = the_plan.autothrottle
    throttles = (
        [ac.writer(name) for name in the_plan.writes_throttle] if at is not None and at.enabled else []
    )
    sched = the_plan.schedule
    check_div, divisor, lev_div = sched.check_divisor, sched.pilot_divisor, sched.leveller_divisor
    step = ac.step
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
        for w, value in writes:
            w(value)
        if aileron is not None and k % lev_div == 0:
            aileron(0.0)
        step()


def _interval(values: list[float]) -> tuple[float, float]:
    """~90 % distribution-free interval of the median (ranks 2 and n-1 of 9)."""
    s = sorted(values)
    return s[1], s[-2]


def measure(
    scenario: str, overrides: tuple[str, ...], delay: str | None
) -> tuple[int, int, dict[str, list[float]]]:
    """(channels, steps, per-round ratios bare/closed for the compiled and Python executors)."""
    duration = None if scenario.startswith("glide") else DURATION
    spec = RunSpec.from_scenario(scenario, overrides, delay=delay, duration=duration)
    ratios: dict[str, list[float]] = {"compiled": [], "python": []}
    with tempfile.TemporaryDirectory() as out:
        the_plan, steps = flown_plan(spec, out)  # also the warm-up
        for _ in range(REPEAT):
            t0 = time.perf_counter()
            bare_loop(spec, the_plan, out, steps)
            bare = time.perf_counter() - t0  # set-up included, as in the runs
            for engine, name in (("auto", "compiled"), ("python", "python")):
                t0 = time.perf_counter()
                result = run(spec, out, engine=engine)
                ratios[name].append(bare / (time.perf_counter() - t0))
                assert result.engine == name and result.status == "completed", result.reason
    return len(the_plan.channels), steps, ratios


def main() -> str:
    rows = []
    for label, scenario, overrides, delay in CASES:
        n_channels, steps, ratios = measure(scenario, overrides, delay)
        for name in ("compiled", "python"):
            lo, hi = _interval(ratios[name])
            median = statistics.median(ratios[name])
            mark = "" if name == "python" else (" ok" if median >= TARGET else " BELOW TARGET")
            rows.append(
                [label, str(n_channels), name, str(steps), f"{median:.2f}{mark}", f"{lo:.2f}-{hi:.2f}"]
            )
    built = "built" if COMPILED_AVAILABLE else "NOT built: the compiled rows fall back to Python"
    return (
        f"### Channel plans vs bare JSBSim loop (no logging, 120 Hz, set-up included; "
        f"sim.engine._fastloop {built}; median of {REPEAT} paired rounds; target compiled >= {TARGET})\n\n"
        + table(["run", "channels", "executor", "steps", "ratio bare/closed", "~90 % interval"], rows)
    )


if __name__ == "__main__":
    print(main())
