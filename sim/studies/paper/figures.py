"""The seed paper's Figures 6-15, redrawn (PNG, matplotlib's Agg canvas, no pyplot).

Time responses are simulated with pitl's discrete pilot blocks at ``DT`` = 1 ms, with
the hold matched to the input so that the samples are exact: zero-order hold for the
step and square inputs, first-order (triangle) hold for the ramp; the exact delay is
an integer-sample buffer (0.5 s = 500 samples).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from pilots import DelaySpec, PilotSpec
from pilots.order import model_error
from sim.figures import new_figure, save_figure
from sim.studies.paper.tables import TAU, W_MAX, paper_plant

DT = 1e-3
SQUARE_HZ = 0.3
FIG6_ORDERS = (1, 4, 7)
FIG13_ORDERS = tuple(range(1, 7))
PD_1O_TD = {"Kp": 10.0, "Tp": 1.0, "T1": 0.4}
MODELS: Mapping[str, Mapping[str, float]] = {
    "P-TD": {"Kp": 10.0},
    "PD-TD": {"Kp": 10.0, "Tp": 1.0, "Tf": 0.1},
    "PD-1O-TD": PD_1O_TD,
    "PD-2O-TD": {"Kp": 10.0, "Tp": 1.0, "wn": 2.5, "zeta": 0.5},
}
"""Figures 10-12. The paper gives no Tf, ωn, ζ: we take Tf = 0.1 s (a tenth of Tp, so the
PD-TD spike Kp·Tp/Tf = 100 stays on the plot) and ωn = 2.5 rad/s = 1/T1, ζ = 0.5 (the
PD-1O-TD lag's corner frequency, underdamped: 'more oscillatory')."""
FIGURE_DELTAS = (0.02, 0.002)
_STYLES = ("-", "--", ":", "-.")
_COLOURS = ("tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple", "tab:brown")


@dataclass(frozen=True)
class PaperInput:
    """A test input of the paper's time-response figures.

    Attributes
    ----------
    name : str
        ``step``, ``ramp`` or ``square``.
    label : str
        Its formula, for the figure title.
    duration : float
        Simulated time in s.
    method : str
        The hold that makes the discrete samples exact for this input (``zoh``, ``foh``).
    func : callable
        u(t), vectorised.
    """

    name: str
    label: str
    duration: float
    method: str
    func: Callable[[np.ndarray], np.ndarray]


TEST_INPUTS = {
    "step": PaperInput("step", "x_in(t) = 1(t)", 3.0, "zoh", lambda t: np.ones_like(t)),
    "ramp": PaperInput("ramp", "x_in(t) = t", 3.0, "foh", lambda t: t),
    "square": PaperInput(
        "square",
        f"0/1 square wave, {SQUARE_HZ} Hz",
        10.0,
        "zoh",
        lambda t: ((t * SQUARE_HZ) % 1.0 < 0.5).astype(float),
    ),
}


def simulate(
    kind: str, params: Mapping[str, float], delay: str, test_input: PaperInput, dt: float = DT
) -> tuple[np.ndarray, np.ndarray]:
    """``(t, x_out)`` of a pilot model for ``delay`` = ``"exact"`` or ``"pade:N"``.

    Parameters
    ----------
    kind : str
        Pilot model (``PD-1O-TD``, ...).
    params : mapping of str to float
        Its parameters.
    delay : str
        ``"exact"`` or ``"pade:N"``; τ is the paper's 0.5 s.
    test_input : PaperInput
        One of :data:`TEST_INPUTS`.
    dt : float
        Sample time in s.
    """
    spec = PilotSpec(kind, dict(params), DelaySpec.parse(delay, TAU, test_input.method))
    t = np.arange(round(test_input.duration / dt) + 1) * dt
    return t, spec.build(dt).simulate(test_input.func(t))


def _new(rows: int = 1, cols: int = 1, size: tuple[float, float] = (8.0, 5.0)):
    fig = new_figure(figsize=size, layout="constrained")
    return fig, fig.subplots(rows, cols, squeeze=False)


def _save(fig: Figure, path: Path) -> Path:
    return save_figure(fig, path, dpi=110)


def fig_orders_time(test_input: PaperInput, path: Path) -> Path:
    """Figures 6-8: PD-1O-TD (Kp 10, Tp 1 s, T1 0.4 s, τ 0.5 s), Padé 1, 4, 7 and exact.

    Parameters
    ----------
    test_input : PaperInput
        One of :data:`TEST_INPUTS`.
    path : Path
        The PNG written (returned).
    """
    fig, ax = _new()
    ax = ax[0, 0]
    t, y = simulate("PD-1O-TD", PD_1O_TD, "exact", test_input)
    ax.plot(t, y, color="0.6", lw=3.0, label="exact delay")
    for style, colour, n in zip(_STYLES, _COLOURS, FIG6_ORDERS, strict=False):
        t, y = simulate("PD-1O-TD", PD_1O_TD, f"pade:{n}", test_input)
        ax.plot(t, y, style, color=colour, lw=1.4, label=f"Padé order {n}")
    ax.plot(t, test_input.func(t), color="k", lw=0.8, alpha=0.5, label="input x_in")
    if test_input.name == "ramp":
        _delay_zone_inset(ax)
    ax.set(
        title=f"PD-1O-TD pilot, {test_input.name} response ({test_input.label}), τ = {TAU} s",
        xlabel="time t (s)",
        ylabel="pilot output x_out (input units)",
    )
    ax.grid(alpha=0.3)
    ax.legend(loc="best")
    return _save(fig, path)


def _delay_zone_inset(ax) -> None:
    """Zoom on the delay zone [0, 0.8] s, where the orders differ."""
    inset = ax.inset_axes((0.57, 0.14, 0.4, 0.34))
    for line in ax.get_lines():
        t, y = line.get_data()
        keep = t <= 0.8
        inset.plot(t[keep], y[keep], line.get_linestyle(), color=line.get_color(), lw=line.get_linewidth())
    inset.set_title("delay zone (zoom)", fontsize="small")
    inset.set_xlabel("t (s)", fontsize="small")
    inset.tick_params(labelsize="small")
    inset.grid(alpha=0.3)


def fig_bode(path: Path) -> Path:
    """Figure 9: Bode diagram of PD-1O-TD with Padé 1, 4, 7 and the exact delay.

    Parameters
    ----------
    path : Path
        The PNG written (returned).
    """
    w = np.geomspace(0.1, 100.0, 1500)
    fig, axes = _new(2, 1, (8.0, 7.0))
    mag, ph = axes[0, 0], axes[1, 0]
    curves = [("exact delay", "exact", "-", "0.6", 3.0)] + [
        (f"Padé order {n}", f"pade:{n}", s, c, 1.4)
        for n, s, c in zip(FIG6_ORDERS, _STYLES, _COLOURS, strict=False)
    ]
    for label, delay, style, colour, lw in curves:
        spec = PilotSpec("PD-1O-TD", PD_1O_TD, DelaySpec.parse(delay, TAU))
        h = spec.frequency_response(w)
        mag.semilogx(w, 20 * np.log10(np.abs(h)), style, color=colour, lw=lw, label=label)
        ph.semilogx(w, np.degrees(np.unwrap(np.angle(h))), style, color=colour, lw=lw, label=label)
    mag.set(
        title="PD-1O-TD pilot: Bode diagram (Kp 10, Tp 1 s, T1 0.4 s, τ 0.5 s)",
        ylabel="magnitude |Y_p(jω)| (dB)",
    )
    mag.text(
        0.98,
        0.05,
        "all curves coincide: P_n(jω) is all-pass, |P_n| = 1",
        transform=mag.transAxes,
        ha="right",
        fontsize="small",
    )
    ph.set(xlabel="frequency ω (rad/s)", ylabel="phase (deg)", ylim=(-3000, 90))
    for a in (mag, ph):
        a.grid(alpha=0.3, which="both")
        a.legend(loc="center left" if a is mag else "lower left")
    return _save(fig, path)


def fig_models_time(test_input: PaperInput, path: Path) -> Path:
    """Figures 10-12: the four pilot models with the Padé-2 delay.

    Parameters
    ----------
    test_input : PaperInput
        One of :data:`TEST_INPUTS`.
    path : Path
        The PNG written (returned).
    """
    fig, ax = _new()
    ax = ax[0, 0]
    for (kind, params), style, colour in zip(MODELS.items(), _STYLES, _COLOURS, strict=False):
        t, y = simulate(kind, params, "pade:2", test_input)
        ax.plot(t, y, style, color=colour, lw=1.4, label=kind)
    ax.set(
        title=f"Pilot models with Padé-2 delay: {test_input.name} response ({test_input.label})",
        xlabel="time t (s)",
        ylabel="pilot output x_out (input units)",
    )
    ax.grid(alpha=0.3)
    ax.legend(
        loc="best", title="Kp 10, Tp 1 s, T1 0.4 s;\nTf 0.1 s; ωn 2.5 rad/s, ζ 0.5", title_fontsize="small"
    )
    return _save(fig, path)


def fig_nyquist(path: Path) -> Path:
    """Figure 13: Nyquist plots of G and Ĝ (ω from 0 to 10 rad/s) for n = 1..6.

    Parameters
    ----------
    path : Path
        The PNG written (returned).
    """
    plant = paper_plant()
    w = np.linspace(0.0, W_MAX, 2000)
    g = plant.response(w) * np.exp(-1j * w * TAU)
    fig, axes = _new(2, 3, (12.0, 7.5))
    for ax, n in zip(axes.ravel(), FIG13_ORDERS, strict=True):
        g_hat = g - model_error(plant, w, TAU, n)
        ax.plot(g.real, g.imag, "-", color="k", lw=1.5, label="G(jω), exact delay")
        ax.plot(g_hat.real, g_hat.imag, ":", color="tab:red", lw=2.0, label=f"Ĝ(jω), Padé {n}")
        ax.set(title=f"n = {n}", xlabel="Re (–)", ylabel="Im (–)", aspect="equal")
        ax.grid(alpha=0.3)
        ax.legend(loc="lower left", fontsize="small")
    fig.suptitle("Nyquist plots of G = 10/(1+0.4s)·e^{-0.5s} and Ĝ = 10/(1+0.4s)·P_n(s), 0 ≤ ω ≤ 10 rad/s")
    return _save(fig, path)


def fig_difference(part: str, path: Path) -> Path:
    """Figures 14-15: ΔP (``part="P"``) or ΔQ (``"Q"``) vs ω, signed and absolute.

    Parameters
    ----------
    part : {"P", "Q"}
        Real (ΔP) or imaginary (ΔQ) part of G − Ĝ.
    path : Path
        The PNG written (returned).
    """
    plant = paper_plant()
    w = np.linspace(0.0, W_MAX, 2000)
    fig, axes = _new(1, 2, (13.0, 5.0))
    lin, log = axes[0, 0], axes[0, 1]
    for n, colour in zip(FIG13_ORDERS, _COLOURS, strict=False):
        d = model_error(plant, w, TAU, n)
        values = d.real if part == "P" else d.imag
        lin.plot(w, values, color=colour, lw=1.3, label=f"n = {n}")
        log.semilogy(w[1:], np.abs(values[1:]), color=colour, lw=1.3, label=f"n = {n}")
    for delta, style in zip(FIGURE_DELTAS, ("--", ":"), strict=True):
        for ax in (lin, log):
            ax.axhline(delta, color="k", ls=style, lw=1.2, label=f"δ = {delta:g}")
    lin.set(ylim=(-0.05, 0.05), title=f"signed Δ{part} (the paper's criterion), zoomed to ±0.05")
    log.set(ylim=(1e-9, 10), title=f"|Δ{part}| (log scale)")
    name = "P_TD − P_APPR = Re(G − Ĝ)" if part == "P" else "Q_TD − Q_APPR = Im(G − Ĝ)"
    for ax, label in ((lin, f"Δ{part}(ω) (–)"), (log, f"|Δ{part}(ω)| (–)")):
        ax.set(xlabel="frequency ω (rad/s)", ylabel=label)
        ax.grid(alpha=0.3, which="both")
    handles, labels = lin.get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncol=len(labels))
    fig.suptitle(f"Δ{part} = {name} vs frequency, Padé orders 1-6")
    return _save(fig, path)


def write_figures(out: Path) -> list[Path]:
    """Write every figure into ``out``; return the paths.

    Parameters
    ----------
    out : Path
        Existing output folder.
    """
    paths = [
        fig_orders_time(TEST_INPUTS["step"], out / "fig06_step_orders.png"),
        fig_orders_time(TEST_INPUTS["ramp"], out / "fig07_ramp_orders.png"),
        fig_orders_time(TEST_INPUTS["square"], out / "fig08_square_orders.png"),
        fig_bode(out / "fig09_bode_orders.png"),
        fig_models_time(TEST_INPUTS["step"], out / "fig10_step_models.png"),
        fig_models_time(TEST_INPUTS["ramp"], out / "fig11_ramp_models.png"),
        fig_models_time(TEST_INPUTS["square"], out / "fig12_square_models.png"),
        fig_nyquist(out / "fig13_nyquist.png"),
        fig_difference("P", out / "fig14_dP.png"),
        fig_difference("Q", out / "fig15_dQ.png"),
    ]
    return paths
