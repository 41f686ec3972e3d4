"""The description of a run's per-step work, built once: :class:`RunPlan` and :func:`plan`.

The pilot is a tuple of :class:`Channel` (plain data): each names its error (a command
table or another channel's output, minus a measured signal, :data:`MEASURED`), its chain
(pilot blocks with their own delay block: exact ring, Padé-n or none; or a user class),
its remnant, its rate and its target: an :class:`Effector` (elevator, aileron, rudder,
throttle) or, with no effector, the command of the channel that names it as ``source``.
A pitch run is one channel (``pitch``: theta -> elevator); a glide-path run is two
(``glide_path``: beam deviation -> the pitch channel's command, then ``pitch``); a
``[task.channels.NAME]`` table adds one (``roll_step``: bank -> aileron), or an outer loop
without effector whose output is the command of the channel naming it as ``source``
(``heading_change``: heading -> bank -> aileron; ``localizer``: localizer dots -> heading ->
bank -> aileron). Beside them stand the plan's non-pilot stages: the :class:`Approach` (the
beams' geometry, :class:`BeamGeometry`, for a glide path or a task's localizer; end conditions),
the :class:`Autothrottle` and the wings :class:`Leveller` (off while a channel drives the
ailerons).

A run step is: read the aircraft (:data:`READS`), compute the beam deviations (approach),
check the limits (every ``check_divisor`` steps) and the approach's end, step each channel
in order (every ``divisor`` steps; it holds its output in between), drive the autothrottle
(every ``pilot_divisor`` steps), store one raw row (:data:`RAW_COLUMNS`, then ``remnant``
when the pitch channel has one, then :data:`LOCALIZER_COLUMNS` when the beams have a
localizer, then each ``own``-logged channel's columns, then the
channels' states), write every effector (its offset + change), run the wings leveller
(every ``leveller_divisor`` steps) and advance JSBSim. The rows are handed to the log
every ``flush_every`` steps.

Everything that sequence needs -- rates, gains, limits, block matrices, delay lengths,
the beam geometry, the row layout -- is a field of the plan; the two executors
(:mod:`sim.engine.loop`: Python reference; ``sim.engine._fastloop``: compiled) read it
from there and type none of it themselves.

The pilot remnant (``[pilot.remnant]``, :mod:`pilots.remnant`) is a precomputed
sequence, one value per pilot update, added to the pitch channel's output (after its delay,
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
from sim.engine import ils
from sim.engine.remnant import resolved_remnant_rms  # flies nothing: reads the resolved number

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
        """Take its channel's error, return the output.

        Parameters
        ----------
        u : float
            The channel's error (the pitch channel's: deg of pitch attitude).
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
    """The ILS beams in the runway's local frame at the aim point (ECEF origin and rotation).

    The glide path rises at ``glide_slope_deg`` through the origin (the aim point); the
    localizer course is the runway's centreline, its antenna ``loc_antenna_ft`` along the
    runway from the origin (beyond the stop end: NaN without a localizer). Deviations are
    positive right of the course (looking along the runway heading) and above the path;
    their dots are the deviation angles over ``loc_deg_per_dot`` and ``gs_deg_per_dot``
    (:mod:`sim.engine.ils`).
    """

    origin: np.ndarray
    rotation: np.ndarray
    tan_gs: float
    glide_slope_deg: float
    semi_major_ft: float = geodesy.A
    e2: float = geodesy.E2
    loc_antenna_ft: float = math.nan
    loc_deg_per_dot: float = math.nan
    gs_deg_per_dot: float = math.nan

    @property
    def has_localizer(self) -> bool:
        """The beam has a localizer (its deviations are logged and measurable)."""
        return not math.isnan(self.loc_antenna_ft)

    def deviation(self, lat_deg: float, lon_deg: float, h_ft: float) -> tuple[float, float]:
        """(ft above the glide path, deg above it) of a geodetic position (:meth:`measure`'s first two)."""
        dev_ft, dev_deg, _, _, _ = self.measure(lat_deg, lon_deg, h_ft)
        return dev_ft, dev_deg

    def measure(
        self, lat_deg: float, lon_deg: float, h_ft: float
    ) -> tuple[float, float, float, float, float]:
        """(ft above the path, deg above it, deg right of the course, localizer dots, glide-path dots).

        Scalar arithmetic in a fixed order: the compiled executor repeats it operation
        for operation, so both give the same bits. The localizer's angle is measured in the
        tangent plane (``atan2(cross, antenna - along)``), the glide path's in the vertical
        plane of the runway (``atan2(up, -along)``).
        """
        lat, lon = math.radians(lat_deg), math.radians(lon_deg)
        sin_lat, cos_lat = math.sin(lat), math.cos(lat)
        n = self.semi_major_ft / math.sqrt(1.0 - self.e2 * sin_lat**2)
        o, r = self.origin, self.rotation
        dx = (n + h_ft) * cos_lat * math.cos(lon) - float(o[0])
        dy = (n + h_ft) * cos_lat * math.sin(lon) - float(o[1])
        dz = (n * (1.0 - self.e2) + h_ft) * sin_lat - float(o[2])
        along = float(r[0, 0]) * dx + float(r[0, 1]) * dy + float(r[0, 2]) * dz
        cross = float(r[1, 0]) * dx + float(r[1, 1]) * dy + float(r[1, 2]) * dz
        up = float(r[2, 0]) * dx + float(r[2, 1]) * dy + float(r[2, 2]) * dz
        dist = -along
        dev_deg = math.degrees(math.atan2(up, dist)) - self.glide_slope_deg
        loc_deg = math.degrees(math.atan2(cross, self.loc_antenna_ft - along))
        return (
            up - dist * self.tan_gs,
            dev_deg,
            loc_deg,
            loc_deg / self.loc_deg_per_dot,
            dev_deg / self.gs_deg_per_dot,
        )


@dataclass(frozen=True)
class Autothrottle:
    """A non-pilot stage: PI on airspeed at every pilot update, ``trim + kp e + ki ∫e`` in [0, 1].

    It writes every engine's throttle (:attr:`RunPlan.writes_throttle`) and runs on approaches.
    """

    enabled: bool
    kp: float
    ki: float
    speed_ref: float
    throttle_trim: float


@dataclass(frozen=True)
class Approach:
    """A non-pilot stage: the glide-slope beam (the measured ``gs_dev_ft``, ``gs_dev_deg``) and
    the end conditions of an approach."""

    beam: BeamGeometry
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


# -- channels ---------------------------------------------------------------------------------
BEAM_SIGNALS: tuple[str, ...] = ("gs_dev_ft", "gs_dev_deg", "loc_dev_deg", "loc_dots", "gs_dots")
"""Measured signals the beam stage computes each step (after :data:`READS`;
:meth:`BeamGeometry.measure`'s order)."""
LOCALIZER_COLUMNS: tuple[tuple[str, str], ...] = (
    ("loc_dev_deg", "deg"),
    ("loc_dots", "dot"),
    ("gs_dots", "dot"),
)
"""The beam's raw (and logged) columns beside ``gs_dev_ft`` and ``gs_dev_deg``: present only when
the run has a localizer (after the remnant, before the channels' own columns)."""
MEASURED: tuple[str, ...] = (*(name for name in READS if name != "elevator_pos"), *BEAM_SIGNALS)
"""What a channel can measure: a read property (by its :data:`READS` name) or a beam deviation."""
WRAPPED: tuple[str, ...] = ("psi",)
"""Measured signals read as 0-360 deg: a channel's error on them is wrapped (:attr:`Channel.wrap`)."""
RUDDER_CMD = "fcs/rudder-cmd-norm"
EFFECTOR_PROPERTIES: dict[str, str] = {"elevator": ELEVATOR_CMD, "aileron": AILERON_CMD, "rudder": RUDDER_CMD}
"""What a channel can drive (besides another channel's command, and ``throttle``: every engine's)."""
EFFECTOR_NAMES: tuple[str, ...] = (*EFFECTOR_PROPERTIES, "throttle")
"""Every effector a channel can drive (:func:`plan` builds each one's :class:`Effector`)."""


@dataclass(frozen=True)
class Effector:
    """Where a channel's output goes: ``offset + change`` into ``properties`` every step.

    ``change`` is ``sign * output`` clipped to ``[change_lo, change_hi]``. The elevator's
    offset is 0 (the FCS adds the pitch trim); the aileron's and rudder's are the trim's
    residual commands, so that every change is about trim.
    """

    name: str
    properties: tuple[str, ...]
    offset: float
    change_lo: float
    change_hi: float


LOG_PITCH, LOG_NONE, LOG_OWN = "pitch", "none", "own"
"""How a channel is logged: the pitch columns of :data:`RAW_COLUMNS` and ``pilot_state_<i>``
(the ``pitch`` channel), nothing of its own (the glide path's outer loop: its output is the
``command`` column), or columns named by the channel (:meth:`Channel.raw_columns`)."""


@dataclass(frozen=True)
class Channel:
    """One loop of the pilot, as data: error -> chain (+ remnant) -> sign -> target.

    Its error is ``command - measured``: ``command`` a table (one value per JSBSim step) or,
    when ``source`` names another channel, that channel's output (an inner loop). Every
    ``divisor`` steps the chain steps on the error (it holds its output in between) and
    ``remnant[k // divisor]`` (if any) is added after it. An effector channel writes
    ``change = clip(sign * y)`` (:class:`Effector`); a command channel (``effector`` None)
    outputs ``(bias + sign * y) + sign * (ki * I)``, ``I`` the sum of ``error * dt``, in this
    order of operations in both executors.
    """

    name: str
    measured: str
    """A :data:`MEASURED` name."""
    command: np.ndarray | None
    source: str | None
    chain: Chain | None
    """The pilot's stages, or None for a user class (:attr:`user`)."""
    user: UserPilot | None
    kind: str
    sign: float
    divisor: int
    dt: float
    """Its sample time (``divisor`` JSBSim steps)."""
    effector: Effector | None
    n_states: int
    bias: float = 0.0
    ki: float = 0.0
    remnant: np.ndarray | None = None
    log: str = LOG_OWN
    wrap: bool = False
    """The error is an angle wrapped into [-180, 180) deg (``(e + 180) % 360 - 180``, Python's
    floored modulo): a channel on the heading, :data:`WRAPPED`."""

    def raw_columns(self) -> tuple[str, ...]:
        """Its own raw (and logged) columns: command, error, pilot output, effector change."""
        if self.log != LOG_OWN:
            return ()
        target = self.effector.name if self.effector is not None else "output"
        cols = [f"{self.name}_command", f"{self.name}_error", f"{self.name}_pilot_output"]
        cols.append(f"{self.name}_{target}" if self.effector is None else f"{self.name}_{target}_change")
        if self.remnant is not None:
            cols.append(f"{self.name}_remnant")
        return tuple(cols)

    def state_columns(self) -> tuple[str, ...]:
        """Its logged state columns (``pilot_state_<i>`` for the pitch channel)."""
        if self.log == LOG_NONE:
            return ()
        prefix = "pilot" if self.log == LOG_PITCH else self.name
        return tuple(f"{prefix}_state_{i}" for i in range(self.n_states))


def channel_units(channel: Channel) -> tuple[str, ...]:
    """The units of :meth:`Channel.raw_columns` (the measured signal's, then norm)."""
    unit = dict(LOGGED_COLUMNS).get(channel.measured, "")
    units = (unit, unit, "norm", unit if channel.effector is None else "norm", "norm")
    return units[: len(channel.raw_columns())]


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
    aileron: float = 0.0
    """The trim's residual aileron command (the aileron channel's changes are about it)."""
    rudder: float = 0.0
    """The trim's residual rudder command."""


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
    trim: Trim
    schedule: Schedule
    limits: Limits
    leveller: Leveller
    channels: tuple[Channel, ...]
    """The pilot's loops, in the order they step (a channel after the one it takes its command from)."""
    approach: Approach | None = None
    autothrottle: Autothrottle | None = None
    reads: tuple[str, ...] = tuple(READS.values())
    """Properties read each step, in this order (named by :attr:`read_names`)."""
    read_names: tuple[str, ...] = tuple(READS)
    writes_throttle: tuple[str, ...] = field(default=())
    remnant_rms: float | None = None
    """The pitch channel's remnant RMS (resolved from ``ratio`` when given so), or None."""

    # -- the pitch channel: what the pitch-only plan had as fields ---------------------------
    @property
    def pitch(self) -> Channel:
        """The channel that drives the elevator on the pitch attitude (``[pilot]``)."""
        return self.channel(PITCH_CHANNEL)

    def channel(self, name: str) -> Channel:
        """The channel called ``name``."""
        for ch in self.channels:
            if ch.name == name:
                return ch
        raise KeyError(name)

    @property
    def elevator_sign(self) -> float:
        """Pitch pilot output to elevator change."""
        return self.pitch.sign

    @property
    def pilot(self) -> Chain | None:
        """The pitch channel's stages; None when any channel is a user class (Python executor only)."""
        if any(ch.chain is None for ch in self.channels):
            return None
        return self.pitch.chain

    @property
    def user_pilot(self) -> UserPilot | None:
        """The user pilot class instance of a channel, or None."""
        return next((ch.user for ch in self.channels if ch.user is not None), None)

    @property
    def pilot_kind(self) -> str:
        """The pitch channel's pilot kind."""
        return self.pitch.kind

    @property
    def remnant(self) -> np.ndarray | None:
        """The pitch channel's remnant, one value per pilot update, or None."""
        return self.pitch.remnant

    @property
    def n_states(self) -> int:
        """Number of logged state values (every channel's, in :attr:`columns` order)."""
        return sum(len(ch.state_columns()) for ch in self.channels)

    @property
    def raw_columns(self) -> tuple[str, ...]:
        """The columns of a raw row before the states: RAW_COLUMNS (+ ``remnant``) + the channels'."""
        base = RAW_COLUMNS if self.remnant is None else (*RAW_COLUMNS, REMNANT_COLUMN[0])
        if self.has_localizer:
            base = (*base, *(name for name, _ in LOCALIZER_COLUMNS))
        return base + tuple(c for ch in self.channels for c in ch.raw_columns())

    @property
    def signal_columns(self) -> tuple[tuple[str, str], ...]:
        """The logged columns before the states: LOGGED_COLUMNS (+ ``remnant``) + the channels'."""
        base = LOGGED_COLUMNS if self.remnant is None else (*LOGGED_COLUMNS, REMNANT_COLUMN)
        if self.has_localizer:
            base = (*base, *LOCALIZER_COLUMNS)
        own = tuple(
            pair for ch in self.channels for pair in zip(ch.raw_columns(), channel_units(ch), strict=True)
        )
        return base + own

    @property
    def has_glide_path(self) -> bool:
        """The run is an approach (its pitch command is the glide-path channel's output)."""
        return any(ch.name == GLIDE_PATH_CHANNEL for ch in self.channels)

    @property
    def has_localizer(self) -> bool:
        """The run's beam stage has a localizer (its :data:`LOCALIZER_COLUMNS` are logged)."""
        return self.approach is not None and self.approach.beam.has_localizer

    @property
    def columns(self) -> list[tuple[str, str]]:
        """The logged columns: :attr:`signal_columns`, then every channel's states."""
        return list(self.signal_columns) + [(name, "") for ch in self.channels for name in ch.state_columns()]

    def raw_index(self, name: str) -> int:
        """Column of raw signal ``name`` in a raw row."""
        return self.raw_columns.index(name)

    def read_index(self, name: str) -> int:
        """Position of signal ``name`` in :attr:`reads`."""
        return self.read_names.index(name)

    def measured_index(self, name: str) -> int:
        """Position of measured signal ``name`` in the executors' per-step values (:data:`MEASURED`)."""
        return MEASURED.index(name)


PITCH_CHANNEL = "pitch"
GLIDE_PATH_CHANNEL = "glide_path"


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
        :func:`sim.engine.remnant.resolved_remnant_rms`, which flies nothing (a ``ratio`` is
        resolved before the plan, by the run's entry point,
        :func:`sim.engine.run.resolve_remnant_rms`).

    Raises
    ------
    ConfigError
        A remnant ``ratio`` not resolved yet, and no ``remnant_rms``.
    """
    cfg, dt = spec.config, spec.dt
    steps = round(cfg["duration_s"] / dt)
    glide = bool(task.has_glide_path)
    divisor = int(cfg["pilot_divisor"])
    pilot_dt = spec.pilot_dt
    extra = dict(cfg["task"].get("channels") or {})
    writes_throttle = tuple(throttle_property(i) for i in range(engine_count))
    effectors = _effectors(trim, writes_throttle)
    remnant_cfg = cfg["pilot"].get("remnant")
    remnant = None
    if remnant_cfg is not None:
        if remnant_rms is None:
            remnant_rms = resolved_remnant_rms(spec)  # type: ignore[arg-type]
        assert remnant_rms is not None
        remnant = remnant_sequence(
            steps // divisor + 1, pilot_dt, float(remnant_cfg["Tn"]), remnant_rms, int(cfg["seed"])
        )
    channels: list[Channel] = []
    approach = autothrottle = None
    if glide:
        approach, autothrottle, outer = _glide_path(cfg["task"], trim, pilot_dt, task, steps, divisor)
        channels.append(outer)
        pitch_command = None
    else:
        sequence = task.command_sequence()
        assert sequence is not None
        pitch_command = np.ascontiguousarray(sequence, dtype=float)
        loc_cfg = cfg["task"].get("localizer")
        if loc_cfg is not None:  # a beam stage without the approach's end conditions
            approach = Approach(
                beam_geometry(
                    task.frame,  # type: ignore[attr-defined]
                    loc_cfg["runway"],
                    loc_cfg["glide_slope_deg"],
                    loc_cfg["aim_point_ft"],
                    loc_cfg,
                ),
                end_agl_ft=-math.inf,
                decision_height_ft=-math.inf,
                max_dev_below_dh_ft=math.inf,
            )
    pilot_spec = spec.pilot_spec()
    chain = None if pilot_spec is None else chain_of(pilot_spec.build(pilot_dt))
    user = None
    if chain is None:
        if user_pilot is None:
            raise ValueError("a user pilot class needs its builder")  # pragma: no cover - a bug
        user = user_pilot()
    channels.append(
        _channel(
            PITCH_CHANNEL,
            "theta",
            pitch_command,
            GLIDE_PATH_CHANNEL if glide else None,
            chain,
            user,
            str(cfg["pilot"]["kind"]),
            float(spec.aircraft.elevator_sign),
            divisor,
            pilot_dt,
            effectors["elevator"],
            remnant=remnant,
            log=LOG_PITCH,
        )
    )
    for name, ch_cfg in extra.items():
        channels.append(_extra_channel(name, ch_cfg, steps, dt, divisor, effectors))
    drives_aileron = any(ch.effector is not None and ch.effector.name == "aileron" for ch in channels)
    schedule = Schedule(
        steps=steps,
        pilot_divisor=divisor,
        check_divisor=1 if glide else CHECK_DIVISOR,
        leveller_divisor=LEVELLER_DIVISOR,
        flush_every=max(1, round(flush_every_s / dt)),
    )
    return RunPlan(
        dt=dt,
        pilot_dt=pilot_dt,
        trim=trim,
        schedule=schedule,
        limits=limits_for(trim),
        leveller=Leveller(
            bool(cfg["task"].get("wings_leveller", True)) and not drives_aileron, float(task.heading)
        ),
        channels=tuple(channels),
        approach=approach,
        autothrottle=autothrottle,
        writes_throttle=writes_throttle,
        remnant_rms=None if remnant is None else float(remnant_rms),  # type: ignore[arg-type]
    )


def _effectors(trim: Trim, throttles: tuple[str, ...]) -> dict[str, Effector]:
    """Every effector of the aircraft, its change range keeping the total command in its range."""
    lim = limits_for(trim)
    return {
        "elevator": Effector("elevator", (ELEVATOR_CMD,), 0.0, lim.change_lo, lim.change_hi),
        "aileron": Effector("aileron", (AILERON_CMD,), trim.aileron, -1.0 - trim.aileron, 1.0 - trim.aileron),
        "rudder": Effector("rudder", (RUDDER_CMD,), trim.rudder, -1.0 - trim.rudder, 1.0 - trim.rudder),
        "throttle": Effector("throttle", throttles, trim.throttle, -trim.throttle, 1.0 - trim.throttle),
    }


def _channel(
    name: str,
    measured: str,
    command: np.ndarray | None,
    source: str | None,
    chain: Chain | None,
    user: UserPilot | None,
    kind: str,
    sign: float,
    divisor: int,
    dt: float,
    effector: Effector | None,
    **more: Any,
) -> Channel:
    """A channel (``dt`` its sample time) with its state size counted (a user pilot is reset and asked for its state)."""
    if chain is not None:
        n_states = chain_state_size(chain)
    else:
        assert user is not None
        user.reset()
        state = user.state if isinstance(user, UserPilotWithState) else None
        n_states = 0 if state is None else int(np.asarray(state).size)
    more.setdefault("wrap", measured in WRAPPED)
    return Channel(
        name, measured, command, source, chain, user, kind, sign, divisor, dt, effector, n_states, **more
    )


def _extra_channel(
    name: str, cfg: Mapping[str, Any], steps: int, dt: float, divisor: int, effectors: Mapping[str, Effector]
) -> Channel:
    """A ``[task.channels.NAME]`` table's channel (validated by the scenario schema)."""
    from scenarios.commands import command_values
    from sim.engine.spec import delay_from_config

    div = int(cfg.get("pilot_divisor") or divisor)
    kind = str(cfg["kind"])
    chain = user = None
    if ":" in kind:
        from sim.engine.custom_pilot import build_custom_pilot  # it imports this module

        user = build_custom_pilot(kind, cfg["params"], dt * div)
    else:
        spec = PilotSpec(kind, cfg["params"], delay_from_config(cfg["delay"]))
        chain = chain_of(spec.build(dt * div))
    command = None
    if cfg.get("command") is not None:
        command = np.ascontiguousarray(command_values(cfg["command"], np.arange(steps + 1) * dt), dtype=float)
        command += float(cfg["command_offset"])
    effector = cfg.get("effector")
    more = (
        {}
        if effector is not None
        else {"bias": float(cfg.get("bias") or 0.0), "ki": float(cfg.get("ki") or 0.0)}
    )
    return _channel(
        name,
        str(cfg["measured"]),
        command,
        cfg.get("source"),
        chain,
        user,
        kind,
        float(cfg["sign"]),
        div,
        dt * div,
        None if effector is None else effectors[effector],
        **more,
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


def _glide_path(
    task_cfg: Mapping[str, Any], trim: Trim, pilot_dt: float, task: object, steps: int, divisor: int
) -> tuple[Approach, Autothrottle, Channel]:
    """The approach's beam and end conditions, its autothrottle and its outer channel.

    The outer channel's error is ``0 - deviation`` (ft below the beam) and its output the
    pitch channel's command, ``(θtrim + outer(e)) + ki ∫e``.
    """
    frame = task.frame  # type: ignore[attr-defined]
    outer_spec: PilotSpec = task.outer_spec  # type: ignore[attr-defined]
    outer = chain_of(outer_spec.build(pilot_dt))
    assert outer is not None  # a built-in kind (checked by RunSpec)
    at = task_cfg["autothrottle"]
    approach = Approach(
        beam_geometry(
            frame,
            task_cfg["runway"],
            task_cfg["glide_slope_deg"],
            task_cfg["aim_point_ft"],
            task_cfg.get("localizer"),
        ),
        end_agl_ft=float(task_cfg["end_agl_ft"]),
        decision_height_ft=float(task_cfg["decision_height_ft"]),
        max_dev_below_dh_ft=float(task_cfg["max_dev_below_dh_ft"]),
    )
    autothrottle = Autothrottle(
        bool(at["enabled"]),
        float(at.get("kp", 0.0)),
        float(at.get("ki", 0.0)),
        float(task.speed_ref),  # type: ignore[attr-defined]
        trim.throttle,
    )
    channel = _channel(
        GLIDE_PATH_CHANNEL,
        "gs_dev_ft",
        np.zeros(steps + 1),
        None,
        outer,
        None,
        outer_spec.kind,
        1.0,
        divisor,
        pilot_dt,
        None,
        bias=trim.theta,
        ki=float(task_cfg["outer_pilot"]["ki"]),
        log=LOG_NONE,
    )
    return approach, autothrottle, channel


def beam_geometry(
    frame: geodesy.LocalFrame,
    runway: Mapping[str, Any],
    glide_slope_deg: float,
    aim_point_ft: float,
    localizer: Mapping[str, Any] | None,
) -> BeamGeometry:
    """The beams of a runway: the glide path through the aim point (``frame``'s origin) and,
    given a ``localizer`` table, the localizer's antenna ``antenna_beyond_ft`` past the stop
    end and its course ``course_width_ft`` wide at the threshold (:mod:`sim.engine.ils`)."""
    extra: dict[str, float] = {}
    if localizer is not None:
        to_antenna = float(runway["length_ft"]) + float(localizer["antenna_beyond_ft"])
        extra = {
            "loc_antenna_ft": to_antenna - float(aim_point_ft),
            "loc_deg_per_dot": ils.localizer_deg_per_dot(float(localizer["course_width_ft"]), to_antenna),
        }
    return BeamGeometry(
        np.ascontiguousarray(frame.origin, dtype=float),
        np.ascontiguousarray(frame.rotation, dtype=float),
        math.tan(math.radians(glide_slope_deg)),
        float(glide_slope_deg),
        gs_deg_per_dot=ils.glide_slope_deg_per_dot(float(glide_slope_deg)),
        **extra,
    )
