"""``pitl run``: fly one scenario (or one per delay variant with --compare).

Exit codes:

* 0: the run (every run with ``--compare``) completed;
* 1: a run did not complete: crashed, diverged or error. Its status and reason are
  printed; for an exception (a pilot class that raised, a bug) its traceback goes to
  stderr;
* 2: bad input, one line on stderr; also a log that cannot be written (a full disk):
  the line names the ``.partial`` file, which reads back up to its last complete block;
* 130: interrupted by SIGINT (Ctrl-C) or SIGTERM at any moment. The run in flight ends as
  ``interrupted`` with a finished, readable ``.mcap`` (no ``.partial`` is left), and
  ``--compare`` flies no further variant. A signal before the log exists leaves no log;
  one after the run's log is finished changes nothing (the run's own code stands).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import TYPE_CHECKING

import aircraft as catalogue
from sim.cli import command_help
from sim.cli.arguments import DELAY_RANGE, add_override_argument, delay, delay_list, delay_s
from sim.cli.common import UsageError, format_table, print_json, tty_progress, usage_checked, writable_dir
from sim.cli.flying import add_live_argument, check_bind, exit_code, fly_and_report, report_run, show_error
from sim.engine.interrupts import interrupts_as_keyboard_interrupt

if TYPE_CHECKING:  # the engine is imported by the handler, not for the parser
    from sim.engine.spec import RunSpec


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "run",
        help=command_help("run"),
        description="Fly a scenario (a .toml file or a shipped name such as "
        "pitch_step) and print its metrics.",
    )
    p.add_argument("scenario", help="scenario file or shipped scenario name")
    p.add_argument("--aircraft", choices=catalogue.names(), help="catalogue aircraft (see `pitl aircraft`)")
    p.add_argument("--pilot", help="pilot kind, e.g. P-TD, PD-1O-TD, or package.module:Class")
    p.add_argument("--delay", type=delay, metavar="DELAY", help="exact | none | pade:N")
    p.add_argument("--tau", type=delay_s, help=f"pilot reaction delay in s ({DELAY_RANGE})")
    add_override_argument(p)
    p.add_argument("--duration", type=float, help="run length in s")
    p.add_argument("--out", default="out", help="output folder (default: out)")
    p.add_argument(
        "--compare",
        type=delay_list,
        metavar="DELAYS",
        help="comma list of delays, e.g. exact,pade:1,pade:2,pade:4,pade:8; human:LOG puts a "
        "person's run (a pitl fly log of the same scenario) beside them",
    )
    p.add_argument("--no-log", action="store_true", help="do not write the .mcap run logs")
    p.add_argument(
        "--realtime",
        action="store_true",
        help="pace the run against the wall clock (Python executor; lateness in the metrics)",
    )
    add_live_argument(p)
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(handler=handle)


def _spec(args: argparse.Namespace) -> RunSpec:
    from sim.engine.spec import RunSpec

    if args.duration is not None and not args.duration > 0:
        raise UsageError(f"--duration must be > 0 s, got {args.duration:g}")
    return usage_checked(
        RunSpec.from_scenario,
        args.scenario,
        args.set,
        aircraft=args.aircraft,
        pilot=args.pilot,
        delay=args.delay,
        tau=args.tau,
        duration=args.duration,
    )


def handle(args: argparse.Namespace) -> int:
    # SIGTERM too: a signal is exit 130, until the (last) run's log is finished
    from sim.engine.run import InterruptedAfterRun, run

    if not args.no_log:
        from sim.logs.recorder import run_logged  # mcap's writer and protobuf: only for a log
    check_bind(args)
    with interrupts_as_keyboard_interrupt(keep_outcome=True):
        spec = _spec(args)
        out = writable_dir(args.out)
        if args.compare:
            if args.realtime or args.live != "none":
                raise UsageError("--compare flies its runs as fast as possible: drop --realtime and --live")
            return _compare(args, spec, out)
        if args.realtime or args.live != "none":
            return fly_and_report(args, spec, None if args.no_log else out, out, realtime=args.realtime)
        try:
            if spec.is_human_pilot:  # a person's stick, handed to the engine (unpaced, as fast as it reads)
                result = usage_checked(_fly_human, spec, None if args.no_log else out, out / "jsbsim")
            elif args.no_log:
                result = usage_checked(run, spec, out / "jsbsim")
            else:
                result = usage_checked(run_logged, spec, out, output_dir=out / "jsbsim")
        except InterruptedAfterRun as late:  # the run and its log were complete already
            result = late.result
        return report_run(args, spec, result)


def _fly_human(spec: RunSpec, log_dir: Path | None, output_dir: Path):
    """A person's run as ``pitl run`` flies it: not paced, logged under :func:`log_name`'s name."""
    from sim.logs.recorder import log_name
    from sim.realtime.session import fly

    return fly(spec, log_dir, realtime=False, name=log_name(spec), output_dir=output_dir)


def _compare(args: argparse.Namespace, spec: RunSpec, out: Path) -> int:
    from sim.engine.metrics import deviation
    from sim.studies.compare import compare, load_human, parse_variants, plot_comparison, split_humans

    delay = spec.delay
    variants = usage_checked(parse_variants, args.compare, delay.tau, delay.method)
    humans = [usage_checked(load_human, path, spec) for path in usage_checked(split_humans, args.compare)[1]]
    progress = tty_progress if sys.stderr.isatty() and not args.json else None
    # a signal stops it (exit 130) until the last run's log is finished; then it is dropped
    baseline, results = usage_checked(
        compare, spec, variants, out / "jsbsim", None if args.no_log else out, progress=progress
    )
    for res in results:
        show_error(res)
    labels = [v.label for v in variants]
    human_labels = [f"human:{h.name}" for h in humans]
    png = out / f"{spec.name}_compare.png"
    plot_comparison(
        [*results, *humans],
        labels + human_labels,
        png,
        f"{spec.name}: exact delay vs Padé orders (τ = {delay.tau:g} s, {spec.config['aircraft']})",
    )
    runs = []
    for res, label in zip(results, labels, strict=True):
        if label == "exact":
            continue
        runs.append(
            {
                "delay": label,
                "status": res.status,
                "reason": res.reason,
                "metrics": res.metrics,
                "deviation": deviation(res, baseline),
                "log": str(res.log_path) if res.log_path else None,
            }
        )
    for log, label in zip(humans, human_labels, strict=True):
        runs.append(
            {
                "delay": label,
                "status": log.status,
                "reason": log.reason,
                "metrics": log.metrics,
                "deviation": deviation(log, baseline),
                "log": str(log.path),
            }
        )
    if args.json:
        print_json(
            {
                "baseline": "exact",
                "baseline_status": baseline.status,
                "baseline_metrics": baseline.metrics,
                "runs": runs,
                "plot": str(png),
            }
        )
    else:
        rows = [
            [
                r["delay"],
                r["status"],
                r["deviation"]["max_abs_dtheta_deg"],
                r["deviation"]["rms_dtheta_deg"],
                r["deviation"]["max_abs_delevator"],
            ]
            for r in runs
        ]
        print(f"{spec.name}: deviation from the exact-delay run ({baseline.status})")
        print(format_table(["delay", "status", "max|Δθ| deg", "rms Δθ deg", "max|Δδe|"], rows))
        print(f"plot: {png}")
    return exit_code(results)
