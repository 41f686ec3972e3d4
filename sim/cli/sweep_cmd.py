"""``pitl sweep``: Padé order × delay (× grid) sweeps with exact-delay baselines."""

from __future__ import annotations

import argparse
import contextlib
import os
import sys
import time
from pathlib import Path

from sim.cli import command_help
from sim.cli.arguments import (
    add_list_argument,
    add_orders_argument,
    add_override_argument,
    delays_s,
    grid_item,
    tolerances_deg,
)
from sim.cli.common import UsageError, usage_checked, writable_dir
from sim.engine.interrupts import interrupts_as_keyboard_interrupt
from sim.sweep.grid import build_points, parse_grid
from sim.sweep.plots import plot_deviation, plot_heatmap, write_min_order
from sim.sweep.runner import (
    DEFAULT_TOLERANCES,
    Progress,
    check_folder,
    locked_folder,
    run_sweep,
)


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "sweep",
        help=command_help("sweep"),
        description="Fly SCENARIO for every Padé order and delay τ (and every "
        "--grid combination), each against its exact-delay baseline.",
    )
    p.add_argument(
        "scenario",
        help="scenario file or shipped name, or a sweep TOML file with a "
        "[sweep] table (options given here override it)",
    )
    add_orders_argument(p)
    p.add_argument(
        "--taus", type=delays_s, metavar="TAUS", help="delays in s: 0.1:0.5:0.05 (stop included) or 0.2,0.3"
    )
    p.add_argument(
        "--grid",
        action="append",
        default=[],
        type=grid_item,
        metavar="KEY=V1,V2",
        help="also sweep a scenario key, e.g. pilot.params.Kp=0.04,0.08 or "
        "=0.02:0.1:0.02 (start:stop:step, stop included; repeatable)",
    )
    p.add_argument(
        "--channel",
        metavar="NAME",
        help="the channel whose delay takes --orders and --taus (pitch, glide_path or a "
        "[task.channels.NAME] table's name; default: the [pilot] loop, pitch); the others keep "
        "the scenario's delays",
    )
    add_override_argument(p, help="fixed scenario override, e.g. pilot.params.Kp=0.05 (repeatable)")
    p.add_argument("--duration", type=float, help="run length in s")
    add_list_argument(
        p,
        "--tolerances",
        tolerances_deg,
        "max|Δθ| tolerances in deg for min_order.csv, spaces or commas "
        f"(default {' '.join(f'{t:g}' for t in DEFAULT_TOLERANCES)})",
        metavar="DEG",
    )
    p.add_argument(
        "--predict",
        action=argparse.BooleanOptionalAction,
        default=False,
        help="add min_order.csv's predicted order and limiting regime (one linearisation and a "
        "prediction from each baseline log, after the runs; see docs/convergence.md); off by default",
    )
    g = p.add_mutually_exclusive_group()
    g.add_argument("--workers", type=int, help="local worker processes (default: CPU count)")
    g.add_argument("--scheduler", metavar="ADDRESS", help="existing dask.distributed scheduler")
    g.add_argument("--dask-local", type=int, metavar="N", help="start a Dask LocalCluster of N workers")
    p.add_argument(
        "--out",
        required=True,
        help="sweep folder (locked while the sweep runs; sweep.json records the sweep)",
    )
    p.add_argument(
        "--resume", action="store_true", help="run only the runs missing from summary.csv (same sweep only)"
    )
    p.set_defaults(handler=handle)


def _pool(args: argparse.Namespace):
    from sim.sweep.pool import DaskPool, LocalPool

    if args.scheduler or args.dask_local is not None:
        if args.dask_local is not None and args.dask_local < 1:
            raise UsageError(f"--dask-local must be >= 1, got {args.dask_local}")
        try:
            import distributed  # noqa: F401
        except ImportError:
            raise UsageError("Dask is not installed: pip install 'pitl[dask]'") from None
        return usage_checked(DaskPool, args.scheduler, args.dask_local)
    workers = args.workers if args.workers is not None else (os.cpu_count() or 1)
    if workers < 1:
        raise UsageError(f"--workers must be >= 1, got {workers}")
    return LocalPool(workers)


def _reporter(stream):
    tty = stream.isatty()
    state = {"last": 0.0}

    def report(p: Progress) -> None:
        eta = "-" if p.eta_s is None else f"{p.eta_s:.0f}s"
        if tty:
            width = 30
            fill = int(width * p.done / p.total) if p.total else width
            stream.write(
                f"\r[{'#' * fill}{'.' * (width - fill)}] {p.done}/{p.total} failed {p.failures} ETA {eta}   "
            )
            stream.flush()
        elif (time.monotonic() - state["last"] >= 5.0 and p.done < p.total) or (
            p.done == p.total and not state.get("final")
        ):
            state["last"] = time.monotonic()
            state["final"] = p.done == p.total
            stream.write(f"sweep: {p.done}/{p.total} done, {p.failures} failed, ETA {eta}\n")
            stream.flush()

    return report


def _apply_sweep_file(args: argparse.Namespace) -> None:
    """Fill options left unset from a sweep TOML file named as SCENARIO."""
    from sim.sweep.config import load_sweep_file

    settings = usage_checked(load_sweep_file, args.scenario)
    if settings is not None:
        if "scenario" not in settings:
            raise UsageError(f"{args.scenario}: [sweep] table has no scenario")
        sweep_file, args.scenario = args.scenario, settings["scenario"]
        for name in ("orders", "taus"):  # parsed and checked by load_sweep_file
            if getattr(args, name) is None and name in settings:
                setattr(args, name, settings[name])
        if args.duration is None and "duration" in settings:
            args.duration = settings["duration"]
        if args.channel is None and "channel" in settings:
            args.channel = settings["channel"]
        if args.tolerances is None and "tolerances" in settings:
            args.tolerances = _file_tolerances(sweep_file, settings["tolerances"])
        args.set = settings.get("set", []) + args.set
        file_grid = [
            g
            for g in settings.get("grid", [])
            if g.partition("=")[0] not in {a.partition("=")[0].strip() for a in args.grid}
        ]
        args.grid = file_grid + args.grid
    for name in ("orders", "taus"):
        if getattr(args, name) is None:
            raise UsageError(f"--{name} is required (or set {name} in a sweep file's [sweep] table)")
    if args.tolerances is None:
        args.tolerances = list(DEFAULT_TOLERANCES)


def _file_tolerances(path: str, text: str) -> list[float]:
    """A sweep file's ``tolerances``, spelt and checked as ``--tolerances``."""
    try:
        return tolerances_deg(text)
    except argparse.ArgumentTypeError as exc:
        raise UsageError(f"{path}: 'sweep.tolerances': {exc}") from None


def _settings(
    args: argparse.Namespace, orders: list[int], taus: list[float], grid: dict[str, list[str]]
) -> dict:
    """What identifies this sweep in ``sweep.json`` (a scenario file by its absolute path)."""
    scenario = Path(args.scenario)
    settings = {
        "scenario": str(scenario.resolve()) if scenario.is_file() else args.scenario,
        "orders": orders,
        "taus": taus,
        "grid": grid,
        "set": list(args.set),
        "duration": args.duration,
    }
    if args.channel is not None:  # a sweep without --channel records what it always did
        settings["channel"] = args.channel
    return settings


def handle(args: argparse.Namespace) -> int:
    from sim.side_process import figure_process

    with contextlib.ExitStack() as stack:
        # two figure processes, forked before any worker or thread starts: they import matplotlib
        # while the runs fly, then draw the heatmap and the deviation plot side by side
        figures = (stack.enter_context(figure_process()), stack.enter_context(figure_process()))
        early = None
        if not (
            args.scheduler or args.dask_local is not None
        ):  # local workers start while the grid is checked
            early = _pool(args)
            stack.callback(early.close)
        return _sweep(args, stack, early, figures)


def _sweep(args: argparse.Namespace, stack: contextlib.ExitStack, pool, figures) -> int:
    """The sweep of ``handle``; ``pool`` already started (local workers) or None (made here);
    ``figures``: the two side processes that draw the plots."""
    _apply_sweep_file(args)
    orders, taus = args.orders, args.taus
    grid = usage_checked(parse_grid, args.grid)
    tolerances = args.tolerances
    if args.duration is not None and not args.duration > 0:
        raise UsageError(f"--duration must be > 0 s, got {args.duration:g}")
    points = usage_checked(
        build_points,
        args.scenario,
        orders,
        taus,
        grid,
        overrides=args.set,
        duration=args.duration,
        channel=args.channel,
    )
    if args.predict and args.channel not in (None, "pitch"):
        raise UsageError(
            f"--predict: the prediction is of the pitch loop's order; not with --channel {args.channel}"
        )
    out = writable_dir(args.out)
    settings = _settings(args, orders, taus, grid)
    with contextlib.ExitStack() as locked:
        usage_checked(locked.enter_context, locked_folder(out))  # refused at once if in use
        finished = usage_checked(check_folder, out, points, resume=args.resume, settings=settings)
        if pool is None:
            pool = _pool(args)
            stack.callback(pool.close)
        report = _reporter(sys.stderr)
        try:
            with interrupts_as_keyboard_interrupt():
                rows = usage_checked(
                    run_sweep,
                    points,
                    out,
                    pool,
                    resume=args.resume,
                    progress=report,
                    settings=settings,
                    finished_rows=finished,
                )
        finally:
            if sys.stderr.isatty():
                sys.stderr.write("\n")
    predict = None
    if args.predict:
        from sim.studies.sweep_prediction import SweepPredictor

        predict = SweepPredictor(out / "runs")
    drawn = [figures[0].submit(plot_heatmap, rows, out / "heatmap.png")]
    drawn.append(figures[1].submit(plot_deviation, rows, out / "deviation.png"))
    write_min_order(rows, out / "min_order.csv", tolerances, predict)
    for job in drawn:
        job.result()
    failed = [r for r in rows if r["status"] != "completed"]
    print(f"sweep: {len(rows)} runs ({len(failed)} not completed) -> {out / 'summary.csv'}")
    for r in failed[:10]:
        print(f"  {r['run_id']} {r['delay']} tau={r['tau']}: {r['status']} ({r['reason']})")
    print(f"min order per τ: {out / 'min_order.csv'}; plots: heatmap.png, deviation.png")
    return 0 if not failed else 1
