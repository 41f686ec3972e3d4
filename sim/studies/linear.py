r"""The aircraft's linear pitch model at a scenario's trim point, from JSBSim itself.

:func:`linearise` sets up and trims JSBSim exactly as :func:`sim.engine.run.run` does, then asks
``jsbsim.FGLinearization`` for (A, B, C, D) and keeps the input ``DeCmd``
(``fcs/elevator-cmd-norm``, the change about trim) and the output ``Theta``, converted to
degrees. By default only the longitudinal states (Vt, Alpha, Theta, Q, Rpm0, Alt) are
kept: the run loop holds the wings level, and the lateral states couple into the pitch
response only weakly.

Sign convention. The run loop feeds the pilot the pitch error
:math:`e = \theta_{cmd} - \theta` (deg) and commands the elevator change
:math:`\delta_e = \sigma\,p` from the pilot output p (norm), with the aircraft's
``elevator_sign`` σ (−1 on the catalogue aircraft: positive elevator is nose-down). So
the controlled element seen by the pilot is

.. math:: Y_c(s) = \frac{\theta(s)}{p(s)} = \sigma\,\frac{\theta_{deg}(s)}{\delta_e(s)},

and :math:`L = Y_p Y_c` closes with the usual negative feedback (:mod:`pilots.analysis`).
"""

from __future__ import annotations

import math
import os
import tempfile
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field

import numpy as np
from scipy.linalg import expm

from pilots.errors import ConfigError
from sim.engine.plan import ELEVATOR_CMD, PITCH_TRIM_CMD, READS
from sim.engine.spec import RunSpec

LONGITUDINAL_STATES = ("Vt", "Alpha", "Theta", "Q", "Rpm0", "Alt")
"""States kept by ``states="longitudinal"`` (those the model has)."""

RAD2DEG = 180.0 / math.pi


@dataclass(frozen=True)
class PitchModel:
    """θ/δe of one aircraft at one trim point.

    Attributes
    ----------
    A, B, C, D : ndarray
        State space from δe (``fcs/elevator-cmd-norm`` about trim) to θ in degrees;
        B is n×1, C is 1×n, D is 1×1.
    state_names : tuple of str
        JSBSim names of the kept states.
    elevator_sign : float
        The aircraft's elevator sign σ (pilot output → elevator change).
    theta_trim_deg : float
        Pitch attitude at trim.
    elevator_trim : float
        ``fcs/pitch-trim-cmd-norm`` at trim.
    speed_trim_kts : float
        Calibrated airspeed at trim.
    airspeed_ft_s : float or None
        True airspeed at trim (``velocities/vt-fps``): the n_alpha of the handling-qualities
        criteria.
    """

    A: np.ndarray = field(repr=False)
    B: np.ndarray = field(repr=False)
    C: np.ndarray = field(repr=False)
    D: np.ndarray = field(repr=False)
    state_names: tuple[str, ...]
    elevator_sign: float
    theta_trim_deg: float
    elevator_trim: float = 0.0
    speed_trim_kts: float = 0.0
    airspeed_ft_s: float | None = None

    @property
    def poles(self) -> np.ndarray:
        """Open-loop poles (rad/s), sorted by decreasing real part."""
        p = np.linalg.eigvals(self.A)
        return p[np.lexsort((-p.imag, -p.real))]

    def theta_per_elevator(self):
        """θ (deg) / δe (norm) as a python-control ``StateSpace``."""
        import control

        return control.ss(self.A, self.B, self.C, self.D)

    def loop_matrices(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The controlled element :math:`Y_c = \\sigma\\,\\theta/\\delta_e` as ``(A, B, C, D)``.

        What :func:`pilots.analysis.as_plant` takes without importing python-control.
        """
        return self.A, self.B, self.elevator_sign * self.C, self.elevator_sign * self.D

    def loop_plant(self):
        """The controlled element :math:`Y_c = \\sigma\\,\\theta/\\delta_e` (``StateSpace``)."""
        import control

        return control.ss(*self.loop_matrices())

    def transfer_function(self):
        """θ (deg) / δe (norm) as a python-control ``TransferFunction``."""
        import control

        return control.ss2tf(self.theta_per_elevator())


def linearise(
    spec: RunSpec, output_dir: str | os.PathLike | None = None, states: str = "longitudinal"
) -> PitchModel:
    """Trim ``spec``'s aircraft as :func:`sim.engine.run.run` does and linearise θ/δe.

    Parameters
    ----------
    spec : RunSpec
        The scenario (aircraft, trim point, rate).
    output_dir : path, optional
        Where JSBSim may write (a temporary folder if None).
    states : {"longitudinal", "all"}
        Keep the longitudinal states only (default) or every JSBSim state.

    Raises
    ------
    ValueError
        Unknown ``states`` value; trim failure (:class:`sim.engine.jsbsim_aircraft.TrimError`).
    """
    if states not in ("longitudinal", "all"):
        raise ConfigError(f"states must be 'longitudinal' or 'all', got {states!r}")
    if output_dir is None:
        with tempfile.TemporaryDirectory(prefix="pitl-lin-") as tmp:
            return linearise(spec, tmp, states)
    import jsbsim

    from sim.engine.jsbsim_aircraft import JSBSimAircraft
    from sim.engine.tasks import make_task

    cfg, trim = spec.config, spec.trim_point
    task = make_task(cfg["task"], trim, cfg["duration_s"], spec.dt)
    ac = JSBSimAircraft(spec.aircraft.model, output_dir, spec.dt)
    ac.set_initial_condition(task.initial_condition())
    ac.trim(f"trim point {cfg['trim']!r} ({trim.altitude_ft:g} ft, {trim.speed_kts:g} kt)")
    theta_trim = ac.get(READS["theta"])
    elevator_trim, speed_trim = ac.get(PITCH_TRIM_CMD), ac.get(READS["airspeed"])
    airspeed = ac.get("velocities/vt-fps")
    lin = jsbsim.FGLinearization(ac.fdm)
    A, B, C, D = (np.asarray(m, dtype=float) for m in lin.state_space)
    x_names, u_names, y_names = list(lin.x_names), list(lin.u_names), list(lin.y_names)
    for needed, names, kind in (("DeCmd", u_names, "input"), ("Theta", y_names, "output")):
        if needed not in names:
            raise ConfigError(
                f"JSBSim linearisation of {spec.aircraft.model!r} has no {kind} "
                f"{needed!r} (has {', '.join(names)})"
            )
    keep = (
        list(range(len(x_names)))
        if states == "all"
        else [i for i, n in enumerate(x_names) if n in LONGITUDINAL_STATES]
    )
    iu, iy = u_names.index("DeCmd"), y_names.index("Theta")
    return PitchModel(
        A[np.ix_(keep, keep)],
        B[keep, iu : iu + 1],
        RAD2DEG * C[iy : iy + 1, keep],
        RAD2DEG * D[iy : iy + 1, iu : iu + 1],
        tuple(x_names[i] for i in keep),
        float(spec.aircraft.elevator_sign),
        float(theta_trim),
        float(elevator_trim),
        float(speed_trim),
        float(airspeed),
    )


class LinearAircraft:
    """A :class:`PitchModel` behind the aircraft interface of the run executors.

    It offers the reads, writes and step of :class:`sim.engine.jsbsim_aircraft.JSBSimAircraft`
    that a run uses: θ is ``θtrim + C x + D u`` and the elevator position ``trim + u``, with
    ``u`` the elevator change last written (already clipped by the executor, as for JSBSim);
    ``step`` advances ``x`` by the model discretised with a zero-order hold over ``dt``.
    Every other read holds its trim value; other writes (aileron, throttle) are ignored.

    Parameters
    ----------
    model : PitchModel
        The linearisation flown.
    dt : float
        Simulation step in s.
    values : mapping of str to float
        The trim value of every other property a run reads.
    """

    engine_count = 1

    def __init__(self, model: PitchModel, dt: float, values: Mapping[str, float]) -> None:
        n = model.A.shape[0]
        M = expm(np.block([[model.A, model.B], [np.zeros((1, n + 1))]]) * dt)
        self._Ad, self._Bd = M[:n, :n], M[:n, n]
        self._C, self._D = model.C[0], float(model.D[0, 0])
        self._theta_trim, self._elevator_trim = model.theta_trim_deg, model.elevator_trim
        self._values = dict(values)
        self.x = np.zeros(n)
        self.u = 0.0

    def get(self, name: str) -> float:
        """Read a property.

        Parameters
        ----------
        name : str
            JSBSim property name.
        """
        return self.reader(name)()

    def reader(self, name: str) -> Callable[[], float]:
        """Bound getter of a property.

        Parameters
        ----------
        name : str
            JSBSim property name.
        """
        if name == READS["theta"]:
            return lambda: self._theta_trim + float(self._C @ self.x) + self._D * self.u
        if name == READS["elevator_pos"]:
            return lambda: self._elevator_trim + self.u
        value = float(self._values.get(name, 0.0))
        return lambda: value

    def writer(self, name: str) -> Callable[[float], None]:
        """Bound setter of a property (only the elevator command acts).

        Parameters
        ----------
        name : str
            JSBSim property name.
        """
        if name == ELEVATOR_CMD:
            return self._set_elevator
        return lambda value: None

    def _set_elevator(self, value: float) -> None:
        self.u = value

    def step(self) -> bool:
        """Advance one step."""
        self.x = self._Ad @ self.x + self._Bd * self.u
        return True


@dataclass(frozen=True)
class LinearRun:
    """A run of the linear model: the executors' logged signals and which executor ran.

    Attributes
    ----------
    signals : dict of str to ndarray
        The logged signals, as in :class:`sim.engine.run.RunResult`.
    status, reason : str
        How the run ended and why.
    engine : str
        ``compiled`` or ``python``.
    """

    signals: dict[str, np.ndarray] = field(repr=False)
    status: str
    reason: str
    engine: str


def fly_linear(model: PitchModel, spec: RunSpec, engine: str = "auto") -> LinearRun:
    """Fly the linear model through the run executors (the run's plan, clipping included).

    The plan is the one :func:`sim.engine.run.run` builds for ``spec`` (same pilot, rates,
    command, checks and elevator clipping); only the aircraft is :class:`LinearAircraft`.

    Parameters
    ----------
    model : PitchModel
        From :func:`linearise`.
    spec : RunSpec
        A pitch task with a built-in pilot.
    engine : {"auto", "python"}
        As in :func:`sim.engine.run.run`.
    """
    from sim.engine.loop import COMPILED_AVAILABLE, RunState, fly_compiled, fly_python
    from sim.engine.plan import Trim, plan
    from sim.engine.run import resolve_remnant_rms
    from sim.engine.tasks import DEFAULT_POSITION, make_task

    if spec.config["task"]["type"] != "pitch" or spec.pilot_spec() is None:
        raise ConfigError(
            f"fly_linear needs a pitch task and a built-in pilot, got task "
            f"{spec.config['task']['type']!r} and pilot {spec.config['pilot']['kind']!r}"
        )
    trim_point = spec.trim_point
    trim = Trim(model.theta_trim_deg, model.speed_trim_kts, model.elevator_trim, 0.0)
    task = make_task(spec.config["task"], trim_point, spec.config["duration_s"], spec.dt)
    task.start(trim.theta, trim.throttle, spec.pilot_dt)
    lat, lon, terrain, heading = DEFAULT_POSITION
    values = {
        READS["airspeed"]: trim.speed,
        READS["altitude"]: trim_point.altitude_ft + terrain,
        READS["agl"]: trim_point.altitude_ft,
        READS["lat"]: lat,
        READS["lon"]: lon,
        READS["psi"]: heading,
    }
    ac = LinearAircraft(model, spec.dt, values)
    resolve_remnant_rms(spec)  # a [pilot.remnant] ratio is of the JSBSim run's pilot output, as for run()
    the_plan = plan(spec, task, trim, ac.engine_count)
    run_state = RunState(the_plan, ac, None)
    compiled = engine == "auto" and COMPILED_AVAILABLE
    ended = (fly_compiled if compiled else fly_python)(run_state)
    table = run_state.finish()
    names = [name for name, _ in the_plan.columns]
    status, reason = ended or ("completed", "reached the end of the run")
    return LinearRun(
        {name: table[:, i].copy() for i, name in enumerate(names[: table.shape[1]])},
        status,
        reason,
        "compiled" if compiled else "python",
    )
