"""``pitl aircraft``: list the aircraft catalogue."""

from __future__ import annotations

import argparse

import aircraft as catalogue
from sim.cli import command_help
from sim.cli.common import format_table, print_json


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("aircraft", help=command_help("aircraft"))
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(handler=handle)


def handle(args: argparse.Namespace) -> int:
    entries = [catalogue.load(n) for n in catalogue.names()]
    if args.json:
        print_json(
            [
                {
                    "name": a.name,
                    "model": a.model,
                    "description": a.description,
                    "trim_points": {k: vars(v) for k, v in a.trim_points.items()},
                    "pilot": {"kind": a.pilot_kind, "params": dict(a.pilot_params)},
                    "targets": dict(a.targets),
                }
                for a in entries
            ]
        )
        return 0
    rows = [
        [a.name, a.model, ", ".join(a.trim_points), f"{a.pilot_kind} {dict(a.pilot_params)}", a.description]
        for a in entries
    ]
    print(format_table(["name", "JSBSim model", "trim points", "default pilot", "description"], rows))
    return 0
