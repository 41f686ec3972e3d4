"""One paced and/or live run, logged: what ``pitl fly`` and ``pitl run --realtime/--live`` fly."""

from __future__ import annotations

import os
from pathlib import Path

from sim.engine.plan import FLUSH_EVERY_S
from sim.engine.run import InterruptedAfterRun, RunResult, run
from sim.engine.spec import RunSpec
from sim.logs.recorder import McapRecorder, log_name
from sim.realtime.live import LIVE_FLUSH_S, LiveRecorder
from sim.realtime.pacing import Pacer
from sim.realtime.pilot import stick_builder
from sim.realtime.recorder import PacedMcapRecorder


def human_log_name(spec: RunSpec) -> str:
    """File stem of a run's log: ``<scenario>_<aircraft>_human`` for a person, else :func:`log_name`.

    Parameters
    ----------
    spec : RunSpec
        The run.
    """
    if spec.is_human_pilot:
        return f"{spec.name}_{spec.config['aircraft']}_human"
    return log_name(spec)


def fly(
    spec: RunSpec,
    log_dir: str | os.PathLike | None,
    *,
    realtime: bool = True,
    stream=None,
    name: str | None = None,
    output_dir: str | os.PathLike | None = None,
    viewer=None,
) -> RunResult:
    """Fly ``spec`` paced against the wall clock and/or streamed live, logged to ``log_dir``.

    Parameters
    ----------
    spec : RunSpec
        The run (a person's, ``pilot.kind = "human"``, whose stick this function hands to the
        engine, :func:`sim.realtime.pilot.stick_builder`; or a model pilot's).
    log_dir : path, optional
        Folder of the log ``<name>.mcap`` (no log if None).
    realtime : bool
        Pace the run (:class:`sim.realtime.pacing.Pacer`); its figures go into the metrics
        (``realtime``) and the log (:mod:`sim.realtime.recorder`).
    stream : rerun.RecordingStream, optional
        Stream the run live to it (:class:`sim.realtime.live.LiveRecorder`); the rows go to
        the recorder every :data:`sim.realtime.live.LIVE_FLUSH_S` simulated s.
    name : str, optional
        The log's file stem (default :func:`human_log_name`).
    output_dir : path, optional
        JSBSim's output folder.
    viewer : subprocess.Popen, optional
        A viewer process ``--live spawn`` started: closing it ends the run ``interrupted``.

    Returns
    -------
    RunResult
        With ``log_path`` set when logged; an interrupted run (Ctrl-C, a device unplugged)
        returns with status ``interrupted`` and a finished log.
    """
    pacer = Pacer(spec.dt) if realtime else None
    stem = name or human_log_name(spec)
    path = None if log_dir is None else Path(log_dir) / f"{stem}.mcap"
    recorder = None
    if path is not None:
        recorder = PacedMcapRecorder(path, pacer) if pacer is not None else McapRecorder(path)
    if stream is not None:
        recorder = LiveRecorder(recorder, stream, stem, pacer, viewer=viewer)
    flush = LIVE_FLUSH_S if stream is not None else FLUSH_EVERY_S
    try:
        result = run(
            spec, output_dir, recorder, pacer=pacer, flush_every_s=flush, user_pilot=stick_builder(spec)
        )
    except InterruptedAfterRun as late:
        late.result.log_path = path
        raise
    result.log_path = path
    return result


__all__ = ["fly", "human_log_name"]
