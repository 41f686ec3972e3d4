"""The description of a run's per-step work, built once: :class:`RunPlan` and :func:`plan`.

A run step is: read the aircraft (:data:`READS`), check the limits (every
``check_divisor`` steps), compute the command (a precomputed pitch table or the
glide-path outer loop on the beam deviation), step the pilot (every ``pilot_divisor``
steps; it holds its output in between), turn its output into an elevator change (sign,
clip about trim), drive the autothrottle (glide path), store one raw row
(:data:`RAW_COLUMNS`, then ``remnant`` when the run has one, then the pilot state), write the elevator, run the wings leveller
(every ``leveller_divisor`` steps) and advance JSBSim. The rows are handed to the log
every ``flush_every`` steps.

Everything that sequence needs -- rates, gains, limits, block matrices, delay lengths,
the beam geometry, the row layout -- is a field of the plan; the two executors
(:mod:`sim.engine.loop`: Python reference; ``sim.engine._fastloop``: compiled) read it
from there and type none of it themselves.

The pilot remnant (``[pilot.remnant]``, :mod:`pilots.remnant`) is a precomputed
sequence, one value per pilot update, added to the pilot's output (after its delay,
before the sign and the clip: it is part of what the pilot commands) and logged as the
``remnant`` column (only when the run has one, after :data:`LOGGED_COLUMNS`).

Pilot blocks are data (:class:`LinearStage`, :class:`pilots.delays.RingDelay`): matrices or a
delay length plus an initial state. The executor keeps the state vectors. An exact delay's
stage is its library block's own description (``ExactDelay.ring``): the library and both
executors step the one recurrence documented there.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any, Protocol, runtime_checkable

import numpy as np

from pilots import LinearBlock, PilotSpec
from pilots.delays import ExactDelay, RingDelay
from pilots.remnant import remnant_sequence
from scenarios import geodesy

RAD2DEG = 180.0 / math.pi

READS: dict[str, str] = {
    "theta": "attitude/theta-deg",
    "q": "velocities/q-rad_sec",
    "alpha": "aero/alpha-deg",
    "phi": "attitude/phi-deg",
    "psi": "attitude/psi-deg",
    "p": "velocities/p-rad_sec",
    "airspeed": "velocities/vc-kts",
    "altitude": "position/h-sl-ft",
    "agl": "position/h-agl-ft",
    "hdot": "velocities/h-dot-fps",
    "lat": "position/lat-geod-deg",
    "lon": "position/long-gc-deg",
    "elevator_pos": "fcs/elevator-pos-norm",
}
"""Properties read every step (in this order; ``elevator_pos`` after the pilot update)."""
WEIGHT_ON_WHEELS = "gear/wow"
ELEVATOR_CMD = "fcs/elevator-cmd-norm"
AILERON_CMD = "fcs/aileron-cmd-norm"
PITCH_TRIM_CMD = "fcs/pitch-trim-cmd-norm"


def throttle_property(engine: int) -> str:
    """The throttle command property of engine ``engine``."""
    return f"fcs/throttle-cmd-norm[{engine}]"


LOGGED_COLUMNS: tuple[tuple[str, str], ...] = (
    ("time", "s"),
    ("command", "deg"),
    ("tracked", "deg"),
    ("error", "deg"),
    ("pilot_output", "norm"),
    ("elevator_cmd", "norm"),
    ("elevator_pos", "norm"),
    ("theta", "deg"),
    ("q", "deg/s"),
    ("alpha", "deg"),
    ("airspeed", "kt"),
    ("altitude", "ft"),
    ("agl", "ft"),
    ("hdot", "ft/s"),
    ("phi", "deg"),
    ("psi", "deg"),
    ("lat", "deg"),
    ("lon", "deg"),
    ("throttle", "norm"),
    ("gs_dev_ft", "ft"),
    ("gs_dev_deg", "deg"),
    ("saturated", "bool"),
)
"""Logged signals (name, unit), in column order; pilot states follow as ``pilot_state_<i>``."""

RAW_COLUMNS: tuple[str, ...] = (
    "command",
    "pilot_output",
    "elevator_change",
    "theta",
    "q_rad",
    "elevator_pos",
    "alpha",
    "airspeed",
    "altitude",
    "agl",
    "hdot",
    "phi",
    "psi",
    "lat",
    "lon",
    "throttle",
    "gs_dev_ft",
    "gs_dev_deg",
)
"""What an executor stores per step (then the pilot state); LOGGED_COLUMNS are derived from it."""
REMNANT_COLUMN = ("remnant", "norm")
"""The remnant's raw and logged column (name, unit), present only when the run has a remnant."""

ENVELOPE: dict[str, float] = {
    "theta_dev_deg": 45.0,
    "phi_deg": 60.0,
    "alpha_deg": 25.0,
    "speed_ratio_lo": 0.5,
    "speed_ratio_hi": 2.0,
}
"""Flight envelope: leaving it ends the run as diverged."""
CRASH: dict[str, float] = {"sink_fps": 10.0, "theta_deg": 20.0, "phi_deg": 20.0}
"""Limits that make a ground contact "hard" (every ground contact ends the run as crashed:
no task lands)."""
FLUSH_EVERY_S = 1.0
CHECK_DIVISOR = 4  # the envelope check runs every 4th step (30 Hz at 120 Hz), every step on approaches
LEVELLER_DIVISOR = 4  # the lateral wings leveller runs every 4th step (30 Hz at 120 Hz)


# -- blocks as data ---------------------------------------------------------------------------
@dataclass(frozen=True)
class LinearStage:
    """``[x_{k+1}; y_k] = matrix @ [x_k; u_k]``: a state-space block as its augmented matrix.

    ``matrix`` is C-contiguous, (n+1)×(n+1); ``x0`` the initial state (n).
    """

    matrix: np.ndarray
    x0: np.ndarray

    @property
    def order(self) -> int:
        """Number of states."""
        return int(self.x0.size)

    @property
    def state_size(self) -> int:
        """Number of logged state values."""
        return self.order


Stage = LinearStage | RingDelay
Chain = tuple[Stage, ...]


@runtime_checkable
class UserPilot(Protocol):
    """A pilot object the plan cannot describe as data (``pkg.mod:Class``)."""

    def reset(self) -> None:
        """Return to the initial state."""

    def step(self, u: float) -> object:
        """Take the pitch error, return the output.

        Parameters
        ----------
        u : float
            The pitch error, deg.
        """


@runtime_checkable
class UserPilotWithState(UserPilot, Protocol):
    """A user pilot whose ``state`` is logged (``pilot_state_0`` ...): the property is optional."""

    @property
    def state(self) -> object:
        """Its state now: a number or an array-like of numbers (flattened when logged)."""


def chain_of(block: object) -> Chain | None:
    """The stages of a built-in pilot block (its own blocks in order), or None if not describable."""
    parts = getattr(block, "blocks", (block,))
    stages: list[Stage] = []
    for part in parts:
        if isinstance(part, LinearBlock):
            matrix = np.ascontiguousarray(part.augmented_matrix, dtype=float)
            stages.append(LinearStage(matrix, np.zeros(part.order)))
        elif isinstance(part, ExactDelay):
            stages.append(part.ring)
        else:
            return None
    return tuple(stages)


def chain_state_size(chain: Chain) -> int:
    """Number of logged state values of a chain."""
    return sum(stage.state_size for stage in chain)


# -- the command source -----------------------------------------------------------------------
@dataclass(frozen=True)
class BeamGeometry:
    """The glide-slope beam in the local frame at the aim point (ECEF origin and rotation)."""

    origin: np.ndarray
    rotation: np.ndarray
    tan_gs: float
    glide_slope_deg: float
    semi_major_ft: float = geodesy.A
    e2: float = geodesy.E2

    def deviation(self, lat_deg: float, lon_deg: float, h_ft: float) -> tuple[float, float]:
        """(ft above the beam, deg above the beam) of a geodetic position.

        Scalar arithmetic in a fixed order: the compiled executor repeats it operation
        for operation, so both give the same bits.
        """
        lat, lon = math.radians(lat_deg), math.radians(lon_deg)
        sin_lat, cos_lat = math.sin(lat), math.cos(lat)
        n = self.semi_major_ft / math.sqrt(1.0 - self.e2 * sin_lat**2)
        o, r = self.origin, self.rotation
        dx = (n + h_ft) * cos_lat * math.cos(lon) - float(o[0])
        dy = (n + h_ft) * cos_lat * math.sin(lon) - float(o[1])
        dz = (n * (1.0 - self.e2) + h_ft) * sin_lat - float(o[2])
        along = float(r[0, 0]) * dx + float(r[0, 1]) * dy + float(r[0, 2]) * dz
        up = float(r[2, 0]) * dx + float(r[2, 1]) * dy + float(r[2, 2]) * dz
        dist = -along
        return up - dist * self.tan_gs, math.degrees(math.atan2(up, dist)) - self.glide_slope_deg


@dataclass(frozen=True)
class Autothrottle:
    """PI on airspeed at every pilot update: ``trim + kp e + ki ∫e``, clipped to [0, 1]."""

    enabled: bool
    kp: float
    ki: float
    speed_ref: float
    throttle_trim: float


@dataclass(frozen=True)
class PitchCommand:
    """A pitch-attitude command table (deg), one value per JSBSim step."""

    values: np.ndarray


@dataclass(frozen=True)
class GlideCommand:
    """The glide-path outer loop: ``θcmd = θtrim - outer(dev) - ki ∫dev`` and its end conditions."""

    outer: Chain
    ki: float
    theta_trim: float
    beam: BeamGeometry
    autothrottle: Autothrottle
    end_agl_ft: float
    decision_height_ft: float
    max_dev_below_dh_ft: float

    def end(self, agl: float, dev_ft: float) -> tuple[str, str] | None:
        """(status, reason) when the approach ends the run now, else None."""
        if agl <= self.end_agl_ft:
            return "completed", f"reached {self.end_agl_ft:g} ft AGL"
        if agl < self.decision_height_ft and abs(dev_ft) > self.max_dev_below_dh_ft:
            return "crashed", (
                f"below decision height ({agl:.0f} ft AGL) {dev_ft:+.0f} ft off the beam "
                f"(limit {self.max_dev_below_dh_ft:g} ft)"
            )
        return None


Command = PitchCommand | GlideCommand


# -- schedule, limits, leveller, trim ---------------------------------------------------------
@dataclass(frozen=True)
class Schedule:
    """What runs at which step: ``k % divisor == 0``."""

    steps: int
    pilot_divisor: int
    check_divisor: int
    leveller_divisor: int
    flush_every: int


@dataclass(frozen=True)
class Trim:
    """The trimmed aircraft's values the run starts from."""

    theta: float
    speed: float
    elevator: float
    throttle: float


@dataclass(frozen=True)
class Limits:
    """The elevator change range about trim and the envelope test (a failure ends the run)."""

    change_hi: float
    change_lo: float
    theta_lo: float
    theta_hi: float
    phi_max: float
    alpha_max: float
    speed_lo: float
    speed_hi: float


@dataclass(frozen=True)
class Leveller:
    """Lateral helper: hold the heading with a bank command (deg) and roll damping."""

    enabled: bool
    heading_deg: float
    bank_limit_deg: float = 10.0
    bank_gain: float = 0.03  # per deg of bank error
    roll_rate_gain: float = 0.01  # per deg/s of roll rate
    aileron_limit: float = 0.3


@dataclass(frozen=True)
class RunPlan:
    """Everything an executor does per step, as data (see the module docstring)."""

    dt: float
    pilot_dt: float
    elevator_sign: float
    trim: Trim
    schedule: Schedule
    limits: Limits
    leveller: Leveller
    command: Command
    pilot: Chain | None
    """The pilot's stages, or None for a user class (:attr:`user_pilot`)."""
    user_pilot: UserPilot | None
    n_states: int
    """Number of pilot state values (logged when the run is logged)."""
    pilot_kind: str
    reads: tuple[str, ...] = tuple(READS.values())
    """Properties read each step, in this order (named by :attr:`read_names`)."""
    read_names: tuple[str, ...] = tuple(READS)
    writes_throttle: tuple[str, ...] = field(default=())
    remnant: np.ndarray | None = None
    """The pilot remnant, one value per pilot update (step ``k`` uses ``k // pilot_divisor``), or None."""
    remnant_rms: float | None = None
    """Its stationary RMS (resolved from ``ratio`` when given so), or None."""

    @property
    def raw_columns(self) -> tuple[str, ...]:
        """The columns of a raw row before the pilot states: RAW_COLUMNS (+ ``remnant``)."""
        return RAW_COLUMNS if self.remnant is None else (*RAW_COLUMNS, REMNANT_COLUMN[0])

    @property
    def signal_columns(self) -> tuple[tuple[str, str], ...]:
        """The logged columns before the pilot states: LOGGED_COLUMNS (+ ``remnant``)."""
        return LOGGED_COLUMNS if self.remnant is None else (*LOGGED_COLUMNS, REMNANT_COLUMN)

    @property
    def has_glide_path(self) -> bool:
        """The command is the glide-path outer loop."""
        return isinstance(self.command, GlideCommand)

    @property
    def columns(self) -> list[tuple[str, str]]:
        """The logged columns: :attr:`signal_columns`, then the pilot states."""
        return list(self.signal_columns) + [(f"pilot_state_{i}", "") for i in range(self.n_states)]

    def raw_index(self, name: str) -> int:
        """Column of raw signal ``name`` in a raw row."""
        return self.raw_columns.index(name)

    def read_index(self, name: str) -> int:
        """Position of signal ``name`` in :attr:`reads`."""
        return self.read_names.index(name)


def limits_for(trim: Trim, changes: tuple[float, float] = (1.0, -1.0)) -> Limits:
    """The elevator change range (total trim + change within ±1) and the envelope about trim."""
    hi, lo = changes
    dev = ENVELOPE["theta_dev_deg"]
    return Limits(
        hi - trim.elevator,
        lo - trim.elevator,
        trim.theta - dev,
        trim.theta + dev,
        ENVELOPE["phi_deg"],
        ENVELOPE["alpha_deg"],
        ENVELOPE["speed_ratio_lo"] * trim.speed,
        ENVELOPE["speed_ratio_hi"] * trim.speed,
    )


class TaskLike(Protocol):
    """What :func:`plan` reads from a task (:mod:`sim.engine.tasks`)."""

    heading: float
    has_glide_path: bool

    def command_sequence(self) -> list[float] | None:
        """The pitch command table, or None (glide path)."""


def plan(
    spec: RunSpecLike,
    task: TaskLike,
    trim: Trim,
    engine_count: int,
    user_pilot: Callable[[], UserPilot] | None = None,
    flush_every_s: float = FLUSH_EVERY_S,
    remnant_rms: float | None = None,
) -> RunPlan:
    """The run's plan: from the spec, its task and the trimmed aircraft's values.

    Parameters
    ----------
    spec : RunSpec
        The run.
    task : PitchTask or GlidePathTask
        Its task (started: ``task.start`` was called with the trim values).
    trim : Trim
        Read from the trimmed aircraft.
    engine_count : int
        Number of engines (the autothrottle writes every throttle).
    user_pilot : callable, optional
        Builds the user pilot class instance (for ``pkg.mod:Class`` kinds).
    flush_every_s : float
        How often (simulated s) the rows go to the recorder; shorter for a live view.
    remnant_rms : float, optional
        The remnant's RMS when the spec has ``[pilot.remnant]``; by default
        :func:`sim.engine.remnant.resolved_remnant_rms` (a ``ratio`` flies the spec
        without remnant first, once per process).
    """
    cfg, dt = spec.config, spec.dt
    steps = round(cfg["duration_s"] / dt)
    glide = bool(task.has_glide_path)
    schedule = Schedule(
        steps=steps,
        pilot_divisor=int(cfg["pilot_divisor"]),
        check_divisor=1 if glide else CHECK_DIVISOR,
        leveller_divisor=LEVELLER_DIVISOR,
        flush_every=max(1, round(flush_every_s / dt)),
    )
    pilot_dt = spec.pilot_dt
    chain: Chain | None = None
    user: UserPilot | None = None
    pilot_spec = spec.pilot_spec()
    if pilot_spec is not None:
        chain = chain_of(pilot_spec.build(pilot_dt))
    if chain is None:
        if user_pilot is None:
            raise ValueError("a user pilot class needs its builder")  # pragma: no cover - a bug
        user = user_pilot()
        user.reset()
        state = user.state if isinstance(user, UserPilotWithState) else None
        n_states = 0 if state is None else int(np.asarray(state).size)
    else:
        n_states = chain_state_size(chain)
    command: Command
    if glide:
        command = _glide_command(cfg["task"], trim, pilot_dt, task)
    else:
        sequence = task.command_sequence()
        assert sequence is not None
        command = PitchCommand(np.ascontiguousarray(sequence, dtype=float))
    remnant_cfg = cfg["pilot"].get("remnant")
    remnant = None
    if remnant_cfg is not None:
        if remnant_rms is None:
            from sim.engine.remnant import resolved_remnant_rms  # it flies runs: imported when needed

            remnant_rms = resolved_remnant_rms(spec)  # type: ignore[arg-type]
        assert remnant_rms is not None
        remnant = remnant_sequence(
            steps // schedule.pilot_divisor + 1,
            pilot_dt,
            float(remnant_cfg["Tn"]),
            remnant_rms,
            int(cfg["seed"]),
        )
    return RunPlan(
        dt=dt,
        pilot_dt=pilot_dt,
        elevator_sign=float(spec.aircraft.elevator_sign),
        trim=trim,
        schedule=schedule,
        limits=limits_for(trim),
        leveller=Leveller(bool(cfg["task"].get("wings_leveller", True)), float(task.heading)),
        command=command,
        pilot=chain,
        user_pilot=user,
        n_states=n_states,
        pilot_kind=str(cfg["pilot"]["kind"]),
        writes_throttle=tuple(throttle_property(i) for i in range(engine_count)),
        remnant=remnant,
        remnant_rms=None if remnant is None else float(remnant_rms),  # type: ignore[arg-type]
    )


class RunSpecLike(Protocol):
    """What :func:`plan` reads from a :class:`sim.engine.spec.RunSpec`."""

    @property
    def config(self) -> Mapping[str, Any]:
        """The canonical configuration."""

    @property
    def dt(self) -> float:
        """JSBSim step."""

    @property
    def pilot_dt(self) -> float:
        """Pilot sample time."""

    @property
    def aircraft(self) -> HasElevatorSign:
        """The catalogue entry."""

    def pilot_spec(self) -> PilotSpec | None:
        """The built-in pilot spec, None for a user class."""


class HasElevatorSign(Protocol):
    """A catalogue entry (its elevator sign)."""

    @property
    def elevator_sign(self) -> float:
        """Pilot output to elevator change."""


def _glide_command(task_cfg: Mapping[str, Any], trim: Trim, pilot_dt: float, task: object) -> GlideCommand:
    frame = task.frame  # type: ignore[attr-defined]
    outer_spec: PilotSpec = task.outer_spec  # type: ignore[attr-defined]
    outer = chain_of(outer_spec.build(pilot_dt))
    assert outer is not None  # a built-in kind (checked by RunSpec)
    at = task_cfg["autothrottle"]
    return GlideCommand(
        outer=outer,
        ki=float(task_cfg["outer_pilot"]["ki"]),
        theta_trim=trim.theta,
        beam=BeamGeometry(
            np.ascontiguousarray(frame.origin, dtype=float),
            np.ascontiguousarray(frame.rotation, dtype=float),
            math.tan(math.radians(task_cfg["glide_slope_deg"])),
            float(task_cfg["glide_slope_deg"]),
        ),
        autothrottle=Autothrottle(
            bool(at["enabled"]),
            float(at.get("kp", 0.0)),
            float(at.get("ki", 0.0)),
            float(task.speed_ref),  # type: ignore[attr-defined]
            trim.throttle,
        ),
        end_agl_ft=float(task_cfg["end_agl_ft"]),
        decision_height_ft=float(task_cfg["decision_height_ft"]),
        max_dev_below_dh_ft=float(task_cfg["max_dev_below_dh_ft"]),
    )
