"""Reproduce the seed paper (Szabolcsi 2007): tables, figures and a report, in one call.

``write_paper(out)`` writes into the directory ``out``:

* ``table1.csv`` — Table 1 (paper grid, signed maxima) plus abs maxima and the MME;
* ``orders.csv`` — minimum Padé order per criterion for δ ∈ {0.02, 0.002, 1e-3, 1e-4};
* ``high_order.csv`` — python-control's coefficient route vs pitl at high orders;
* ``fig06_*.png`` … ``fig15_*.png`` — the paper's Figures 6-15;
* ``REPORT.md`` — every number of the paper next to ours.

The library never prints; the ``pitl paper`` command reports what was written.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

from sim.atomic_file import atomic_write
from sim.side_process import FIGURE_MODULES, SideProcess
from sim.studies.paper.highorder import breakpoints, high_order_table
from sim.studies.paper.report import render_report, step_stats
from sim.studies.paper.tables import orders_table, table1, write_csv, write_orders, write_table1

__all__ = ["PaperOutput", "write_paper"]


@dataclass(frozen=True)
class PaperOutput:
    """What :func:`write_paper` wrote, and how long each part took.

    Attributes
    ----------
    files : tuple of Path
        Every file written, in the order written.
    timings : dict of str to float
        Seconds spent per part (``table1``, ``orders``, ``high_order``, ``breakpoints``,
        ``figures``, ``step_stats``).
    """

    files: tuple[Path, ...]
    timings: dict[str, float]


def _write_figures(out: Path) -> list[Path]:
    """:func:`sim.studies.paper.figures.write_figures`, imported where it runs (the side process)."""
    from sim.studies.paper.figures import write_figures

    return write_figures(out)


def write_paper(out: Path | str) -> PaperOutput:
    """Compute everything and write it into the existing directory ``out``.

    Parameters
    ----------
    out : path
        Output directory; it must exist and be writable.

    Returns
    -------
    PaperOutput
    """
    out = Path(out)
    timings: dict[str, float] = {}
    files: list[Path] = []

    def timed(name: str, func, *args):
        start = time.perf_counter()
        result = func(*args)
        timings[name] = time.perf_counter() - start
        return result

    # the figures are drawn in a side process (matplotlib imported there) while the tables are
    # computed here: the two halves take about as long
    with SideProcess((*FIGURE_MODULES, "sim.studies.paper.figures")) as figures:
        start = time.perf_counter()
        drawn = figures.submit(_write_figures, out)
        rows1 = timed("table1", table1)
        files.append(write_table1(out / "table1.csv", rows1))
        rows_orders = timed("orders", orders_table)
        files.append(write_orders(out / "orders.csv", rows_orders))
        rows_high = timed("high_order", high_order_table)
        files.append(
            write_csv(
                out / "high_order.csv",
                list(rows_high[0].__dataclass_fields__),
                [list(vars(r).values()) for r in rows_high],
            )
        )
        breaks = timed("breakpoints", breakpoints)
        stats = timed("step_stats", step_stats)
        files.extend(drawn.result())
        timings["figures"] = time.perf_counter() - start  # beside the rest: until the last was drawn
    report = out / "REPORT.md"
    with atomic_write(report) as fh:
        fh.write(render_report(rows1, rows_orders, rows_high, breaks, stats))
    files.append(report)
    return PaperOutput(tuple(files), timings)
