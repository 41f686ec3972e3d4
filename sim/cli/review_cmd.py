"""``pitl review``: MCAP run logs, or a sweep folder, → one Rerun recording with an embedded layout.

Where the recording goes: one of ``-o/--save PATH``, ``--spawn`` (a new viewer),
``--connect`` / ``--url URL``, ``--serve``, ``--stdout``; with none of them it is saved to
``review.rrd``. These are the options ``rr.script_setup`` reads (Rerun's script options,
``rr.script_add_args``, but for its ``--headless``: saving a file is the default here, and
``--spawn`` asks for a viewer). ``rr.script_setup`` opens the output and
``rr.script_teardown`` keeps a ``--serve`` server up until Ctrl-C.
"""

from __future__ import annotations

import argparse
import csv
import hashlib
import os
import sys
import uuid
from pathlib import Path

from sim.cli.arguments import selector, viewer_url
from sim.cli.common import UsageError, writable_file

DEFAULT_SAVE = "review.rrd"
_OUTPUTS = ("--save", "--spawn", "--connect/--url", "--serve", "--stdout")


class _Save(argparse.Action):
    """``-o/--save PATH``, remembering which spelling named the file (for messages)."""

    def __call__(self, parser, namespace, values, option_string=None) -> None:  # type: ignore[override]
        namespace.save = values
        namespace.save_flag = option_string


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "review",
        help="overlay run logs (.mcap) in one Rerun recording (.rrd)",
        description="Read run logs (files, or directories searched for .mcap) "
        "and write one Rerun recording where the runs overlay: one "
        "plot per signal group, a 3D view, the specs. The recording is saved to "
        f"{DEFAULT_SAVE} unless another output is chosen: give at most one of "
        f"{', '.join(_OUTPUTS)}. A sweep folder (with summary.csv) opens on an overview of "
        "the sweep, then every run's θ and δe at 10 Hz, then full-rate groups of the runs "
        "--select picks (all of them for up to 20 runs).",
    )
    p.add_argument("paths", nargs="+", metavar="PATH", help=".mcap file or directory")
    p.add_argument(
        "--select",
        action="append",
        default=[],
        type=selector,
        metavar="KEY=VALUE",
        help="keep runs whose metadata match (repeatable; VALUE may be a,b): "
        "e.g. order=4, delay=pade:4, aircraft=c172p, status=completed; for a sweep "
        "folder, summary.csv columns choose the full-rate runs",
    )
    add_output_arguments(p)
    p.set_defaults(handler=handle, save_flag="--save")


def add_output_arguments(parser: argparse.ArgumentParser) -> None:
    """Where the recording goes: the attributes ``rr.script_setup`` reads, at most one given.

    Parameters
    ----------
    parser : argparse.ArgumentParser
    """
    parser.add_argument(
        "-o",
        "--save",
        action=_Save,
        metavar="PATH",
        help=f"save the recording to the .rrd file PATH (default {DEFAULT_SAVE})",
    )
    parser.add_argument("--spawn", action="store_true", help="stream to a new Rerun viewer")
    parser.add_argument(
        "--connect", action="store_true", help="stream to a running Rerun viewer (default address)"
    )
    parser.add_argument(
        "--url",
        type=viewer_url,
        metavar="URL",
        help="stream to the running Rerun viewer at URL (--connect to it)",
    )
    parser.add_argument(
        "--serve",
        action="store_true",
        help="serve the recording to a web viewer from this process until Ctrl-C",
    )
    parser.add_argument(
        "--stdout",
        action="store_true",
        help="write the recording to stdout (e.g. | rerun -); pitl's lines go to stderr",
    )


def choose_output(args: argparse.Namespace) -> None:
    """Settle ``args`` for ``rr.script_setup``: one output, a .rrd file if none was chosen.

    ``--url URL`` means ``--connect`` to it; ``--spawn`` is script_setup's fallback
    (no other output, not ``headless``).

    Parameters
    ----------
    args : argparse.Namespace

    Raises
    ------
    UsageError
        More than one output given.
    """
    if args.url is not None:
        args.connect = True
    given = (args.save is not None, args.spawn, args.connect, args.serve, args.stdout)
    names = (args.save_flag, *_OUTPUTS[1:])
    chosen = [flag for flag, on in zip(names, given, strict=True) if on]
    if len(chosen) > 1:
        raise UsageError(f"give one output of {', '.join(_OUTPUTS)}, got {' and '.join(chosen)}")
    args.headless = not args.spawn
    if not chosen:
        args.save = DEFAULT_SAVE


_SPAWN_INSTEAD = "use --save PATH and open it with rerun PATH, or --serve"


def _spawn_viewer(args: argparse.Namespace) -> None:
    """``--spawn``: start the viewer and wait until it listens, then stream to it (``--connect``).

    Rerun's own spawn looks for the viewer on ``PATH`` only, and when the viewer cannot open
    a window (no display) the recording waits for it for ever, deaf to Ctrl-C and SIGTERM;
    pitl's start finds the viewer next to this interpreter and fails in one line instead.
    """
    if not args.spawn:
        return
    from sim.realtime.live import DEFAULT_URL, SERVE_PORT, spawn_viewer

    args.viewer = spawn_viewer(SERVE_PORT, flag="--spawn", instead=_SPAWN_INSTEAD)
    args.spawn, args.connect, args.url = False, True, DEFAULT_URL


def handle(args: argparse.Namespace) -> int:
    # Rerun's own log lines are off: pitl reports what failed in one line (e.g. no viewer
    # at a --connect URL); RUST_LOG is read when rerun is first imported
    os.environ.setdefault("RUST_LOG", "off")
    import rerun as rr

    from sim.logs.run_log import find_logs, read_logs
    from sim.review.recording import (
        APP_ID,
        log_runs,
        make_blueprint,
        parse_selectors,
        recording_id,
        run_names,
        select,
    )
    from sim.review.sweep import is_sweep_folder

    choose_output(args)
    # with --stdout the recording is stdout: everything pitl says goes to stderr
    say = sys.stderr if args.stdout else sys.stdout
    if len(args.paths) == 1 and is_sweep_folder(args.paths[0]):
        return _review_sweep(args, say)
    selectors = parse_selectors(args.select)
    paths = find_logs(args.paths)
    logs, skipped, truncated = read_logs(paths)
    if not logs:
        raise UsageError(
            skipped[0]
            if len(skipped) == 1
            else f"none of the {len(skipped)} logs is readable (first: {skipped[0]})"
        )
    for why in skipped:  # an unreadable log is left out, not fatal
        print(f"pitl review: warning: skipped {why}", file=sys.stderr)
    chosen = select(logs, selectors)
    if not chosen:
        raise UsageError(f"no run matches --select {' '.join(args.select)} (among {len(logs)} logs)")
    for note in truncated:
        print(f"pitl review: warning: {note}", file=sys.stderr)
    if args.save is not None:
        writable_file(args.save, args.save_flag)
    blueprint = make_blueprint(chosen, run_names(chosen))
    _spawn_viewer(args)
    rec = rr.script_setup(args, APP_ID, recording_id=recording_id(chosen), default_blueprint=blueprint)
    log_runs(rec, chosen)
    _flush(rec, args)
    for log in chosen:
        print(
            f"{log.name}: {log.status}, {log.signals['time'].size} steps, t_end {log.t_end:.2f} s", file=say
        )
    if args.save is not None:
        print(f"wrote {args.save} ({len(chosen)} runs); open with: rerun {args.save}", file=say)
    if args.serve:
        print(f"serving {len(chosen)} runs to the web viewer; Ctrl-C stops", file=say, flush=True)
    rr.script_teardown(args)
    rec.disconnect()
    return 0


def _sweep_logs(folder: Path, rows: list[dict[str, str]]) -> tuple[dict, list[str]]:
    """Run id -> RunLog of every row whose log is readable (in ``folder/runs`` or at its path)."""
    from sim.logs.run_log import read_logs

    paths = []
    for r in rows:
        here = folder / "runs" / f"{r['run_id']}.mcap"
        path = here if here.exists() else Path(r.get("log") or here)
        if path.exists():
            paths.append(path)
    logs, skipped, _ = read_logs(paths)
    return {log.metadata.get("run_id") or log.path.stem: log for log in logs}, skipped


def _min_order_markdown(path: Path) -> str:
    if not path.is_file():
        return ""
    with open(path, newline="") as f:
        table = list(csv.reader(f))
    if len(table) < 2:
        return ""
    lines = ["## min_order.csv", "", "| " + " | ".join(table[0]) + " |", "|" + "---|" * len(table[0])]
    return "\n".join(lines + ["| " + " | ".join(r) + " |" for r in table[1:]])


def _review_sweep(args: argparse.Namespace, say) -> int:
    """``pitl review SWEEPDIR``: overview, every run's key signals, full rate for the chosen runs."""
    import rerun as rr

    from sim.review.recording import APP_ID, parse_selectors
    from sim.review.sweep import blueprint_for, chosen, log_sweep
    from sim.sweep.summary import BASE_COLUMNS, TAIL_COLUMNS, read_rows

    folder = Path(args.paths[0])
    header, rows = read_rows(folder / "summary.csv")
    if not rows or header is None:
        raise UsageError(f"{folder / 'summary.csv'}: no finished runs to review")
    grid_keys = header[len(BASE_COLUMNS) : len(header) - len(TAIL_COLUMNS)]
    full_rows = chosen(rows, parse_selectors(args.select, aliases={}))
    if args.select and not full_rows:
        raise UsageError(f"no run matches --select {' '.join(args.select)} (among {len(rows)} runs)")
    logs, skipped = _sweep_logs(folder, rows)
    for why in skipped:
        print(f"pitl review: warning: skipped {why}", file=sys.stderr)
    full_ids = [r["run_id"] for r in full_rows]
    if args.save is not None:
        writable_file(args.save, args.save_flag)
    states = bool(args.select)  # the pilot states only for runs picked by name
    blueprint = blueprint_for(rows, grid_keys, logs, full_ids, states)
    rid = str(uuid.UUID(hashlib.sha256(str(folder.resolve()).encode()).hexdigest()[:32]))
    _spawn_viewer(args)
    rec = rr.script_setup(args, APP_ID, recording_id=rid, default_blueprint=blueprint)
    log_sweep(rec, rows, grid_keys, logs, full_ids, _min_order_markdown(folder / "min_order.csv"), states)
    _flush(rec, args)
    full = sum(i in logs for i in full_ids)
    print(f"sweep {folder}: {len(rows)} runs, {len(logs)} logs; full rate for {full}", file=say)
    if args.save is not None:
        print(f"wrote {args.save}; open with: rerun {args.save}", file=say)
    if args.serve:
        print("serving the sweep review to the web viewer; Ctrl-C stops", file=say, flush=True)
    rr.script_teardown(args)
    rec.disconnect()
    return 0


CONNECT_TIMEOUT_S = 5.0
"""How long ``--connect`` waits for the viewer to take the recording."""


def _flush(rec, args: argparse.Namespace) -> None:
    """Wait until the recording is out; a viewer that cannot be reached is the user's to fix.

    Raises
    ------
    UsageError
        ``--connect``: no viewer at the URL took the recording within :data:`CONNECT_TIMEOUT_S`.
    """
    if not args.connect:
        rec.flush()
        return
    try:
        rec.flush(timeout_sec=CONNECT_TIMEOUT_S)
    except RuntimeError as exc:  # rerun's flush: the gRPC sink could not deliver
        viewer = getattr(args, "viewer", None)
        if viewer is not None and viewer.poll() is not None:  # it listened, then could not open a window
            raise UsageError(
                f"--spawn: the Rerun viewer did not start (exit {viewer.poll()}; no display?): {_SPAWN_INSTEAD}"
            ) from None
        flag = "--connect (default address)" if args.url is None else f"--url {args.url}"
        raise UsageError(
            f"{flag}: no Rerun viewer took the recording within {CONNECT_TIMEOUT_S:g} s ({exc})"
        ) from None
