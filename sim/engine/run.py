"""One closed-loop run: JSBSim + task + pilot, observe -> command -> pilot -> elevator -> step.

The pilot runs every ``pilot_divisor`` JSBSim steps and holds its output in between.
Its output is a change of elevator about trim; the sign is the aircraft's (positive
``fcs/elevator-cmd-norm`` is nose-down on the catalogue aircraft) and the total
(trim + change) is clipped to ±1, counted as saturation. A run ends ``completed``,
``crashed``, ``diverged``, ``error`` or ``interrupted``, always with a reason and time.

From the moment its log exists until it is finished, a run cannot be cut short:

* an exception in the loop (a pilot that raises, or returns NaN, inf, an array or no
  number: :func:`sim.engine.loop.pilot_output`) ends it with status ``error``, the exception
  as reason (in :attr:`RunResult.error` too);
* a KeyboardInterrupt (SIGINT, or SIGTERM under
  :func:`sim.engine.interrupts.interrupts_as_keyboard_interrupt`) ends it as ``interrupted``;
  opening the log, each written block and the finishing sequence (last rows, metrics,
  end record, rename) run with signals held (:func:`sim.engine.interrupts.interrupts_held`), so a
  signal during them still gives a finished log whose status is ``interrupted``. A
  signal that arrives after that status was decided raises
  :class:`InterruptedAfterRun` (carrying the finished result) once the log is finished,
  or, under ``interrupts_as_keyboard_interrupt(keep_outcome=True)`` (``pitl run``), is
  kept until the next run starts (which it stops before its log exists);
* an OSError of the recorder (disk full) propagates: the log stays ``.partial``,
  readable up to its last complete block.

A KeyboardInterrupt before the log exists propagates (no log is written).

The engine's edge: :func:`run` first prepares what the spec leaves to be resolved
(:func:`resolve_remnant_rms`: a ``[pilot.remnant]`` ratio flies the spec without remnant once)
and then flies exactly the spec it was given: the plan and the executors resolve nothing and
fly nothing else. A pilot that is not a built-in kind nor a ``pkg.mod:Class`` (a person's stick,
``pilot.kind = "human"``, :mod:`sim.realtime.pilot`) is built by the caller and handed in
(``user_pilot``); the engine imports nothing from :mod:`sim.realtime`.
"""

from __future__ import annotations

import os
import tempfile
import traceback
from collections.abc import Callable
from contextlib import ExitStack
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from pilots.errors import ConfigError, PitlError
from sim.engine.blas_threads import one_blas_thread
from sim.engine.custom_pilot import build_custom_pilot
from sim.engine.interrupts import interrupts_held, run_decided, run_started
from sim.engine.jsbsim_aircraft import JSBSimAircraft
from sim.engine.loop import COMPILED_AVAILABLE, FlightModel, RunState, fly_compiled, fly_python
from sim.engine.metrics import RunMetrics, compute_metrics
from sim.engine.plan import (
    AILERON_CMD,
    FLUSH_EVERY_S,
    PITCH_TRIM_CMD,
    READS,
    RUDDER_CMD,
    RunPlan,
    Trim,
    UserPilot,
    plan,
    throttle_property,
)
from sim.engine.remnant import needs_reference, record_remnant_rms, resolved_remnant_rms, without_remnant
from sim.engine.setup import run_task, trimmed_aircraft
from sim.engine.spec import RunSpec
from sim.engine.wind import KT_TO_FPS, set_wind

ENGINES = ("compiled", "python")
"""The executors a run can report in :attr:`RunResult.engine`."""

INTERRUPTED = ("interrupted", "interrupted by the user")
"""(status, reason) of a run ended by SIGINT/SIGTERM."""


class RunRecorder(Protocol):
    """Logs one run: its start, its rows in blocks (about once a simulated second), its end.

    :class:`sim.logs.recorder.McapRecorder` writes an MCAP log; ``run(spec, recorder=...)``
    takes any object with these three methods.
    """

    def begin(self, spec: RunSpec, columns: list[tuple[str, str]], engine: str) -> None:
        """Start the log, before the first row.

        Parameters
        ----------
        spec : RunSpec
            The run.
        columns : list of (str, str)
            The (name, unit) of every column, in row order.
        engine : str
            The executor that flies the run: ``"compiled"`` or ``"python"``.
        """

    def write(self, rows: np.ndarray) -> None:
        """Append a block of rows and make it durable.

        Parameters
        ----------
        rows : numpy.ndarray
            A (rows, columns) float64 array in the ``columns`` order of :meth:`begin`.
        """

    def end(self, status: str, reason: str, t_end: float, metrics: RunMetrics) -> None:
        """Finish the log with the run's outcome.

        Called once the log was begun, unless ``write`` or ``end`` raised an OSError: then
        the log is left as it is.

        Parameters
        ----------
        status : str
            ``completed``, ``crashed``, ``diverged``, ``error`` or ``interrupted``.
        reason : str
            Why the run ended.
        t_end : float
            Simulated time of the last row, s.
        metrics : RunMetrics
            The run's metrics (empty for a run without rows).
        """


@dataclass
class RunResult:
    """Outcome of one run.

    Parameters
    ----------
    spec : RunSpec
        The run that was flown.
    status : str
        ``completed``, ``crashed``, ``diverged``, ``error`` or ``interrupted``.
    reason : str
        Why the run ended, with the time.
    t_end : float
        Simulated time of the last row, s.
    metrics : RunMetrics
        Tracking metrics (:func:`sim.engine.metrics.compute_metrics`).
    signals : dict of str to numpy.ndarray
        Every logged column, one array each.
    log_path : pathlib.Path, optional
        The finished log, when the run was logged.
    error : BaseException, optional
        The exception that ended a run with status ``error``.
    engine : str
        The executor that flew the run: ``"compiled"`` or ``"python"``.
    """

    spec: RunSpec
    status: str
    reason: str
    t_end: float
    metrics: RunMetrics
    signals: dict[str, np.ndarray] = field(repr=False)
    log_path: Path | None = None
    error: BaseException | None = field(default=None, repr=False)
    """The exception that ended a run with status ``error`` (its traceback without locals)."""
    engine: str = "python"
    """The executor that flew the run: ``"compiled"`` or ``"python"``."""

    @property
    def ok(self) -> bool:
        """True when the run completed."""
        return self.status == "completed"


class RunStopped(KeyboardInterrupt):
    """Raised inside the loop (an input device unplugged, ...) to end the run as ``interrupted``.

    Its message is the run's reason.
    """


class Pacer(Protocol):
    """Paces a run against the wall clock (:class:`sim.realtime.pacing.Pacer`)."""

    def wrap(self, aircraft: FlightModel) -> FlightModel:
        """The aircraft whose ``step()`` waits for its deadline.

        Parameters
        ----------
        aircraft : FlightModel
            The aircraft the run steps (:class:`sim.engine.jsbsim_aircraft.JSBSimAircraft`).
        """

    def stats(self) -> dict[str, Any]:
        """Lateness and overrun figures of the run so far (into the metrics as ``realtime``)."""

    def finish(self) -> None:
        """The run is over: undo what pacing changed (the scheduling policy)."""


class InterruptedAfterRun(KeyboardInterrupt):
    """SIGINT/SIGTERM arrived after the run's outcome was decided, while its log was finished.

    The run and its log are complete; :attr:`result` is the run's :class:`RunResult`.
    Being a KeyboardInterrupt, it still stops a caller that runs more than one run.

    Parameters
    ----------
    result : RunResult
        The finished run (its status is the outcome decided before the signal).
    """

    def __init__(self, result: RunResult) -> None:
        super().__init__(f"interrupted after the run ended ({result.status})")
        self.result = result


UserPilotBuilder = Callable[[], UserPilot]
"""Builds the ``[pilot]`` channel's pilot object when the run flies (after the trim)."""


def _user_pilot(spec: RunSpec) -> UserPilot:
    p = spec.config["pilot"]
    return build_custom_pilot(p["kind"], p["params"], spec.pilot_dt)


def _check_human(spec: RunSpec, user_pilot: UserPilotBuilder | None) -> None:
    """A person's run needs their stick handed in: the engine opens no device."""
    if spec.is_human_pilot and user_pilot is None:
        raise ConfigError(
            "pilot.kind 'human' flies a person's stick, which the caller hands in: "
            "run(spec, user_pilot=...) (sim.realtime.session.fly, `pitl fly` and `pitl run` do)"
        )


def resolve_remnant_rms(spec: RunSpec, user_pilot: UserPilotBuilder | None = None) -> float | None:
    """The remnant's RMS of ``spec``, resolved before its run: the one place a ratio is flown.

    ``rms`` is read as given; a ``ratio`` flies the spec without remnant (unlogged, in a
    temporary folder) once per process and records ``sqrt(ratio) * RMS(pilot_output)``
    (:func:`sim.engine.remnant.record_remnant_rms`), which the plan and the log's metadata then
    read (:func:`sim.engine.remnant.resolved_remnant_rms`). :func:`run` calls it first.

    Parameters
    ----------
    spec : RunSpec
        The run.
    user_pilot : callable, optional
        The pilot builder handed to :func:`run` (the reference flies the same pilot).

    Returns
    -------
    float or None
        The RMS (pilot output units), None when the run has no remnant.

    Raises
    ------
    KeyboardInterrupt
        A signal (Ctrl-C) during the reference flight, before the run's log exists.
    """
    if needs_reference(spec):
        _check_human(spec, user_pilot)
        reference = _flown(without_remnant(spec), None, None, "auto", None, FLUSH_EVERY_S, user_pilot)
        if reference.status == "interrupted":
            raise KeyboardInterrupt("interrupted while resolving the remnant ratio")
        return record_remnant_rms(spec, reference.signals["pilot_output"])
    return resolved_remnant_rms(spec)


def run(
    spec: RunSpec,
    output_dir: str | os.PathLike[str] | None = None,
    recorder: RunRecorder | None = None,
    engine: str = "auto",
    *,
    pacer: Pacer | None = None,
    flush_every_s: float = FLUSH_EVERY_S,
    user_pilot: UserPilotBuilder | None = None,
) -> RunResult:
    """Fly ``spec`` once: resolve its remnant (:func:`resolve_remnant_rms`), then fly it.

    Parameters
    ----------
    spec : RunSpec
        The validated run.
    output_dir : path, optional
        The only folder JSBSim may write into (some aircraft write CSV files); a temporary
        folder if None.
    recorder : RunRecorder, optional
        Receives the rows and the outcome (e.g. :class:`sim.logs.recorder.McapRecorder`).
    engine : {"auto", "python"}
        ``"auto"`` runs the plan (:func:`sim.engine.plan.plan`) on the compiled executor
        (``sim.engine._fastloop``) when it is built and the pilot is a built-in kind, else
        on the Python executor; ``"python"`` forces the Python executor. Both do the same
        reads, writes, checks and pilot update per step, to the bit;
        :attr:`RunResult.engine` says which one ran.
    pacer : Pacer, optional
        Paces the run against the wall clock (:class:`sim.realtime.pacing.Pacer`): each
        JSBSim step waits for its deadline. A paced run flies on the Python executor; its
        pacing figures go into the metrics as ``realtime``.
    flush_every_s : float
        How often (simulated s) the rows go to the recorder (shorter for a live view).
    user_pilot : callable, optional
        Builds the ``[pilot]`` channel's pilot object, called once the aircraft is trimmed;
        needed for a person's stick (``pilot.kind = "human"``:
        :func:`sim.realtime.pilot.stick_builder`), and by default
        :func:`sim.engine.custom_pilot.build_custom_pilot` for a ``pkg.mod:Class`` kind. The
        run calls the object's ``close()``, when it has one, at its end.

    Returns
    -------
    RunResult
        Status ``completed``, ``crashed``, ``diverged``, ``error`` or ``interrupted``, with
        its reason; an interrupted run returns (its log finished) rather than raising.
    """
    _check_human(spec, user_pilot)
    remnant_rms = resolve_remnant_rms(spec, user_pilot)  # a ratio flies the spec without remnant first
    return _flown(spec, output_dir, recorder, engine, pacer, flush_every_s, user_pilot, remnant_rms)


def _flown(
    spec: RunSpec,
    output_dir: str | os.PathLike[str] | None,
    recorder: RunRecorder | None,
    engine: str,
    pacer: Pacer | None,
    flush_every_s: float,
    user_pilot: UserPilotBuilder | None,
    remnant_rms: float | None = None,
) -> RunResult:
    """Fly exactly ``spec`` (its remnant, if any, resolved already to ``remnant_rms``)."""
    run_started()  # a signal kept since a previous run ended (sim.engine.interrupts) stops us here
    if engine not in ("auto", "python"):
        raise ConfigError(f"engine must be 'auto' or 'python', got {engine!r}")
    done: list[RunResult] = []  # the result, as soon as its log is finished
    try:
        with ExitStack() as stack:
            if output_dir is None:
                output_dir = stack.enter_context(tempfile.TemporaryDirectory(prefix="pitl-"))
            stack.enter_context(one_blas_thread())  # spinning BLAS threads would take the other core
            return _run(
                spec, output_dir, recorder, engine, done, pacer, flush_every_s, user_pilot, remnant_rms
            )
    except KeyboardInterrupt as exc:  # after the log was finished: the run is complete
        if done and not isinstance(exc, InterruptedAfterRun):
            raise InterruptedAfterRun(done[0]) from None
        raise


def _run(
    spec: RunSpec,
    output_dir: str | os.PathLike[str],
    recorder: RunRecorder | None,
    engine: str,
    done: list[RunResult],
    pacer: Pacer | None = None,
    flush_every_s: float = FLUSH_EVERY_S,
    user_pilot: UserPilotBuilder | None = None,
    remnant_rms: float | None = None,
) -> RunResult:
    cfg = spec.config
    task = run_task(spec)
    ac = trimmed_aircraft(spec, output_dir, task)  # loaded and trimmed: the same for every run of its key
    _set_turbulence(ac, cfg.get("turbulence", {}), cfg["seed"])  # from here on, this run's own parts
    set_wind(ac, cfg.get("wind"))
    trimmed = Trim(
        theta=ac.get(READS["theta"]),
        speed=ac.get(READS["airspeed"]),
        elevator=ac.get(PITCH_TRIM_CMD),
        throttle=ac.get(throttle_property(0)),
        aileron=ac.get(AILERON_CMD),
        rudder=ac.get(RUDDER_CMD),
    )
    task.start(trimmed.theta, trimmed.throttle, spec.pilot_dt)
    build = user_pilot if user_pilot is not None else lambda: _user_pilot(spec)
    the_plan = plan(spec, task, trimmed, ac.engine_count, build, flush_every_s, remnant_rms)
    try:
        return _fly(spec, the_plan, ac if pacer is None else pacer.wrap(ac), recorder, engine, done, pacer)
    finally:
        if pacer is not None:
            pacer.finish()
        close = getattr(the_plan.user_pilot, "close", None)  # a person's input device
        if callable(close):
            close()


def _fly(
    spec: RunSpec,
    the_plan: RunPlan,
    ac: FlightModel,
    recorder: RunRecorder | None,
    engine: str,
    done: list[RunResult],
    pacer: Pacer | None,
) -> RunResult:
    cfg = spec.config
    columns = the_plan.columns
    run_state = RunState(the_plan, ac, recorder)
    compiled = engine == "auto" and COMPILED_AVAILABLE and the_plan.pilot is not None and pacer is None
    executor = "compiled" if compiled else "python"
    finish = _Finish(spec, run_state, recorder, columns, done, executor, pacer)
    opened = False
    try:
        outcome: tuple[str, str] | None = None
        error = None
        try:
            with interrupts_held():  # the log is opened whole (a signal meanwhile is raised after)
                if recorder is not None:
                    recorder.begin(spec, columns, executor)
                opened = True
            outcome = (fly_compiled(run_state) if compiled else fly_python(run_state)) or (
                "completed",
                f"reached the end of the run ({cfg['duration_s']:g} s)",
            )
        except KeyboardInterrupt as exc:
            if not opened:
                raise
            outcome = (INTERRUPTED[0], str(exc)) if isinstance(exc, RunStopped) else INTERRUPTED
        except Exception as exc:
            if not opened or exc is run_state.log_error:
                raise
            outcome, error = ("error", _exception_line(exc)), _without_locals(exc)
        finally:
            if outcome is None and opened and run_state.log_error is None:  # SystemExit & co.
                finish(("error", "the run was stopped"), None)
        return finish(outcome, error)
    except KeyboardInterrupt as exc:  # a signal after the loop, before the finishing held it
        if not opened or finish.result is not None or isinstance(exc, InterruptedAfterRun):
            raise
        return finish(INTERRUPTED, None)


class _Finish:
    """Log the last rows, compute the metrics, end the log: all with signals held.

    A signal that arrives before the end record is written makes the run
    ``interrupted``; one that arrives later raises :class:`InterruptedAfterRun`.
    """

    def __init__(
        self,
        spec: RunSpec,
        run_state: RunState,
        recorder: RunRecorder | None,
        columns: list[tuple[str, str]],
        done: list[RunResult],
        engine: str,
        pacer: Pacer | None = None,
    ) -> None:
        self.spec, self.run_state, self.recorder, self.columns = spec, run_state, recorder, columns
        self.done, self.engine, self.pacer = done, engine, pacer
        self.result: RunResult | None = None

    def __call__(self, outcome: tuple[str, str], error: BaseException | None) -> RunResult:
        spec, run_state, recorder = self.spec, self.run_state, self.recorder
        status, reason = outcome
        try:
            with interrupts_held() as held:
                try:
                    table = run_state.finish()
                    t = max(table.shape[0] - 1, 0) * spec.dt
                    signals = {
                        name: table[:, i].copy() for i, (name, _) in enumerate(self.columns[: table.shape[1]])
                    }
                    metrics: RunMetrics = (
                        compute_metrics(signals, spec, run_state.plan.trim.theta) if table.shape[0] else {}
                    )
                    if self.pacer is not None:
                        metrics["realtime"] = self.pacer.stats()
                except Exception as exc:  # a bug (or the disk): end the log with what is known
                    if recorder is not None and exc is not run_state.log_error:
                        recorder.end(
                            "error", _exception_line(exc), max(run_state.flushed - 1, 0) * spec.dt, {}
                        )
                    raise
                if held.take():
                    status, reason, error = *INTERRUPTED, None
                if recorder is not None:
                    recorder.end(status, reason, t, metrics)
                self.result = RunResult(
                    spec,
                    status,
                    f"{reason} at t = {t:.3f} s",
                    t,
                    metrics,
                    signals,
                    error=error,
                    engine=self.engine,
                )
                self.done.append(self.result)
                run_decided()
                late = held.take()
        except KeyboardInterrupt:  # handed on as the held signals were released
            if self.result is None:
                raise
            late = True
        if late:
            raise InterruptedAfterRun(self.result)
        return self.result


def _exception_line(exc: BaseException) -> str:
    """An exception as one line: its message for pitl's own errors, else ``Type: message``."""
    text = str(exc) if isinstance(exc, PitlError) else f"{type(exc).__name__}: {exc}"
    return text.splitlines()[0] if text.strip() else type(exc).__name__


def _without_locals(exc: BaseException) -> BaseException:
    """``exc`` with its traceback kept printable but its frames' locals (the run's rows) freed."""
    traceback.clear_frames(exc.__traceback__)
    return exc


TURBULENCE_MODELS = {"milspec": 3, "tustin": 4}
"""Scenario turbulence type -> JSBSim ``atmosphere/turb-type``."""


def _set_turbulence(ac: JSBSimAircraft, turbulence: dict[str, Any], seed: int) -> None:
    """Switch on JSBSim's seeded MIL-F-8785C turbulence after trim (trim is in still air)."""
    kind = turbulence.get("type", "none")
    if kind == "none":
        return
    ac.set("simulation/randomseed", seed)
    ac.set("atmosphere/turb-type", TURBULENCE_MODELS[kind])
    ac.set("atmosphere/turbulence/milspec/severity", turbulence["severity"])
    ac.set("atmosphere/turbulence/milspec/windspeed_at_20ft_AGL-fps", turbulence["wind_20ft_kts"] * KT_TO_FPS)


__all__ = [
    "ENGINES",
    "INTERRUPTED",
    "KT_TO_FPS",
    "TURBULENCE_MODELS",
    "InterruptedAfterRun",
    "Pacer",
    "RunRecorder",
    "RunResult",
    "RunStopped",
    "UserPilotBuilder",
    "resolve_remnant_rms",
    "run",
]
