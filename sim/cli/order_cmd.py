"""``pitl order``: minimum Padé order of a delay for a plant G0(s) and a tolerance δ."""

from __future__ import annotations

import argparse
import math
import sys

from pilots import MAX_PADE_ORDER
from pilots.order import CRITERIA, DEFAULT_W_MAX, GRIDS, OrderResult, minimum_order
from sim.cli import command_help
from sim.cli.arguments import DELAY_RANGE, add_plant_arguments, delay_s
from sim.cli.common import UsageError, format_table, print_json, usage_checked


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "order",
        help=command_help("order"),
        description="Smallest Padé order n such that the model G0(s)·P_n(s) of "
        "G0(s)·exp(-s·tau) meets the tolerance δ. G0 = num/den must be strictly "
        "proper and stable. Criteria: signed (the paper's 7.11-7.12), abs "
        "(|ΔP|, |ΔQ|), mme (sup |G - Ĝ| on [0, W], default), bound (the paper's "
        "Section 2.1 algorithm over [0, ω_x]; may demand thousands).",
    )
    add_plant_arguments(p, required=True, what="G0")
    p.add_argument("--tau", type=delay_s, required=True, help=f"delay in s ({DELAY_RANGE})")
    p.add_argument("--delta", type=float, required=True, help="tolerance δ (> 0)")
    p.add_argument(
        "--w-max",
        type=float,
        default=DEFAULT_W_MAX,
        help=f"band [0, W] in rad/s (> 0, default {DEFAULT_W_MAX:g}; not used by bound)",
    )
    p.add_argument("--criterion", default="mme", choices=CRITERIA, help="error criterion (default mme)")
    p.add_argument(
        "--freq-grid",
        default="fine",
        choices=GRIDS,
        help="frequencies of the error supremum: fine (converged, default) or paper (MATLAB "
        "linspace(0, W), 100 points; signed, abs and mme only)",
    )
    p.add_argument(
        "--max-order", type=int, default=None, help="give up above this order (default 500; 2**50 for bound)"
    )
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(handler=handle)


def _polynomial(coefficients: list[float]) -> str:
    degree = len(coefficients) - 1
    terms = []
    for i, c in enumerate(coefficients):
        power = degree - i
        if c == 0:
            continue
        s = "" if power == 0 else "s" if power == 1 else f"s^{power}"
        coefficient = "" if s and c == 1 else "-" if s and c == -1 else f"{c:g} "
        terms.append((coefficient + s).strip())
    return " + ".join(terms).replace("+ -", "- ") or "0"


def _progress(stream):
    """Self-overwriting ``n/max: error`` line for a terminal, else None (no output)."""
    if not stream.isatty():
        return None

    def report(n: int, top: int, err: float) -> None:
        stream.write(f"\rpitl order: n = {n}/{top}, error {err:.3g}   ")
        stream.flush()

    return report


def handle(args: argparse.Namespace) -> int:
    num, den = args.num, args.den
    for option, value in (("--delta", args.delta), ("--w-max", args.w_max)):
        if not (math.isfinite(value) and value > 0):
            raise UsageError(f"{option} must be a finite number > 0, got {value:g}")
    progress = _progress(sys.stderr)
    try:
        result: OrderResult = usage_checked(
            minimum_order,
            num,
            den,
            args.tau,
            args.delta,
            args.criterion,
            args.w_max,
            args.freq_grid,
            args.max_order,
            progress,
        )
    finally:
        if progress is not None:
            sys.stderr.write("\n")
    if args.json:
        print_json(result.to_dict())
        return 0 if result.order is not None else 1
    band = (
        f"[0, ω_x = {result.omega_x:.6g}] rad/s"
        if result.criterion == "bound"
        else f"[0, {result.w_max:g}] rad/s ({result.grid} grid)"
    )
    print(
        f"G0(s) = ({_polynomial(num)}) / ({_polynomial(den)}), tau = {result.tau:g} s, "
        f"delta = {result.delta:g}, criterion {result.criterion} on {band}"
    )
    headers = ["n", "error", "<= delta"]
    rows = []
    for i, (n, err) in enumerate(zip(result.orders, result.errors, strict=True)):
        if result.log10_errors is not None:
            shown = f"{err:.6g}" if err > 0 else f"1e{result.log10_errors[i]:.1f}"
        else:
            shown = f"{err:.6g}"
        row = [n, shown, "yes" if err <= result.delta else "no"]
        if result.dP is not None:
            row[2:2] = [f"{result.dP[i]:.6g}", f"{result.dQ[i]:.6g}"]
        rows.append(row)
    if result.dP is not None:
        prefix = "max " if result.criterion == "signed" else "max |"
        suffix = "" if result.criterion == "signed" else "|"
        headers[2:2] = [f"{prefix}dP{suffix}", f"{prefix}dQ{suffix}"]
    if result.note is not None:
        print(result.note)
    if rows:
        print(format_table(headers, rows))
    if result.order is None:
        top = result.orders[-1] if result.orders else args.max_order or MAX_PADE_ORDER
        print(f"no order up to {top} meets delta = {result.delta:g}")
        return 1
    print(f"minimum Padé order: {result.order}")
    return 0
