"""Review of a sweep folder in one Rerun recording: overview first, then every run, then detail.

* ``/overview/<point>/by_order/tau_<τ>``: log10 max|Δθ| (deg) from the exact delay on the
  ``pade_order`` sequence timeline, one series per τ (and per grid point);
  ``/overview/<point>/by_tau/order_<n>``: the same on the ``delay_tau`` timeline (s), one
  series per order; ``/overview/summary``: counts and ``min_order.csv`` as markdown.
* ``/runs/<point>/tau_<τ>/<delay>/<signal>``: every run's key signals
  (:data:`EVERY_RUN_SIGNALS`, and in a ``--channel`` sweep the swept channel's measured
  signal and what it drives, :func:`key_signals`) on ``sim_time``, thinned to :data:`KEY_RATE_HZ`.
* ``/run/<name>/<group>``: full-rate signal groups of the chosen runs, one multi-component
  series per group (one time column per group, not per signal; values rounded to float32
  precision, which the .rrd compresses), their 3D poses and specs.

The blueprint opens on the overview tab with the ``pade_order`` timeline; the run tabs
plot against ``sim_time`` (pick it in the time panel).
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from pilots.errors import ConfigError
from sim.logs.run_log import RunLog
from sim.review.recording import (
    NO_VIEW,
    PALETTE,
    TIMELINE,
    group_order,
    group_title,
    is_state_group,
    log_spatial,
    shade,
    signal_groups,
    spec_markdown,
    thin,
    value_matches,
)

ORDER_TIMELINE = "pade_order"
TAU_TIMELINE = "delay_tau"
EVERY_RUN_SIGNALS = ("theta", "elevator_cmd")
"""Signals of every run in the recording (thinned); the rest only for the chosen runs."""
KEY_RATE_HZ = 10.0
FULL_RATE_RUNS = 20
"""Up to this many runs, all get full-rate groups unless ``--select`` picks some."""
DEVIATION = "max_abs_dtheta_deg"
CHANNEL = "channel"
"""``summary.csv``'s column naming the swept channel (:data:`sim.sweep.summary.CHANNEL_COLUMN`)."""


def swept_channel(rows: Sequence[Mapping[str, str]]) -> str | None:
    """The channel a ``--channel`` sweep swept (None: a sweep of the pitch loop without the column).

    Parameters
    ----------
    rows : sequence of mapping
        ``summary.csv`` rows.
    """
    names = sorted({r[CHANNEL] for r in rows if r.get(CHANNEL)})
    return ", ".join(names) or None


def key_signals(row: Mapping[str, str], log: RunLog) -> tuple[str, ...]:
    """What the every-run tab shows of one run: :data:`EVERY_RUN_SIGNALS`, then (a channel
    sweep) the columns its deviation compares (:func:`sim.sweep.worker.deviation_columns`).

    Parameters
    ----------
    row : mapping
        The run's ``summary.csv`` row.
    log : RunLog
        The run's log (its spec names the channel's measured signal and effector).
    """
    from sim.sweep.worker import deviation_columns

    channel = row.get(CHANNEL)
    if not channel:
        return EVERY_RUN_SIGNALS
    try:
        extra = deviation_columns(log.spec, channel)
    except (KeyError, TypeError):  # a log whose spec has no such channel: the default signals
        return EVERY_RUN_SIGNALS
    return (*EVERY_RUN_SIGNALS, *(c for c in extra if c not in EVERY_RUN_SIGNALS))


def _safe(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9_\-]", "_", text)


def _tau_name(tau: float) -> str:
    return "tau_" + _safe(f"{tau:g}")


def _delay_name(row: Mapping[str, str]) -> str:
    return "exact" if not row.get("order") else f"pade_{row['order']}"


def _points(rows: Sequence[Mapping[str, str]], grid_keys: Sequence[str]) -> dict[tuple, str]:
    """Grid values -> entity name of the grid point (``all`` without grid keys, else ``p<i>``)."""
    out: dict[tuple, str] = {}
    for r in rows:
        key = tuple(r.get(k, "") for k in grid_keys)
        out.setdefault(key, "all" if not grid_keys else f"p{len(out)}")
    return out


def _label(key: tuple, grid_keys: Sequence[str]) -> str:
    return ", ".join(f"{k}={v}" for k, v in zip(grid_keys, key, strict=True))


def _dev(row: Mapping[str, str]) -> float:
    try:
        return float(row.get(DEVIATION) or "nan")
    except ValueError:
        return float("nan")


def select_rows(
    rows: Sequence[Mapping[str, str]], selectors: Sequence[tuple[str, list[str]]]
) -> list[Mapping[str, str]]:
    """Rows of ``summary.csv`` whose columns match every selector (``order=4``, ``tau=0.2``).

    Parameters
    ----------
    rows : sequence of mapping
        ``summary.csv`` rows.
    selectors : sequence of (str, list of str)
        :func:`sim.review.recording.parse_selectors`'s output (no aliases: column names).

    Raises
    ------
    ConfigError
        A key that is not a column of ``summary.csv``.
    """
    known = set(rows[0]) if rows else set()
    for key, _ in selectors:
        if key not in known:
            raise ConfigError(
                f"--select: unknown key {key!r} for a sweep; summary.csv columns: {', '.join(sorted(known))}"
            )
    return [r for r in rows if all(value_matches(r.get(k), v) for k, v in selectors)]


def _colour(row: Mapping[str, str], orders: Sequence[int]) -> list[int]:
    if not row.get("order"):
        return [20, 20, 20]
    k = orders.index(int(row["order"]))
    return list(PALETTE[k % len(PALETTE)])


def log_overview(rec, rows: Sequence[Mapping[str, str]], grid_keys: Sequence[str], notes: str = "") -> None:
    """The summary on non-time axes: log10 max|Δθ| against order (per τ) and against τ (per order).

    Parameters
    ----------
    rec : rerun.RecordingStream
        Where to log.
    rows : sequence of mapping
        ``summary.csv`` rows.
    grid_keys : sequence of str
        The sweep's ``--grid`` keys (one overview series per grid point).
    notes : str
        Markdown added to the summary document.
    """
    import rerun as rr

    points = _points(rows, grid_keys)
    pade = [r for r in rows if r.get("order") and r.get("status") == "completed" and _dev(r) > 0]
    orders = sorted({int(r["order"]) for r in pade})
    taus = sorted({float(r["tau"]) for r in pade})
    by_order: dict[tuple[str, float], list[tuple[int, float]]] = {}
    by_tau: dict[tuple[str, int], list[tuple[float, float]]] = {}
    for r in pade:
        point = points[tuple(r.get(k, "") for k in grid_keys)]
        tau, order, value = float(r["tau"]), int(r["order"]), math.log10(_dev(r))
        by_order.setdefault((point, tau), []).append((order, value))
        by_tau.setdefault((point, order), []).append((tau, value))

    def send(path: str, name: str, colour: list[int], index, values: list[float]) -> None:
        rec.log(path, rr.SeriesLines(colors=[colour], names=[name]), static=True)
        rec.log(path, rr.SeriesPoints(colors=[colour], marker_sizes=[3.0]), static=True)
        rr.send_columns(path, indexes=[index], columns=rr.Scalars.columns(scalars=values), recording=rec)

    for (point, tau), pts in by_order.items():
        pts.sort()
        send(
            f"/overview/{point}/by_order/{_tau_name(tau)}",
            f"{point}: τ={tau:g} s",
            shade((31, 119, 180), taus.index(tau), len(taus)),
            rr.TimeColumn(ORDER_TIMELINE, sequence=[o for o, _ in pts]),
            [v for _, v in pts],
        )
    for (point, order), pts in by_tau.items():
        pts.sort()
        send(
            f"/overview/{point}/by_tau/order_{order}",
            f"{point}: Padé {order}",
            list(PALETTE[orders.index(order) % len(PALETTE)]),
            rr.TimeColumn(TAU_TIMELINE, duration=[t for t, _ in pts]),
            [v for _, v in pts],
        )
    rec.log(
        "/overview/summary",
        rr.TextDocument(summary_markdown(rows, grid_keys, points, notes), media_type=rr.MediaType.MARKDOWN),
        static=True,
    )


def summary_markdown(
    rows: Sequence[Mapping[str, str]], grid_keys: Sequence[str], points: Mapping[tuple, str], notes: str
) -> str:
    """Counts by status, the grid points and ``notes`` (e.g. ``min_order.csv`` as a table).

    Parameters
    ----------
    rows : sequence of mapping
        ``summary.csv`` rows.
    grid_keys : sequence of str
        The sweep's ``--grid`` keys.
    points : mapping of tuple to str
        Grid values -> the point's entity name.
    notes : str
        Markdown appended.
    """
    statuses: dict[str, int] = {}
    for r in rows:
        statuses[r.get("status", "")] = statuses.get(r.get("status", ""), 0) + 1
    counts = ", ".join(f"{n} {s}" for s, n in sorted(statuses.items()))
    channel = swept_channel(rows)
    what = "y: log10 max |Δθ| from the exact delay (deg)."
    if channel is not None:
        what = (
            f"Channel swept: **{channel}** (the other channels keep the scenario's delays). y: log10 max "
            "|Δ| of the channel's measured signal from the exact delay, in its unit (docs/sweeps.md)."
        )
    lines = [f"# Sweep: {len(rows)} runs", "", counts, "", what]
    if grid_keys:
        lines += ["", "| point | " + " | ".join(grid_keys) + " |", "|---|" + "---|" * len(grid_keys)]
        lines += [f"| {name} | " + " | ".join(key) + " |" for key, name in points.items()]
    return "\n".join(lines) + ("\n\n" + notes if notes else "") + "\n"


def run_entity(row: Mapping[str, str], grid_keys: Sequence[str], points: Mapping[tuple, str]) -> str:
    """``/runs/<point>/tau_<τ>/<delay>`` of a summary row.

    Parameters
    ----------
    row : mapping
        A ``summary.csv`` row.
    grid_keys : sequence of str
        The sweep's ``--grid`` keys.
    points : mapping of tuple to str
        Grid values -> the point's entity name.
    """
    point = points[tuple(row.get(k, "") for k in grid_keys)]
    return f"/runs/{point}/{_tau_name(float(row['tau']))}/{_delay_name(row)}"


def log_key_signals(rec, row: Mapping[str, str], log: RunLog, entity: str, colour: Sequence[int]) -> None:
    """One run's :data:`EVERY_RUN_SIGNALS`, thinned to :data:`KEY_RATE_HZ`.

    Parameters
    ----------
    rec : rerun.RecordingStream
        Where to log.
    row : mapping
        The run's ``summary.csv`` row (its delay and τ label the series).
    log : RunLog
        The run's log.
    entity : str
        The run's entity path (:func:`run_entity`).
    colour : sequence of int
        The series' colour.
    """
    import rerun as rr

    t = log.signals["time"]
    if not t.size:
        return
    take = thin(t, KEY_RATE_HZ)
    index = [rr.TimeColumn(TIMELINE, duration=t[take])]
    label = f"{row.get('delay', '')} τ={float(row['tau']):g}"
    for signal in key_signals(row, log):
        if signal not in log.signals:
            continue
        path = f"{entity}/{signal}"
        rec.log(path, rr.SeriesLines(colors=[colour], names=[label], widths=[1.0]), static=True)
        rr.send_columns(
            path, indexes=index, columns=rr.Scalars.columns(scalars=log.signals[signal][take]), recording=rec
        )


def full_rate_groups(log: RunLog, with_states: bool = True) -> dict[str, list[str]]:
    """The signal groups a chosen run gets at full rate (lat/lon travel as the pose).

    Parameters
    ----------
    log : RunLog
        The run's log.
    with_states : bool
        Include the pilot's internal states (a Padé-n delay has n + 1 of them: the largest
        group). Runs picked with ``--select`` get them; the automatic "all of up to 20
        runs" does not, so that a sweep's .rrd stays smaller than its logs.
    """
    return {
        g: signals
        for g, signals in signal_groups(log).items()
        if g not in NO_VIEW and (with_states or not is_state_group(g))
    }


def log_full_rate(rec, log: RunLog, name: str, colour, with_states: bool = True) -> list[str]:
    """A chosen run at full rate: each signal group as one multi-component series, pose, spec.

    Parameters
    ----------
    rec : rerun.RecordingStream
        Where to log.
    log : RunLog
        The run's log.
    name : str
        Its entity name under ``/run`` (:func:`full_name`).
    colour : sequence of int
        The run's colour.
    with_states : bool
        Include the pilot states (:func:`full_rate_groups`).

    Returns
    -------
    list of str
        The groups logged (:func:`full_rate_groups`).
    """
    import rerun as rr

    t = log.signals["time"]
    groups = full_rate_groups(log, with_states)
    if t.size:
        index = [rr.TimeColumn(TIMELINE, duration=t)]
        for group, signals in groups.items():
            path = f"/run/{name}/{group}"
            colours = [shade(colour, j, len(signals)) for j in range(len(signals))]
            names = [f"{name}: {s}" + (f" [{log.units[s]}]" if log.units.get(s) else "") for s in signals]
            rec.log(
                path, rr.SeriesLines(colors=colours, names=names, widths=[1.5] * len(signals)), static=True
            )
            # float32 precision (7 digits) is plenty to look at, and compresses: the MCAP is the record
            values = np.column_stack([log.signals[s] for s in signals]).astype(np.float32).astype(np.float64)
            rr.send_columns(path, indexes=index, columns=rr.Scalars.columns(scalars=values), recording=rec)
    log_spatial(rec, log, name, colour, {}, pose_rate_hz=KEY_RATE_HZ, max_points=1000)
    rec.log(
        f"/run/{name}/spec",
        rr.TextDocument(spec_markdown(log, name), media_type=rr.MediaType.MARKDOWN),
        static=True,
    )
    return list(groups)


def sweep_blueprint(
    points: Mapping[tuple, str],
    full: Sequence[str],
    groups: Sequence[str],
    signals: Sequence[str] = EVERY_RUN_SIGNALS,
    channel: str | None = None,
):
    """Overview tab (opened first, on ``pade_order``), every-run tab, full-rate tab if any.

    Parameters
    ----------
    points : mapping of tuple to str
        Grid values -> the point's entity name.
    full : sequence of str
        Entity names of the full-rate runs (:func:`full_name`).
    groups : sequence of str
        The signal groups they have.
    signals : sequence of str, optional
        The every-run tab's signals (:func:`key_signals`), one view each.
    channel : str, optional
        The swept channel of a ``--channel`` sweep, named in the overview's view titles.
    """
    import rerun.blueprint as rrb

    measured = "max|Δθ| (deg)" if channel is None else f"max|Δ measured| of channel {channel}"

    legend = rrb.PlotLegend(corner=rrb.Corner2D.RightBottom, visible=True)
    names = list(points.values())
    overview = rrb.Grid(
        rrb.TimeSeriesView(
            origin="/overview",
            name=f"log10 {measured} vs Padé order, per τ (timeline pade_order)",
            contents=[f"/overview/{p}/by_order/**" for p in names],
            plot_legend=legend,
        ),
        rrb.TimeSeriesView(
            origin="/overview",
            name=f"log10 {measured} vs τ, per order (timeline delay_tau)",
            contents=[f"/overview/{p}/by_tau/**" for p in names],
            plot_legend=legend,
        ),
        rrb.TextDocumentView(origin="/overview/summary", name="summary"),
        name="overview",
    )
    every = rrb.Grid(
        *[
            rrb.TimeSeriesView(
                origin="/runs", name=f"{s}, every run ({KEY_RATE_HZ:g} Hz; timeline sim_time)",
                contents=[f"/runs/**/{s}"], plot_legend=rrb.PlotLegend(visible=False),
            )
            for s in signals
        ],
        name="every run",
    )  # fmt: skip
    tabs = [overview, every]
    if full:
        order = group_order(groups)
        views = [
            rrb.TimeSeriesView(
                origin="/run", name=group_title(g), contents=[f"/run/{n}/{g}" for n in full],
                plot_legend=legend,
            )
            for g in order
        ]  # fmt: skip
        spatial = rrb.Spatial3DView(
            origin="/", name="3D (local frame, m)",
            contents=[f"/run/{n}/trajectory" for n in full] + [f"/run/{n}/pose/**" for n in full],
        )  # fmt: skip
        specs = rrb.Tabs(*[rrb.TextDocumentView(origin=f"/run/{n}/spec", name=n) for n in full])
        tabs.append(
            rrb.Horizontal(
                rrb.Grid(*views),
                rrb.Vertical(spatial, specs),
                column_shares=[3, 2],
                name="chosen runs, full rate",
            )
        )
    return rrb.Blueprint(
        rrb.Tabs(*tabs, active_tab=0),
        rrb.TimePanel(timeline=ORDER_TIMELINE, play_state="paused"),
        rrb.SelectionPanel(state="collapsed"),
        rrb.BlueprintPanel(state="collapsed"),
        collapse_panels=False,
    )


def chosen(
    rows: Sequence[Mapping[str, str]], selectors: Sequence[tuple[str, list[str]]]
) -> list[Mapping[str, str]]:
    """Runs that get full-rate groups: the selected ones, or all of up to :data:`FULL_RATE_RUNS`.

    Parameters
    ----------
    rows : sequence of mapping
        ``summary.csv`` rows.
    selectors : sequence of (str, list of str)
        ``--select``'s (:func:`select_rows`); none: the automatic choice.
    """
    if selectors:
        return select_rows(rows, selectors)
    return list(rows) if len(rows) <= FULL_RATE_RUNS else []


def full_name(row: Mapping[str, str], grid_keys: Sequence[str], points: Mapping[tuple, str]) -> str:
    """Entity name of a chosen run under ``/run``: ``<point>_tau_<τ>_<delay>``.

    Parameters
    ----------
    row : mapping
        The run's ``summary.csv`` row.
    grid_keys : sequence of str
        The sweep's ``--grid`` keys.
    points : mapping of tuple to str
        Grid values -> the point's entity name.
    """
    return run_entity(row, grid_keys, points).removeprefix("/runs/").replace("/", "_")


def log_sweep(
    rec,
    rows: Sequence[Mapping[str, str]],
    grid_keys: Sequence[str],
    logs: Mapping[str, RunLog],
    full_ids: Sequence[str],
    notes: str = "",
    with_states: bool = True,
) -> None:
    """Log the overview, every run's key signals and the full-rate runs into ``rec``.

    Parameters
    ----------
    rec : rerun.RecordingStream
        Where to log.
    rows : sequence of mapping
        ``summary.csv`` rows.
    grid_keys : sequence of str
        The sweep's ``--grid`` keys.
    logs : mapping of run id to RunLog
        The readable logs (a row without one is in the overview only).
    full_ids : sequence of str
        Run ids that get full-rate groups.
    notes : str
        Markdown added to the overview's summary.
    with_states : bool
        Full-rate runs include the pilot states (:func:`full_rate_groups`).
    """
    points = _points(rows, grid_keys)
    log_overview(rec, rows, grid_keys, notes)
    orders = sorted({int(r["order"]) for r in rows if r.get("order")})
    wanted = set(full_ids)
    for r in rows:
        log = logs.get(r["run_id"])
        if log is None:
            continue
        colour = _colour(r, orders)
        log_key_signals(rec, r, log, run_entity(r, grid_keys, points), colour)
        if r["run_id"] in wanted:
            log_full_rate(rec, log, full_name(r, grid_keys, points), colour, with_states)


def blueprint_for(
    rows: Sequence[Mapping[str, str]],
    grid_keys: Sequence[str],
    logs: Mapping[str, RunLog],
    full_ids: Sequence[str],
    with_states: bool = True,
):
    """The blueprint of :func:`log_sweep`'s recording.

    Parameters
    ----------
    rows : sequence of mapping
        ``summary.csv`` rows.
    grid_keys : sequence of str
        The sweep's ``--grid`` keys.
    logs : mapping of run id to RunLog
        The readable logs.
    full_ids : sequence of str
        Run ids that get full-rate groups.
    with_states : bool
        As given to :func:`log_sweep`.
    """
    points = _points(rows, grid_keys)
    by_id = {r["run_id"]: r for r in rows}
    full = [full_name(by_id[i], grid_keys, points) for i in full_ids if i in logs]
    groups: dict[str, None] = {}
    for i in full_ids:
        if i in logs:
            groups.update(dict.fromkeys(full_rate_groups(logs[i], with_states)))
    signals: dict[str, None] = dict.fromkeys(EVERY_RUN_SIGNALS)
    for r in rows:
        if r.get(CHANNEL) and r["run_id"] in logs:
            signals.update(dict.fromkeys(key_signals(r, logs[r["run_id"]])))
    return sweep_blueprint(points, full, list(groups), list(signals), swept_channel(rows))


def is_sweep_folder(path: str | Path) -> bool:
    """Whether ``path`` is a folder with a ``summary.csv`` (a ``pitl sweep`` output).

    Parameters
    ----------
    path : str or path-like
        What ``pitl review`` was given.
    """
    return Path(path).is_dir() and (Path(path) / "summary.csv").is_file()
