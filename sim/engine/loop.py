"""The executors of a :class:`sim.engine.plan.RunPlan`: Python (reference) and compiled.

Per step (the plan's schedule): observe (13 cached property reads) -> beams -> checks ->
each channel in order (error, chain, remnant, sign and clip, or a command for the next
channel) -> autothrottle -> raw row -> effector writes -> wings leveller -> JSBSim step.
Both executors store raw rows (the plan's raw columns, then the channels' states when the
run is logged); :meth:`RunState.rows_to_signals` turns blocks of them into the logged
columns, in numpy, for both.

:func:`fly_python` runs every plan, user pilot classes on any channel included;
:func:`fly_compiled` runs a plan whose channels are data (every built-in kind, task,
delay and channel graph) through ``sim.engine._fastloop`` (Cython, optional). Both give
the same bits.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from functools import lru_cache
from typing import Protocol

import numpy as np

from pilots.delays import RingDelay
from pilots.errors import RunError
from sim.engine.interrupts import interrupts_held
from sim.engine.plan import (
    AILERON_CMD,
    CRASH,
    ENVELOPE,
    LOGGED_COLUMNS,
    MEASURED,
    PITCH_CHANNEL,
    RAD2DEG,
    RAW_COLUMNS,
    WEIGHT_ON_WHEELS,
    Chain,
    Channel,
    LinearStage,
    RunPlan,
    UserPilotWithState,
)
from sim.engine.tasks import Observation

try:  # the optional compiled executor (built by setup.py when a compiler is available)
    from sim.engine._fastloop import CompiledRun
except ImportError:  # pragma: no cover - depends on the build
    CompiledRun = None

COMPILED_AVAILABLE = CompiledRun is not None
"""Whether ``sim.engine._fastloop`` is built."""

_RAW = {name: i for i, name in enumerate(RAW_COLUMNS)}
_SIG = {name: i for i, (name, _) in enumerate(LOGGED_COLUMNS)}


@lru_cache(maxsize=16)
def _copies(
    raw_columns: tuple[str, ...], signal_names: tuple[str, ...], n_states: int
) -> tuple[np.ndarray, np.ndarray]:
    """(raw columns, signal columns) copied unchanged: the raw signals, then the pilot states."""
    raw = {name: i for i, name in enumerate(raw_columns)}
    pairs = [(raw[name], i) for i, name in enumerate(signal_names) if name in raw]
    pairs += [(len(raw_columns) + j, len(signal_names) + j) for j in range(n_states)]
    src, dst = zip(*pairs, strict=False)
    return np.array(src, dtype=np.intp), np.array(dst, dtype=np.intp)


def check(
    obs: Observation, theta_trim: float, speed_trim: float, on_ground: bool = False, last_sink: float = 0.0
) -> tuple[str, str] | None:
    """Why the run must end now (NaN, ground contact, envelope), or None."""
    values = (obs.theta, obs.q, obs.alpha, obs.airspeed, obs.altitude, obs.phi)
    if not all(math.isfinite(v) for v in values):
        return "diverged", "NaN in the aircraft state"
    if on_ground or obs.agl <= 0.0:
        # the gear absorbs the sink within a few frames: judge it by the last airborne check too
        sink = max(-obs.hdot, last_sink)
        hard = (
            sink > CRASH["sink_fps"] or abs(obs.theta) > CRASH["theta_deg"] or abs(obs.phi) > CRASH["phi_deg"]
        )
        return "crashed", (
            f"{'hard ' if hard else ''}ground contact at {sink:.1f} ft/s sink, "
            f"theta {obs.theta:.1f} deg, phi {obs.phi:.1f} deg"
        )
    if abs(obs.theta - theta_trim) > ENVELOPE["theta_dev_deg"]:
        return "diverged", f"envelope exceeded: theta {obs.theta:.1f} deg"
    if abs(obs.phi) > ENVELOPE["phi_deg"]:
        return "diverged", f"envelope exceeded: bank {obs.phi:.1f} deg"
    if abs(obs.alpha) > ENVELOPE["alpha_deg"]:
        return "diverged", f"envelope exceeded: alpha {obs.alpha:.1f} deg"
    if not ENVELOPE["speed_ratio_lo"] * speed_trim <= obs.airspeed <= ENVELOPE["speed_ratio_hi"] * speed_trim:
        return "diverged", f"envelope exceeded: airspeed {obs.airspeed:.0f} kt"
    return None


def pilot_output(value: object, kind: str) -> float:
    """The pilot's output as a float; a RunError if it is not one finite number.

    Parameters
    ----------
    value
        What the pilot's ``step`` returned.
    kind : str
        The pilot kind (named in the error).

    Raises
    ------
    RunError
        ``value`` is NaN, infinite, an array or not a number at all: the run ends with
        status ``error`` and this message as its reason.
    """
    if not isinstance(value, bool) and isinstance(value, numbers.Real):
        number = float(value)
        if math.isfinite(number):
            return number
        what = repr(number)
    elif (shape := getattr(value, "shape", None)) is not None:
        what = f"an array of shape {shape}"
    else:
        what = f"{value!r} ({type(value).__name__})"
    raise RunError(f"pilot {kind!r} returned {what}: its step() must return one finite number")


class FlightModel(Protocol):
    """The flight model an executor steps: property getters and setters, one step at a time.

    :class:`sim.engine.jsbsim_aircraft.JSBSimAircraft` (a JSBSim FDM), or a wrapper of it
    such as the paced aircraft of :class:`sim.realtime.pacing.Pacer`.
    """

    def reader(self, name: str) -> Callable[[], float]:
        """Bound getter of a property.

        Parameters
        ----------
        name : str
            The property (e.g. ``attitude/theta-deg``).
        """

    def writer(self, name: str) -> Callable[[float], object]:
        """Bound setter of a property.

        Parameters
        ----------
        name : str
            The property (e.g. ``fcs/elevator-cmd-norm``).
        """

    def step(self) -> bool:
        """Advance one step."""


class RowWriter(Protocol):
    """Where the executors hand the logged rows, a block at a time.

    The narrow view of a run's :class:`sim.engine.run.RunRecorder` that :class:`RunState` needs.
    """

    def write(self, rows: np.ndarray) -> None:
        """Append a block of rows.

        Parameters
        ----------
        rows : numpy.ndarray
            A (rows, columns) float64 array of logged columns.
        """


@dataclass
class RunState:
    """One run's plan, aircraft and recorder, and the rows it produced."""

    plan: RunPlan
    ac: FlightModel
    recorder: RowWriter | None
    logged: list[np.ndarray] = field(default_factory=list)
    flushed: int = 0
    pending: Callable[[int], np.ndarray] | None = None
    """Raw rows from step ``start`` on, as an array."""
    log_error: OSError | None = None
    """The recorder could not write (the log is closed)."""
    _layouts: dict[int, tuple[int, np.ndarray, np.ndarray]] = field(default_factory=dict, repr=False)

    @property
    def log_states(self) -> bool:
        """Pilot states are stored only when the run is logged."""
        return self.recorder is not None and self.plan.n_states > 0

    @property
    def signal_names(self) -> tuple[str, ...]:
        """Names of the logged signals before the pilot states (the plan's signal columns)."""
        return tuple(name for name, _ in self.plan.signal_columns)

    @property
    def n_logged_states(self) -> int:
        """Number of state columns of a raw row."""
        return self.plan.n_states if self.log_states else 0

    def rows_to_signals(self, block: np.ndarray, start: int) -> np.ndarray:
        """Raw rows (raw columns + states) from step ``start`` -> signal columns (+ states).

        A dozen numpy calls per block (the recorder calls this once per chunk: the cost is
        the number of calls, not their size).
        """
        n, width = block.shape
        n_out, src, dst = self._layout(width)
        out = np.empty((n, n_out))
        if n == 0:
            return out
        trim = self.plan.trim.elevator
        out[:, dst] = block[:, src]  # theta goes to "theta" and "tracked"
        np.multiply(np.arange(start, start + n), self.plan.dt, out=out[:, _SIG["time"]])
        np.subtract(out[:, _SIG["command"]], out[:, _SIG["theta"]], out=out[:, _SIG["error"]])
        np.add(block[:, _RAW["elevator_change"]], trim, out=out[:, _SIG["elevator_cmd"]])
        np.multiply(block[:, _RAW["q_rad"]], RAD2DEG, out=out[:, _SIG["q"]])
        total = block[:, _RAW["pilot_output"]] * self.plan.elevator_sign
        total += trim
        np.greater(np.abs(total, out=total), 1.0, out=out[:, _SIG["saturated"]], casting="unsafe")
        return out

    def _layout(self, width: int) -> tuple[int, np.ndarray, np.ndarray]:
        """(signal columns, raw columns copied, their signal columns) of a raw block ``width`` wide."""
        layout = self._layouts.get(width)
        if layout is None:
            raw_columns, names = self.plan.raw_columns, self.signal_names
            n_states = width - len(raw_columns)
            src, dst = _copies(raw_columns, names, n_states)
            src = np.append(src, raw_columns.index("theta"))
            dst = np.append(dst, names.index("tracked"))
            layout = self._layouts[width] = (len(names) + n_states, src, dst)
        return layout

    def log(self, block: np.ndarray, start: int) -> None:
        """Pass a block of raw rows (steps ``start``...) to the recorder; keep it as signals.

        A signal (Ctrl-C) waits until the block is written and counted (sim.engine.interrupts).
        An OSError of the recorder is kept in :attr:`log_error` and raised.
        """
        if self.recorder is None or block.shape[0] == 0:
            return
        with interrupts_held():
            rows = np.ascontiguousarray(self.rows_to_signals(block, start))
            try:
                self.recorder.write(rows)
            except OSError as exc:
                self.log_error = exc
                raise
            self.logged.append(rows)
            self.flushed = start + block.shape[0]

    def finish(self) -> np.ndarray:
        """Log what is left and return all rows as LOGGED_COLUMNS columns (+ states when logged)."""
        if self.recorder is not None:
            if self.pending is not None:
                self.log(self.pending(self.flushed), self.flushed)
            if self.logged:
                return np.concatenate(self.logged)
            return np.zeros((0, len(self.signal_names) + self.n_logged_states))
        rest = self.pending(0) if self.pending is not None else np.zeros((0, len(self.plan.raw_columns)))
        return self.rows_to_signals(rest, 0)


# -- the Python executor --------------------------------------------------------------------
StepFn = Callable[[float], float]
StateFn = Callable[[], list[float]]


def _linear_stage(stage: LinearStage) -> tuple[StepFn, StateFn]:
    """Executor-owned state of a linear stage: ``y = M [x; u]`` summed column by column.

    ``acc = M[:, 0] v_0; acc += M[:, j] v_j`` is the compiled executor's order of
    operations, so both give the same bits.
    """
    n = stage.order
    columns = [np.ascontiguousarray(c) for c in stage.matrix.T]
    v = np.concatenate([stage.x0, [0.0]])
    cell = [v]
    rest = list(enumerate(columns))[1:]
    first = columns[0]

    def step(u: float) -> float:
        cur = cell[0]
        cur[n] = u
        acc = first * cur[0]
        for j, col in rest:
            acc += col * cur[j]
        cell[0] = acc
        return float(acc[n])

    return step, lambda: cell[0][:n].tolist()


def _ring_stage(ring: RingDelay) -> tuple[StepFn, StateFn]:
    """Executor-owned ring buffer of an exact delay, stepped by :meth:`RingDelay.step`."""
    buf = ring.initial_buffer()
    head = [0]
    ring_step = ring.step

    def step(u: float) -> float:
        y, head[0] = ring_step(buf, head[0], u)
        return y

    return step, lambda: RingDelay.state_of(buf, head[0])


def chain_executor(chain: Chain) -> tuple[StepFn, StateFn]:
    """A step function and a state snapshot for a chain of stages (the executor owns the state)."""
    parts = [_linear_stage(s) if isinstance(s, LinearStage) else _ring_stage(s) for s in chain]
    if len(parts) == 1:
        return parts[0]
    steps = [p[0] for p in parts]
    states = [p[1] for p in parts]

    def step(u: float) -> float:
        for f in steps:
            u = f(u)
        return u

    def state() -> list[float]:
        out: list[float] = []
        for f in states:
            out += f()
        return out

    return step, state


def _pilot_functions(channel: Channel) -> tuple[Callable[[float], object], StateFn]:
    """A channel's step function and state snapshot (its chain's, or its user pilot's)."""
    if channel.chain is not None:
        return chain_executor(channel.chain)
    user = channel.user
    assert user is not None
    if not isinstance(user, UserPilotWithState):  # nothing to log (the plan has no state columns)
        return user.step, list
    stateful = user

    def state() -> list[float]:
        values: list[float] = np.asarray(stateful.state, dtype=np.float64).ravel().tolist()
        return values

    return user.step, state


class _ChannelRun:
    """The Python executor's carried values of one channel (see :class:`sim.engine.plan.Channel`)."""

    def __init__(self, channel: Channel, index: Mapping[str, int], ac: FlightModel) -> None:
        self.step, self.state = _pilot_functions(channel)
        self.kind, self.div, self.sign, self.dt = channel.kind, channel.divisor, channel.sign, channel.dt
        self.measured = MEASURED.index(channel.measured)
        self.commands = None if channel.command is None else channel.command.tolist()
        self.source = -1 if channel.source is None else index[channel.source]
        self.remnants = None if channel.remnant is None else channel.remnant.tolist()
        eff = channel.effector
        self.writers = () if eff is None else tuple(ac.writer(name) for name in eff.properties)
        self.offset = 0.0 if eff is None else eff.offset
        self.lo, self.hi = (0.0, 0.0) if eff is None else (eff.change_lo, eff.change_hi)
        self.bias, self.ki, self.wrap = channel.bias, channel.ki, channel.wrap
        self.own = bool(channel.raw_columns())
        self.logs_state = bool(channel.state_columns())
        self.command = self.error = self.out = self.remnant = self.change = self.integral = 0.0
        self.snap: list[float] = [0.0] * len(channel.state_columns())

    def own_row(self) -> tuple[float, ...]:
        """Its own raw columns (:meth:`sim.engine.plan.Channel.raw_columns`)."""
        row = (self.command, self.error, self.out, self.change)
        return row if self.remnants is None else (*row, self.remnant)


def fly_python(run_state: RunState) -> tuple[str, str] | None:
    """Execute the plan in Python (any pilot); returns (status, reason) if the run ended early."""
    plan, ac = run_state.plan, run_state.ac
    sched, lim, lev, trim = plan.schedule, plan.limits, plan.leveller, plan.trim
    dt, steps, divisor = plan.dt, sched.steps, sched.pilot_divisor
    check_div, lev_div, flush_every = sched.check_divisor, sched.leveller_divisor, sched.flush_every
    set_aileron = ac.writer(AILERON_CMD)
    throttles = [ac.writer(name) for name in plan.writes_throttle]
    r_theta, r_q, r_alpha, r_phi, r_psi, r_p, r_speed, r_alt, r_agl, r_hdot, r_lat, r_lon, r_elev = (
        ac.reader(name) for name in plan.reads
    )
    r_wow = ac.reader(WEIGHT_ON_WHEELS)
    raw: list[tuple[float, ...]] = []
    snaps: list[list[float]] = []  # per step: the channels' states (logged runs only)
    log_states, n_states = run_state.log_states, plan.n_states
    index = {ch.name: i for i, ch in enumerate(plan.channels)}
    runs = [_ChannelRun(ch, index, ac) for ch in plan.channels]
    pitch = runs[index[PITCH_CHANNEL]]
    own = [c for c in runs if c.own]
    stateful = [c for c in runs if c.logs_state]
    writing = [c for c in runs if c.writers]
    isfinite = math.isfinite
    approach, at = plan.approach, plan.autothrottle
    if approach is not None:
        measure = approach.beam.measure
    with_localizer = plan.has_localizer
    autothrottle = at is not None and at.enabled
    pilot_dt = plan.pilot_dt
    speed_integral = 0.0
    theta_lo, theta_hi, phi_max, alpha_max = lim.theta_lo, lim.theta_hi, lim.phi_max, lim.alpha_max
    speed_lo, speed_hi = lim.speed_lo, lim.speed_hi
    bank_limit, aileron_limit = lev.bank_limit_deg, lev.aileron_limit
    throttle, last_sink = trim.throttle, 0.0
    dev_ft = dev_deg = loc_deg = loc_dots = gs_dots = math.nan
    append, n_raw = raw.append, len(plan.raw_columns)
    with_remnant = pitch.remnants is not None

    def pending(start: int) -> np.ndarray:
        # a Ctrl-C between the two appends of a step leaves one more row than state
        end = min(len(raw), len(snaps)) if log_states else len(raw)
        rows = raw[start:end]
        block = np.array(rows, dtype=float).reshape(len(rows), n_raw)
        if log_states and rows:
            block = np.hstack([block, np.array(snaps[start:end], dtype=float).reshape(len(rows), n_states)])
        return block

    run_state.pending = pending
    for k in range(steps + 1):
        theta = r_theta()
        q = r_q()
        alpha = r_alpha()
        phi = r_phi()
        psi = r_psi()
        p = r_p()
        airspeed = r_speed()
        alt = r_alt()
        agl = r_agl()
        hdot = r_hdot()
        lat = r_lat()
        lon = r_lon()
        ended = None
        if approach is not None:
            dev_ft, dev_deg, loc_deg, loc_dots, gs_dots = measure(lat, lon, alt)
        # fast in-envelope test; check() names the reason
        if check_div == 1 or k % check_div == 0:
            on_ground = r_wow() > 0.0
            if on_ground or not (
                theta_lo <= theta <= theta_hi
                and -phi_max <= phi <= phi_max
                and -alpha_max <= alpha <= alpha_max
                and speed_lo <= airspeed <= speed_hi
                and agl > 0.0
                and isfinite(q)
                and isfinite(alt)
            ):
                obs = Observation(
                    k * dt,
                    theta,
                    q * RAD2DEG,
                    alpha,
                    phi,
                    psi,
                    p * RAD2DEG,
                    airspeed,
                    alt,
                    agl,
                    hdot,
                    lat,
                    lon,
                )
                ended = check(obs, trim.theta, trim.speed, on_ground, last_sink)
            if ended is None:
                last_sink = -hdot
        if approach is not None and ended is None:
            ended = approach.end(agl, dev_ft)
        if ended is None:
            # the measured signals, in sim.engine.plan.MEASURED order
            values = (
                theta, q, alpha, phi, psi, p, airspeed, alt, agl, hdot, lat, lon,
                dev_ft, dev_deg, loc_deg, loc_dots, gs_dots,
            )  # fmt: skip
            for c in runs:
                if c.div != 1 and k % c.div != 0:
                    continue
                c.command = command = c.commands[k] if c.commands is not None else runs[c.source].out
                error = command - values[c.measured]
                if c.wrap:  # a heading: the short way round
                    error = (error + 180.0) % 360.0 - 180.0
                c.error = error
                out = c.step(error)
                if type(out) is not float or not isfinite(out):
                    out = pilot_output(out, c.kind)
                if c.remnants is not None:  # after the delay, before sign and clip
                    c.remnant = c.remnants[k // c.div]
                    out = out + c.remnant
                if c.writers:
                    u = c.sign * out
                    c.change = c.hi if u > c.hi else (c.lo if u < c.lo else u)
                    c.out = out
                else:
                    c.integral += error * c.dt
                    c.out = c.change = (c.bias + c.sign * out) + c.sign * (c.ki * c.integral)
                if log_states and c.logs_state:
                    c.snap = c.state()
            if autothrottle and (divisor == 1 or k % divisor == 0):
                err = at.speed_ref - airspeed  # type: ignore[union-attr]
                speed_integral += err * pilot_dt
                cmd = at.throttle_trim + at.kp * err + at.ki * speed_integral  # type: ignore[union-attr]
                throttle = 1.0 if cmd > 1.0 else (0.0 if cmd < 0.0 else cmd)
                for w in throttles:
                    w(throttle)
        row: tuple[float, ...] = (
            pitch.command,
            pitch.out,
            pitch.change,
            theta,
            q,
            r_elev(),
            alpha,
            airspeed,
            alt,
            agl,
            hdot,
            phi,
            psi,
            lat,
            lon,
            throttle,
            dev_ft,
            dev_deg,
        )
        if with_remnant:
            row = (*row, pitch.remnant)
        if with_localizer:
            row = (*row, loc_deg, loc_dots, gs_dots)
        for c in own:
            row += c.own_row()
        append(row)
        if log_states:
            snap: list[float] = []
            for c in stateful:
                snap += c.snap
            snaps.append(snap)
        if run_state.recorder is not None and len(raw) - run_state.flushed >= flush_every:
            run_state.log(pending(run_state.flushed), run_state.flushed)
        if ended or k == steps:
            return ended
        for c in writing:  # a change about trim (the elevator's trim is the FCS's pitch trim)
            value = c.change if c.offset == 0.0 else c.offset + c.change
            for w in c.writers:
                w(value)
        if lev.enabled and k % lev_div == 0:  # lateral helper: hold the heading
            heading_error = (lev.heading_deg - psi + 180.0) % 360.0 - 180.0
            phi_cmd = (
                bank_limit
                if heading_error > bank_limit
                else (-bank_limit if heading_error < -bank_limit else heading_error)
            )
            aileron = lev.bank_gain * (phi_cmd - phi) - lev.roll_rate_gain * RAD2DEG * p
            set_aileron(
                aileron_limit
                if aileron > aileron_limit
                else (-aileron_limit if aileron < -aileron_limit else aileron)
            )
        ac.step()
    return None


# -- the compiled executor ------------------------------------------------------------------
def fly_compiled(run_state: RunState) -> tuple[str, str] | None:
    """Execute the plan through ``sim.engine._fastloop`` (a plan whose channels are data)."""
    plan, ac = run_state.plan, run_state.ac
    assert CompiledRun is not None and plan.pilot is not None
    sched = plan.schedule
    out = np.zeros((sched.steps + 1, len(plan.raw_columns) + run_state.n_logged_states))
    trim = plan.trim

    def check_at(
        k: int,
        theta: float,
        q: float,
        alpha: float,
        phi: float,
        psi: float,
        p: float,
        airspeed: float,
        alt: float,
        agl: float,
        hdot: float,
        lat: float,
        lon: float,
        on_ground: bool,
        last_sink: float,
    ) -> tuple[str, str] | None:
        obs = Observation(
            k * plan.dt, theta, q * RAD2DEG, alpha, phi, psi, p * RAD2DEG, airspeed, alt, agl, hdot, lat, lon
        )
        return check(obs, trim.theta, trim.speed, on_ground, last_sink)

    runner = CompiledRun(
        plan,
        tuple(ac.reader(name) for name in plan.reads),
        ac.reader(WEIGHT_ON_WHEELS),
        tuple(
            tuple(ac.writer(name) for name in ch.effector.properties) if ch.effector is not None else ()
            for ch in plan.channels
        ),
        ac.writer(AILERON_CMD),
        tuple(ac.writer(name) for name in plan.writes_throttle),
        ac.step,
        out,
        check_at,
    )
    run_state.pending = lambda start: out[start : runner.done]
    k0 = 0
    while True:
        k1 = min(sched.steps + 1, k0 + sched.flush_every)
        code = runner.run(k0, k1)
        done = runner.done
        if run_state.recorder is not None:
            run_state.log(out[run_state.flushed : done], run_state.flushed)
        if code == runner.BAD_OUTPUT:  # the run ends before the bad output's row
            pilot_output(runner.pilot_out, plan.channels[runner.bad_channel].kind)
        if code == runner.CHECK_FAILED:
            ended: tuple[str, str] = runner.ended
            return ended
        if code == runner.TASK_ENDED:
            assert plan.approach is not None
            row = out[done - 1]
            return plan.approach.end(float(row[_RAW["agl"]]), float(row[_RAW["gs_dev_ft"]]))
        if code == runner.LAST_ROW:
            return None
        k0 = k1


__all__ = [
    "COMPILED_AVAILABLE",
    "FlightModel",
    "RowWriter",
    "RunState",
    "chain_executor",
    "check",
    "fly_compiled",
    "fly_python",
    "pilot_output",
]
