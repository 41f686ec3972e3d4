"""``pitl pade``: poles, all-pass check and accurate band of a Padé delay."""

from __future__ import annotations

import argparse

import numpy as np

from pilots import PadeApproximant, PadeDelay
from sim.cli import command_help
from sim.cli.arguments import DELAY_RANGE, delay_s
from sim.cli.common import format_table, print_json, usage_checked

ACCURACY = 1e-9


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "pade",
        help=command_help("pade"),
        description=f"Poles (rad/s), all-pass check and the band where |exp(-jωτ) - P_n(jω)| < {ACCURACY:g}.",
    )
    p.add_argument("--tau", type=delay_s, required=True, help=f"delay in s ({DELAY_RANGE})")
    p.add_argument("--order", type=int, required=True, help="Padé order, 1..500")
    p.add_argument(
        "--dt", type=float, default=None, help="also discretise at this sample time (s) and check stability"
    )
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(handler=handle)


def report(tau: float, order: int, dt: float | None) -> dict:
    """Everything ``pitl pade`` prints, as a dict."""
    approx = PadeApproximant(tau, order)
    poles = approx.poles
    w = np.concatenate([[0.0], np.geomspace(1e-3, 1e4, 2000) / approx.tau])
    magnitude_error = float(np.max(np.abs(np.abs(approx.frequency_response(w)) - 1.0)))
    A, B, _, _ = approx.state_space()
    gramian_residual = float(np.max(np.abs(A + A.T + B @ B.T)))
    data = {
        "tau": approx.tau,
        "order": approx.order,
        "poles": [[float(p.real), float(p.imag)] for p in poles],
        "max_real_part": float(poles.real.max()),
        "allpass": {
            "max_abs_magnitude_minus_one": magnitude_error,
            "balanced_gramian_residual": gramian_residual,
        },
        "accurate_band": {"tolerance": ACCURACY, "omega_max_rad_s": approx.accurate_band(ACCURACY)},
    }
    if dt is not None:
        block = PadeDelay(tau, order, dt)
        Ad = block.matrices[0]
        data["discrete"] = {
            "dt": block.dt,
            "method": block.method,
            "spectral_radius": float(np.max(np.abs(np.linalg.eigvals(Ad)))),
            "norm_2": float(np.linalg.norm(Ad, 2)),
        }
    return data


def handle(args: argparse.Namespace) -> int:
    data = usage_checked(report, args.tau, args.order, args.dt)
    if args.json:
        print_json(data)
        return 0
    print(f"Padé [{data['order']}/{data['order']}] approximant of exp(-s*{data['tau']:g})")
    rows = [[i + 1, re, im] for i, (re, im) in enumerate(data["poles"])]
    print(format_table(["#", "Re (rad/s)", "Im (rad/s)"], rows))
    ap = data["allpass"]
    print(
        f"all-pass check: max ||P(jω)| - 1| = {ap['max_abs_magnitude_minus_one']:.2e}, "
        f"balanced-Gramian residual {ap['balanced_gramian_residual']:.2e}"
    )
    print(f"all poles in the left half-plane: max Re = {data['max_real_part']:.6g} rad/s")
    band = data["accurate_band"]
    print(f"error < {band['tolerance']:g} for 0 <= ω <= {band['omega_max_rad_s']:.6g} rad/s")
    if "discrete" in data:
        d = data["discrete"]
        print(
            f"discrete ({d['method']}, dt = {d['dt']:g} s): spectral radius "
            f"{d['spectral_radius']:.6f}, ||Ad||_2 = {d['norm_2']:.12f}"
        )
    return 0
