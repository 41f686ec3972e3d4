"""The function every sweep worker runs: one logged run plus its deviation from the baseline."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any, Mapping

DEVIATION_KEYS = ("max_abs_dtheta_deg", "rms_dtheta_deg", "max_abs_delevator")
_BASELINES: dict[str, Any] = {}  # baseline log path -> RunLog, a few per worker process
_CACHE_SIZE = 8


def _baseline(path: str):
    """The baseline's log, read once per worker process (runs of one baseline cluster)."""
    log = _BASELINES.get(path)
    if log is None:
        from .logs import load_run

        if len(_BASELINES) >= _CACHE_SIZE:
            _BASELINES.pop(next(iter(_BASELINES)))
        log = _BASELINES[path] = load_run(path)
    return log


def execute(task: Mapping[str, Any]) -> dict[str, Any]:
    """Fly one sweep run; never raises (an exception becomes status ``error``).

    Parameters
    ----------
    task : mapping
        ``config`` (RunSpec configuration), ``run_id``, ``runs_dir`` and ``baseline_log``
        (path of the exact-delay MCAP, or None for a baseline).

    Returns
    -------
    dict
        ``run_id``, ``status``, ``reason``, ``metrics``, ``log``, ``elapsed_s`` and the
        deviation keys (None when there is no usable baseline).
    """
    from .compare import deviation
    from .recorder import run_logged
    from .spec import RunSpec

    t0 = time.perf_counter()
    out: dict[str, Any] = {"run_id": task["run_id"], "metrics": {}, "log": "",
                           **{k: None for k in DEVIATION_KEYS}}
    try:
        spec = RunSpec(task["config"])
        result = run_logged(spec, task["runs_dir"], name=task["run_id"])
        out.update(status=result.status, reason=result.reason, metrics=result.metrics,
                   log=str(result.log_path))
        baseline = task.get("baseline_log")
        if baseline:
            if Path(baseline).exists():
                out.update(deviation(result, _baseline(baseline)))
            else:
                out["reason"] += "; no baseline log"
    except Exception as exc:  # noqa: BLE001 - every failure is a row
        out.update(status="error", reason=f"{type(exc).__name__}: {exc}".splitlines()[0])
    out["elapsed_s"] = time.perf_counter() - t0
    return out
