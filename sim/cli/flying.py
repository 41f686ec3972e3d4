"""What ``pitl run`` and ``pitl fly`` share: the ``--live`` flags, a paced and streamed flight,
and the report of a run (text table or ``--json``) with its exit code.

Both commands import this module and neither imports the other. Nothing here imports the
engine, Rerun or the devices until a handler calls it: ``pitl run --help`` and
``pitl fly --help`` build their parsers only.
"""

from __future__ import annotations

import argparse
import os
import sys
import traceback
from pathlib import Path
from typing import TYPE_CHECKING

from pilots.errors import PitlError
from sim.cli.arguments import add_bind_argument, live_mode
from sim.cli.common import UsageError, format_table, print_json, usage_checked

if TYPE_CHECKING:  # the engine is imported by the handlers, not for the parsers
    from sim.engine.run import RunResult
    from sim.engine.spec import RunSpec

EXIT_FAILED, EXIT_INTERRUPTED = 1, 130


def add_live_argument(p: argparse.ArgumentParser) -> None:
    """``--live spawn|connect[:URL]|serve[:PORT]|none`` (:func:`sim.cli.arguments.live_mode`) and ``--bind``.

    Parameters
    ----------
    p : argparse.ArgumentParser
    """
    p.add_argument(
        "--live",
        default="none",
        type=live_mode,
        metavar="MODE",
        help="stream the run to Rerun: spawn (a local viewer), connect[:URL] (a running viewer), "
        "serve[:PORT] (gRPC + web viewer), none (default)",
    )
    add_bind_argument(p, "--live spawn or serve")


def check_bind(args: argparse.Namespace) -> None:
    """Refuse ``--bind`` unless ``--live`` starts something that listens (spawn, serve).

    Parameters
    ----------
    args : argparse.Namespace
        The command line (``live``, ``bind``).

    Raises
    ------
    UsageError
        ``--bind`` with ``--live connect`` or ``none``.
    """
    if args.bind is not None and args.live.partition(":")[0] not in ("spawn", "serve"):
        raise UsageError(f"--bind applies to --live spawn and --live serve[:PORT], got --live {args.live}")


def open_live(args: argparse.Namespace):
    """The Rerun stream of ``args.live`` (a ``LiveStream``); a one-line note on stderr where it goes.

    Raises
    ------
    UsageError
        ``--bind`` without a mode that listens, or the stream could not be opened.
    """
    check_bind(args)
    bind = args.bind
    os.environ.setdefault("RUST_LOG", "off")  # rerun's own log lines (read when rerun is imported)
    from sim.realtime.live import describe, open_stream
    from sim.review.viewer_address import DEFAULT_BIND

    live = usage_checked(open_stream, args.live, bind=bind or DEFAULT_BIND)
    if live.stream is not None:
        print(describe(args.live, live), file=sys.stderr)
    return live


def fly_and_report(
    args: argparse.Namespace, spec: RunSpec, log_dir: Path | None, out: Path, realtime: bool
) -> int:
    """Fly ``spec`` paced (``realtime``) and streamed to ``args.live``; report it as ``pitl run`` does.

    Parameters
    ----------
    args : argparse.Namespace
        The command line (``live`` and what :func:`report_run` reads).
    spec : RunSpec
        The run.
    log_dir : Path or None
        Where its log goes (None: not logged).
    out : Path
        The output folder (JSBSim writes into ``out/jsbsim``).
    realtime : bool
        Pace the run to the wall clock.
    """
    from sim.engine.run import InterruptedAfterRun
    from sim.realtime.live import close_live
    from sim.realtime.session import fly

    live = open_live(args)
    try:
        result = usage_checked(
            fly,
            spec,
            log_dir,
            realtime=realtime,
            stream=live.stream,
            viewer=live.viewer,
            output_dir=out / "jsbsim",
        )
    except InterruptedAfterRun as late:  # the run and its log were complete already
        result = late.result
    finally:
        close_live(live)  # bounded: a viewer that went away does not hold pitl
    return report_run(args, spec, result)


def exit_code(results: list[RunResult]) -> int:
    """130 if a run was interrupted, else 0 if every run completed, else 1.

    Parameters
    ----------
    results : list of RunResult
        The runs of one command.
    """
    from sim.engine.run import INTERRUPTED

    if any(r.status == INTERRUPTED[0] for r in results):
        return EXIT_INTERRUPTED
    return 0 if all(r.ok for r in results) else EXIT_FAILED


def show_error(result: RunResult) -> None:
    """The traceback of the exception that ended a run on stderr (not for pitl's own one-line errors).

    Parameters
    ----------
    result : RunResult
        A finished run.
    """
    if result.error is not None and not isinstance(result.error, PitlError):
        traceback.print_exception(result.error, file=sys.stderr)


def report_run(args: argparse.Namespace, spec: RunSpec, result: RunResult) -> int:
    """Print a run's status, metrics and log (a table, or JSON with ``args.json``); its exit code.

    Parameters
    ----------
    args : argparse.Namespace
        The command line (``json``).
    spec : RunSpec
        The run's spec.
    result : RunResult
        The finished run.
    """
    show_error(result)
    data = {
        "status": result.status,
        "reason": result.reason,
        "engine": result.engine,
        "metrics": result.metrics,
        "spec": spec.to_dict(),
        "log": str(result.log_path) if result.log_path else None,
    }
    if args.json:
        print_json(data)
    else:
        print(f"{spec.name}: {result.status} ({result.reason})")
        print(format_table(["metric", "value"], flatten(result.metrics)))
        if result.log_path:
            print(f"log: {result.log_path}")
    return exit_code([result])


def flatten(metrics: dict, prefix: str = "") -> list[list]:
    """Nested metrics → ``[dotted.name, value]`` rows (``-`` for None).

    Parameters
    ----------
    metrics : dict
        A run's metrics (dicts nest).
    prefix : str
        Prepended to every name.
    """
    rows = []
    for key, value in metrics.items():
        if isinstance(value, dict):
            rows += flatten(value, f"{prefix}{key}.")
        else:
            rows.append([f"{prefix}{key}", "-" if value is None else value])
    return rows
