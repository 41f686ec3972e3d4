"""Logs → one Rerun recording (``.rrd``) where runs overlay, with an embedded blueprint.

Entities (one recording id, so every run shares the views):

* ``/run/<name>/<group>/<signal>``: scalars on the ``sim_time`` duration timeline,
  groups from :data:`GROUPS` (pilot states under ``pilot_state``); a channel's own signals
  (``NAME_command``, ``NAME_error``, ...: :func:`logged_channels`) under
  ``channels/NAME`` and its states under ``channels/NAME/state``;
* ``/run/<name>/trajectory`` (line strip) and ``/run/<name>/pose`` (Transform3D over
  time, with a box for the aircraft) in the run's local frame (m; x along the runway or
  initial heading, y left, z up); ``/world/runway_<i>`` and ``/world/beam_<i>`` for
  glide paths;
* ``/run/<name>/spec``: the spec and key facts as a markdown document.

The blueprint's first tab has one view per key signal (θ with the command, elevator,
tracking error, pilot output; glide-slope deviation and airspeed for approaches) with
every run overlaid in its own colour; the second tab has one view per signal group. A run
with a channel of its own besides pitch (``roll_step``: ``[task.channels.roll]``) gets one
more tab per channel, the pitch channel's included: command and measured signal, error,
pilot output and effector change, delay states. Pitch-only and glide-path logs (and logs
written before channels) have no such tab. The whole time range is visible; a 3D view and
the specs sit beside them.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import math
import os
import re
import uuid
import warnings
from collections.abc import Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from pilots.errors import ConfigError, PitlWarning
from sim.atomic_file import atomic_write
from sim.logs.encoding import FT, attitude_quaternions, local_frame, local_positions
from sim.logs.run_log import RunLog, identification_path

APP_ID = "pitl_review"
TIMELINE = "sim_time"
GROUPS: dict[str, tuple[str, ...]] = {
    "command": ("command", "tracked", "error"),
    "elevator": ("pilot_output", "elevator_cmd", "elevator_pos", "saturated"),
    "attitude": ("theta", "q", "alpha"),
    "lateral": ("phi", "psi"),
    "air_data": ("airspeed", "hdot"),
    "height": ("altitude", "agl"),
    "engine": ("throttle",),
    "glide": ("gs_dev_ft", "gs_dev_deg", "gs_dots"),
    "localizer": ("loc_dev_deg", "loc_dots"),
    "position": ("lat", "lon"),
}
"""Signal groups, in view order; ``pilot_state_<i>`` go to ``pilot_state``, others to ``other``."""
NO_VIEW = ("position",)
KEY_VIEWS = (
    ("theta", "pitch attitude θ (deg) and command"),
    ("elevator_cmd", "elevator command (norm)"),
    ("error", "tracking error (deg)"),
    ("pilot_output", "pilot output (norm)"),
    ("gs_dev_ft", "glide-slope deviation (ft)"),
    ("airspeed", "airspeed (kt)"),
)
"""(signal, view title) of the signals with a view of their own on the first tab: every run
overlaid, one colour each."""
PALETTE = [
    (31, 119, 180),
    (255, 127, 14),
    (44, 160, 44),
    (214, 39, 40),
    (148, 103, 189),
    (140, 86, 75),
    (227, 119, 194),
    (127, 127, 127),
    (188, 189, 34),
    (23, 190, 207),
]
ALIASES = {
    "order": "delay_order",
    "kind": "delay_kind",
    "tau": "delay_tau",
    "pilot": "pilot_kind",
    "method": "delay_method",
    "version": "pitl_version",
}
POSE_RATE_HZ = 30.0
MAX_TRAJECTORY_POINTS = 5000


def check_viewer_url(url: str, flag: str) -> str:
    """``url`` if it is a viewer address Rerun can connect to, else :class:`~pilots.errors.ConfigError`.

    The parser is :func:`sim.review.viewer_address.parse_viewer_url` (scheme, host, port 1..65535,
    path ``/proxy``).

    Parameters
    ----------
    url : str
        A viewer's gRPC address.
    flag : str
        The flag that gave it, named in the message.
    """
    from sim.review.viewer_address import parse_viewer_url

    parse_viewer_url(url, flag)
    return str(url)


def group_of(signal: str) -> str | None:
    """The group of a signal (None for ``time``).

    Parameters
    ----------
    signal : str
        A logged signal's name.
    """
    if signal == "time":
        return None
    if signal.startswith("pilot_state_"):
        return "pilot_state"
    for group, names in GROUPS.items():
        if signal in names:
            return group
    return "other"


CHANNELS_GROUP = "channels"
"""Entity folder of the channels' own signals: ``channels/NAME`` and ``channels/NAME/state``."""
STATE_SUFFIX = "/state"


@dataclass(frozen=True)
class LoggedChannel:
    """One loop of a run's pilot as its log shows it: the columns that hold its signals.

    Recovered from the columns alone (:func:`logged_channels`); the measured signal is the
    one the ``spec.json`` attachment names, if the log has its column.

    Parameters
    ----------
    name : str
        The channel's name (``pitch`` for the ``[pilot]`` loop).
    command : str
        Its command column (``NAME_command``; ``command`` for pitch).
    measured : str or None
        The column of the signal it measures (``tracked`` for pitch); None if not logged.
    error : str
        Its error column, command − measured.
    pilot_output : str
        Its pilot's output column.
    target : str or None
        The effector change (``NAME_<effector>_change``; ``elevator_cmd``, trim + change, for
        pitch) or the output to another channel's command (``NAME_output``).
    remnant : str or None
        Its remnant column, if it has a remnant.
    states : tuple of str
        Its pilot and delay state columns, in index order.
    """

    name: str
    command: str
    measured: str | None
    error: str
    pilot_output: str
    target: str | None
    remnant: str | None
    states: tuple[str, ...]

    @property
    def target_label(self) -> str:
        """What :attr:`target` holds, in words: ``aileron change``, ``elevator command``, ``output``."""
        if self.target is None or self.target == f"{self.name}_output":
            return "output"
        if self.target == "elevator_cmd":
            return "elevator command"
        return self.target.removeprefix(f"{self.name}_").replace("_", " ")

    @property
    def signals(self) -> tuple[str, ...]:
        """Every column of the channel (the measured signal excepted: it is the aircraft's)."""
        own = (self.command, self.error, self.pilot_output, self.target, self.remnant)
        return (*(c for c in own if c is not None), *self.states)


def _states(columns: Sequence[str], prefix: str) -> tuple[str, ...]:
    pattern = re.compile(re.escape(prefix) + r"_state_(\d+)")
    found = [(int(m.group(1)), c) for c in columns if (m := pattern.fullmatch(c))]
    return tuple(c for _, c in sorted(found))


def logged_channels(log: RunLog) -> list[LoggedChannel]:
    """The pitch channel and then the channels of ``log`` that log signals of their own.

    A channel ``NAME`` logs ``NAME_command``, ``NAME_error``, ``NAME_pilot_output``, its
    effector change ``NAME_<effector>_change`` (or ``NAME_output`` when it drives another
    channel's command), ``NAME_remnant`` with a remnant and ``NAME_state_<i>``
    (:meth:`sim.engine.plan.Channel.raw_columns`). The pitch channel keeps the columns logs
    always had (:func:`pitch_channel`) and is listed only beside such a channel: a
    pitch-only or glide-path log, or one written before channels, has none (an empty list),
    and is reviewed as before.

    Parameters
    ----------
    log : RunLog
        A run's log.
    """
    own = own_channels(log)
    pitch = pitch_channel(log) if own else None
    return [pitch, *own] if pitch is not None else own


def own_channels(log: RunLog) -> list[LoggedChannel]:
    """The channels of ``log`` with columns named by the channel, in column order (see :func:`logged_channels`).

    Parameters
    ----------
    log : RunLog
        A run's log.
    """
    from sim.engine.plan import EFFECTOR_NAMES

    columns = list(log.signals)
    present = set(columns)
    task = log.spec.get("task") if isinstance(log.spec, Mapping) else None
    spec_channels = task.get("channels") if isinstance(task, Mapping) else None
    if not isinstance(spec_channels, Mapping):
        spec_channels = {}
    own = []
    for column in columns:
        name = column.removesuffix("_pilot_output")
        if name == column or not name or not {f"{name}_command", f"{name}_error"} <= present:
            continue
        targets = [f"{name}_{e}_change" for e in EFFECTOR_NAMES] + [f"{name}_output"]
        table = spec_channels.get(name)
        measured = table.get("measured") if isinstance(table, Mapping) else None
        own.append(
            LoggedChannel(
                name,
                f"{name}_command",
                measured if isinstance(measured, str) and measured in present else None,
                f"{name}_error",
                column,
                next((t for t in targets if t in present), None),
                f"{name}_remnant" if f"{name}_remnant" in present else None,
                _states(columns, name),
            )
        )
    return own


def pitch_channel(log: RunLog) -> LoggedChannel | None:
    """The pitch channel of ``log`` in the columns logs always had; None without ``pilot_output``.

    ``command``, ``tracked`` (θ), ``error``, ``pilot_output``, ``elevator_cmd`` (trim +
    change), ``remnant`` and ``pilot_state_<i>``.

    Parameters
    ----------
    log : RunLog
        A run's log.
    """
    from sim.engine.plan import PITCH_CHANNEL

    present = set(log.signals)
    if not {"command", "error", "pilot_output"} <= present:
        return None
    return LoggedChannel(
        PITCH_CHANNEL,
        "command",
        "tracked" if "tracked" in present else None,
        "error",
        "pilot_output",
        "elevator_cmd" if "elevator_cmd" in present else None,
        "remnant" if "remnant" in present else None,
        _states(list(log.signals), "pilot"),
    )


def channel_group_of(log: RunLog) -> dict[str, str]:
    """Signal -> group for the signals of the log's own channels (not the pitch channel's).

    ``channels/NAME`` for a channel's signals and ``channels/NAME/state`` for its states;
    every other signal keeps :func:`group_of`'s group.

    Parameters
    ----------
    log : RunLog
        A run's log.
    """
    out = {}
    for ch in own_channels(log):
        base = f"{CHANNELS_GROUP}/{ch.name}"
        out.update({s: base for s in ch.signals})
        out.update({s: base + STATE_SUFFIX for s in ch.states})
    return out


def is_state_group(group: str) -> bool:
    """Whether a group holds a pilot's internal states (``pilot_state``, ``channels/NAME/state``).

    Parameters
    ----------
    group : str
        A group of :func:`signal_groups`.
    """
    return group == "pilot_state" or (group.startswith(CHANNELS_GROUP + "/") and group.endswith(STATE_SUFFIX))


def group_order(present: Iterable[str]) -> list[str]:
    """The groups with a view, in view order: :data:`GROUPS`, pilot states, channels, other.

    Parameters
    ----------
    present : iterable of str
        Groups of the runs (:func:`signal_groups`), channels in the order first seen.
    """
    present = list(dict.fromkeys(present))
    channels = [g for g in present if g.startswith(CHANNELS_GROUP + "/")]
    return [g for g in [*GROUPS, "pilot_state", *channels, "other"] if g in present and g not in NO_VIEW]


def group_query(path: str, group: str, groups: Iterable[str]) -> list[str]:
    """The query expressions of one run's group ``path``: its entities, a sub-group's excluded.

    ``channels/NAME/**`` would take ``channels/NAME/state/**`` in too: that has its own view.

    Parameters
    ----------
    path : str
        The group's entity path in one run (``/run/<name>/<group>``).
    group : str
        The group.
    groups : iterable of str
        Every group of the recording.
    """
    inner = [g for g in groups if g.startswith(group + "/")]
    if not inner:
        return [f"{path}/**"]
    return [f"+ {path}/**", *(f"- {path}{g.removeprefix(group)}/**" for g in inner)]


def group_title(group: str) -> str:
    """A group's view title: ``air data``, ``pilot state``, ``roll channel``, ``roll channel states``.

    Parameters
    ----------
    group : str
        A group of :func:`signal_groups`.
    """
    if group.startswith(CHANNELS_GROUP + "/"):
        name = group.removeprefix(CHANNELS_GROUP + "/")
        if name.endswith(STATE_SUFFIX):
            return f"{name.removesuffix(STATE_SUFFIX)} channel states"
        return f"{name} channel"
    return group.replace("_", " ")


# -- selection ------------------------------------------------------------------------
def parse_selectors(
    items: Iterable[str], aliases: Mapping[str, str] = ALIASES
) -> list[tuple[str, list[str]]]:
    """``key=value[,value...]`` strings → (key, accepted values).

    Parameters
    ----------
    items : iterable of str
        The ``--select`` values.
    aliases : mapping of str to str
        Short keys renamed (:data:`ALIASES`: log metadata names; a sweep's ``summary.csv``
        columns need none).

    Raises
    ------
    ConfigError
        An item that is not ``key=value``.
    """
    out = []
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key.strip() or not value.strip():
            raise ConfigError(f"--select {item!r}: expected key=value (e.g. order=4, delay=pade:4)")
        key = key.strip()
        out.append((aliases.get(key, key), [v.strip() for v in value.split(",")]))
    return out


def _facts(log: RunLog) -> dict[str, str]:
    return {**log.metadata, "status": log.status, "name": log.name}


def value_matches(actual: str | None, wanted: Sequence[str]) -> bool:
    """Whether ``actual`` is one of ``wanted``, as text or as a number (``0.30`` matches ``0.3``).

    Parameters
    ----------
    actual : str or None
        A log's metadata value or a summary row's cell (None: the key is absent: no match).
    wanted : sequence of str
        The accepted values of a selector.
    """
    if actual is None:
        return False
    for value in wanted:
        if actual == value:
            return True
        try:
            if float(actual) == float(value):
                return True
        except ValueError:
            pass
    return False


def select(logs: Sequence[RunLog], selectors: Sequence[tuple[str, list[str]]]) -> list[RunLog]:
    """Logs whose metadata match every selector.

    Parameters
    ----------
    logs : sequence of RunLog
        The logs to choose from.
    selectors : sequence of (str, list of str)
        :func:`parse_selectors`'s output.

    Raises
    ------
    ConfigError
        A key no log has.
    """
    known = set().union(*(_facts(log) for log in logs)) if logs else set()
    for key, _ in selectors:
        if key not in known:
            raise ConfigError(
                f"--select: unknown key {key!r}; known: {', '.join(sorted(known | set(ALIASES)))}"
            )
    return [log for log in logs if all(value_matches(_facts(log).get(k), v) for k, v in selectors)]


# -- recording ------------------------------------------------------------------------
def run_names(logs: Sequence[RunLog]) -> list[str]:
    """Unique entity-path-safe run names from the file names.

    Parameters
    ----------
    logs : sequence of RunLog
        The runs, in recording order.
    """
    names, seen = [], {}
    for log in logs:
        base = re.sub(r"[^A-Za-z0-9_\-]", "_", log.name) or "run"
        seen[base] = seen.get(base, 0) + 1
        names.append(base if seen[base] == 1 else f"{base}_{seen[base]}")
    return names


def recording_id(logs: Sequence[RunLog]) -> str:
    """Deterministic recording id from the runs' ids and file names.

    Parameters
    ----------
    logs : sequence of RunLog
        The runs of the recording.
    """
    key = json.dumps([[log.metadata.get("run_id", ""), log.name] for log in logs])
    return str(uuid.UUID(hashlib.sha256(key.encode()).hexdigest()[:32]))


def shade(rgb: tuple[int, int, int], j: int, n: int) -> list[int]:
    """Signal ``j`` of ``n`` in a group: the run colour, lighter for later signals.

    Parameters
    ----------
    rgb : tuple of int
        The run's colour (0..255 each).
    j : int
        The signal's position in its group.
    n : int
        The group's number of signals.
    """
    f = 0.0 if n <= 1 else 0.55 * j / (n - 1)
    return [round(c + (255 - c) * f) for c in rgb]


def build_recording(logs: Sequence[RunLog], output: str | os.PathLike):
    """Write ``output`` (``.rrd``) with every log and the blueprint; return the blueprint.

    Parameters
    ----------
    logs : sequence of RunLog
        At least one.
    output : path-like
        The ``.rrd`` file written (its folder is created).
    """
    import rerun as rr

    if not logs:
        raise ConfigError("no runs to review")
    rec = rr.RecordingStream(APP_ID, recording_id=recording_id(logs))
    blueprint = make_blueprint(logs, run_names(logs))
    output = Path(output)
    output.parent.mkdir(parents=True, exist_ok=True)
    with saved_to(rec, output, blueprint):
        log_runs(rec, logs)
    return blueprint


@contextlib.contextmanager
def saved_to(rec, path: str | os.PathLike, blueprint) -> Iterator[None]:
    """Collect what ``rec`` logs in the block, then write it to the ``.rrd`` file ``path`` whole.

    Rerun's own file sink (``rec.save``) never returns from its flush when the disk fills up;
    here the recording goes to an in-memory stream and is written with
    :func:`sim.atomic_file.atomic_write`: a complete file, or an ``OSError`` naming ``path``
    and no partial file.

    Parameters
    ----------
    rec : rerun.RecordingStream
        A recording with no output set yet.
    path : path-like
        The ``.rrd`` file (its folder must exist).
    blueprint : rerun.blueprint.Blueprint
        Sent first, as the recording's default and active layout.

    Raises
    ------
    OSError
        The file could not be written (its ``filename`` is ``path``).
    """
    stream = rec.binary_stream()
    rec.send_blueprint(blueprint, make_active=True, make_default=True)
    yield
    data = stream.read(flush=True) or b""
    rec.disconnect()
    with atomic_write(path, "wb") as fh:
        fh.write(data)


def log_runs(rec, logs: Sequence[RunLog]) -> None:
    """Log every run of ``logs`` into ``rec``, a RecordingStream whose output is set already.

    Parameters
    ----------
    rec : rerun.RecordingStream
        Saving to a file, streaming to a viewer or to stdout (the blueprint,
        :func:`make_blueprint`, goes with its output).
    logs : sequence of RunLog
        The runs, each in its colour of :data:`PALETTE`.
    """
    import rerun as rr

    rec.log("/", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
    worlds: dict[str, int] = {}
    for k, (log, name) in enumerate(zip(logs, run_names(logs), strict=True)):
        colour = PALETTE[k % len(PALETTE)]
        _log_signals(rec, log, name, colour)
        log_spatial(rec, log, name, colour, worlds)
        rec.log(
            f"/run/{name}/spec",
            rr.TextDocument(spec_markdown(log, name), media_type=rr.MediaType.MARKDOWN),
            static=True,
        )
        _log_identification(rec, log, name, colour)


FREQUENCY_TIMELINE = "frequency_mrad_s"
"""Sequence timeline of an identification's forcing lines (ω in mrad/s): pick it in the
time panel to see the describing function against frequency."""


class IdentificationWarning(PitlWarning):
    """A file where ``pitl identify`` stores its result beside a log does not hold one; the
    log is reviewed without it."""


def identification(log: RunLog) -> dict | None:
    """The ``pitl identify`` result stored beside ``log``; None if there is none or it is unfit.

    The file is read bounded and checked as pitl writes it
    (:func:`sim.studies.identify.load_result`: size, UTF-8, JSON depth before parsing, every
    key's type, one describing-function pair per line). One that does not fit is skipped
    with an :class:`IdentificationWarning` naming the file and the first thing wrong.

    Parameters
    ----------
    log : RunLog
        A run's log.
    """
    from sim.studies.identify import load_result

    path = identification_path(log.path)
    if not os.path.lexists(path):
        return None
    try:
        return load_result(path)
    except ConfigError as exc:
        warnings.warn(f"skipped {exc}; the run is reviewed without it", IdentificationWarning, stacklevel=1)
        return None


def identification_markdown(result: Mapping, name: str) -> str:
    """The fitted model, its parameters with standard errors, VAF and cost as markdown.

    Parameters
    ----------
    result : mapping
        An identification result (:func:`identification`).
    name : str
        The run's name, in the title.
    """
    stderr = result.get("stderr") or {}
    rows = "\n".join(
        f"| {k} | {v:.6g} | {stderr[k]:.3g} |"
        if isinstance(stderr.get(k), (int, float))
        else f"| {k} | {v} | – |"
        for k, v in result["params"].items()
    )
    vaf = result.get("vaf_pct")
    return (
        f"# {name}: identified pilot\n\n**model**: {result['model']}"
        + (f", **VAF** {vaf:.2f} %" if isinstance(vaf, (int, float)) else "")
        + f", {len(result['frequencies_rad_s'])} forcing lines\n\n"
        f"| parameter | value | standard error |\n|---|---|---|\n{rows}\n"
    )


def _log_identification(rec, log: RunLog, name: str, colour) -> None:
    """The identification stored beside the log: a text document and |H|, ∠H at the lines."""
    import rerun as rr

    result = identification(log)
    if result is None:
        return
    base = f"/run/{name}/identification"
    rec.log(
        base,
        rr.TextDocument(identification_markdown(result, name), media_type=rr.MediaType.MARKDOWN),
        static=True,
    )
    h = np.array([complex(re, im) for re, im in result["describing_function"]])
    w = np.asarray(result["frequencies_rad_s"], dtype=float)
    index = [rr.TimeColumn(FREQUENCY_TIMELINE, sequence=np.round(w * 1000).astype(np.int64))]
    with np.errstate(divide="ignore"):  # a zero line is -inf dB, not a warning
        gain_db = 20 * np.log10(np.abs(h))
    for signal, values in (
        ("gain_db", gain_db),
        ("phase_deg", np.degrees(np.unwrap(np.angle(h)))),
    ):
        rec.log(
            f"{base}/{signal}", rr.SeriesPoints(colors=[colour], names=[f"{name}: {signal}"]), static=True
        )
        rr.send_columns(
            f"{base}/{signal}", indexes=index, columns=rr.Scalars.columns(scalars=values), recording=rec
        )


def signal_groups(log: RunLog) -> dict[str, list[str]]:
    """Group -> the log's signals in it, those with a finite sample only.

    A signal of one of the log's own channels goes to ``channels/NAME`` or
    ``channels/NAME/state`` (:func:`channel_group_of`), every other to :func:`group_of`'s.

    Parameters
    ----------
    log : RunLog
        A run's log.
    """
    groups: dict[str, list[str]] = {}
    channel_groups = channel_group_of(log)
    for signal, values in log.signals.items():
        group = channel_groups.get(signal) or group_of(signal)
        if group is not None and values.size and np.isfinite(values).any():
            groups.setdefault(group, []).append(signal)
    return groups


def _log_signals(rec, log: RunLog, name: str, colour) -> None:
    import rerun as rr

    t = log.signals["time"]
    if not t.size:
        return
    index = [rr.TimeColumn(TIMELINE, duration=t)]
    for group, signals in signal_groups(log).items():
        for j, signal in enumerate(signals):
            path = f"/run/{name}/{group}/{signal}"
            unit = log.units.get(signal, "")
            label = f"{name}: {signal}" + (f" [{unit}]" if unit else "")
            rec.log(
                path,
                rr.SeriesLines(colors=[shade(colour, j, len(signals))], names=[label], widths=[1.5]),
                static=True,
            )
            rr.send_columns(
                path, indexes=index, columns=rr.Scalars.columns(scalars=log.signals[signal]), recording=rec
            )


def log_spatial(
    rec,
    log: RunLog,
    name: str,
    colour,
    worlds: dict[str, int],
    pose_rate_hz: float = POSE_RATE_HZ,
    max_points: int = MAX_TRAJECTORY_POINTS,
) -> None:
    """The run's trajectory, its pose over time and, for a glide path, its runway and beam.

    In the run's local frame (:func:`sim.logs.encoding.local_frame`): ``/run/<name>/trajectory``,
    ``/run/<name>/pose`` and, once per runway in ``worlds``, ``/world/runway_<i>`` and
    ``/world/beam_<i>``. Nothing for a log without samples or spec.

    Parameters
    ----------
    rec : rerun.RecordingStream
        Where to log.
    log : RunLog
        The run (its spec gives the frame; its ``lat``, ``lon``, ``altitude`` and attitude the pose).
    name : str
        The run's entity name.
    colour : sequence of int
        The run's colour.
    worlds : dict of str to int
        Runways logged already (their JSON -> index); updated.
    pose_rate_hz : float
        Rate of the poses sent (thinned from the log's), Hz.
    max_points : int
        At most this many points in the trajectory's line strip.
    """
    import rerun as rr

    s = log.signals
    if not s["time"].size or not log.spec:
        return
    frame, heading = local_frame(log.spec)
    xyz = local_positions(frame, s["lat"], s["lon"], s["altitude"])
    step = max(1, math.ceil(len(xyz) / max_points))
    rec.log(
        f"/run/{name}/trajectory", rr.LineStrips3D([xyz[::step]], colors=[colour], radii=[0.5]), static=True
    )
    take = thin(s["time"], pose_rate_hz)
    quat = attitude_quaternions(s["theta"][take], s["phi"][take], s["psi"][take], heading)
    rr.send_columns(
        f"/run/{name}/pose",
        indexes=[rr.TimeColumn(TIMELINE, duration=s["time"][take])],
        columns=rr.Transform3D.columns(translation=xyz[take], quaternion=quat),
        recording=rec,
    )
    rec.log(f"/run/{name}/pose", rr.Boxes3D(half_sizes=[[4.0, 5.5, 1.0]], colors=[colour]), static=True)
    rec.log(
        f"/run/{name}/pose/heading", rr.Arrows3D(vectors=[[15.0, 0.0, 0.0]], colors=[colour]), static=True
    )
    task = log.spec.get("task", {})
    if task.get("type") == "glide_path":
        key = json.dumps(task.get("runway"), sort_keys=True)
        if key not in worlds:
            worlds[key] = i = len(worlds)
            _log_runway(rec, task, i)


def _log_runway(rec, task: dict, i: int) -> None:
    import rerun as rr

    aim = task["aim_point_ft"] * FT
    length = task["runway"].get("length_ft", max(6000.0, 3 * task["aim_point_ft"])) * FT
    half = task["runway"].get("width_ft", 150.0) * FT / 2
    x0, x1 = -aim, -aim + length
    outline = [[x0, -half, 0], [x1, -half, 0], [x1, half, 0], [x0, half, 0], [x0, -half, 0]]
    rec.log(
        f"/world/runway_{i}",
        rr.LineStrips3D([outline, [[x0, 0, 0], [x1, 0, 0]]], colors=[[200, 200, 200]]),
        static=True,
    )
    dist = task.get("start_distance_nmi", 5.0) * 1852.0 * 1.1
    tan_gs = math.tan(math.radians(task["glide_slope_deg"]))
    rec.log(
        f"/world/beam_{i}",
        rr.LineStrips3D([[[0, 0, 0], [-dist, 0, dist * tan_gs]]], colors=[[255, 0, 255]]),
        static=True,
    )


def thin(time: np.ndarray, rate_hz: float) -> slice:
    """Every k-th sample so that ``time`` is sampled at about ``rate_hz`` (all if slower).

    Parameters
    ----------
    time : ndarray
        Sample times, s (evenly spaced; the median step counts).
    rate_hz : float
        The rate wanted, Hz.
    """
    dt = float(np.median(np.diff(time))) if time.size > 1 else 1.0
    return slice(None, None, max(1, round(1.0 / (dt * rate_hz))))


def spec_markdown(log: RunLog, name: str) -> str:
    """The run's key facts, status and spec JSON as markdown.

    Parameters
    ----------
    log : RunLog
        A run's log.
    name : str
        The run's name, in the title.
    """
    rows = "\n".join(f"| {k} | {v} |" for k, v in log.metadata.items())
    metrics = "\n".join(f"| {k} | {v} |" for k, v in log.metrics.items() if not isinstance(v, (dict, list)))
    return (
        f"# {name}\n\n**status**: {log.status} — {log.reason}\n\nfile: `{log.path}`\n\n"
        f"| key | value |\n|---|---|\n{rows}\n\n## Metrics\n\n| metric | value |\n|---|---|\n"
        f"{metrics}\n\n## Spec\n\n```json\n{json.dumps(log.spec, indent=2, sort_keys=True)}\n```\n"
    )


def make_blueprint(logs: Sequence[RunLog], names: Sequence[str]):
    """Time-series view per group (all runs), a 3D view and the specs; whole time range.

    Parameters
    ----------
    logs : sequence of RunLog
        The runs of the recording.
    names : sequence of str
        Their entity names (:func:`run_names`).
    """
    import rerun.blueprint as rrb

    present: dict[str, None] = {}
    for log in logs:
        for group in signal_groups(log):
            present[group] = None
    order = group_order(present)
    everything = rrb.TimeRange(start=rrb.TimeRangeBoundary.infinite(), end=rrb.TimeRangeBoundary.infinite())
    legend = rrb.PlotLegend(corner=rrb.Corner2D.RightBottom, visible=True)
    views = [
        rrb.TimeSeriesView(
            origin="/run",
            name=group_title(g),
            contents=[q for n in names for q in group_query(f"/run/{n}/{g}", g, present)],
            axis_x=rrb.TimeAxis(view_range=everything),
            plot_legend=legend,
        )
        for g in order
    ]
    key_views = []
    for signal, title in KEY_VIEWS:
        group = group_of(signal)
        if group not in present:
            continue
        contents = [f"/run/{n}/{group}/{signal}" for n in names]
        if signal == "theta" and names:  # the command once, for reference
            contents.append(f"/run/{names[0]}/command/command")
        key_views.append(
            rrb.TimeSeriesView(
                origin="/run",
                name=title,
                contents=contents,
                axis_x=rrb.TimeAxis(view_range=everything),
                plot_legend=legend,
            )
        )
    spatial = rrb.Spatial3DView(
        origin="/",
        name="3D (local frame, m)",
        contents=["/world/**"]
        + [f"/run/{n}/trajectory" for n in names]
        + [f"/run/{n}/pose/**" for n in names],
    )
    identified = [n for log, n in zip(logs, names, strict=True) if identification(log) is not None]
    specs = rrb.Tabs(
        *[rrb.TextDocumentView(origin=f"/run/{n}/spec", name=n) for n in names],
        *[
            rrb.TextDocumentView(origin=f"/run/{n}/identification", name=f"{n}: identified")
            for n in identified
        ],
    )
    plots = rrb.Tabs(
        rrb.Grid(*key_views, name="runs compared"),
        rrb.Grid(*views, name="all signals"),
        *channel_panels(logs, names),
    )
    layout = rrb.Horizontal(plots, rrb.Vertical(spatial, specs, row_shares=[3, 2]), column_shares=[3, 2])
    return rrb.Blueprint(
        layout,
        rrb.TimePanel(timeline=TIMELINE, play_state="paused"),
        rrb.SelectionPanel(state="collapsed"),
        rrb.BlueprintPanel(state="collapsed"),
        collapse_panels=False,
    )


def entity_paths(log: RunLog, name: str) -> dict[str, str]:
    """Signal -> its entity path in the recording (``/run/<name>/<group>/<signal>``).

    Only the signals :func:`_log_signals` logs (a group of :func:`signal_groups`).

    Parameters
    ----------
    log : RunLog
        A run's log.
    name : str
        Its entity name (:func:`run_names`).
    """
    return {s: f"/run/{name}/{g}/{s}" for g, signals in signal_groups(log).items() for s in signals}


CHANNEL_VIEWS = (
    ("command and measured ({unit})", ("command", "measured")),
    ("error ({unit})", ("error",)),
    ("pilot output and {target} (norm)", ("pilot_output", "target", "remnant")),
    ("pilot and delay states", ("states",)),
)
"""The views of a channel's panel group: (title, the :class:`LoggedChannel` fields shown);
``{unit}`` is the command's unit, ``{target}`` :attr:`LoggedChannel.target_label`."""


def channel_panels(logs: Sequence[RunLog], names: Sequence[str]) -> list:
    """One panel group (a grid named ``NAME channel``) per channel of the runs, in order first seen.

    Each has the views of :data:`CHANNEL_VIEWS` (a view only where some run has its signals),
    every run overlaid: the pitch channel's group holds every run's pitch loop. None when no
    run has a channel of its own (:func:`own_channels`): pitch-only and glide-path reviews
    look as they did before channels.

    Parameters
    ----------
    logs : sequence of RunLog
        The runs of the recording.
    names : sequence of str
        Their entity names (:func:`run_names`).
    """
    import rerun.blueprint as rrb

    everything = rrb.TimeRange(start=rrb.TimeRangeBoundary.infinite(), end=rrb.TimeRangeBoundary.infinite())
    legend = rrb.PlotLegend(corner=rrb.Corner2D.RightBottom, visible=True)
    contents: dict[str, list[list[str]]] = {}  # channel -> entities of each view
    titles: dict[str, list[str]] = {}
    owns = [own_channels(log) for log in logs]
    if not any(owns):
        return []
    for log, name, own in zip(logs, names, owns, strict=True):
        paths = entity_paths(log, name)
        pitch = pitch_channel(log)
        for ch in [pitch, *own] if pitch is not None else own:
            if ch.name not in contents:
                contents[ch.name] = [[] for _ in CHANNEL_VIEWS]
                unit = log.units.get(ch.command) or "-"
                titles[ch.name] = [
                    f"{ch.name}: " + title.format(unit=unit, target=ch.target_label)
                    for title, _ in CHANNEL_VIEWS
                ]
            for entities, (_, fields) in zip(contents[ch.name], CHANNEL_VIEWS, strict=True):
                for field in fields:
                    value = getattr(ch, field)
                    entities += [
                        paths[c] for c in (value if isinstance(value, tuple) else (value,)) if c in paths
                    ]
    return [
        rrb.Grid(
            *[
                rrb.TimeSeriesView(
                    origin="/run",
                    name=title,
                    contents=entities,
                    axis_x=rrb.TimeAxis(view_range=everything),
                    plot_legend=legend,
                )
                for title, entities in zip(titles[channel], views, strict=True)
                if entities
            ],
            name=f"{channel} channel",
        )
        for channel, views in contents.items()
    ]
