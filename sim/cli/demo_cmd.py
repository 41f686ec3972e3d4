"""``pitl demo``: the main job — exact delay vs Padé 1, 2, 4, 7 on the c172p, logged and reviewed."""

from __future__ import annotations

import argparse
import sys
import time

from sim.cli import command_help
from sim.cli.common import format_table, print_json, tty_progress, writable_dir


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "demo",
        help=command_help("demo"),
        description="Fly pitch_step on the c172p with the exact delay and Padé "
        "orders 1, 2, 4, 7; write the .mcap logs, one review.rrd "
        "overlaying them, a comparison PNG and a summary table.",
    )
    p.add_argument("--out", default="demo", help="output folder (default: demo)")
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    p.set_defaults(handler=handle)


def handle(args: argparse.Namespace) -> int:
    from sim.engine.interrupts import interrupts_as_keyboard_interrupt
    from sim.studies.demo import run_demo

    out = writable_dir(args.out)
    progress = tty_progress if sys.stderr.isatty() and not args.json else None
    start = time.perf_counter()
    with interrupts_as_keyboard_interrupt():
        result = run_demo(out, progress=progress)
    if args.json:
        print_json({"summary": result.summary, "rrd": str(result.rrd), "png": str(result.png)})
    else:
        rows = [
            [r["delay"], r["status"], r["max_abs_dtheta_deg"], r["rms_dtheta_deg"], r["max_abs_delevator"]]
            for r in result.summary
        ]
        print("pitch_step on c172p (P-TD pilot, τ = 0.3 s): deviation from the exact-delay run")
        print(format_table(["delay", "status", "max|Δθ| deg", "rms Δθ deg", "max|Δδe|"], rows))
        print(f"logs: {out}/*.mcap   plot: {result.png}")
        print(f"review: rerun {result.rrd}    ({time.perf_counter() - start:.1f} s)")
    return 0 if all(r.ok for r in result.runs) else 1
