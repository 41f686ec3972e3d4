"""``pitl fly``: a person flies a scenario in real time with a joystick, gamepad, keyboard or a replay.

The stick (after dead zone, invert and gain) is the pilot output: the run is an ordinary
``pitl run`` of ``pilot.kind = "human"``, paced against the wall clock and logged to
``<out>/<scenario>_<aircraft>_human.mcap``; ``--live`` streams it to a Rerun viewer.

Exit codes as ``pitl run``: 0 completed, 1 crashed/diverged/error, 2 bad input (a device that
is not there: one line listing the devices found), 130 interrupted (Ctrl-C, SIGTERM or the
device unplugged) with a finished log.
"""

from __future__ import annotations

import argparse

import aircraft as catalogue
from sim.cli import command_help
from sim.cli.arguments import add_override_argument, input_device
from sim.cli.common import UsageError, usage_checked, writable_dir
from sim.cli.flying import add_live_argument, check_bind, fly_and_report
from sim.engine.interrupts import interrupts_as_keyboard_interrupt


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "fly",
        help=command_help("fly"),
        description="Fly a scenario in real time: your stick replaces the pilot model. "
        "Pull back (positive stick) for nose up.",
    )
    p.add_argument("scenario", help="scenario file or shipped scenario name")
    p.add_argument(
        "--input",
        required=True,
        type=input_device,
        metavar="DEVICE",
        help="joystick[:N] | gamepad[:N] | keyboard | replay:FILE (a CSV with columns time,stick)",
    )
    p.add_argument("--axis", type=int, help="stick axis of the joystick or gamepad (default 1: left stick y)")
    p.add_argument("--invert", action="store_true", default=None, help="negate the stick")
    p.add_argument("--deadzone", type=float, help="dead zone about centre, 0-0.9 (default 0.05)")
    p.add_argument("--stick-gain", type=float, help="pilot output at full stick (default 1)")
    add_live_argument(p)
    p.add_argument(
        "--no-realtime", action="store_true", help="fly a replay as fast as possible (replay:FILE only)"
    )
    p.add_argument("--aircraft", choices=catalogue.names(), help="catalogue aircraft (see `pitl aircraft`)")
    add_override_argument(p)
    p.add_argument("--duration", type=float, help="run length in s")
    p.add_argument("--out", default="out", help="output folder (default: out)")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(handler=handle)


def input_overrides(args: argparse.Namespace) -> list[str]:
    """The ``pilot.*`` overrides of a person's run from the device options."""
    from sim.engine.spec import HUMAN_KIND

    extra = [f'pilot.kind="{HUMAN_KIND}"', f"pilot.input.device={_toml_string(args.input)}"]
    for key, value in (
        ("axis", args.axis),
        ("invert", args.invert),
        ("deadzone", args.deadzone),
        ("stick_gain", args.stick_gain),
    ):
        if value is not None:
            toml = str(value).lower() if isinstance(value, bool) else repr(value)
            extra.append(f"pilot.input.{key}={toml}")
    return extra


def _toml_string(text: str) -> str:
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"') + '"'


def handle(args: argparse.Namespace) -> int:
    from sim.engine.spec import RunSpec
    from sim.realtime.devices import parse_device

    check_bind(args)
    kind, _ = usage_checked(parse_device, args.input)
    if args.no_realtime and kind != "replay":
        raise UsageError(
            f"--no-realtime needs --input replay:FILE (a person flies in real time), got {args.input!r}"
        )
    if args.duration is not None and not args.duration > 0:
        raise UsageError(f"--duration must be > 0 s, got {args.duration:g}")
    with interrupts_as_keyboard_interrupt(keep_outcome=True):
        spec = usage_checked(
            RunSpec.from_scenario,
            args.scenario,
            [*args.set, *input_overrides(args)],
            aircraft=args.aircraft,
            duration=args.duration,
        )
        out = writable_dir(args.out)
        return fly_and_report(args, spec, out, out, realtime=not args.no_realtime)
