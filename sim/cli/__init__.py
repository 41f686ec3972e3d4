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

# subcommand name -> (module relative to this package with register(subparsers), its one-line help).
# The help is here so that ``pitl --help`` lists every command without importing its module.
COMMANDS: dict[str, tuple[str, str]] = {
    "pade": (".pade_cmd", "poles and accuracy of a Padé delay approximant"),
    "run": (".run_cmd", "fly a scenario with JSBSim in the loop"),
    "aircraft": (".aircraft_cmd", "list the aircraft catalogue"),
    "demo": (".demo_cmd", "exact vs Padé-n pitch tracking on the c172p: logs, review.rrd, PNG"),
    "order": (".order_cmd", "minimum Padé order for a tolerance δ"),
    "paper": (".paper_cmd", "reproduce the seed paper (tables, figures, REPORT.md)"),
    "review": (".review_cmd", "overlay run logs (.mcap) in one Rerun recording (.rrd)"),
    "analyze": (".analyze_cmd", "linear margins, critical gain and PIO frequency of the pilot loop"),
    "sweep": (".sweep_cmd", "sweep Padé order × delay against the exact delay"),
    "hq": (
        ".hq_cmd",
        "handling-qualities and PIO criteria (bandwidth, LOES, CAP, dropback, Neal-Smith, Smith-Geddes)",
    ),
    "convergence": (
        ".convergence_cmd",
        "closed-loop deviation against Padé order: regimes, their cause, predicted orders",
    ),
    "identify": (
        ".identify_cmd",
        "identify the pilot of tracking runs: describing function and fitted model",
    ),
    "fly": (".fly_cmd", "fly a scenario yourself, in real time (joystick, gamepad, keyboard or a replay)"),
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


def command_help(name: str) -> str:
    """The one-line help of subcommand ``name``, as ``pitl --help`` lists it.

    Parameters
    ----------
    name : str
        A key of :data:`COMMANDS`.
    """
    return COMMANDS[name][1]


class _VersionAction(argparse._VersionAction):
    """``--version``: reads pitl's version from the installed metadata only when asked."""

    def __call__(self, parser, namespace, values, option_string=None):  # type: ignore[no-untyped-def]
        from sim import __version__

        self.version = f"pitl {__version__}"
        super().__call__(parser, namespace, values, option_string)


def build_parser(command: str | None = None) -> argparse.ArgumentParser:
    """The ``pitl`` parser with every registered subcommand.

    Parameters
    ----------
    command : str, optional
        Build only this subcommand's parser in full (importing its module); every other
        subcommand gets a bare parser, enough for ``pitl --help`` to list it (a name that
        is not a subcommand, such as ``""``: only bare parsers). Default: every
        subcommand in full.
    """
    parser = _Parser(prog="pitl", description="pilot-in-the-loop flight simulation toolkit")
    parser.add_argument("--version", action=_VersionAction)
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.required = True
    for name, (module, summary) in COMMANDS.items():
        if command is None or name == command:
            importlib.import_module(module, __name__).register(sub)
        else:
            sub.add_parser(name, help=summary)
    return parser


def _command_in(argv: Sequence[str]) -> str | None:
    """The subcommand ``argv`` names (its first word that is not an option), if it names one.

    ``pitl``'s own options (``--version``, ``--help``) take no value, so the first word that
    does not start with ``-`` is the subcommand; ``None`` when there is none (``pitl
    --version``), so that no subcommand's module is imported.
    """
    words = iter(argv)
    for word in words:
        if word == "--":  # what follows is positional
            word = next(words, "")
        elif word.startswith("-"):
            continue
        return word if word in COMMANDS else None
    return None


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``pitl`` console script; returns the exit code (see the module)."""
    try:
        words = sys.argv[1:] if argv is None else list(argv)
        parser = build_parser(_command_in(words) or "")
        args = parser.parse_args(words)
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
