"""``pitl convergence``: how the closed-loop deviation falls with the Padé order, and why.

Exit codes: 0 every run completed; 1 a run did not complete (its row says so); 2 bad input.
"""

from __future__ import annotations

import argparse
import sys
from typing import Any

import aircraft as catalogue
from sim.cli import command_help
from sim.cli.arguments import (
    add_list_argument,
    add_orders_argument,
    add_override_argument,
    delays_s,
    hold_methods,
    rates_hz,
    tolerances_deg,
)
from sim.cli.common import format_table, print_json, tty_progress, usage_checked, writable_dir

EXIT_FAILED = 1


def register(sub: argparse._SubParsersAction) -> None:
    from sim.studies.convergence_settings import DEFAULT_ORDERS, DEFAULT_TOLERANCES_DEG

    p = sub.add_parser(
        "convergence",
        help=command_help("convergence"),
        description="Fly a scenario with the exact delay and with each Padé order (JSBSim and its "
        "linearisation), fit the fast (exponential) and slow (algebraic) regimes of max|Δθ| against the "
        "order, split the open-loop delay error on the exact run's signal into its Padé part and its hold "
        "part, and predict the order each tolerance needs. See docs/convergence.md.",
    )
    p.add_argument("scenario", help="scenario file or shipped name (e.g. pitch_step)")
    add_orders_argument(p, DEFAULT_ORDERS)
    p.add_argument(
        "--taus", type=delays_s, help="pilot delays in s: 0.2,0.3 or 0.1:0.5:0.1 (default: the scenario's)"
    )
    add_list_argument(
        p,
        "--methods",
        hold_methods,
        "hold methods, spaces or commas: foh zoh tustin (default foh)",
        default=["foh"],
        metavar="METHOD",
    )
    add_list_argument(
        p,
        "--rates",
        rates_hz,
        "JSBSim rates in Hz, spaces or commas: 60 120 240 (default: the scenario's)",
        metavar="HZ",
    )
    add_list_argument(
        p,
        "--tolerances",
        tolerances_deg,
        "max|Δθ| tolerances in deg, spaces or commas "
        f"(default {' '.join(f'{t:g}' for t in DEFAULT_TOLERANCES_DEG)})",
        default=list(DEFAULT_TOLERANCES_DEG),
        metavar="DEG",
    )
    p.add_argument("--duration", type=float, help="simulated duration in s (default: the scenario's)")
    p.add_argument("--aircraft", choices=catalogue.names(), help="catalogue aircraft (see `pitl aircraft`)")
    add_override_argument(p)
    p.add_argument("--no-linear", action="store_true", help="skip the linearised closed loop")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.add_argument("--out", default="out", help="folder for the PNGs (default: out)")
    p.add_argument("--no-plots", action="store_true", help="do not write PNGs")
    p.set_defaults(handler=handle)


def handle(args: argparse.Namespace) -> int:
    from sim.side_process import figure_process

    # two figure processes import matplotlib while the study flies, then draw one figure each
    with figure_process(not args.no_plots) as deviation, figure_process(not args.no_plots) as spectrum:
        return _handle(args, deviation, spectrum)


def _handle(args: argparse.Namespace, deviation, spectrum) -> int:
    from sim.engine.spec import RunSpec
    from sim.studies.convergence import convergence_study, plot_deviation, plot_spectrum, to_json

    spec = usage_checked(
        RunSpec.from_scenario, args.scenario, args.set, aircraft=args.aircraft, duration=args.duration
    )
    out = None if args.no_plots else writable_dir(args.out)
    progress = tty_progress if sys.stderr.isatty() and not args.json else None
    result = usage_checked(
        convergence_study,
        spec,
        orders=args.orders,
        taus=args.taus,
        methods=args.methods,
        rates=args.rates,
        tolerances=args.tolerances,
        linear=not args.no_linear,
        output_dir=None,
        progress=progress,
    )
    plots = []
    if out is not None:
        drawn = [
            deviation.submit(plot_deviation, result, out / f"{spec.name}_convergence.png"),
            spectrum.submit(plot_spectrum, result, out / f"{spec.name}_convergence_spectrum.png"),
        ]
        plots = [job.result() for job in drawn]
    data = to_json(result)
    data["plots"] = [str(p) for p in plots]
    if args.json:
        print_json(data)
    else:
        _print(data)
    ok = all(c["exact"]["status"] == "completed" for c in data["cases"])
    ok = ok and all(r["status"] == "completed" for c in data["cases"] for r in c["rows"])
    return 0 if ok else EXIT_FAILED


def _g(value: Any) -> str:
    return "-" if value is None else f"{value:.3g}"


def _print(data: dict) -> None:
    print(
        f"{data['scenario']} ({data['aircraft']}, {data['duration_s']:g} s): deviation from the exact-delay run"
    )
    if data["linear_note"]:
        print(f"note: {data['linear_note']}")
    for case in data["cases"]:
        print(f"\nτ = {case['tau']:g} s, {case['method']}, {case['rate_hz']:g} Hz")
        if case["exact"]["status"] != "completed":
            print(f"warning: the exact-delay run {case['exact']['status']} ({case['exact']['reason']})")
        rows = []
        for r in case["rows"]:
            nl, li, ol, pr = r["nonlinear"], r["linear"] or {}, r["open_loop"], r["predicted"]
            rows.append(
                [
                    r["order"],
                    r["status"],
                    _g(nl["max_abs_dtheta_deg"]),
                    _g(nl["rms_dtheta_deg"]),
                    _g(nl["max_abs_delevator"]),
                    _g(li.get("max_abs_dtheta_deg")),
                    _g(pr["max_abs_dtheta_deg"]),
                    _g(pr["pade_dtheta_deg"]),
                    _g(pr["hold_dtheta_deg"]),
                    _g(ol["max"]),
                ]
            )
        headers = [
            "order",
            "status",
            "max|Δθ|",
            "rms Δθ",
            "max|Δδe|",
            "linear",
            "predicted",
            "Padé part",
            "hold part",
            "open loop",
        ]
        print(format_table(headers, rows))
        print(
            "(Δθ in deg, Δδe and the open-loop delay error in norm; predicted = h * d_n, linear first order)"
        )
        for line in _regime_lines(case):
            print(line)


def _regime_lines(case: dict) -> list[str]:
    lines = []
    fit = case["regimes"]["nonlinear"]
    if fit["fast"]:
        f = fit["fast"]
        lines.append(
            f"fast regime (orders {f['orders'][0]}-{f['orders'][1]}): ×{f['factor_per_order']:.3g} per order "
            f"(rate {f['rate_per_order']:.3g}/order)"
        )
    if fit["slow"]:
        s = fit["slow"]
        lines.append(
            f"slow regime (orders {s['orders'][0]}-{s['orders'][1]}): slope {s['slope']:.3g} on log-log"
        )
    if fit["handover_order"] is not None:
        lines.append(f"hand-over at n ≈ {fit['handover_order']:.3g}")
    parts = case["handover_by_parts"]
    if parts is not None:
        lines.append(
            f"why: from n = {parts} the hold part of the delay error ({case['method']}) exceeds the Padé part "
            f"(the band |e^(-jωτ) − P_n(jω)| < {case['band_tolerance']:g} reaches {case['band_rad_s'][str(parts)]:.0f} "
            f"rad/s, Nyquist {case['nyquist_rad_s']:.0f} rad/s): the slow regime is what the hold makes of the "
            "samples, not the Padé approximant"
        )
    else:
        lines.append("why: the Padé part dominates at every order listed (the fast regime is not over yet)")
    fl = case["floor"]
    lines.append(
        f"hold part at n = {fl['order']}: {fl['hold_dtheta_deg']:.3g} deg"
        + (f", falling with slope {fl['hold_slope']['slope']:.3g}" if fl["hold_slope"] else "")
        + "; it stays flat until Padé-n's band reaches the samples' first image at 2π/T"
        + (f" (by n = {case['image_order']} of the orders flown)" if case["image_order"] else "")
    )
    orders = [r["order"] for r in case["rows"]]
    for tol, m in case["min_order"].items():
        lo, hi = m["bracket"]
        bracket = "none up to 500" if lo is None else f"{lo}-{'>500' if hi is None else hi}"
        measured = m["measured"]
        below = [n for n in orders if measured is not None and n < measured]
        failing = f", {below[-1]} fails" if below and measured - below[-1] > 1 else ""
        lines.append(
            f"max|Δθ| < {tol} deg: measured min order {_g(measured)} (of the orders flown{failing}), "
            f"predicted {_g(m['predicted'])} (bracket {bracket}), limited by the "
            f"{m['limiting_regime']} regime"
        )
    return lines
