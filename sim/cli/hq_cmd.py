"""``pitl hq``: handling-qualities and PIO criteria, exact delays against Padé-n."""

from __future__ import annotations

import argparse

import aircraft as catalogue
from pilots.hq.evaluate import COMPARED
from pilots.hq.levels import CATEGORIES
from sim.cli import command_help
from sim.cli.arguments import add_orders_argument, add_override_argument, add_plant_arguments, delay_s
from sim.cli.common import UsageError, format_table, print_json, usage_checked, writable_dir

CRITERIA = ("bandwidth", "loes", "cap", "dropback", "neal_smith", "smith_geddes")
DEFAULT_ORDERS = (1, 2, 4, 8)


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "hq",
        help=command_help("hq"),
        description="Pitch handling-qualities criteria of JSBSim's theta/elevator linearisation at a "
        "scenario's trim point (or of --num/--den), with the exact delays and with each Padé order "
        "standing in for both; the smallest order that keeps each criterion's Level and numbers "
        "(within 1 %). Definitions and sources: docs/handling_qualities.md.",
    )
    p.add_argument("scenario", nargs="?", help="scenario file or shipped name (e.g. pitch_step)")
    p.add_argument(
        "--aircraft",
        choices=catalogue.names(),
        help="catalogue aircraft (scenario mode; see `pitl aircraft`)",
    )
    add_override_argument(p, help="override a scenario key (scenario mode, repeatable)")
    add_plant_arguments(p, what="theta/delta or theta/Fs (instead of a SCENARIO)")
    p.add_argument("--n-alpha", type=float, help="n_alpha in g/rad for CAP (with --num/--den)")
    add_orders_argument(p, DEFAULT_ORDERS)
    p.add_argument(
        "--category",
        default="A",
        type=str.upper,
        choices=CATEGORIES,
        help="flight-phase category (default A)",
    )
    p.add_argument(
        "--fcs-delay", type=float, default=0.0, help="aircraft-side transport delay in s (default 0)"
    )
    p.add_argument("--tau", type=delay_s, default=0.3, help="Neal-Smith pilot delay τ in s (default 0.3)")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.add_argument("--out", default="out", help="folder for the PNGs (default: out)")
    p.add_argument("--no-plots", action="store_true", help="do not write PNGs")
    p.add_argument(
        "--catalogue",
        action="store_true",
        help="print the markdown tables for the catalogue aircraft (criteria, min orders, PIO "
        "cross-check); --fcs-delay defaults to 0.1 s here",
    )
    p.set_defaults(handler=handle)


def _compute(args: argparse.Namespace):
    common = {
        "orders": args.orders,
        "category": args.category,
        "fcs_delay": args.fcs_delay,
        "pilot_delay": args.tau,
    }
    from sim.studies.hq import hq_for_scenario, hq_for_transfer_function

    if (args.num is None) != (args.den is None):
        raise UsageError("--num and --den go together")
    if args.num is not None:
        if args.scenario:
            raise UsageError("give either a SCENARIO or --num/--den, not both")
        num, den = args.num, args.den
        result = usage_checked(hq_for_transfer_function, num, den, n_alpha=args.n_alpha, **common)
        return result, (num, den), "plant"
    if not args.scenario:
        raise UsageError("give a SCENARIO (e.g. pitch_step) or a transfer function with --num and --den")
    if args.n_alpha is not None:
        raise UsageError("--n-alpha goes with --num/--den; in scenario mode it comes from the airspeed")
    from sim.engine.spec import RunSpec

    spec = usage_checked(RunSpec.from_scenario, args.scenario, args.set, aircraft=args.aircraft)
    result, plant = usage_checked(hq_for_scenario, spec, **common)
    return result, plant, spec.name


def handle(args: argparse.Namespace) -> int:
    if args.catalogue:
        from sim.studies.hq import catalogue_report

        fcs = args.fcs_delay if args.fcs_delay else 0.1
        print(usage_checked(catalogue_report, fcs, args.orders))
        return 0
    from sim.side_process import figure_process

    with figure_process(not args.no_plots) as figures:  # matplotlib loads while the numbers are worked out
        result, plant, name = _compute(args)
        plots = []
        if figures is not None:
            from sim.studies.hq import plot_hq

            plots = figures.submit(plot_hq, result, plant, writable_dir(args.out), name).result()
    if args.json:
        result["plots"] = [str(p) for p in plots]
        print_json(result)
        return 0
    s = result["settings"]
    print(
        f"{name}: {result['plant']['source']}, category {s['category']}, fcs delay {s['fcs_delay_s']:g} s, "
        f"pilot delay {s['pilot_delay_s']:g} s"
    )
    models = [("exact", result["exact"])] + [(f"pade:{n}", r) for n, r in result["orders"].items()]
    for crit in CRITERIA:
        if crit not in result["exact"]:
            continue
        keys = list(COMPARED[crit])
        extra = ["pio_prone"] if crit == "smith_geddes" else []
        rows = [
            [label] + [_cell(r[crit].get(k)) for k in keys + extra] + [_cell(r[crit].get("level"))]
            for label, r in models
        ]
        print(f"\n{crit} (min order {_cell(result['min_order'].get(crit))})")
        print(format_table(["delay", *keys, *extra, "level"], rows))
        note = result["exact"][crit].get("note")
        if note:
            print(f"note (exact): {note}")
    mins = result["min_order"]
    print(
        "\nminimum Padé order keeping each Level (and numbers within 1 %): "
        + ", ".join(f"{k} {_cell(v)}" for k, v in mins.items())
    )
    every = None if any(v is None for v in mins.values()) else max(mins.values())
    print(f"every criterion: {_cell(every)}")
    for png in plots:
        print(f"plot: {png}")
    return 0


def _cell(value):
    if value is None:
        return "-"
    if isinstance(value, bool):
        return "yes" if value else "no"
    return value
