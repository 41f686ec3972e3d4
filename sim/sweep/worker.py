"""What every sweep worker runs: logged runs, each with its deviation from its baseline.

A worker needs no file system in common with the sweep's client: a Padé run's task carries
the baseline's ``time``, ``theta`` and ``elevator_cmd`` arrays (:data:`BASELINE_SIGNALS`),
a baseline's row carries them back, and with ``runs_dir`` None the log is written to a
temporary folder and its bytes come back in the row (``log_bytes``) for the client to store.
"""

from __future__ import annotations

import tempfile
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any, TypedDict

import numpy as np


class SweepTask(TypedDict):
    """What a worker needs for one run (picklable)."""

    config: dict[str, Any]
    """The RunSpec configuration (``RunSpec.to_dict()``)."""
    run_id: str
    """The run's id: its row's ``run_id`` and its log's file stem."""
    runs_dir: str | None
    """Folder of the log, or None: a temporary folder, the log's bytes returned in the row."""
    is_baseline: bool
    """An exact-delay baseline: its row carries its signals back (``baseline_signals``)."""
    baseline: dict[str, np.ndarray] | None
    """A Padé run's baseline signals (:data:`BASELINE_SIGNALS`), None if there are none."""
    baseline_note: str
    """Why a Padé run has no baseline signals ("" otherwise)."""
    deviation_of: tuple[str, str]
    """The logged columns the deviation compares (:func:`deviation_columns`)."""


Row = dict[str, Any]
"""One summary row: ``run_id``, ``status``, ``reason``, ``metrics``, ``log``, ``elapsed_s``,
deviations; ``baseline_signals`` (a baseline) and ``log_bytes`` (no ``runs_dir``) for the client."""

DEVIATION_KEYS = ("max_abs_dtheta_deg", "rms_dtheta_deg", "max_abs_delevator")
BASELINE_SIGNALS = ("time", "theta", "elevator_cmd")
"""What :func:`sim.engine.metrics.deviation` reads of the baseline."""
PITCH_COLUMNS = ("theta", "elevator_cmd")
"""The pitch channel's measured signal and effector command: a sweep's deviation by default."""


def deviation_columns(config: Mapping[str, Any], channel: str | None) -> tuple[str, str]:
    """The logged columns whose deviation from the baseline a channel sweep reports.

    The swept channel's measured signal and what it drives, in the roles of θ and δe in
    :func:`sim.engine.metrics.deviation` (so that one formula serves every channel):
    ``theta`` and ``elevator_cmd`` for ``pitch`` (or None); ``gs_dev_ft`` and ``command``
    (the pitch command it outputs) for ``glide_path``; for a ``[task.channels.NAME]``
    channel its ``measured`` signal (``phi`` for a roll channel) and its effector change
    ``NAME_<effector>_change`` or, for an outer loop, its output ``NAME_output``.

    Parameters
    ----------
    config : Mapping
        The run's configuration (``RunSpec.to_dict()``).
    channel : str or None
        The swept channel (:func:`sim.sweep.grid.channel_names`).
    """
    from sim.sweep.grid import GLIDE_PATH, PITCH

    if channel is None or channel == PITCH:
        return PITCH_COLUMNS
    if channel == GLIDE_PATH:
        return ("gs_dev_ft", "command")
    table = config["task"]["channels"][channel]
    effector = table.get("effector")
    return (table["measured"], f"{channel}_{effector}_change" if effector else f"{channel}_output")


class Signals:
    """Named arrays standing in for a RunLog where only ``signals`` is read.

    Parameters
    ----------
    signals : Mapping of str to ndarray
        Signal name -> samples (copied into a dict, the arrays not copied).
    """

    def __init__(self, signals: Mapping[str, np.ndarray]) -> None:
        self.signals = dict(signals)


def baseline_signals(
    signals: Mapping[str, np.ndarray], columns: tuple[str, str] = PITCH_COLUMNS
) -> dict[str, np.ndarray]:
    """The arrays of a run that a deviation reads, under :data:`BASELINE_SIGNALS`' names.

    Parameters
    ----------
    signals : Mapping of str to ndarray
        A run's signals, holding ``time`` and ``columns``.
    columns : tuple of str, optional
        The columns standing for ``theta`` and ``elevator_cmd`` (:func:`deviation_columns`).

    Returns
    -------
    dict of str to ndarray
        Just the :data:`BASELINE_SIGNALS`.

    Raises
    ------
    KeyError
        One of them is missing.
    """
    names = dict(zip(BASELINE_SIGNALS, ("time", *columns), strict=True))
    return {k: np.asarray(signals[names[k]]) for k in BASELINE_SIGNALS}


def make_task(
    config: dict[str, Any],
    run_id: str,
    runs_dir: str | None,
    *,
    is_baseline: bool,
    baseline: dict[str, np.ndarray] | None = None,
    baseline_note: str = "",
    deviation_of: tuple[str, str] = PITCH_COLUMNS,
) -> SweepTask:
    """A :class:`SweepTask` (every key given).

    Parameters
    ----------
    config : dict
        The RunSpec configuration (``RunSpec.to_dict()``).
    run_id : str
        The run's id.
    runs_dir : str or None
        Folder the worker writes the log to; None: a temporary folder, the log's bytes
        returned in the row.
    is_baseline : bool
        Whether this is an exact-delay baseline (its signals come back in its row).
    baseline : dict of str to ndarray, optional
        A Padé run's baseline signals (:func:`baseline_signals`); None: no deviation is
        computed.
    baseline_note : str, optional
        Why a Padé run has no baseline signals, added to its row's ``reason``.
    deviation_of : tuple of str, optional
        The columns compared (:func:`deviation_columns`; default the pitch channel's).
    """
    return {
        "config": config,
        "run_id": run_id,
        "runs_dir": runs_dir,
        "is_baseline": is_baseline,
        "baseline": baseline,
        "baseline_note": baseline_note,
        "deviation_of": deviation_of,
    }


def _fly(task: SweepTask, folder: str, out: Row) -> None:
    from sim.engine.metrics import deviation
    from sim.engine.spec import RunSpec
    from sim.logs.recorder import run_logged

    result = run_logged(RunSpec(task["config"]), folder, name=task["run_id"])
    out.update(status=result.status, reason=result.reason, metrics=result.metrics, log=str(result.log_path))
    columns = task.get("deviation_of", PITCH_COLUMNS)
    if task["is_baseline"]:
        out["baseline_signals"] = baseline_signals(result.signals, columns)
    elif task["baseline"] is not None:
        out.update(deviation(Signals(baseline_signals(result.signals, columns)), Signals(task["baseline"])))
    else:
        note = f"no deviation: {task['baseline_note'] or 'no baseline'}"
        out["reason"] = f"{out['reason']}; {note}" if out["reason"] else note
    if task["runs_dir"] is None:
        if result.log_path is None:  # run_logged always writes one
            raise RuntimeError(f"run {task['run_id']}: run_logged returned no log")
        out["log_bytes"] = Path(result.log_path).read_bytes()
        out["log"] = ""


def died_row(task: SweepTask, why: str) -> Row:
    """The row of a run whose process died running it.

    Parameters
    ----------
    task : SweepTask
        The run.
    why : str
        The row's reason (e.g. the exit code).
    """
    return {"run_id": task["run_id"], "status": "worker_died", "reason": why, "metrics": {}, "log": ""}


def execute(task: SweepTask) -> Row:
    """Fly one sweep run; never raises (an exception becomes status ``error``).

    Parameters
    ----------
    task : SweepTask
        The run (:func:`make_task`).

    Returns
    -------
    dict
        ``run_id``, ``status``, ``reason``, ``metrics``, ``log``, ``elapsed_s`` and the
        deviation keys (None when there is no baseline); ``baseline_signals`` for a baseline
        that flew, ``log_bytes`` when the task has no ``runs_dir``.
    """
    t0 = time.perf_counter()
    out: Row = {"run_id": task["run_id"], "metrics": {}, "log": "", **{k: None for k in DEVIATION_KEYS}}
    try:
        if task["runs_dir"] is None:
            with tempfile.TemporaryDirectory(prefix="pitl-sweep-") as folder:
                _fly(task, folder, out)
        else:
            _fly(task, task["runs_dir"], out)
    except Exception as exc:  # every failure is a row
        out.pop("log_bytes", None)
        out.update(status="error", reason=f"{type(exc).__name__}: {exc}".splitlines()[0], log="")
    out["elapsed_s"] = time.perf_counter() - t0
    return out


def execute_batch(tasks: Sequence[SweepTask]) -> list[Row]:
    """:func:`execute` every task in turn (one Dask task runs several short runs).

    Parameters
    ----------
    tasks : sequence of SweepTask
        The runs, flown one after the other.

    Returns
    -------
    list of dict
        One row per task, in order (see :func:`execute`).
    """
    return [execute(t) for t in tasks]
