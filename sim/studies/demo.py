"""The main job (`make demo`, `pitl demo`): exact delay vs Padé orders on the default scenario.

Runs ``pitch_step`` on the c172p once with the exact delay and once per Padé order,
logs every run to MCAP, writes one Rerun recording overlaying them, a comparison PNG
and returns a summary of the deviations from the exact-delay run.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

from pilots import DelaySpec
from sim.engine.metrics import deviation
from sim.engine.run import RunResult
from sim.engine.spec import RunSpec
from sim.logs.run_log import load_run
from sim.side_process import SideProcess
from sim.studies.compare import compare, plot_comparison

DEMO_SCENARIO = "pitch_step"
DEMO_ORDERS = (1, 2, 4, 7)


@dataclass
class DemoResult:
    """Where the demo wrote its files, and its runs.

    Attributes
    ----------
    runs : list of RunResult
        The exact-delay run first, then one run per Padé order.
    labels : list of str
        Delay label of each run (``exact``, ``pade:1``, ...), in the order of ``runs``.
    rrd : Path
        The Rerun recording of all runs (``review.rrd``).
    png : Path
        The comparison plot (``comparison.png``).
    summary : list of dict
        One row per run: delay, status, log path and its deviation from the exact run.
    """

    runs: list[RunResult]
    labels: list[str]
    rrd: Path
    png: Path
    summary: list[dict]


_PLOTTED = ("time", "command", "theta", "elevator_cmd")


@dataclass
class _Plotted:
    """What :func:`plot_comparison` reads of a run: its signals (sent to the figure process)."""

    signals: dict


def _record(logs: Sequence[Path | None], rrd: Path) -> None:
    from sim.review.recording import build_recording

    build_recording([load_run(p) for p in logs], rrd)


def run_demo(
    out: Path,
    orders: Sequence[int] = DEMO_ORDERS,
    scenario: str = DEMO_SCENARIO,
    progress: Callable[[int, int, str], None] | None = None,
) -> DemoResult:
    """Fly the comparison, log it and build the review recording and plot in ``out``.

    Parameters
    ----------
    out : Path
        Existing output folder: the MCAP logs, ``review.rrd``, ``comparison.png`` and the
        JSBSim run folder (``jsbsim/``) go there.
    orders : sequence of int
        Padé orders flown next to the exact delay.
    scenario : str
        Built-in scenario name or TOML path.
    progress : callable, optional
        ``progress(done, total, label)`` after each run.

    Returns
    -------
    DemoResult
    """
    spec = RunSpec.from_scenario(scenario)
    tau, method = spec.delay.tau, spec.delay.method
    variants = [DelaySpec("exact", tau, None, method)] + [DelaySpec("pade", tau, n, method) for n in orders]
    # matplotlib and Rerun are imported on the other core while the runs fly; the plot and the
    # recording are then made side by side
    with SideProcess(["sim.figures"]) as figures, SideProcess(["sim.review.recording"]) as recorder:
        baseline, results = compare(spec, variants, out / "jsbsim", log_dir=out, progress=progress)
        labels = [v.label for v in variants]
        png = out / "comparison.png"
        plot = figures.submit(
            plot_comparison,
            [_Plotted({k: r.signals[k] for k in _PLOTTED}) for r in results],
            labels,
            png,
            f"{spec.name} on {spec.config['aircraft']}: exact delay vs "
            f"Padé orders {', '.join(map(str, orders))} (τ = {tau:g} s)",
        )
        rrd = out / "review.rrd"
        recording = recorder.submit(_record, [r.log_path for r in results], rrd)
        plot.result()
        recording.result()
    summary = []
    for res, label in zip(results, labels, strict=True):
        row = {"delay": label, "status": res.status, "log": str(res.log_path)}
        row.update(deviation(res, baseline))
        summary.append(row)
    return DemoResult(results, labels, rrd, png, summary)
