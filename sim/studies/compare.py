"""Compare runs that differ only in the pilot delay: deviation from the exact-delay run.

A person's run (a ``pitl fly`` log, ``human:LOG`` in the ``--compare`` list) can stand beside
them: it is read from its log, checked to be of the same aircraft and task, and compared
with the exact-delay run like any variant.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from pilots import DelaySpec
from pilots.errors import ConfigError
from scenarios.schema import shown
from sim.engine.metrics import HasSignals
from sim.engine.run import INTERRUPTED, RunResult, run
from sim.engine.spec import RunSpec

if TYPE_CHECKING:  # reading logs is imported where a person's log is read
    from sim.logs.run_log import RunLog

HUMAN_PREFIX = "human:"
"""A ``--compare`` item ``human:LOG`` names a person's run log."""


def split_humans(text: str) -> tuple[str, list[Path]]:
    """``"human:a.mcap,exact,pade:4"`` -> (``"exact,pade:4"``, [a.mcap]).

    Parameters
    ----------
    text : str
        A ``--compare`` list: delays and ``human:LOG`` items.

    Returns
    -------
    delays : str
        The delays, as a comma list.
    logs : list of pathlib.Path
        The person's run logs, in order.

    Raises
    ------
    ConfigError
        A ``human:`` item without a file.
    """
    delays, logs = [], []
    for item in (v.strip() for v in text.split(",")):
        if item.startswith(HUMAN_PREFIX):
            if not item[len(HUMAN_PREFIX) :]:
                raise ConfigError(f"--compare: human:LOG needs a pitl fly log file, got {item!r}")
            logs.append(Path(item[len(HUMAN_PREFIX) :]))
        elif item:
            delays.append(item)
    return ",".join(delays), logs


def load_human(path: Path, spec: RunSpec) -> RunLog:
    """A person's run log, checked to fly ``spec``'s aircraft and task.

    Parameters
    ----------
    path : pathlib.Path
        A ``pitl fly`` log.
    spec : RunSpec
        The scenario the model pilots fly.

    Returns
    -------
    sim.logs.run_log.RunLog

    Raises
    ------
    LogError
        Not a readable pitl log.
    ConfigError
        Not a person's run, or another aircraft, trim or task than ``spec``'s.
    """
    from sim.logs.run_log import load_run

    log = load_run(path)
    flown = log.spec
    if flown.get("pilot", {}).get("kind") != "human":
        raise ConfigError(
            f"--compare human:{path}: not a person's run (pilot kind {log.metadata.get('pilot_kind')!r})"
        )
    for key in ("aircraft", "trim", "task", "rate_hz"):
        if flown.get(key) != spec.config[key]:
            raise ConfigError(
                f"--compare human:{path}: the log flew another {key!r} ({shown(flown.get(key))}) than "
                f"the scenario ({shown(spec.config[key])})"
            )
    return log


def parse_variants(text: str, tau: float, method: str = "foh") -> list[DelaySpec]:
    """``"exact,pade:1,pade:4"`` -> DelaySpecs, the exact-delay baseline first if missing.

    Parameters
    ----------
    text : str
        A comma list of delays (``exact``, ``pade:N``, ``none``); ``human:LOG`` items are
        skipped (:func:`split_humans`), and a list of only those gives the exact delay.
    tau : float
        The delay τ in s of every variant.
    method : str
        The Padé hold method (``foh``, ``zoh``, ``tustin``).

    Returns
    -------
    list of pilots.DelaySpec
    """
    delays, humans = split_humans(text)
    if humans and not delays:
        delays = "exact"
    variants = [DelaySpec.parse(v, tau, method) for v in delays.split(",") if v.strip()]
    if not variants:
        raise ConfigError(f"--compare needs a comma list such as exact,pade:1,pade:4, got {text!r}")
    if not any(v.kind == "exact" for v in variants):
        variants.insert(0, DelaySpec("exact", tau, None, method))
    labels = [v.label for v in variants]
    if len(set(labels)) != len(labels):
        raise ConfigError(f"--compare lists a delay twice: {text!r}")
    return variants


def compare(
    spec: RunSpec,
    variants: Sequence[DelaySpec],
    output_dir: Path,
    log_dir: Path | None = None,
    progress: Callable[[int, int, str], None] | None = None,
) -> tuple[RunResult, list[RunResult]]:
    """Run ``spec`` once per delay variant; returns (exact baseline, all runs in order).

    With ``log_dir`` every run is logged to ``log_dir/<scenario>_<aircraft>_<delay>.mcap``.

    Parameters
    ----------
    spec : RunSpec
        The run; its delay is replaced by each variant.
    variants : sequence of DelaySpec
        The delays to fly, one holding kind ``exact`` (the baseline).
    output_dir : Path
        Where unlogged runs write their outputs.
    log_dir : Path, optional
        Where to log every run as MCAP.
    progress : callable, optional
        Called as ``progress(done, total, label)`` after each run.

    Raises
    ------
    KeyboardInterrupt
        A run was interrupted (SIGINT/SIGTERM), or a signal came just after one ended
        (:class:`sim.engine.run.InterruptedAfterRun`): the variants after it are not flown; the
        logs of the runs so far, the interrupted one included, are finished.
    """
    from sim.logs.recorder import run_logged

    results = []
    for i, delay in enumerate(variants):
        variant = spec.with_delay(delay)
        if log_dir is None:
            result = run(variant, output_dir)
        else:
            result = run_logged(variant, log_dir, output_dir=output_dir)
        if result.status == INTERRUPTED[0]:
            raise KeyboardInterrupt(f"run {delay.label} interrupted: {result.reason}")
        results.append(result)
        if progress:
            progress(i + 1, len(variants), delay.label)
    baseline = next(r for r, d in zip(results, variants, strict=True) if d.kind == "exact")
    return baseline, results


def plot_comparison(results: Sequence[HasSignals], labels: Sequence[str], path: Path, title: str) -> None:
    """PNG: command and θ (top) and elevator (bottom) vs time, all variants overlaid.

    Parameters
    ----------
    results : sequence of RunResult
        The runs, in the order of ``labels``.
    labels : sequence of str
        One legend label per run.
    path : pathlib.Path
        The PNG to write.
    title : str
        The figure title.
    """
    from sim.figures import new_figure, place_axes, save_figure

    fig = new_figure(figsize=(10, 7), dpi=110)
    ax1, ax2 = fig.subplots(2, 1, sharex=True)
    first = results[0].signals
    ax1.plot(first["time"], first["command"], color="black", lw=1.2, ls="--", label="command")
    for res, label in zip(results, labels, strict=True):
        s = res.signals
        style = {"lw": 2.2, "color": "black"} if label == "exact" else {"lw": 1.1}
        ax1.plot(s["time"], s["theta"], label=f"θ, {label}", **style)
        ax2.plot(s["time"], s["elevator_cmd"], label=label, **style)
    ax1.set_ylabel("pitch attitude θ (deg)")
    ax1.set_title(title)
    ax1.legend(loc="best", fontsize=8, ncol=2)
    ax1.grid(alpha=0.3)
    ax2.set_ylabel("elevator command δe (norm, + nose down)")
    ax2.set_xlabel("time (s)")
    ax2.legend(loc="best", fontsize=8, ncol=3)
    ax2.grid(alpha=0.3)
    place_axes(fig, left=0.8, right=0.2, top=0.4, bottom=0.55, hgap=0.2)
    save_figure(fig, path)
