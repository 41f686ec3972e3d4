"""Real-time pacing (`pitl fly`, `pitl run --realtime`): lateness at 120 Hz and drift.

A replay-stick run of ``pitch_sum_of_sines`` on the c172p, paced by
:class:`sim.realtime.pacing.Pacer` and logged as ``pitl fly`` logs it (MCAP with the
per-step lateness topic), for :data:`DURATION_S` s of simulated time at 120 Hz. Lateness is
the time from a step's absolute deadline ``t0 + k·dt`` to the moment it steps; reported:
median, p99 (target ≤ 2 ms on this machine) and max over every step, the number of
overruns (a step later than one step), and the drift at the end (wall-clock time at the
last step minus its simulated time; absolute deadlines keep it to that one step's lateness,
target ≤ one step). Also the wall time of the whole run against its simulated span. The
machine is shared: lateness measures the host's scheduling too.
"""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

from bench.common import table

DURATION_S = 60.0


def measure(duration: float = DURATION_S) -> dict:
    from sim.engine.spec import RunSpec
    from sim.realtime.session import fly

    with tempfile.TemporaryDirectory(prefix="pitl-bench-rt-") as tmp:
        csv = Path(tmp) / "stick.csv"
        csv.write_text("time,stick\n0,0\n5,0.1\n10,-0.1\n1000,0\n")
        spec = RunSpec.from_scenario(
            "pitch_sum_of_sines",
            ['pilot.kind="human"', f'pilot.input.device="replay:{csv}"'],
            duration=duration,
        )
        t0 = time.perf_counter()
        result = fly(spec, tmp)
        wall = time.perf_counter() - t0
    stats = dict(result.metrics["realtime"])
    stats["wall_s"] = wall
    stats["status"] = result.status
    return stats


def main(duration: float = DURATION_S) -> str:
    s = measure(duration)
    dt_ms = s["dt_s"] * 1e3
    rows = [
        ["steps paced", str(s["paced_steps"]), ""],
        ["lateness median (ms)", f"{s['lateness_p50_ms']:.3f}", ""],
        ["lateness p99 (ms)", f"{s['lateness_p99_ms']:.3f}", "≤ 2"],
        ["lateness max (ms)", f"{s['lateness_max_ms']:.3f}", ""],
        [f"overruns (> {dt_ms:.2f} ms late)", str(s["overruns"]), ""],
        ["drift at the end (ms)", f"{s['drift_s'] * 1e3:.3f}", f"≤ {dt_ms:.2f}"],
        [f"wall time of a {duration:g}-s run (s)", f"{s['wall_s']:.2f}", ""],
        ["scheduling", s["scheduling"], ""],
    ]
    return table(["quantity", "measured", "target"], rows)


if __name__ == "__main__":
    sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
    print(main(float(sys.argv[1]) if len(sys.argv) > 1 else DURATION_S))
