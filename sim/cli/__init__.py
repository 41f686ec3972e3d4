"""The ``pitl`` command line. Each subcommand lives in its own module.

Exit codes:

===  ==========================================================================
0    ok
1    a run did not complete (crashed, diverged, error)
2    bad input: one line on stderr naming the key or flag, what is allowed and the
     value given, no traceback. These are pitl's own errors
     (:class:`pilots.errors.PitlError`: usage, configuration, trim, property, log,
     sweep errors) and an ``OSError`` that names a path (``filename`` set: the user's
     file or folder is missing, in the way or not permitted; the line names it).
3    internal error: any other exception is a bug in pitl; its traceback is
     printed, followed by one line asking to report it. So is an ``OSError`` that
     names no path (a socket, a pipe, a worker gone): pitl's to handle, not the user's,
     and a ``BrokenPipeError`` on anything but stdout.
130  interrupted (SIGINT/SIGTERM), with a finished, readable log
141  stdout was closed early (e.g. ``pitl ... --json | head -c 10``): pitl stops
     quietly, as a program killed by SIGPIPE would (128 + 13)
===  ==========================================================================
"""

from __future__ import annotations

import argparse
import importlib
import os
import select
import sys
import traceback
from collections.abc import Sequence

from pilots.errors import PitlError
from sim.cli.common import UsageError, one_line_warnings
from sim.engine.interrupts import EXIT_INTERRUPTED

EXIT_BAD_INPUT, EXIT_BUG = 2, 3  # 0 and 1 come from the handlers; 130 from sim.engine.interrupts
EXIT_BROKEN_PIPE = 128 + 13
BUG_HINT = "pitl: internal error (a bug): please report it with the traceback above"

# subcommand name -> module (relative to this package) with register(subparsers)
COMMANDS = {
    "pade": ".pade_cmd",
    "run": ".run_cmd",
    "aircraft": ".aircraft_cmd",
    "demo": ".demo_cmd",
    "order": ".order_cmd",
    "paper": ".paper_cmd",
    "review": ".review_cmd",
    "analyze": ".analyze_cmd",
    "sweep": ".sweep_cmd",
    "hq": ".hq_cmd",
    "convergence": ".convergence_cmd",
    "identify": ".identify_cmd",
    "fly": ".fly_cmd",
}


class _Parser(argparse.ArgumentParser):
    """ArgumentParser whose usage errors are one line and exit code 2; no abbreviated flags.

    ``allow_abbrev=False``: a flag is spelt out, so that an abbreviation of one flag cannot
    stand for another (``--pilot`` is the pilot kind in ``run``, never a prefix of a longer
    flag elsewhere).
    """

    def __init__(self, *args, **kwargs) -> None:
        kwargs.setdefault("allow_abbrev", False)
        super().__init__(*args, **kwargs)

    def error(self, message: str) -> None:  # type: ignore[override]
        raise UsageError(f"{self.prog}: {message}")


def build_parser() -> argparse.ArgumentParser:
    """The ``pitl`` parser with every registered subcommand."""
    from sim import __version__

    parser = _Parser(prog="pitl", description="pilot-in-the-loop flight simulation toolkit")
    parser.add_argument("--version", action="version", version=f"pitl {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.required = True
    for module in COMMANDS.values():
        importlib.import_module(module, __name__).register(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``pitl`` console script; returns the exit code (see the module)."""
    try:
        parser = build_parser()
        args = parser.parse_args(argv)
        with one_line_warnings(f"pitl {args.command}"):  # pitl's warnings, one line each
            code = int(args.handler(args) or 0)
        sys.stdout.flush()  # a closed stdout shows here, not at interpreter exit
        return code
    except BrokenPipeError as exc:
        if _stdout_is_closed():
            return _stdout_closed()
        return _os_error(exc)  # another pipe (a worker, a socket) went away
    except PitlError as exc:
        return _bad_input(str(exc))
    except OSError as exc:
        return _os_error(exc)
    except KeyboardInterrupt:
        print("pitl: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except Exception as exc:
        return _bug(exc)


def _bad_input(message: str) -> int:
    print(f"pitl: error: {message}", file=sys.stderr)
    return EXIT_BAD_INPUT


def _os_error(exc: OSError) -> int:
    """Exit 2 for an OSError on a path (the user's file or folder), else a bug (exit 3).

    Call it from the ``except`` clause that caught ``exc`` (a bug prints its traceback).
    """
    if exc.filename is None:
        return _bug(exc)
    return _bad_input(_os_error_line(exc))


def _os_error_line(exc: OSError) -> str:
    """``'path': reason`` (and the second path of a rename/link) for a file-system error."""
    reason = exc.strerror or str(exc) or type(exc).__name__
    if exc.filename2 is not None:
        return f"{str(exc.filename)!r} -> {str(exc.filename2)!r}: {reason}"
    return f"{str(exc.filename)!r}: {reason}"


def _bug(exc: BaseException) -> int:
    """An exception that is nobody's bad input: the traceback, a one-line hint, exit 3.

    The hint blames pitl unless the exception came out of a custom pilot's constructor
    (:func:`sim.engine.custom_pilot.failed_pilot_kind`): then it names that class.
    """
    from sim.engine.custom_pilot import failed_pilot_kind

    traceback.print_exc()
    kind = failed_pilot_kind(exc)
    if kind is None:
        print(BUG_HINT, file=sys.stderr)
    else:
        print(
            f"pitl: custom pilot {kind!r} raised in its constructor (see the traceback above)",
            file=sys.stderr,
        )
    return EXIT_BUG


def _stdout_is_closed() -> bool:
    """Whether nobody reads stdout any more (its pipe or socket reports an error or hang-up)."""
    try:
        poller = select.poll()
        poller.register(sys.stdout.fileno(), select.POLLOUT)
        events = poller.poll(0)
    except (AttributeError, OSError, ValueError):  # no poll() or no file descriptor
        return False
    return any(mask & (select.POLLERR | select.POLLHUP) for _, mask in events)


def _stdout_closed() -> int:
    """The reader of stdout went away: drop what is left unwritten and stop quietly.

    The standard recipe: point stdout at ``/dev/null`` so that the interpreter's
    final flush does not fail again and print a traceback.
    """
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        os.close(devnull)
    except (OSError, ValueError):  # stdout has no file descriptor (e.g. replaced in tests)
        pass
    return EXIT_BROKEN_PIPE
