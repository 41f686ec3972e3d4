"""``pitl identify``: the pilot of tracking runs (logs or CSV): describing function and fitted model."""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np

from pilots import KINDS
from pilots.identification.model import NMS_SUFFIX
from sim.cli import command_help
from sim.cli.arguments import add_override_argument, number_list, parameter_values
from sim.cli.common import format_table, print_json, usage_checked, writable_dir

MODELS = (*KINDS, *(kind + NMS_SUFFIX for kind in KINDS))
"""What ``--model`` takes: a pilot kind, or one with the neuromuscular mode (``+nms``)."""


def _frequencies(text: str) -> list[float]:
    """``w1,w2,...`` (rad/s) -> floats."""
    return number_list(
        text, "frequency", "give w1,w2,... rad/s, e.g. --frequencies 0.2,0.5,1.1", positive=True
    )


def _window(text: str) -> tuple[float, float]:
    """``T0:T1`` (s) -> (T0, T1)."""
    parts = text.split(":")
    try:
        lo, hi = (float(p) for p in parts)
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"give the window as T0:T1 in s (e.g. 60:120), got {text!r}"
        ) from None
    if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
        raise argparse.ArgumentTypeError(f"the window T0:T1 needs finite T0 < T1 (s), got {text!r}")
    return lo, hi


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "identify",
        help=command_help("identify"),
        description="Describing function H = U/E of the pilot at the forcing lines of sum-of-sines "
        "tracking runs (pitl logs or CSV files of one task, averaged), its remnant-based "
        "uncertainty and coherence, a pilot model fitted to it (any pitl kind with an exact "
        "delay tau, optionally +nms) and its VAF in the time domain. Results are stored beside "
        "each log as <log stem>.identify.json.",
    )
    p.add_argument(
        "inputs", nargs="+", metavar="INPUT", help="pitl .mcap logs or CSV files with a header row"
    )
    p.add_argument(
        "--model",
        choices=MODELS,
        help=f"a pilot kind, or KIND{NMS_SUFFIX} with the neuromuscular mode (default: the logs' pilot kind)",
    )
    p.add_argument(
        "--free",
        nargs="+",
        action="extend",
        default=[],
        metavar="NAME",
        help="also fit these parameters with defaults (e.g. Tf)",
    )
    add_override_argument(
        p, "--fix", help="hold a parameter at a value, e.g. Tf=0.01 (repeatable; crossover needs element=...)"
    )
    p.add_argument(
        "--channel",
        metavar="NAME",
        help="logs: identify this channel (pitch or a [task.channels.NAME] table's name): its "
        "NAME_error, NAME_pilot_output and NAME_command, at its own sum-of-sines lines (or its "
        "command's spectrum); the flown values are its pilot's (default: the pitch loop's columns "
        "and the [task] command's lines)",
    )
    p.add_argument("--time", help="CSV: the time column (s)")
    p.add_argument("--error", help="CSV: the error column (pilot input); logs: default 'error'")
    p.add_argument("--output", help="CSV: the pilot output column; logs: default 'pilot_output'")
    p.add_argument(
        "--forcing",
        action="append",
        default=[],
        metavar="COL",
        help="forcing column (target; a second one: disturbance); its spectrum gives the lines",
    )
    p.add_argument(
        "--frequencies",
        action="append",
        type=_frequencies,
        metavar="W1,W2,...",
        help="forcing lines in rad/s (a second --frequencies: the disturbance set)",
    )
    p.add_argument("--window", type=_window, metavar="T0:T1", help="measurement window in s")
    p.add_argument(
        "--skip-periods", type=int, help="run-in periods dropped (default: 1 if the record holds 2 or more)"
    )
    p.add_argument("--out", default="out", help="folder for the PNGs (default: out)")
    p.add_argument("--no-plots", action="store_true", help="do not write PNGs")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(handler=handle)


def handle(args: argparse.Namespace) -> int:
    from sim.engine.plan import PITCH_CHANNEL
    from sim.studies.identify import identify_inputs, load_inputs, plot_identification, store_beside_logs

    out = None if args.no_plots else writable_dir(args.out)
    sources = usage_checked(
        load_inputs,
        args.inputs,
        time=args.time,
        error=args.error,
        output=args.output,
        forcing=args.forcing,
        frequencies=args.frequencies,
        channel=args.channel,
    )
    ident = usage_checked(
        identify_inputs,
        sources,
        args.model,
        args.free,
        parameter_values(args.fix),
        window_s=args.window,
        skip_periods=args.skip_periods,
    )
    result = ident.result
    stored = store_beside_logs(ident)
    name = _stem(Path(args.inputs[0])) + ("" if args.channel in (None, PITCH_CHANNEL) else f"_{args.channel}")
    plots = [] if out is None else plot_identification(ident, out, name)
    if args.json:
        result = dict(result, plots=[str(p) for p in plots], stored=[str(p) for p in stored])
        print_json(result)
        return 0
    _print(result)
    for path in [*stored, *plots]:
        print(f"wrote {path}")
    return 0


def _stem(path: Path) -> str:
    name = path.name
    for suffix in (".partial", ".mcap", ".csv"):
        name = name.removesuffix(suffix)
    return name


def _print(result: dict) -> None:
    window = result["window_s"]
    channel = f"channel {result['channel']}: " if result.get("channel") else ""
    print(
        f"{channel}{result['model']} fitted to {len(result['frequencies_rad_s'])} forcing lines of "
        f"{result['n_records']} record(s), window {window[0]:g}..{window[1]:g} s"
    )
    truth = result.get("truth") or {}
    if channel and truth.get("kind"):
        print(f"flown: {truth['kind']} (the {result['channel']} channel's pilot)")
    true_params = dict(truth.get("params") or {})
    if truth.get("delay"):
        true_params["tau"] = truth["delay"].get("tau")
    rows = []
    for name, value in result["params"].items():
        se = result["stderr"].get(name)
        rows.append(
            [name, value, "fixed" if se is None else se, "" if name not in true_params else true_params[name]]
        )
    print(format_table(["parameter", "value", "stderr", "flown"], rows))
    vaf = result["vaf_pct"]
    print(f"VAF {vaf:.2f} %, cost {result['cost']:.4g}" if vaf is not None else f"cost {result['cost']:.4g}")
    h = np.array([complex(re, im) for re, im in result["describing_function"]])
    se = [np.nan if s is None else s for s in result["describing_function_stderr"]]
    line_rows = [
        [w, s, float(abs(x)), float(np.degrees(np.angle(x))), float(e), float(c)]
        for w, s, x, e, c in zip(
            result["frequencies_rad_s"], result["sets"], h, se, result["coherence"], strict=True
        )
    ]
    print(format_table(["ω (rad/s)", "set", "|H|", "phase (deg)", "σ(H)", "coherence"], line_rows))
