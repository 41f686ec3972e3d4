"""Sweep outputs from summary rows: ``min_order.csv``, ``heatmap.png``, ``deviation.png``."""

from __future__ import annotations

import csv
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from sim.atomic_file import atomic_write
from sim.sweep.summary import BASE_COLUMNS, TAIL_COLUMNS

MAX_PANELS = 12
"""Grid points drawn in ``heatmap.png`` and ``deviation.png`` (the first ones; the title says so)."""
MAX_LEGEND = 10
"""Up to this many τ get a legend entry in ``deviation.png``; more are coloured by τ with a colour bar."""
MAX_TICKS = 8


def _groups(rows: Sequence[dict]) -> dict[tuple, list[dict]]:
    """Padé rows by grid values (grid columns are the ones between base and tail)."""
    out: dict[tuple, list[dict]] = {}
    if not rows:
        return out
    fixed = set(BASE_COLUMNS + TAIL_COLUMNS)
    grid_keys = [k for k in rows[0] if k not in fixed]
    for r in rows:
        if str(r.get("order", "")) == "":
            continue
        key = tuple((k, str(r.get(k))) for k in grid_keys)
        out.setdefault(key, []).append(r)
    return out


def _dev(row: dict) -> float:
    value = row.get("max_abs_dtheta_deg")
    try:
        return float(value) if value not in (None, "") else float("nan")
    except ValueError:
        return float("nan")


def _completed_by_tau(group: Sequence[dict]) -> dict[float, list[tuple[int, float]]]:
    """(order, max|Δθ|) of the completed runs, by τ, each list sorted by order."""
    by_tau: dict[float, list[tuple[int, float]]] = {}
    for r in group:
        pts = by_tau.setdefault(float(r["tau"]), [])
        if r["status"] == "completed":
            pts.append((int(r["order"]), _dev(r)))
    return {tau: sorted(by_tau[tau]) for tau in sorted(by_tau)}


Predict = Callable[[Sequence[Mapping[str, Any]], float], Mapping[str, Any]]
"""Extra columns of one ``min_order.csv`` cell: (the cell's Padé rows, tolerance) -> columns."""


def min_order_table(
    rows: Sequence[dict], tolerances: Sequence[float], predict: Predict | None = None
) -> list[dict]:
    """Per grid values, τ and tolerance: smallest completed order with max|Δθ| < tolerance.

    Parameters
    ----------
    rows : sequence of dict
        Summary rows.
    tolerances : sequence of float
        max|Δθ| tolerances in deg.
    predict : callable, optional
        Adds columns to each cell from its Padé rows (e.g.
        :class:`sim.studies.sweep_prediction.SweepPredictor`: the predicted order).

    Returns
    -------
    list of dict
        One row per grid point, τ and tolerance: the grid values, ``tau``,
        ``tolerance_deg``, ``min_order`` ("" if no completed order is within tolerance)
        and the columns of ``predict``.
    """
    table = []
    for key, group in _groups(rows).items():
        for tau, pts in _completed_by_tau(group).items():
            cell = [r for r in group if float(r["tau"]) == tau] if predict is not None else []
            for tol in tolerances:
                ok = next((order for order, dev in pts if dev < tol), "")
                extra = dict(predict(cell, tol)) if predict is not None else {}
                table.append({**dict(key), "tau": tau, "tolerance_deg": tol, "min_order": ok, **extra})
    return table


def write_min_order(
    rows: Sequence[dict], path: Path, tolerances: Sequence[float], predict: Predict | None = None
) -> list[dict]:
    """Write ``min_order.csv``; returns its rows.

    Parameters
    ----------
    rows : sequence of dict
        Summary rows.
    path : Path
        The file written.
    tolerances : sequence of float
        max|Δθ| tolerances in deg.
    predict : callable, optional
        Extra columns per cell (see :func:`min_order_table`).
    """
    table = min_order_table(rows, tolerances, predict)
    header = list(table[0]) if table else ["tau", "tolerance_deg", "min_order"]
    with atomic_write(path, newline="") as f:
        w = csv.DictWriter(f, header)
        w.writeheader()
        w.writerows(table)
    return table


def _figure(n: int, width: float = 7.0, height: float = 4.5):
    from sim.figures import new_figure

    fig = new_figure(figsize=(width, height * n), dpi=100)
    axes = fig.subplots(n, 1, squeeze=False)[:, 0]
    return fig, axes


MARGINS_IN = {"left": 0.9, "right": 0.25, "top": 0.45, "bottom": 0.6, "gap": 1.1}
"""The plots' margins and the gap between panels, in inches: fixed, because a tight layout costs
about 0.2 s a figure (seconds with many panels), the largest part of a short sweep's plotting."""


def _layout(fig) -> None:
    """Place the panels with :data:`MARGINS_IN` (room for tick labels, axis labels and titles)."""
    width, height = fig.get_size_inches()
    panels = max(1, sum(ax.get_label() != "<colorbar>" for ax in fig.axes))
    m = MARGINS_IN
    panel = (height - m["top"] - m["bottom"] - m["gap"] * (panels - 1)) / panels
    fig.subplots_adjust(
        left=m["left"] / width,
        right=1 - m["right"] / width,
        top=1 - m["top"] / height,
        bottom=m["bottom"] / height,
        hspace=m["gap"] / panel,
    )


def _deviation_label(key: tuple) -> str:
    """The deviation's axis label: of θ, or of a swept channel's measured signal (docs/sweeps.md)."""
    channel = dict(key).get("channel")
    if channel in (None, "", "pitch"):
        return "max |Δθ| from exact (deg)"
    return f"max |Δ| of {channel}'s measured signal from exact"


def _title(key: tuple) -> str:
    return ", ".join(f"{k}={v}" for k, v in key) or "all runs"


def _panels(rows: Sequence[dict]) -> tuple[list[tuple[tuple, list[dict]]], str]:
    """The first :data:`MAX_PANELS` grid points and a note on the rest ("" if none left out)."""
    groups = list((_groups(rows) or {(): []}).items())
    note = f" (grid point {{i}} of {len(groups)})" if len(groups) > MAX_PANELS else ""
    return groups[:MAX_PANELS], note


def _ticks(values: Sequence[float]) -> tuple[list[int], list[str]]:
    step = max(1, -(-len(values) // MAX_TICKS))
    picked = list(range(0, len(values), step))
    return picked, [f"{values[i]:g}" for i in picked]


def plot_heatmap(rows: Sequence[dict], path: Path) -> None:
    """order × τ → max|Δθ| from exact (deg), log colour scale; one panel per grid point.

    Parameters
    ----------
    rows : sequence of dict
        Summary rows; the Padé rows are drawn (cells of runs that did not complete, or
        with no positive deviation, are left blank), the first :data:`MAX_PANELS` grid
        points only.
    path : Path
        The image written (format from its suffix, e.g. ``heatmap.png``).
    """
    from matplotlib.colors import LogNorm

    from sim.figures import save_figure

    panels, note = _panels(rows)
    fig, axes = _figure(len(panels))
    for i, (ax, (key, group)) in enumerate(zip(axes, panels, strict=True)):
        orders = sorted({int(r["order"]) for r in group})
        taus = sorted({float(r["tau"]) for r in group})
        column = {t: j for j, t in enumerate(taus)}
        line = {o: j for j, o in enumerate(orders)}
        grid = np.full((len(orders), len(taus)), np.nan)
        for r in group:
            if r["status"] == "completed":
                grid[line[int(r["order"])], column[float(r["tau"])]] = _dev(r)
        finite = grid[np.isfinite(grid) & (grid > 0)]
        if finite.size:
            norm = LogNorm(vmin=max(finite.min(), 1e-12), vmax=max(finite.max(), finite.min() * 10))
            image = ax.imshow(
                np.where(grid > 0, grid, np.nan), origin="lower", aspect="auto", norm=norm, cmap="viridis"
            )
            fig.colorbar(image, ax=ax, label=_deviation_label(key))
        ax.set_xticks(*_ticks(taus))
        ax.set_yticks(*_ticks([float(o) for o in orders]))
        ax.set_xlabel("pilot delay τ (s)")
        ax.set_ylabel("Padé order")
        ax.set_title(_title(key) + note.format(i=i + 1))
    _layout(fig)
    save_figure(fig, path)


def plot_deviation(rows: Sequence[dict], path: Path) -> None:
    """max|Δθ| vs order, one line per τ (log y); one panel per grid point.

    Up to :data:`MAX_LEGEND` delays are named in a legend; more are drawn as one line
    collection coloured by τ, with a colour bar.

    Parameters
    ----------
    rows : sequence of dict
        Summary rows; the completed Padé runs with a positive deviation are drawn, the
        first :data:`MAX_PANELS` grid points only.
    path : Path
        The image written (format from its suffix, e.g. ``deviation.png``).
    """
    from matplotlib.collections import LineCollection
    from matplotlib.colors import Normalize

    from sim.figures import save_figure

    panels, note = _panels(rows)
    fig, axes = _figure(len(panels))
    for i, (ax, (key, group)) in enumerate(zip(axes, panels, strict=True)):
        lines = {tau: [(o, d) for o, d in pts if d > 0] for tau, pts in _completed_by_tau(group).items()}
        lines = {tau: pts for tau, pts in lines.items() if pts}
        if 0 < len(lines) <= MAX_LEGEND:
            for tau, pts in lines.items():
                ax.semilogy(*zip(*pts, strict=True), marker="o", label=f"τ = {tau:g} s")
            ax.legend(fontsize=8)
        elif lines:
            taus = list(lines)
            norm = Normalize(min(taus), max(taus))
            segments = [np.array(pts, dtype=float) for pts in lines.values()]
            collection = LineCollection(segments, array=np.array(taus), cmap="viridis", norm=norm, lw=0.8)
            ax.add_collection(collection)
            ax.set_yscale("log")
            ax.autoscale()
            fig.colorbar(collection, ax=ax, label="pilot delay τ (s)")
        ax.set_xlabel("Padé order")
        ax.set_ylabel(_deviation_label(key))
        ax.set_title(_title(key) + note.format(i=i + 1))
        ax.grid(alpha=0.3, which="both")
    _layout(fig)
    save_figure(fig, path)
