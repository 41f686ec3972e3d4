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
import contextlib
import csv
import hashlib
import io
import os
import sys
import uuid
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from sim.cli import command_help
from sim.cli.arguments import add_bind_argument, selector, viewer_url
from sim.cli.common import UsageError, usage_checked, writable_file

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
        help=command_help("review"),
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
    add_bind_argument(parser, "--spawn or --serve")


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
        More than one output given, or ``--bind`` without ``--spawn`` or ``--serve``.
    """
    if args.bind is not None and not (args.spawn or args.serve):
        raise UsageError(f"--bind applies to --spawn and --serve, got --bind {args.bind} without them")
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
_CONNECT_INSTEAD = "start a viewer first (rerun), or use --spawn or --serve"


def _open_viewer(args: argparse.Namespace) -> None:
    """Start what ``--spawn`` or ``--serve`` asks for, or probe the ``--connect`` address; then stream there.

    ``--spawn`` starts the native viewer and ``--serve`` a gRPC + web-viewer server
    (:mod:`sim.review.server`, on ``--bind``, default 127.0.0.1); both become ``--connect`` to
    it. Rerun's own spawn looks for the viewer on ``PATH`` only, and when the viewer cannot open
    a window (no display) the recording waits for it for ever, deaf to Ctrl-C and SIGTERM; its
    own serve listens on every interface.

    Raises
    ------
    UsageError
        The viewer or server did not start, or nothing listens at the ``--connect`` address.
    """
    from sim.review.connection import probe_viewer
    from sim.review.server import serve_web, spawn_viewer
    from sim.review.viewer_address import DEFAULT_BIND, client_host, grpc_url, parse_viewer_url

    bind = args.bind or DEFAULT_BIND
    if args.spawn:
        args.viewer = usage_checked(spawn_viewer, SERVE_PORT, bind, flag="--spawn", instead=_SPAWN_INSTEAD)
        args.spawn, args.connect, args.url = False, True, grpc_url(client_host(bind), SERVE_PORT)
    elif args.serve:
        args.server = usage_checked(serve_web, SERVE_PORT, WEB_PORT, bind, flag="--serve")
        args.serve, args.connect, args.url = False, True, args.server.grpc_url
    elif args.connect:
        flag = "--connect (default address)" if args.url is None else f"--url {args.url}"
        address = usage_checked(parse_viewer_url, args.url or DEFAULT_URL, flag)
        usage_checked(probe_viewer, address, flag, _CONNECT_INSTEAD)


SERVE_PORT, WEB_PORT = 9876, 9090
"""``--spawn``'s viewer and ``--serve``'s gRPC port, ``--serve``'s web-viewer port (Rerun's)."""
DEFAULT_URL = "rerun+http://127.0.0.1:9876/proxy"
"""``--connect``'s address."""


@contextlib.contextmanager
def _viewer(args: argparse.Namespace):
    """:func:`_open_viewer`, and the ``--serve`` server stopped at the end whatever happens."""
    from sim.review.server import stop

    _open_viewer(args)
    try:
        yield
    finally:
        server = getattr(args, "server", None)
        if server is not None:
            stop(server.process)


def _serve_until_interrupted(args: argparse.Namespace, runs: str, say) -> None:
    """``--serve``: print the web viewer's address, wait for Ctrl-C (or the server's end)."""
    server = getattr(args, "server", None)
    if server is None:
        return
    from sim.engine.interrupts import interrupts_as_keyboard_interrupt

    print(f"serving {runs} at {server.web_url}; Ctrl-C stops", file=say, flush=True)
    try:
        with interrupts_as_keyboard_interrupt():  # SIGTERM too
            server.process.wait()
    except KeyboardInterrupt:
        print("Ctrl-C received: the server stops", file=say)


def handle(args: argparse.Namespace) -> int:
    # Rerun's own log lines are off: pitl reports what failed in one line (e.g. no viewer
    # at a --connect URL); RUST_LOG is read when rerun is first imported
    os.environ.setdefault("RUST_LOG", "off")

    from sim.logs.run_log import find_logs, read_logs
    from sim.review.recording import (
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
    with _viewer(args):
        with _recording(args, recording_id(chosen), blueprint) as rec:
            log_runs(rec, chosen)
        for log in chosen:
            print(
                f"{log.name}: {log.status}, {log.signals['time'].size} steps, t_end {log.t_end:.2f} s",
                file=say,
            )
        if args.save is not None:
            print(f"wrote {args.save} ({len(chosen)} runs); open with: rerun {args.save}", file=say)
        _serve_until_interrupted(args, f"{len(chosen)} runs", say)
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
    """The sweep's ``min_order.csv`` as a markdown table ("" if absent; skipped with a warning if unfit)."""
    from pilots.errors import ConfigError
    from scenarios.user_files import read_text

    if not path.exists():
        return ""
    try:
        table = list(csv.reader(io.StringIO(read_text(path, "a CSV file", MAX_MIN_ORDER_BYTES), newline="")))
    except (ConfigError, csv.Error) as exc:
        why = str(exc) if isinstance(exc, ConfigError) else f"{path}: {exc}"
        print(f"pitl review: warning: skipped {why}", file=sys.stderr)
        return ""
    if len(table) < 2:
        return ""
    lines = ["## min_order.csv", "", "| " + " | ".join(table[0]) + " |", "|" + "---|" * len(table[0])]
    return "\n".join(lines + ["| " + " | ".join(r) + " |" for r in table[1:]])


def _review_sweep(args: argparse.Namespace, say) -> int:
    """``pitl review SWEEPDIR``: overview, every run's key signals, full rate for the chosen runs."""

    from sim.review.recording import parse_selectors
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
    with _viewer(args):
        with _recording(args, rid, blueprint) as rec:
            log_sweep(
                rec, rows, grid_keys, logs, full_ids, _min_order_markdown(folder / "min_order.csv"), states
            )
        full = sum(i in logs for i in full_ids)
        print(f"sweep {folder}: {len(rows)} runs, {len(logs)} logs; full rate for {full}", file=say)
        if args.save is not None:
            print(f"wrote {args.save}; open with: rerun {args.save}", file=say)
        _serve_until_interrupted(args, "the sweep review", say)
    return 0


MAX_MIN_ORDER_BYTES = 10_000_000
"""Largest ``min_order.csv`` shown in a sweep's review (one row per delay and tolerance)."""


@contextlib.contextmanager
def _recording(args: argparse.Namespace, recording_id: str, blueprint) -> Iterator[Any]:
    """The recording to log into, delivered when the block ends.

    ``--save``: written whole by :func:`sim.review.recording.saved_to` (a full disk is an
    ``OSError`` naming the file, exit 2, and no partial file; Rerun's own file sink would hang in
    its flush). Any other output: opened by ``rr.script_setup`` and delivered by :func:`_flush`.
    """
    import rerun as rr

    from sim.review.recording import APP_ID, saved_to

    if args.save is not None:
        rec = rr.RecordingStream(APP_ID, recording_id=recording_id)
        with saved_to(rec, args.save, blueprint):
            yield rec
        return
    rec = rr.script_setup(args, APP_ID, recording_id=recording_id, default_blueprint=blueprint)
    yield rec
    _flush(rec, args)


CONNECT_TIMEOUT_S = 60.0
"""How long a recording may take to reach the viewer and be closed (a sweep's review is large;
a viewer that is not there is refused at once by the probe, :func:`_open_viewer`)."""


def _flush(rec, args: argparse.Namespace) -> None:
    """Deliver the recording: to a file, or to the viewer within :data:`CONNECT_TIMEOUT_S` (then closed).

    Raises
    ------
    UsageError
        The viewer did not take the recording in time (a spawned one that could not open its
        window, or one that went away or does not answer).
    """
    from sim.review.connection import close_stream

    if not args.connect:
        rec.flush()
        rec.disconnect()
        return
    if close_stream(rec, CONNECT_TIMEOUT_S):
        return
    viewer = getattr(args, "viewer", None)
    if viewer is not None and viewer.poll() is not None:  # it listened, then could not open a window
        raise UsageError(
            f"--spawn: the Rerun viewer did not start (exit {viewer.poll()}; no display?): {_SPAWN_INSTEAD}"
        )
    flag = "--connect (default address)" if args.url is None else f"--url {args.url}"
    if getattr(args, "server", None) is not None:
        flag = "--serve"
    raise UsageError(f"{flag}: the Rerun viewer did not take the recording within {CONNECT_TIMEOUT_S:g} s")
