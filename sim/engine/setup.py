"""A run's set-up: its aircraft loaded, at its initial condition and trimmed.

This is the one description of that step (:func:`trimmed_aircraft`, called by every run).
What it produces depends on the run's :class:`SetupKey` alone (the JSBSim model, the
integration step and the initial condition, which holds the trim point), so a process that
holds a trimmed aircraft can fork a child per run, and each child flies from exactly the
memory a fresh set-up would have built: bit for bit, where a reset FDM is not (3e-14 to
4e-9 off a fresh one). :func:`hold` gives a prepared aircraft to the next run of its key in
this process; :mod:`sim.sweep.reuse` forks such children for sweeps.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from typing import Any

from sim.engine.jsbsim_aircraft import InitialCondition, JSBSimAircraft
from sim.engine.spec import RunSpec
from sim.engine.tasks import make_task


@dataclass(frozen=True)
class SetupKey:
    """Everything that decides a run's trimmed state, and nothing more.

    Parameters
    ----------
    model : str
        JSBSim aircraft model name.
    dt : float
        Integration step, s.
    initial_condition : InitialCondition
        Where the aircraft is trimmed (position, altitude, speed, γ, heading, flaps, gear).
    """

    model: str
    dt: float
    initial_condition: InitialCondition


def run_task(spec: RunSpec) -> Any:
    """The task object of ``spec`` (:func:`sim.engine.tasks.make_task`).

    Parameters
    ----------
    spec : RunSpec
        The run.
    """
    cfg = spec.config
    return make_task(cfg["task"], spec.trim_point, cfg["duration_s"], spec.dt)


def setup_key(spec: RunSpec, task: Any | None = None) -> SetupKey:
    """The key of ``spec``'s set-up: runs with equal keys start from the same trimmed state.

    Parameters
    ----------
    spec : RunSpec
        The run.
    task : optional
        Its task object (:func:`run_task`), if already built.
    """
    task = run_task(spec) if task is None else task
    return SetupKey(spec.aircraft.model, spec.dt, task.initial_condition())


def fresh_trimmed_aircraft(
    spec: RunSpec, output_dir: str | os.PathLike[str], task: Any | None = None
) -> JSBSimAircraft:
    """A new FDM of ``spec``'s aircraft, loaded, at its initial condition and trimmed.

    Whatever this reads of the spec must be in its :class:`SetupKey`: runs of equal keys
    are given one trimmed aircraft (:func:`hold`, :mod:`sim.sweep.reuse`).

    Parameters
    ----------
    spec : RunSpec
        The run.
    output_dir : path
        The only folder JSBSim may write into.
    task : optional
        The run's task object (:func:`run_task`), if already built.

    Raises
    ------
    ConfigError
        JSBSim cannot load the model.
    TrimError
        JSBSim rejects the initial condition, or the aircraft cannot be trimmed there.
    """
    task = run_task(spec) if task is None else task
    trim = spec.trim_point
    ac = JSBSimAircraft(spec.aircraft.model, output_dir, spec.dt)
    ac.set_initial_condition(task.initial_condition())
    ac.trim(f"trim point {spec.config['trim']!r} ({trim.altitude_ft:g} ft, {trim.speed_kts:g} kt)")
    return ac


_held: list[tuple[SetupKey, JSBSimAircraft]] = []  # at most one: the next run of its key takes it


def hold(key: SetupKey, aircraft: JSBSimAircraft) -> None:
    """Give ``aircraft`` (trimmed for ``key``, never stepped) to the next run of ``key`` here.

    Parameters
    ----------
    key : SetupKey
        The set-up it was built for (:func:`setup_key`).
    aircraft : JSBSimAircraft
        From :func:`fresh_trimmed_aircraft`, in this process or in the process this one was
        forked from.
    """
    _held[:] = [(key, aircraft)]


def trimmed_aircraft(
    spec: RunSpec, output_dir: str | os.PathLike[str], task: Any | None = None
) -> JSBSimAircraft:
    """The run's trimmed aircraft: the held one if it was built for this run's key, else a new one.

    A held aircraft is taken once; the files its model writes continue in ``output_dir``
    (:meth:`~sim.engine.jsbsim_aircraft.JSBSimAircraft.move_output`), and where they cannot
    be moved a new one is built.

    Parameters
    ----------
    spec : RunSpec
        The run.
    output_dir : path
        The only folder JSBSim may write into.
    task : optional
        The run's task object (:func:`run_task`), if already built.

    Raises
    ------
    ConfigError
        JSBSim cannot load the model.
    TrimError
        JSBSim rejects the initial condition, or the aircraft cannot be trimmed there.
    """
    task = run_task(spec) if task is None else task
    if _held and _held[0][0] == setup_key(spec, task):
        _, aircraft = _held.pop()
        if aircraft.move_output(output_dir):
            return aircraft
    return fresh_trimmed_aircraft(spec, output_dir, task)


__all__ = ["SetupKey", "fresh_trimmed_aircraft", "hold", "run_task", "setup_key", "trimmed_aircraft"]
