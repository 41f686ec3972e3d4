"""Identify the pilot of tracking runs: pitl logs or CSV files -> describing function, fitted model.

A pitl log gives e (``error``), u (``pilot_output``), the forcing signal (``command``) and
the forcing frequencies (from the spec's sum-of-sines command); a CSV file gives the columns
named by the caller and the lines from ``frequencies`` or the forcing columns' spectra.
With a channel (``pitl identify LOG --channel NAME``), a log gives that channel's error,
pilot output and command (:func:`sim.review.recording.logged_channels`), the lines of its own
sum-of-sines command (or its command's spectrum) and its own pilot table as the truth.
The numerics are :mod:`pilots.identification`; this module reads the inputs, writes the
result (``<log stem>.identify.json`` beside each log) and the plots, and runs the Padé-bias
study.
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from pilots import KINDS
from pilots.errors import ConfigError
from pilots.identification import (
    DescribingFunction,
    FitResult,
    PilotModel,
    Record,
    describing_function,
    identify,
    predict,
)
from pilots.identification.fitting import DEFAULT_STARTS
from scenarios.schema import Field, MapOf, number, shown, string, validate
from scenarios.user_files import check_items, is_finite_number, load_json, read_text
from sim.logs.encoding import PARTIAL_SUFFIX
from sim.logs.run_log import IDENTIFICATION_SUFFIX, identification_path

ERROR_COLUMN, OUTPUT_COLUMN, FORCING_COLUMN = "error", "pilot_output", "command"
"""Signals of a pitl log used as e, u and the (target) forcing."""


@dataclass
class Source:
    """One input: its record and what it says about the task.

    Attributes
    ----------
    path : Path
        The file.
    record : Record
        Its signals.
    frequencies : list of ndarray or None
        Forcing lines per set (from a log's spec), or None.
    pilot : dict or None
        The pilot table of a log's spec (the truth), or None: with ``channel``, that
        channel's (its ``kind``, ``params`` and ``delay``).
    channel : str or None
        The channel identified (``--channel``), or None.
    """

    path: Path
    record: Record
    frequencies: list[np.ndarray] | None = None
    pilot: dict[str, Any] | None = None
    channel: str | None = None

    @property
    def is_log(self) -> bool:
        """Whether the input is a pitl MCAP log."""
        return is_log_path(self.path)


@dataclass
class Identification:
    """Everything one identification produced.

    Attributes
    ----------
    sources : list of Source
        The inputs.
    describing_function : DescribingFunction
        The estimate at the forcing lines.
    fit : FitResult
        The fitted model.
    vaf_pct : float
        Mean VAF of the time-domain check over the window.
    result : dict
        The JSON result (see :func:`identify_inputs`).
    """

    sources: list[Source]
    describing_function: DescribingFunction
    fit: FitResult
    vaf_pct: float
    result: dict[str, Any] = field(default_factory=dict)


def is_log_path(path: str | os.PathLike[str]) -> bool:
    """Whether ``path`` names a pitl MCAP log (``.mcap`` or ``.mcap.partial``).

    Parameters
    ----------
    path : path-like
        A file name.
    """
    name = Path(path).name
    return name.endswith(".mcap") or name.endswith(".mcap" + PARTIAL_SUFFIX)


def sum_of_sines_lines(spec: Mapping[str, Any], where: str) -> list[np.ndarray]:
    """Forcing lines (rad/s) of a run's spec: its sum-of-sines command's frequencies.

    Parameters
    ----------
    spec : mapping
        The run's configuration (a log's ``spec``).
    where : str
        Name of the log in messages.

    Raises
    ------
    ConfigError
        The run's task has no sum-of-sines command (no forcing lines).
    """
    from scenarios.commands import sum_of_sines_components

    command = (spec.get("task") or {}).get("command") or {}
    if command.get("type") != "sum_of_sines":
        raise ConfigError(
            f"{where}: no forcing lines: the run's command is {command.get('type', 'absent')!r}, "
            "not 'sum_of_sines' (give --frequencies)"
        )
    return [sum_of_sines_components(command)[0]]


CHANNEL_PILOT_KEYS = ("kind", "params", "delay", "remnant")
"""The keys of a ``[task.channels.NAME]`` table that describe its pilot (the truth shown)."""


def log_channel(log: Any, channel: str) -> tuple[tuple[str, str, str], list[np.ndarray] | None, dict | None]:
    """A log's channel: its signals, forcing lines and pilot table.

    Parameters
    ----------
    log : RunLog
        The log (:func:`sim.logs.run_log.load_run`).
    channel : str
        ``pitch`` (the ``[pilot]`` loop, in the columns logs always had) or the name of a
        channel logging columns of its own (``NAME_error``, ``NAME_pilot_output``,
        ``NAME_command``).

    Returns
    -------
    (error, output, forcing) : tuple of str
        The channel's columns used as e, u and the forcing.
    lines : list of ndarray or None
        The lines of the channel's own sum-of-sines command; None (found from the command's
        spectrum) when its command is of another type or comes from another channel.
    pilot : dict or None
        The pilot that flew it: the ``[pilot]`` table for pitch, else the channel table's
        :data:`CHANNEL_PILOT_KEYS`.

    Raises
    ------
    ConfigError
        The log has no channel ``channel`` (the message names its channels).
    """
    from scenarios.commands import sum_of_sines_components
    from sim.engine.plan import PITCH_CHANNEL
    from sim.review.recording import own_channels, pitch_channel

    pitch = pitch_channel(log)
    found = {c.name: c for c in ([pitch] if pitch is not None else []) + own_channels(log)}
    if channel not in found:
        names = ", ".join(found) or "none"
        raise ConfigError(f"{log.path}: --channel: no channel {channel!r}; the log's channels: {names}")
    ch = found[channel]
    spec = log.spec if isinstance(log.spec, Mapping) else {}
    task = spec.get("task") if isinstance(spec.get("task"), Mapping) else {}
    if channel == PITCH_CHANNEL:
        table: Mapping[str, Any] = task
        pilot = dict(spec.get("pilot") or {}) or None
    else:
        table = (task.get("channels") or {}).get(channel) or {}
        pilot = {k: table[k] for k in CHANNEL_PILOT_KEYS if k in table} or None
    command = table.get("command")
    lines = None
    if isinstance(command, Mapping) and command.get("type") == "sum_of_sines":
        lines = [sum_of_sines_components(command)[0]]
    return (ch.error, ch.pilot_output, ch.command), lines, pilot


def log_source(
    path: str | os.PathLike[str],
    error: str = ERROR_COLUMN,
    output: str = OUTPUT_COLUMN,
    forcing: Sequence[str] = (FORCING_COLUMN,),
    frequencies: Sequence[Sequence[float]] | None = None,
    channel: str | None = None,
) -> Source:
    """A pitl log as an identification input.

    Parameters
    ----------
    path : path-like
        The ``.mcap`` log.
    error, output : str
        Signals used as e and u.
    forcing : sequence of str
        Forcing signals (instruments; the first is the target).
    frequencies : sequence of sequence of float, optional
        Forcing lines instead of the spec's.
    channel : str, optional
        A channel of the log (:func:`log_channel`): its error, pilot output and command take
        the place of ``error``, ``output`` and ``forcing``, its lines and pilot those of the
        ``[pilot]`` loop.

    Raises
    ------
    LogError
        Not a readable pitl log.
    ConfigError
        A signal missing, no forcing lines, or no channel ``channel``.
    """
    from sim.logs.run_log import load_run

    log = load_run(path)
    where = str(log.path)
    pilot = dict(log.spec.get("pilot") or {}) or None
    channel_lines: list[np.ndarray] | None = None
    if channel is not None:
        (error, output, forcing_name), channel_lines, pilot = log_channel(log, channel)
        forcing = (forcing_name,)
    cols = {"time": "time", "error": error, "output": output}
    for flag, name in cols.items():
        if name not in log.signals:
            raise ConfigError(f"{where}: no signal {name!r} for {flag}; signals: {', '.join(log.signals)}")
    for name in forcing:
        if name not in log.signals:
            raise ConfigError(f"{where}: no forcing signal {name!r}; signals: {', '.join(log.signals)}")
    lines = [np.asarray(f, dtype=float) for f in frequencies] if frequencies else None
    if lines is None:
        lines = channel_lines if channel is not None else sum_of_sines_lines(log.spec, where)
    record = Record(
        log.signals["time"],
        log.signals[error],
        log.signals[output],
        tuple(log.signals[n] for n in forcing),
        name=where,
        labels=("time", error, output, *forcing),
    )
    return Source(Path(path), record, lines, pilot, channel)


def csv_source(
    path: str | os.PathLike[str],
    time: str,
    error: str,
    output: str,
    forcing: Sequence[str] = (),
    frequencies: Sequence[Sequence[float]] | None = None,
) -> Source:
    """A CSV file with a header row as an identification input.

    Parameters
    ----------
    path : path-like
        The file.
    time, error, output : str
        Columns of the sample times (s), e and u.
    forcing : sequence of str
        Forcing columns (their spectra give the lines without ``frequencies``).
    frequencies : sequence of sequence of float, optional
        Forcing lines (rad/s) per set.

    Raises
    ------
    ConfigError
        A column missing, a cell that is not a number, NaN, or neither lines nor forcing.
    """
    path = Path(path)
    text = read_text(path, "a CSV file")
    try:
        rows = list(csv.reader(io.StringIO(text, newline="")))
    except csv.Error as exc:  # e.g. a field larger than the csv module's limit
        raise ConfigError(f"{path}: not a CSV file ({exc})") from None
    if not rows:
        raise ConfigError(f"{path}: an empty file (a CSV file needs a header row)")
    header = [h.strip() for h in rows[0]]
    wanted = {"--time": time, "--error": error, "--output": output}
    wanted |= {f"--forcing {i + 1}": name for i, name in enumerate(forcing)}
    for flag, name in wanted.items():
        if name not in header:
            raise ConfigError(f"{path}: no column {name!r} ({flag}); columns: {', '.join(header)}")
    names = [time, error, output, *forcing]
    data = {name: _column(path, rows, header.index(name), name) for name in names}
    if not frequencies and not forcing:
        raise ConfigError(f"{path}: no forcing lines: give --frequencies w1,w2,... or --forcing COLUMN")
    record = Record(
        data[time],
        data[error],
        data[output],
        tuple(data[n] for n in forcing),
        name=str(path),
        labels=tuple(names),
    )
    lines = [np.asarray(f, dtype=float) for f in frequencies] if frequencies else None
    return Source(path, record, lines)


def _column(path: Path, rows: list[list[str]], index: int, name: str) -> np.ndarray:
    values = np.empty(len(rows) - 1)
    for i, row in enumerate(rows[1:]):
        try:
            values[i] = float(row[index])
        except (ValueError, IndexError):
            cell = row[index] if index < len(row) else ""
            raise ConfigError(f"{path}: column {name!r} row {i + 2}: {cell!r} is not a number") from None
    return values


def load_inputs(
    paths: Sequence[str | os.PathLike[str]],
    *,
    time: str | None = None,
    error: str | None = None,
    output: str | None = None,
    forcing: Sequence[str] = (),
    frequencies: Sequence[Sequence[float]] | None = None,
    channel: str | None = None,
) -> list[Source]:
    """Read every input: ``.mcap`` files as pitl logs, any other file as CSV.

    Parameters
    ----------
    paths : sequence of path-like
        The inputs.
    time, error, output : str, optional
        Columns (CSV: ``time``, ``error`` and ``output`` are required) or signals (logs:
        default ``error`` and ``pilot_output``).
    forcing : sequence of str
        Forcing columns or signals (logs: default ``command``).
    frequencies : sequence of sequence of float, optional
        Forcing lines per set (rad/s), instead of the spec's or the forcing spectra.
    channel : str, optional
        A channel of every log (see :func:`log_source`); not with ``error``, ``output``,
        ``forcing`` (the channel names them) nor with a CSV input.

    Raises
    ------
    ConfigError
        No inputs, a CSV input without ``time``/``error``/``output``, a channel with signals
        named or with a CSV input, or a bad input.
    LogError
        An unreadable log.
    """
    if not paths:
        raise ConfigError("give at least one INPUT (a pitl .mcap log or a CSV file)")
    if channel is not None:
        named = [f"--{k}" for k, v in (("error", error), ("output", output), ("forcing", forcing)) if v]
        if named:
            raise ConfigError(f"--channel {channel} names its own signals: not with {', '.join(named)}")
        csvs = [str(p) for p in paths if not is_log_path(p)]
        if csvs:
            raise ConfigError(f"--channel: {csvs[0]} is not a pitl .mcap log (a CSV file has no channels)")
    sources = []
    for p in paths:
        if not Path(p).is_file():
            raise ConfigError(f"{p}: no such file")
        if is_log_path(p):
            sources.append(
                log_source(
                    p,
                    error or ERROR_COLUMN,
                    output or OUTPUT_COLUMN,
                    forcing or (FORCING_COLUMN,),
                    frequencies,
                    channel,
                )
            )
        else:
            missing = [
                f"--{k}" for k, v in (("time", time), ("error", error), ("output", output)) if v is None
            ]
            if missing:
                raise ConfigError(f"{p}: a CSV input needs {', '.join(missing)} COLUMN")
            assert time is not None and error is not None and output is not None
            sources.append(csv_source(p, time, error, output, forcing, frequencies))
    return sources


def default_model(sources: Sequence[Source]) -> str:
    """The pilot kind that flew the logs (all the same), for ``--model`` left out.

    Parameters
    ----------
    sources : sequence of Source
        The inputs.

    Raises
    ------
    ConfigError
        A CSV input, a custom pilot, or logs of different pilot kinds.
    """
    kinds = {(s.pilot or {}).get("kind") if s.is_log else None for s in sources}
    if len(kinds) != 1 or None in kinds:
        raise ConfigError(
            f"--model is needed (a pilot kind, optionally +nms: {', '.join(KINDS)}) unless every input is "
            "a pitl log of the same built-in pilot kind"
        )
    kind = kinds.pop()
    if kind not in KINDS:
        raise ConfigError(f"--model is needed: the logs' pilot {kind!r} is not a built-in kind")
    return str(kind)


def identify_inputs(
    sources: Sequence[Source],
    model: str | None = None,
    free: Sequence[str] = (),
    fixed: Mapping[str, object] | None = None,
    *,
    window_s: tuple[float, float] | None = None,
    skip_periods: int | None = None,
    n_starts: int = DEFAULT_STARTS,
) -> Identification:
    """Describing function, fitted model and time-domain check of inputs of one task.

    Parameters
    ----------
    sources : sequence of Source
        The inputs (averaged).
    model : str, optional
        ``KIND`` or ``KIND+nms`` (default: the logs' pilot kind, see :func:`default_model`).
    free : sequence of str
        Parameters with defaults to fit too.
    fixed : mapping, optional
        Parameters held at given values.
    window_s : (float, float), optional
        The measurement window, s (default: whole periods after a run-in period).
    skip_periods : int, optional
        Run-in periods dropped (default: 1 if the record holds two or more).
    n_starts : int
        Least-squares starts.

    Returns
    -------
    Identification
        With ``result`` the JSON: ``model``, ``params``, ``stderr``, ``vaf_pct``, ``cost``,
        ``frequencies_rad_s``, ``describing_function`` ([re, im] per line), ``coherence``,
        and ``describing_function_stderr``, ``sets``, ``free``, ``window_s``,
        ``n_records``, ``inputs``, ``truth`` (a log's pilot table: its channel's
        with ``--channel``), and ``channel`` when one was given.

    Raises
    ------
    ConfigError
        Inputs of different forcing lines, an unknown model or parameter, a non-periodic
        window, fewer lines than free parameters.
    """
    if not sources:
        raise ConfigError("give at least one INPUT")
    pilot_model = PilotModel.parse(model or default_model(sources), free, fixed)
    lines = sources[0].frequencies
    for s in sources[1:]:
        if not _same_lines(lines, s.frequencies):
            raise ConfigError(
                f"{s.path}: inputs averaged together must share the forcing lines of {sources[0].path}"
            )
    records = [s.record for s in sources]
    df = describing_function(records, lines, skip_periods=skip_periods, window_s=window_s)
    fitted, score = identify(records, df, pilot_model, n_starts)
    out = Identification(list(sources), df, fitted, score)
    out.result = result_dict(out)
    return out


def _same_lines(a: list[np.ndarray] | None, b: list[np.ndarray] | None) -> bool:
    if a is None or b is None:
        return a is b
    return len(a) == len(b) and all(
        x.shape == y.shape and np.allclose(x, y) for x, y in zip(a, b, strict=True)
    )


def _finite(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


def result_dict(ident: Identification) -> dict[str, Any]:
    """The JSON result of an identification (see :func:`identify_inputs`).

    Parameters
    ----------
    ident : Identification
        The identification.
    """
    df, fitted = ident.describing_function, ident.fit
    truths = [s.pilot for s in ident.sources if s.pilot]
    result = {
        "model": fitted.model.label,
        "params": {k: (v if isinstance(v, str) else float(v)) for k, v in fitted.params.items()},  # type: ignore[arg-type]
        "stderr": {k: float(v) for k, v in fitted.stderr.items()},
        "vaf_pct": _finite(ident.vaf_pct),
        "cost": fitted.cost,
        "frequencies_rad_s": [float(w) for w in df.frequencies],
        "describing_function": [[float(h.real), float(h.imag)] for h in df.values],
        "coherence": [float(c) for c in df.coherence],
        "describing_function_stderr": [_finite(float(s)) for s in df.stderr],
        "sets": list(df.sets),
        "free": list(fitted.model.free),
        "window_s": [df.window.start_s, df.window.end_s],
        "n_records": df.n_records,
        "inputs": [str(s.path) for s in ident.sources],
        "truth": truths[0] if truths else None,
    }
    channel = ident.sources[0].channel if ident.sources else None
    if channel is not None:  # a result without --channel keeps the keys it always had
        result["channel"] = channel
    return result


_ANY_NUMBER = Field((float, int))
RESULT_SCHEMA = {
    "model": string(),
    "params": MapOf(Field((float, int, str))),
    "stderr": MapOf(_ANY_NUMBER, None),
    "vaf_pct": number(None),
    "cost": number(None),
    "frequencies_rad_s": Field((list,)),
    "describing_function": Field((list,)),
    "coherence": Field((list,), None),
    "describing_function_stderr": Field((list,), None),
    "sets": Field((list,), None),
    "free": Field((list,), None),
    "window_s": Field((list,), None),
    "n_records": Field((int,), None),
    "inputs": Field((list,), None),
    "truth": Field((dict,), None),
    "channel": Field((str,), None),
}
"""The keys of a stored identification (:func:`result_dict`) and their types (:mod:`scenarios.schema`)."""

MAX_LINE_RAD_S = 1e12
"""Highest forcing line accepted in a stored result (its mrad/s must fit a 64-bit sequence)."""


def check_result(data: Any, source: str) -> dict[str, Any]:
    """A stored identification result (``<log stem>.identify.json``), checked as pitl writes it.

    Every key of :data:`RESULT_SCHEMA` has its type; every parameter is a finite number but the
    crossover model's ``element`` (a string); the forcing lines are finite, > 0 and at
    most :data:`MAX_LINE_RAD_S`; the describing function has one finite ``[re, im]`` pair per
    line; ``coherence``, ``describing_function_stderr`` and ``sets`` (when given) one item per line.

    Parameters
    ----------
    data : object
        The parsed JSON document.
    source : str
        Its file, first in the message.

    Returns
    -------
    dict
        ``data`` (with defaults of absent optional keys left out).

    Raises
    ------
    ConfigError
        The first key that does not fit, named, with what it must be and what it holds.
    """
    result = validate(data, RESULT_SCHEMA, source)
    lines = result["frequencies_rad_s"]
    check_items(lines, _line, f"a line in (0, {MAX_LINE_RAD_S:g}] rad/s", source, "frequencies_rad_s")
    if not lines:
        raise ConfigError(f"{source}: 'frequencies_rad_s' is empty (a result has at least one line)")
    n = len(lines)
    check_items(
        result["describing_function"],
        _pair,
        "a pair [re, im] of finite numbers",
        source,
        "describing_function",
        n,
    )
    for key, ok, what in (
        ("coherence", _number, "a number"),
        ("describing_function_stderr", lambda e: e is None or is_finite_number(e), "a finite number or null"),
        ("sets", _text, "a string"),
    ):
        if key in result:
            check_items(result[key], ok, what, source, key, n)
    for key in ("free", "inputs"):
        check_items(result.get(key, []), _text, "a string", source, key)
    check_items(
        result.get("window_s", [0.0, 1.0]), is_finite_number, "a finite number", source, "window_s", 2
    )
    for key, value in result["params"].items():
        if key == "element" and not isinstance(value, str):
            raise ConfigError(f"{source}: 'params.element' must be a string, got {shown(value)}")
        if key != "element" and not is_finite_number(value):
            raise ConfigError(f"{source}: 'params.{key}' must be a finite number, got {shown(value)}")
    return result


def _line(w: Any) -> bool:
    return is_finite_number(w) and 0 < w <= MAX_LINE_RAD_S


def _pair(value: Any) -> bool:
    return isinstance(value, list) and len(value) == 2 and all(is_finite_number(v) for v in value)


def _number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _text(value: Any) -> bool:
    return isinstance(value, str)


def load_result(path: str | os.PathLike[str]) -> dict[str, Any]:
    """A stored identification result read back: bounded JSON (depth checked before parsing),
    then :func:`check_result`.

    Parameters
    ----------
    path : path-like
        The ``<log stem>.identify.json`` (see :func:`~sim.logs.run_log.identification_path`).

    Raises
    ------
    ConfigError
        Not a regular file, unreadable, too large, not UTF-8, not JSON, nested too deeply, or
        not an identification result (:func:`check_result`).
    """
    return check_result(load_json(path), str(path))


def store_beside_logs(ident: Identification) -> list[Path]:
    """Write the JSON result beside every log input (``<log stem>.identify.json``).

    A channel other than pitch is stored as ``<log stem>.<channel>.identify.json``, so that
    identifying it leaves the pitch loop's result (the one the review shows) as it was.
    Each file is written anew and renamed into place (a symlink or FIFO there is replaced).

    Parameters
    ----------
    ident : Identification
        The identification.
    """
    from sim.engine.plan import PITCH_CHANNEL

    written = []
    for s in ident.sources:
        if s.is_log:
            path = identification_path(s.path)
            if s.channel not in (None, PITCH_CHANNEL):
                path = path.with_name(
                    f"{path.name.removesuffix(IDENTIFICATION_SUFFIX)}.{s.channel}{IDENTIFICATION_SUFFIX}"
                )
            _replace_file(path, json.dumps(ident.result, indent=2) + "\n")
            written.append(path)
    return written


def _replace_file(path: Path, text: str) -> None:
    """Write ``text`` to a new file renamed onto ``path``: a symlink or FIFO found at ``path``
    is replaced, never written through (nor waited on), and a failed write leaves no file."""
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        tmp.write_text(text)
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


def _figure(size: tuple[float, float]) -> Any:
    from sim.figures import new_figure

    fig = new_figure(figsize=size, dpi=110)
    return fig


def plot_identification(ident: Identification, out: Path, name: str) -> list[Path]:
    """Bode plot of the describing function (2σ error bars) with the fitted model, and
    the measured and predicted output over the window (PNGs).

    Parameters
    ----------
    ident : Identification
        The identification.
    out : Path
        Folder of the PNGs.
    name : str
        Stem of the file names (``<name>_identify_bode.png``, ``<name>_identify_time.png``).
    """
    from sim.figures import save_figure

    df, fitted = ident.describing_function, ident.fit
    paths = []
    w = df.frequencies
    dense = np.geomspace(w.min() / 2, w.max() * 2, 400)
    model = fitted.response(dense)
    sigma = np.nan_to_num(df.stderr / np.sqrt(2), nan=0.0)  # per component of the complex error
    mag = np.abs(df.values)
    fig = _figure((7, 6))
    ax_mag, ax_ph = fig.subplots(2, 1, sharex=True)
    for label in dict.fromkeys(df.sets):
        on = np.array([s == label for s in df.sets])
        ax_mag.errorbar(w[on], mag[on], yerr=2 * sigma[on], fmt="o", capsize=3, label=f"measured ({label})")
        phase = np.degrees(np.unwrap(np.angle(df.values)))[on]
        ax_ph.errorbar(w[on], phase, yerr=np.degrees(2 * sigma[on] / mag[on]), fmt="o", capsize=3)
    ax_mag.plot(dense, np.abs(model), "-", label=f"fitted {fitted.model.label}")
    model_phase = np.degrees(np.unwrap(np.angle(model)))
    measured_phase = np.degrees(np.unwrap(np.angle(df.values)))
    shift = 360.0 * np.round((np.interp(w[0], dense, model_phase) - measured_phase[0]) / 360.0)
    ax_ph.plot(dense, model_phase - shift, "-")
    ax_mag.set_xscale("log")
    ax_mag.set_yscale("log")
    ax_mag.set_ylabel("|H_p|")
    ax_ph.set_ylabel("phase (deg)")
    ax_ph.set_xlabel("ω (rad/s)")
    ax_mag.set_title(f"{name}: describing function (2σ bars), VAF {ident.vaf_pct:.1f} %", fontsize=9)
    ax_mag.legend(fontsize=8)
    for ax in (ax_mag, ax_ph):
        ax.grid(alpha=0.3, which="both")
    fig.tight_layout()
    paths.append(out / f"{name}_identify_bode.png")
    save_figure(fig, paths[-1])

    rec = ident.sources[0].record
    part = df.window.slice
    fig = _figure((8, 4))
    ax = fig.subplots()
    ax.plot(rec.time[part], rec.output[part], lw=1, label="measured u")
    ax.plot(
        rec.time[part],
        predict(fitted.model, fitted.params, rec.time, rec.error)[part],
        lw=1,
        label="predicted û",
    )
    ax.set_xlabel("time (s)")
    ax.set_ylabel("pilot output")
    ax.set_title(f"{rec.name}: fitted {fitted.model.label} driven by the measured error", fontsize=9)
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    paths.append(out / f"{name}_identify_time.png")
    save_figure(fig, paths[-1])
    return paths


PADE_BIAS_TAUS = (0.2, 0.3)
PADE_BIAS_ORDERS = tuple(range(1, 9))


def pade_bias(
    taus: Sequence[float] = PADE_BIAS_TAUS,
    orders: Sequence[int] = PADE_BIAS_ORDERS,
    scenario: str = "pitch_sum_of_sines",
    overrides: Sequence[str] = (),
) -> list[dict[str, Any]]:
    """Fly ``scenario`` with a Padé-n pilot delay and identify it with the exact-delay model.

    Each run lasts two of the task's base periods (the first is the run-in); the model is
    the scenario's own pilot kind with ``tau`` free.

    Parameters
    ----------
    taus : sequence of float
        True delays τ, s.
    orders : sequence of int
        Padé orders n.
    scenario : str
        A sum-of-sines scenario.
    overrides : sequence of str
        Scenario overrides (``key=value``).

    Returns
    -------
    list of dict
        Per (τ, n): ``tau``, ``order``, ``tau_hat``, ``tau_bias_ms``, ``kp``, ``kp_hat``,
        ``kp_bias_pct``, ``vaf_pct``, ``status``.
    """
    from sim.engine.run import run
    from sim.engine.spec import RunSpec

    rows = []
    for tau in taus:
        for n in orders:
            spec = RunSpec.from_scenario(scenario, list(overrides), delay=f"pade:{n}", tau=tau)
            period = spec.config["task"]["command"]["base_period_s"]
            spec = RunSpec.from_scenario(
                scenario, [*overrides, f"duration_s={2 * period}"], delay=f"pade:{n}", tau=tau
            )
            result = run(spec)
            sig = result.signals
            record = Record(sig["time"], sig[ERROR_COLUMN], sig[OUTPUT_COLUMN], (sig[FORCING_COLUMN],))
            source = Source(Path(spec.config["name"]), record, sum_of_sines_lines(spec.config, scenario))
            ident = identify_inputs([source], spec.config["pilot"]["kind"])
            kp = float(spec.config["pilot"]["params"]["Kp"])
            kp_hat = float(ident.fit.params["Kp"])  # type: ignore[arg-type]
            tau_hat = float(ident.fit.params["tau"])  # type: ignore[arg-type]
            rows.append(
                {
                    "tau": tau,
                    "order": n,
                    "tau_hat": tau_hat,
                    "tau_bias_ms": 1e3 * (tau_hat - tau),
                    "kp": kp,
                    "kp_hat": kp_hat,
                    "kp_bias_pct": 100 * (kp_hat / kp - 1),
                    "vaf_pct": ident.vaf_pct,
                    "status": result.status,
                }
            )
    return rows


def pade_bias_table(rows: Sequence[Mapping[str, Any]]) -> str:
    """The Padé-bias rows as a Markdown table (τ bias in ms and K_p bias in %, per n and τ).

    Parameters
    ----------
    rows : sequence of mapping
        From :func:`pade_bias`.
    """
    taus = sorted({r["tau"] for r in rows})
    orders = sorted({r["order"] for r in rows})
    by = {(r["tau"], r["order"]): r for r in rows}
    head = ["n"] + [f"τ = {t:g} s: τ̂ − τ (ms)" for t in taus] + [f"τ = {t:g} s: K̂p/Kp − 1 (%)" for t in taus]
    lines = ["| " + " | ".join(head) + " |", "|" + "|".join("---:" for _ in head) + "|"]
    for n in orders:
        cells = [str(n)]
        cells += [f"{by[(t, n)]['tau_bias_ms']:+.3g}" if (t, n) in by else "" for t in taus]
        cells += [f"{by[(t, n)]['kp_bias_pct']:+.2g}" if (t, n) in by else "" for t in taus]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


__all__ = [
    "CHANNEL_PILOT_KEYS",
    "Identification",
    "Source",
    "check_result",
    "csv_source",
    "default_model",
    "identify_inputs",
    "load_inputs",
    "load_result",
    "log_channel",
    "log_source",
    "pade_bias",
    "pade_bias_table",
    "plot_identification",
    "result_dict",
    "store_beside_logs",
]
