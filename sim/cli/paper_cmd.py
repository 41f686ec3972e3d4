"""``pitl paper``: reproduce the seed paper's tables and figures into a directory."""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from sim.cli import command_help
from sim.cli.common import UsageError, print_json


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "paper",
        help=command_help("paper"),
        description="Write table1.csv, orders.csv, high_order.csv, the PNG "
        "Figures 6-15 and REPORT.md into DIR (created if needed).",
    )
    p.add_argument("--out", required=True, metavar="DIR", help="output directory")
    p.add_argument("--json", action="store_true", help="print the written files as JSON")
    p.set_defaults(handler=handle)


def writable_directory(path: str) -> Path:
    """Create ``path`` if needed and check a file can be written there (else UsageError)."""
    out = Path(path)
    try:
        out.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=out, prefix=".pitl-write-test-"):
            pass
    except OSError as exc:
        reason = exc.strerror or type(exc).__name__
        raise UsageError(
            f"--out {path!r} is not a writable directory ({reason}); give a directory you can write to"
        ) from None
    return out


def handle(args: argparse.Namespace) -> int:
    out = writable_directory(args.out)
    from sim.studies.paper import write_paper

    start = time.perf_counter()
    try:
        result = write_paper(out)
    except OSError as exc:
        raise UsageError(f"--out {args.out!r}: could not write ({exc.strerror or exc})") from None
    elapsed = time.perf_counter() - start
    if args.json:
        print_json(
            {
                "out": str(out),
                "files": [str(f) for f in result.files],
                "seconds": elapsed,
                "timings": result.timings,
            }
        )
        return 0
    for f in result.files:
        print(f)
    print(f"wrote {len(result.files)} files to {out} in {elapsed:.1f} s")
    return 0
