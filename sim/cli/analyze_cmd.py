"""``pitl analyze``: linear pilot-vehicle margins, exact delay vs Padé orders, with plots."""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np

import aircraft as catalogue
from pilots import KINDS, DelaySpec, PilotSpec
from pilots.analysis import DEFAULT_ORDERS, LoopAnalysis, OpenLoop, analyze, as_plant, gain_for_crossover
from sim.cli import command_help
from sim.cli.arguments import (
    add_orders_argument,
    add_override_argument,
    add_plant_arguments,
    delay_s,
    parameter_values,
)
from sim.cli.common import UsageError, format_table, print_json, usage_checked, writable_dir


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "analyze",
        help=command_help("analyze"),
        description="Open loop L = Yp*Yc with the exact delay and with Padé orders: crossover, "
        "phase and gain margin, critical pilot gain, PIO frequency, Padé closed-loop "
        "poles; Bode, Nyquist and Nichols PNGs. The plant is JSBSim's theta/elevator "
        "linearisation at a scenario's trim point, or --num/--den.",
    )
    p.add_argument("scenario", nargs="?", help="scenario file or shipped name (e.g. pitch_step)")
    add_plant_arguments(p, what="the plant (instead of a SCENARIO)")
    p.add_argument(
        "--pilot",
        choices=tuple(KINDS),
        help="built-in pilot kind (default: the scenario's, or P-TD with --num/--den)",
    )
    add_override_argument(
        p, "--param", help="pilot parameter, e.g. Kp=0.04 (repeatable; with a SCENARIO: pilot.params.Kp=0.04)"
    )
    p.add_argument("--tau", type=delay_s, help="pilot reaction delay in s (default: the scenario's, or 0.3)")
    p.add_argument("--aircraft", choices=catalogue.names(), help="catalogue aircraft (scenario mode)")
    add_override_argument(p, help="override a scenario key (scenario mode, repeatable)")
    add_orders_argument(p, DEFAULT_ORDERS)
    p.add_argument(
        "--crossover", type=float, metavar="W", help="first set Kp so that the crossover frequency is W rad/s"
    )
    p.add_argument("--out", default="out", help="folder for the PNGs (default: out)")
    p.add_argument("--no-plots", action="store_true", help="do not write PNGs")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(handler=handle)


def _setup(args: argparse.Namespace) -> tuple[PilotSpec, object, str, dict]:
    """(pilot spec, plant, name, plant description) from the arguments."""
    params = parameter_values(args.param)
    if (args.num is None) != (args.den is None):
        raise UsageError("--num and --den go together")
    if args.num is not None:
        if args.scenario:
            raise UsageError("give either a SCENARIO or --num/--den, not both")
        num, den = args.num, args.den
        plant = usage_checked(as_plant, (num, den))  # checked by pilots.plant.workable_polynomials
        kind = args.pilot or "P-TD"
        tau = 0.3 if args.tau is None else args.tau
        spec = usage_checked(lambda: PilotSpec(kind, params, DelaySpec("exact", tau)))
        return spec, plant, "plant", {"source": "user", "num": num, "den": den}
    if not args.scenario:
        raise UsageError("give a SCENARIO (e.g. pitch_step) or a plant with --num and --den")
    from sim.engine.spec import RunSpec
    from sim.studies.linear import linearise

    overrides = list(args.set) + [f"pilot.params.{item}" for item in args.param]
    run_spec = usage_checked(
        RunSpec.from_scenario,
        args.scenario,
        overrides,
        aircraft=args.aircraft,
        pilot=args.pilot,
        tau=args.tau,
    )
    spec = run_spec.pilot_spec()
    if spec is None:
        raise UsageError("pitl analyze needs a built-in pilot kind, not a custom pilot class")
    model = usage_checked(linearise, run_spec)
    info = {
        "source": f"jsbsim:{run_spec.config['aircraft']}:{run_spec.config['trim']}",
        "states": list(model.state_names),
        "theta_trim_deg": model.theta_trim_deg,
        "elevator_sign": model.elevator_sign,
        "poles": [[float(p.real), float(p.imag)] for p in model.poles],
    }
    return spec, as_plant(model.loop_matrices()), run_spec.name, info  # no python-control to import


def handle(args: argparse.Namespace) -> int:
    from sim.side_process import figure_process

    with figure_process(not args.no_plots) as figures:  # matplotlib loads while the loops are worked out
        return _handle(args, figures)


def _handle(args: argparse.Namespace, figures) -> int:
    orders = args.orders
    spec, plant, name, plant_info = _setup(args)
    tuning = None
    if args.crossover is not None:
        spec = usage_checked(gain_for_crossover, spec, plant, args.crossover)
        tuning = {"target_crossover_rad_s": args.crossover, "Kp": float(spec.params["Kp"])}
    result = usage_checked(analyze, spec, plant, orders)
    warnings = _warnings(result, tuning)
    for line in warnings:
        print(f"warning: {line}", file=sys.stderr)
    plots = []
    if figures is not None:  # the curves are worked out here, drawn there
        curves = loop_curves(spec, plant, result, name)
        plots = figures.submit(draw_loops, *curves, writable_dir(args.out), name).result()
    if args.json:
        data = result.to_dict()
        data["pilot"] = {"kind": spec.kind, "params": dict(spec.params), "tau": spec.delay.tau}
        data["plant"] = plant_info
        if tuning:
            data["crossover_tuning"] = tuning
        data["warnings"] = warnings
        data["plots"] = [str(p) for p in plots]
        print_json(_json_safe(data))
        return 0
    params = ", ".join(f"{k}={v:g}" if isinstance(v, float) else f"{k}={v}" for k, v in spec.params.items())
    print(
        f"{name}: {spec.kind} pilot ({params}), delay τ = {spec.delay.tau:g} s; plant {plant_info['source']}"
    )
    if tuning:
        print(f"crossover tuning: Kp = {tuning['Kp']:.6g} gives a crossover at {args.crossover:g} rad/s")
    rows = [_row("exact", result.exact, None)]
    for n, loop in result.orders.items():
        rows.append(_row(f"pade:{n}", loop.margins, loop))
    print(
        format_table(
            [
                "delay",
                "ωc rad/s",
                "PM deg",
                "GM",
                "critical Kp",
                "ω_PIO rad/s",
                "PIO period s",
                "CL stable",
                "min ζ (CL)",
                "GM lower",
            ],
            rows,
        )
    )
    exact = result.exact
    if exact.critical_gain is not None:
        print(
            f"critical pilot gain (exact delay): {exact.critical_gain:.6g} "
            f"(Kp × GM); PIO at {exact.pio_freq_rad_s:.4g} rad/s, period "
            f"{2 * math.pi / exact.pio_freq_rad_s:.4g} s"
        )
    if exact.critical_gain_lower is not None:
        print(
            f"lower critical pilot gain (exact delay): {exact.critical_gain_lower:.6g} "
            f"(Kp × GM lower): the loop is conditionally stable"
        )
    print(
        "gain crossings (exact delay): "
        + (", ".join(f"{w:.6g} rad/s (PM {pm:.4g}°)" for w, pm in exact.gain_crossings) or "none")
    )
    shown = exact.phase_crossings[:_SHOW_PHASE]
    more = len(exact.phase_crossings) - len(shown)
    print(
        "phase crossings (exact delay): "
        + (", ".join(f"{w:.6g} rad/s (GM {gm:.4g})" for w, gm in shown) or "none")
        + (f", ... {more} more up to {exact.phase_limit_rad_s:.6g} rad/s (--json lists all)" if more else "")
    )
    for png in plots:
        print(f"plot: {png}")
    return 0


_SHOW_PHASE = 6


def _warnings(result: LoopAnalysis, tuning: dict | None) -> list[str]:
    """One line per problem: unstable or degenerate loops, Padé disagreement, tuning."""
    out = [f"exact delay: {w}" for w in result.exact.warnings]
    for n, loop in result.orders.items():
        out += [f"pade:{n}: {w}" for w in loop.margins.warnings]
        if loop.stable != loop.margins.closed_loop_stable:
            out.append(
                f"pade:{n}: the Nyquist count ({loop.margins.unstable_closed_loop_poles} "
                f"unstable poles) disagrees with the closed-loop poles"
            )
    if tuning is not None:
        target = tuning["target_crossover_rad_s"]
        if not result.exact.closed_loop_stable:
            out.append(
                f"--crossover {target:g}: the gain Kp = {tuning['Kp']:.6g} that puts |L| = 1 at "
                f"{target:g} rad/s gives an unstable closed loop: this crossover cannot be "
                "reached with a stable loop"
            )
        others = [w for w in result.exact.gain_crossings_rad_s if abs(w / target - 1) > 1e-6]
        if others:
            out.append(
                f"--crossover {target:g}: |L| = 1 also at " + ", ".join(f"{w:.6g}" for w in others) + " rad/s"
            )
    return out


def _row(label: str, m, loop) -> list:
    def v(x):
        return "-" if x is None else x

    period = None if m.pio_freq_rad_s is None else 2 * math.pi / m.pio_freq_rad_s
    stable = m.closed_loop_stable if loop is None else loop.stable
    damping = "-" if loop is None else _least_damping(loop.closed_loop_poles)
    return [
        label,
        v(m.crossover_rad_s),
        v(m.phase_margin_deg),
        v(m.gain_margin),
        v(m.critical_gain),
        v(m.pio_freq_rad_s),
        v(period),
        "yes" if stable else "no",
        damping,
        v(m.gain_margin_lower),
    ]


def _least_damping(poles: np.ndarray) -> float | str:
    """Smallest damping ratio -Re/|p| of the oscillatory closed-loop poles."""
    osc = poles[poles.imag > 1e-9]
    return "-" if osc.size == 0 else float(np.min(-osc.real / np.abs(osc)))


def _json_safe(value):
    if isinstance(value, dict):
        return {k: _json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_json_safe(v) for v in value]
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def loop_curves(spec: PilotSpec, plant, result: LoopAnalysis, name: str) -> tuple[np.ndarray, list, str]:
    """The exact-delay loop's and every Padé order's frequency responses, for :func:`draw_loops`.

    Returns (ω, one (label, |L| in dB, phase in deg, L(jω)) per loop, the plots' title): plain
    arrays, which go to the figure process.
    """
    freqs = [f for f in (result.exact.crossover_rad_s, result.exact.pio_freq_rad_s) if f]
    lo = min(freqs) / 30 if freqs else 1e-2
    hi = max(freqs) * 10 if freqs else 1e2
    w = np.geomspace(lo, hi, 3000)
    loops = [("exact", OpenLoop(spec, plant))] + [
        (f"pade:{n}", OpenLoop(spec, plant, n)) for n in result.orders
    ]
    curves = [
        (
            label,
            loop.log_magnitude(w) * 20 / math.log(10),
            np.degrees(loop.phase(w)),
            loop.frequency_response(w),
        )
        for label, loop in loops
    ]
    title = f"{name}: {spec.kind}, τ = {spec.delay.tau:g} s, exact delay vs Padé"
    return w, curves, title


def draw_loops(w: np.ndarray, curves: list, title: str, out: Path, name: str) -> list[Path]:
    """The Bode, Nyquist and Nichols PNGs of :func:`loop_curves`' curves, in ``out``."""
    from sim.figures import new_figure, place_axes, save_figure

    paths = []

    def figure(size):
        fig = new_figure(figsize=size, dpi=110)
        return fig

    def style(label):
        return {"lw": 2.4, "color": "black", "zorder": 5} if label == "exact" else {"lw": 1.1}

    def finish(fig, ax, xlabel: str, ylabel: str, suffix: str) -> None:
        """Labels, grid, legend, then save as ``<name>_<suffix>.png``."""
        ax.set_xlabel(xlabel)
        ax.set_ylabel(ylabel)
        ax.set_title(title, fontsize=9)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
        place_axes(fig, left=0.8, right=0.2, top=0.35, bottom=0.55)
        paths.append(out / f"{name}_{suffix}.png")
        save_figure(fig, paths[-1])

    fig = figure((9, 7))
    ax1, ax2 = fig.subplots(2, 1, sharex=True)
    for label, db, ph, _ in curves:
        ax1.semilogx(w, db, label=label, **style(label))
        ax2.semilogx(w, ph, label=label, **style(label))
    ax1.axhline(0, color="grey", lw=0.8)
    for k in range(-1, -int(np.ceil(-min(c[2].min() for c in curves) / 360)) - 1, -1):
        ax2.axhline(180 + 360 * k, color="grey", lw=0.8, ls="--")
    ax1.set_ylabel("|L| (dB)")
    ax1.set_title(title)
    ax1.legend(fontsize=8, ncol=3)
    ax2.set_ylabel("phase of L (deg)")
    ax2.set_xlabel("ω (rad/s)")
    for ax in (ax1, ax2):
        ax.grid(alpha=0.3, which="both")
    place_axes(fig, left=0.8, right=0.2, top=0.4, bottom=0.55, hgap=0.2)
    paths.append(out / f"{name}_bode.png")
    save_figure(fig, paths[-1])

    fig = figure((7, 7))
    ax = fig.subplots()
    for label, _, _, L in curves:
        ax.plot(L.real, L.imag, label=label, **style(label))
    ax.plot([-1], [0], "r+", ms=14, mew=2, label="−1")
    ax.set_xlim(-2.5, 1.0)
    ax.set_ylim(-2.0, 1.5)
    ax.set_aspect("equal")
    finish(fig, ax, "Re L(jω)", "Im L(jω)", "nyquist")

    fig = figure((8, 6))
    ax = fig.subplots()
    for label, db, ph, _ in curves:
        ax.plot(ph, db, label=label, **style(label))
    ax.plot([-180], [0], "r+", ms=14, mew=2, label="(−180°, 0 dB)")
    lowest = min(float(c[2].min()) for c in curves)
    ax.set_xlim(max(-720.0, lowest), max(0.0, max(float(c[2].max()) for c in curves)) + 10)
    ax.set_ylim(-30, 20)
    finish(fig, ax, "open-loop phase (deg)", "open-loop gain (dB)", "nichols")
    return paths
