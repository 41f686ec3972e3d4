"""Handling-qualities criteria of a scenario's JSBSim linearisation or of a given θ/δ.

:func:`hq_for_scenario` trims and linearises the scenario's aircraft exactly as
``pitl analyze`` does (:func:`sim.studies.linear.linearise`), takes θ (deg) / δe (norm),
and evaluates every criterion of :mod:`pilots.hq` with the exact delays and with each
Padé order (:func:`pilots.hq.evaluate.evaluate`); :func:`hq_for_transfer_function` does
the same for a given numerator and denominator. :func:`plot_hq` draws the bandwidth,
Neal-Smith and Smith-Geddes charts and the LOES fit over the Bode plot.

Small matrices only: BLAS is held to one thread (:mod:`sim.engine.blas_threads`), which
is an order of magnitude faster for them on a busy machine.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from pathlib import Path

import numpy as np

from pilots import MAX_DELAY_S, MIN_DELAY_S, check_range
from pilots.errors import ConfigError
from pilots.hq import levels
from pilots.hq.evaluate import evaluate
from pilots.hq.loes import FIT_BAND_RAD_S, loes_response, low_frequency_part, low_frequency_response
from pilots.hq.system import delayed_response
from pilots.plant import workable_polynomials
from sim.engine.blas_threads import one_blas_thread
from sim.engine.spec import RunSpec

DEFAULT_ORDERS = (1, 2, 4, 8)
KTS_TO_FT_S = 1.6878098571011957


def _check_delays(fcs_delay: float, pilot_delay: float) -> tuple[float, float]:
    """The FCS delay (0, or a delay in pitl's stated range) and the pilot delay (in the range)."""
    if fcs_delay != 0:
        fcs_delay = check_range(fcs_delay, "--fcs-delay", MIN_DELAY_S, MAX_DELAY_S, " s (or 0: none)")
    return float(fcs_delay), check_range(pilot_delay, "--tau", MIN_DELAY_S, MAX_DELAY_S, " s")


def _evaluate(plant, orders, category, fcs_delay, pilot_delay, **extra) -> dict:
    category = levels.check_category(category)
    fcs_delay, pilot_delay = _check_delays(fcs_delay, pilot_delay)
    with one_blas_thread():
        result = evaluate(
            plant, orders, category=category, fcs_delay=fcs_delay, pilot_delay=pilot_delay, **extra
        )
    result["settings"] = {
        "category": category,
        "fcs_delay_s": fcs_delay,
        "pilot_delay_s": pilot_delay,
        "orders": sorted(int(n) for n in result["orders"]),
    }
    return result


def hq_for_transfer_function(
    num: Iterable[float],
    den: Iterable[float],
    orders: Iterable[int] = DEFAULT_ORDERS,
    category: str = "A",
    fcs_delay: float = 0.0,
    pilot_delay: float = 0.3,
    n_alpha: float | None = None,
) -> dict:
    """Every criterion on θ/δ = num/den (highest power first); see :mod:`pilots.hq.evaluate`.

    Parameters
    ----------
    num, den : iterable of float
        Numerator and denominator of θ/δ, highest power first.
    orders : iterable of int
        The Padé orders evaluated next to the exact delays.
    category : str
        Flight-phase category (``A``, ``B`` or ``C``; :data:`pilots.hq.levels.CATEGORIES`).
    fcs_delay : float
        Aircraft-side (flight-control system) transport delay in s; 0: none.
    pilot_delay : float
        The pilot's reaction delay τ in s (Neal-Smith and the pilot-loop criteria).
    n_alpha : float, optional
        Load factor per angle of attack n/α in g/rad, for CAP; None: no CAP.

    Returns
    -------
    dict
        The criteria with the exact delays (``exact``), per Padé order (``orders``), the
        smallest order agreeing with the exact Levels (``min_order``), ``settings`` and
        ``plant``.
    """
    checked = workable_polynomials(list(num), list(den))
    num, den = checked.num.tolist(), checked.den.tolist()
    if n_alpha is not None and not (math.isfinite(n_alpha) and n_alpha > 0):
        raise ConfigError(f"--n-alpha must be a number > 0 g/rad, got {n_alpha!r}")
    result = _evaluate((num, den), orders, category, fcs_delay, pilot_delay, n_alpha=n_alpha)
    result["plant"] = {"source": "user", "num": num, "den": den}
    return result


def hq_for_scenario(
    spec: RunSpec,
    orders: Iterable[int] = DEFAULT_ORDERS,
    category: str = "A",
    fcs_delay: float = 0.0,
    pilot_delay: float = 0.3,
) -> tuple[dict, object]:
    """(result, θ/δe plant) for the scenario's aircraft at its trim point.

    Parameters
    ----------
    spec : RunSpec
        The scenario (aircraft, trim point; its pilot is not used).
    orders : iterable of int
        The Padé orders evaluated next to the exact delays.
    category : str
        Flight-phase category (``A``, ``B`` or ``C``; :data:`pilots.hq.levels.CATEGORIES`).
    fcs_delay : float
        Aircraft-side (flight-control system) transport delay in s; 0: none.
    pilot_delay : float
        The pilot's reaction delay τ in s (Neal-Smith and the pilot-loop criteria).

    Returns
    -------
    result : dict
        As :func:`hq_for_transfer_function`, ``plant`` describing the linearisation.
    plant : tuple of ndarray
        θ (deg) / δe (normalised) as state-space matrices ``(A, B, C, D)``.

    Raises
    ------
    TrimError
        The trim failed. ConfigError for bad settings.
    """
    from sim.studies.linear import linearise

    levels.check_category(category)  # before the (slow) linearisation
    _check_delays(fcs_delay, pilot_delay)  # before the (slow) linearisation
    model = linearise(spec)
    plant = (model.A, model.B, model.C, model.D)  # theta (deg) / elevator (norm), without python-control
    result = _evaluate(plant, orders, category, fcs_delay, pilot_delay, airspeed_ft_s=model.airspeed_ft_s)
    result["plant"] = {
        "source": f"jsbsim:{spec.config['aircraft']}:{spec.config['trim']}",
        "states": list(model.state_names),
        "poles": [[float(p.real), float(p.imag)] for p in model.poles],
        "airspeed_ft_s": model.airspeed_ft_s,
        "theta_trim_deg": model.theta_trim_deg,
    }
    return result, plant


__all__ = ["hq_for_scenario", "hq_for_transfer_function", "plot_hq"]


# -- plots ------------------------------------------------------------------------------
def _figure(size):
    from sim.figures import new_figure

    fig = new_figure(figsize=size, dpi=110)
    return fig


def _models(result: dict) -> list[tuple[str, dict]]:
    return [("exact", result["exact"])] + [(f"pade:{n}", r) for n, r in result["orders"].items()]


def plot_hq(result: dict, plant, out: Path, name: str) -> list[Path]:
    """Bandwidth, Neal-Smith and Smith-Geddes charts and the LOES fit over the Bode plot (PNGs).

    Parameters
    ----------
    result : dict
        What :func:`hq_for_transfer_function` or :func:`hq_for_scenario` returned.
    plant : object
        The θ/δ the result was computed from (``(num, den)``, state-space matrices or a
        python-control system).
    out : Path
        Existing output folder.
    name : str
        File name stem of the PNGs.

    Returns
    -------
    list of Path
        The PNGs written.
    """
    from sim.figures import place_axes, save_figure

    category = result["settings"]["category"]
    paths = []

    def save(fig, suffix: str) -> None:
        place_axes(fig, left=0.8, right=0.2, top=0.35, bottom=0.55, hgap=0.2)
        paths.append(out / f"{name}_hq_{suffix}.png")
        save_figure(fig, paths[-1])

    # bandwidth chart: tau_p against w_BW with the category's rectangles
    fig = _figure((7, 5))
    ax = fig.subplots()
    table = levels.BANDWIDTH.get(category, ())
    for level, w_min, tp_max in reversed(table):
        ax.fill_between([w_min, 20], [0, 0], [tp_max, tp_max], alpha=0.15, label=f"Level {level}")
    for label, r in _models(result):
        b = r["bandwidth"]
        if b["w_bw_rad_s"] is not None:
            ax.plot(b["w_bw_rad_s"], b["tau_p_s"] or 0.0, "o" if label == "exact" else "x", label=label)
    ax.set_xscale("log")
    ax.set_xlabel("ω_BW (rad/s)")
    ax.set_ylabel("τ_p (s)")
    ax.set_title(f"{name}: bandwidth, category {category} (boundaries unverified, see levels.py)", fontsize=9)
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3, which="both")
    save(fig, "bandwidth")

    # Neal-Smith chart
    fig = _figure((7, 5))
    ax = fig.subplots()
    for level, res_max, lo, hi in reversed(levels.NEAL_SMITH["levels"]):
        ax.fill_between([lo, hi], [-5, -5], [res_max, res_max], alpha=0.15, label=f"Level {level}")
    for label, r in _models(result):
        ns = r["neal_smith"]
        if ns["resonance_db"] is not None:
            ax.plot(
                ns["pilot_compensation_deg"],
                ns["resonance_db"],
                "o" if label == "exact" else "x",
                label=label,
            )
    ax.set_xlabel("pilot compensation (deg)")
    ax.set_ylabel("closed-loop resonance (dB)")
    ax.set_title(f"{name}: Neal-Smith (boundaries unverified)", fontsize=9)
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    save(fig, "neal_smith")

    # Smith-Geddes chart: phase at w_c against w_c
    fig = _figure((7, 5))
    ax = fig.subplots()
    for level, lowest in levels.SMITH_GEDDES["levels_deg"]:
        ax.axhline(lowest, ls="--", lw=0.8, color="grey")
        ax.text(0.02, lowest + 2, f"Level {level} above", fontsize=8, transform=ax.get_yaxis_transform())
    for label, r in _models(result):
        sg = r["smith_geddes"]
        if sg["w_c_rad_s"] is not None:
            ax.plot(sg["w_c_rad_s"], sg["phase_deg"], "o" if label == "exact" else "x", label=label)
    ax.set_xlabel("ω_c (rad/s)")
    ax.set_ylabel("Φ(ω_c) (deg)")
    ax.set_title(f"{name}: Smith-Geddes (boundaries unverified)", fontsize=9)
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    save(fig, "smith_geddes")

    # LOES fit over the aircraft's own Bode plot
    fig = _figure((8, 7))
    ax1, ax2 = fig.subplots(2, 1, sharex=True)
    w = np.geomspace(0.03, 30, 800)
    tau = result["settings"]["fcs_delay_s"]
    g = delayed_response(plant, tau)
    ax1.semilogx(w, g.magnitude_db(w), "k", lw=2.2, label="aircraft (exact delay)")
    ax2.semilogx(w, g.phase_deg(w), "k", lw=2.2, label="aircraft (exact delay)")
    lo = result["exact"]["loes"]
    part = low_frequency_part(g)
    low = None if part is None else low_frequency_response(part, w)
    db, ph = loes_response(w, lo["K"], lo["T_theta2_s"], lo["zeta_sp"], lo["w_sp_rad_s"], lo["tau_e_s"], low)
    ax1.semilogx(w, db, "r--", label=f"LOES (mismatch {lo['mismatch']:.3g})")
    ax2.semilogx(w, ph, "r--", label="LOES")
    for ax in (ax1, ax2):
        ax.axvspan(*FIT_BAND_RAD_S, color="grey", alpha=0.08)
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=8)
    ax1.set_ylabel("|θ/δ| (dB)")
    ax2.set_ylabel("phase (deg)")
    ax2.set_xlabel("ω (rad/s)")
    ax1.set_title(f"{name}: LOES fit over {FIT_BAND_RAD_S[0]:g}-{FIT_BAND_RAD_S[1]:g} rad/s", fontsize=9)
    save(fig, "loes")
    return paths


# -- the catalogue table -------------------------------------------------------------------
CATALOGUE = (
    ("c172p", "cruise"),
    ("c172p", "approach"),
    ("737", "cruise"),
    ("737", "approach"),
    ("f16", "cruise"),
    ("f16", "approach"),
    ("global5000", "cruise"),
    ("global5000", "approach"),
)


def catalogue_rows(
    fcs_delay: float = 0.1, orders: Iterable[int] = DEFAULT_ORDERS, scenario: str = "pitch_step"
) -> list[dict]:
    """One row per catalogue aircraft and trim point: the exact-delay Levels and min orders.

    Category A at cruise, C on approach.

    Parameters
    ----------
    fcs_delay : float
        Aircraft-side transport delay in s (0: none).
    orders : iterable of int
        The Padé orders compared with the exact delays.
    scenario : str
        The scenario each aircraft is trimmed in (its pilot is not used).

    Returns
    -------
    list of dict
        ``aircraft``, ``trim``, ``category`` and the :func:`hq_for_scenario` ``result``.
    """
    rows = []
    for aircraft, trim in CATALOGUE:
        spec = RunSpec.from_scenario(scenario, [f'trim="{trim}"'], aircraft=aircraft)
        category = "C" if trim == "approach" else "A"
        result, _ = hq_for_scenario(spec, orders, category, fcs_delay)
        rows.append({"aircraft": aircraft, "trim": trim, "category": category, "result": result})
    return rows


def catalogue_markdown(rows: list[dict]) -> str:
    """A markdown table of :func:`catalogue_rows`: key numbers, Level (exact) and min order.

    Parameters
    ----------
    rows : list of dict
        What :func:`catalogue_rows` returned.
    """
    header = (
        "| aircraft | trim | cat | ω_BW rad/s (L) | ω_sp rad/s | ζ_sp | τ_e s (L) | CAP (L) | DB/q_ss s (L) "
        "| NS comp °, res dB (L) | SG Φ(ω_c) ° (L, PIO) | min order: BW, LOES, CAP, DB, NS, SG | all |"
    )
    lines = [header, "|" + "---|" * 13]

    def f(x, fmt=".3g"):
        return "–" if x is None else format(x, fmt)

    for row in rows:
        e, m = row["result"]["exact"], row["result"]["min_order"]
        bw, lo, cp, db = e["bandwidth"], e["loes"], e.get("cap", {}), e["dropback"]
        ns, sg = e["neal_smith"], e["smith_geddes"]
        mins = [m.get(k) for k in ("bandwidth", "loes", "cap", "dropback", "neal_smith", "smith_geddes")]
        every = None if any(v is None for v in mins) else max(mins)
        lines.append(
            f"| {row['aircraft']} | {row['trim']} | {row['category']} | {f(bw['w_bw_rad_s'])} ({f(bw['level'])}) "
            f"| {f(lo['w_sp_rad_s'])} | {f(lo['zeta_sp'])} | {f(lo['tau_e_s'])} ({lo['level']}) "
            f"| {f(cp.get('cap'))} ({f(cp.get('level'))}) | {f(db['db_qss_s'])} ({db['level']}) "
            f"| {f(ns['pilot_compensation_deg'])}, {f(ns['resonance_db'])} ({f(ns['level'])}) "
            f"| {f(sg['phase_deg'], '.4g')} ({f(sg['level'])}, {'yes' if sg['pio_prone'] else 'no'}) "
            f"| {', '.join(f(v) for v in mins)} | {f(every)} |"
        )
    return "\n".join(lines)


# -- nonlinear cross-check ----------------------------------------------------------------
CROSS_CHECK_FACTORS = (0.8, 0.9, 1.1, 1.25)
"""Pilot gains flown in the nonlinear loop, as multiples of the linear critical gain."""
CROSS_CHECK_PERIODS = 24
"""A cross-check run lasts at least this many linear PIO periods (and at least the
scenario's duration): the PIO detector looks at the last half of a run and needs three
cycles there, so a 20-s run cannot show a PIO whose period is above ~2.9 s (the 737,
f16 and global5000 on approach), and a loop just above its critical gain needs time to
grow out of the step response."""


def pio_cross_check(spec: RunSpec, factors: Iterable[float] = CROSS_CHECK_FACTORS) -> dict:
    """The linear PIO prediction next to the nonlinear JSBSim loop at raised pilot gains.

    Linear: the critical pilot gain and PIO period of the scenario's pilot loop with the
    exact delay (:func:`pilots.analysis.analyze` on the same JSBSim linearisation). Nonlinear:
    the scenario flown (:func:`sim.engine.run.run`) with Kp = factor × critical gain for each
    factor, judged by the run loop's PIO detector (:func:`sim.engine.metrics.detect_pio`),
    each run lasting at least :data:`CROSS_CHECK_PERIODS` linear PIO periods (``duration_s``).
    ``onset_factor`` is the smallest factor at which a PIO is detected (None: none).

    Parameters
    ----------
    spec : RunSpec
        The scenario, with a built-in pilot kind (its Kp is replaced).
    factors : iterable of float
        Pilot gains to fly, as multiples of the linear critical gain.

    Returns
    -------
    dict
        ``kp_nominal``, ``critical_kp_linear``, ``pio_period_linear_s``, ``duration_s``,
        one entry per flown factor in ``runs`` and ``onset_factor``.
    """
    from pilots.analysis import analyze
    from sim.engine.run import run
    from sim.studies.linear import linearise

    pilot = spec.pilot_spec()
    if pilot is None:
        raise ConfigError("the PIO cross-check needs a built-in pilot kind, not a custom pilot class")
    model = linearise(spec)
    with one_blas_thread():
        margins = analyze(pilot, model.loop_plant(), orders=()).exact
    out = {
        "kp_nominal": float(pilot.params["Kp"]),
        "critical_kp_linear": margins.critical_gain,
        "pio_period_linear_s": None if not margins.pio_freq_rad_s else 2 * math.pi / margins.pio_freq_rad_s,
        "runs": [],
        "onset_factor": None,
    }
    if margins.critical_gain is None:
        out["note"] = "the linear loop has no critical gain (unstable or no phase crossing)"
        return out
    period = out["pio_period_linear_s"]
    duration = max(spec.config["duration_s"], CROSS_CHECK_PERIODS * period) if period else None
    out["duration_s"] = duration
    for factor in sorted(factors):
        kp = factor * margins.critical_gain
        config = spec.to_dict()
        config["pilot"]["params"]["Kp"] = kp
        if duration is not None:
            config["duration_s"] = duration
        flown = run(RunSpec.from_config(config, f"{spec.name} at Kp = {kp:.4g}"))
        pio = flown.metrics.get("pio", {})
        out["runs"].append(
            {
                "factor": factor,
                "kp": kp,
                "status": flown.status,
                "pio": bool(pio.get("detected")),
                "period_s": pio.get("period_s"),
                "growth_rate_per_s": pio.get("growth_rate_per_s"),
            }
        )
        if pio.get("detected") and out["onset_factor"] is None:
            out["onset_factor"] = factor
    return out


def cross_check_markdown(rows: list[dict], checks: list[dict]) -> str:
    """Markdown: each catalogue point's PIO predictions (criteria, linear loop) and the nonlinear outcome.

    Parameters
    ----------
    rows : list of dict
        What :func:`catalogue_rows` returned.
    checks : list of dict
        :func:`pio_cross_check` of each row, in the same order.
    """
    lines = [
        "| aircraft | trim | Smith-Geddes PIO-prone | Neal-Smith Level | bandwidth Level "
        "| linear critical Kp | linear PIO period s | run s | nonlinear PIO onset (× critical Kp) | nonlinear period s |",
        "|" + "---|" * 10,
    ]

    def f(x, fmt=".3g"):
        return "–" if x is None else format(x, fmt)

    for row, check in zip(rows, checks, strict=True):
        e = row["result"]["exact"]
        onset = check["onset_factor"]
        period = next((r["period_s"] for r in check["runs"] if r["pio"]), None)
        tried = ", ".join(f"{r['factor']:g}" for r in check["runs"])
        lines.append(
            f"| {row['aircraft']} | {row['trim']} | {'yes' if e['smith_geddes']['pio_prone'] else 'no'} "
            f"| {f(e['neal_smith']['level'])} | {f(e['bandwidth']['level'])} | {f(check['critical_kp_linear'], '.4g')} "
            f"| {f(check['pio_period_linear_s'])} | {f(check.get('duration_s'), '.0f')} | {f(onset) if onset else ('none of ' + tried if tried else '–')} "
            f"| {f(period)} |"
        )
    return "\n".join(lines)


def catalogue_report(fcs_delay: float = 0.1, orders: Iterable[int] = DEFAULT_ORDERS) -> str:
    """Both catalogue tables (criteria and min orders; PIO cross-check) as markdown.

    Parameters
    ----------
    fcs_delay : float
        Aircraft-side transport delay in s (0: none).
    orders : iterable of int
        The Padé orders compared with the exact delays.
    """
    _check_delays(fcs_delay, 0.3)
    rows = catalogue_rows(fcs_delay, orders)
    checks = [
        pio_cross_check(RunSpec.from_scenario("pitch_step", [f'trim="{r["trim"]}"'], aircraft=r["aircraft"]))
        for r in rows
    ]
    return (
        f"Criteria with the exact delays (FCS delay {fcs_delay:g} s, pilot delay 0.3 s; category A "
        f"at cruise, C on approach) and the smallest Padé order of {sorted(orders)} that keeps "
        "each Level and number (within 1 %):\n\n"
        + catalogue_markdown(rows)
        + "\n\nPIO: the criteria's prediction next to the nonlinear JSBSim loop (the scenario's "
        "pilot, exact 0.3 s delay, no FCS delay) flown at multiples of the linear critical gain:\n\n"
        + cross_check_markdown(rows, checks)
    )
