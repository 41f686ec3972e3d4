"""What ``heatmap.png``, ``deviation.png`` and ``min_order.csv`` show, read off the drawn figure.

The figure is taken as ``save_figure`` gets it and its data checked against the rows written
here: which cell holds which deviation (and which are blank), the tick labels, the titles and
the note on grid points left out, the legend or the colour bar by τ. Nothing flies.
"""

from __future__ import annotations

import csv
import itertools

import numpy as np
import pytest
from matplotlib.collections import LineCollection

import sim.figures
from sim.sweep import plots
from sim.sweep.plots import MAX_LEGEND, MAX_PANELS, plot_deviation, plot_heatmap, write_min_order
from sim.sweep.summary import BASE_COLUMNS, TAIL_COLUMNS


def row(order, tau, dev, status="completed", **grid):
    r = dict.fromkeys(BASE_COLUMNS, "")
    r.update(grid)
    r.update(dict.fromkeys(TAIL_COLUMNS, ""))
    r.update(
        run_id=f"p{order}_{tau}_{grid}", delay=f"pade:{order}" if order else "exact", order=str(order or "")
    )
    r.update(tau=str(tau), status=status, max_abs_dtheta_deg="" if dev is None else repr(dev))
    return r


@pytest.fixture
def drawn(monkeypatch, tmp_path):
    """drawn(plot, rows) -> the Figure the plot saved (and the path it gave)."""
    saved = []
    monkeypatch.setattr(sim.figures, "save_figure", lambda fig, path: saved.append((fig, path)))

    def draw(plot, rows):
        plot(rows, tmp_path / "f.png")
        ((fig, path),) = saved
        saved.clear()
        assert path == tmp_path / "f.png"
        return fig

    return draw


def test_the_heatmap_cells_are_the_deviations_with_failed_and_zero_runs_blank(drawn):
    rows = [row(None, 0.3, None), row(None, 0.1, None)]  # the exact baselines are not drawn
    rows += [row(1, 0.1, 0.4), row(2, 0.1, 0.05), row(4, 0.1, 0.001)]
    rows += [row(1, 0.3, 2.0), row(2, 0.3, 0.5, status="diverged"), row(4, 0.3, 0.0)]
    fig = drawn(plot_heatmap, rows)
    ax, bar = fig.axes  # one panel and its colour bar
    (image,) = ax.images
    grid = np.ma.filled(image.get_array(), np.nan)  # lines: orders 1, 2, 4; columns: τ 0.1, 0.3
    np.testing.assert_array_equal(grid, [[0.4, 2.0], [0.05, np.nan], [0.001, np.nan]])
    assert image.origin == "lower"
    assert (image.norm.vmin, image.norm.vmax) == (0.001, 2.0)
    assert bar.get_ylabel() == "max |Δθ| from exact (deg)" and image.colorbar.ax is bar
    assert [t.get_text() for t in ax.get_xticklabels()] == ["0.1", "0.3"]
    assert [t.get_text() for t in ax.get_yticklabels()] == ["1", "2", "4"]
    assert list(ax.get_xticks()) == [0, 1] and list(ax.get_yticks()) == [0, 1, 2]
    assert (ax.get_xlabel(), ax.get_ylabel(), ax.get_title()) == (
        "pilot delay τ (s)",
        "Padé order",
        "all runs",
    )


def test_a_heatmap_of_one_deviation_spans_a_decade_and_one_of_none_has_no_colours(drawn):
    fig = drawn(plot_heatmap, [row(3, 0.2, 0.02)])
    (image,) = fig.axes[0].images
    assert (image.norm.vmin, image.norm.vmax) == (0.02, pytest.approx(0.2))
    fig = drawn(plot_heatmap, [row(3, 0.2, 0.5, status="crashed"), row(4, 0.2, 0.0)])
    assert len(fig.axes) == 1 and not fig.axes[0].images  # nothing to colour: no image, no bar


def test_many_orders_get_at_most_eight_ticks():
    # 20 values: every ceil(20 / 8) = 3rd, from the first
    picked, labels = plots._ticks([float(o) for o in range(1, 21)])
    assert picked == [0, 3, 6, 9, 12, 15, 18] and labels == ["1", "4", "7", "10", "13", "16", "19"]
    assert plots._ticks([0.1, 0.25]) == ([0, 1], ["0.1", "0.25"])
    assert plots._ticks([float(o) for o in range(1, 9)])[0] == list(range(8))  # 8: every one
    assert plots._ticks([float(o) for o in range(1, 10)])[0] == [0, 2, 4, 6, 8]  # 9: every 2nd


def test_grid_points_are_panels_titled_by_their_values_and_the_rest_are_noted(drawn):
    rows = [row(1, 0.3, 0.1 * (k + 1), Kp=str(k)) for k in range(MAX_PANELS + 2)]
    fig = drawn(plot_heatmap, rows)
    panels = [ax for ax in fig.axes if ax.get_title()]
    assert len(panels) == MAX_PANELS == 12
    assert panels[0].get_title() == f"Kp=0 (grid point 1 of {MAX_PANELS + 2})"
    assert panels[-1].get_title() == f"Kp={MAX_PANELS - 1} (grid point {MAX_PANELS} of {MAX_PANELS + 2})"
    fig = drawn(plot_deviation, rows)
    assert [ax.get_title() for ax in fig.axes][:2] == [
        f"Kp={k} (grid point {k + 1} of {MAX_PANELS + 2})" for k in (0, 1)
    ]
    fig = drawn(plot_deviation, rows[:MAX_PANELS])  # all drawn: no note
    assert [ax.get_title() for ax in fig.axes] == [f"Kp={k}" for k in range(MAX_PANELS)]
    assert fig.get_size_inches() == pytest.approx((7.0, 4.5 * MAX_PANELS))


def test_deviation_lines_by_tau_with_a_legend(drawn):
    rows = [row(None, 0.2, None), row(1, 0.2, 0.3), row(2, 0.2, 0.02), row(3, 0.2, 0.0), row(4, 0.2, 1e-4)]
    rows += [row(1, 0.1, 0.05), row(2, 0.1, 0.5, status="diverged"), row(3, 0.1, 0.001)]
    rows += [row(1, 0.4, 0.0)]  # no positive deviation: no line
    fig = drawn(plot_deviation, rows)
    (ax,) = fig.axes
    lines = {line.get_label(): line.get_xydata().tolist() for line in ax.get_lines()}
    assert lines == {"τ = 0.1 s": [[1, 0.05], [3, 0.001]], "τ = 0.2 s": [[1, 0.3], [2, 0.02], [4, 1e-4]]}
    assert [t.get_text() for t in ax.get_legend().get_texts()] == ["τ = 0.1 s", "τ = 0.2 s"]
    assert ax.get_yscale() == "log"
    assert (ax.get_xlabel(), ax.get_ylabel()) == ("Padé order", "max |Δθ| from exact (deg)")


def test_more_than_ten_taus_are_one_collection_coloured_by_tau(drawn):
    taus = [round(0.05 * (k + 1), 2) for k in range(MAX_LEGEND + 1)]
    rows = [row(o, tau, 0.1 / o * (1 + tau)) for tau in taus for o in (1, 2, 3)]
    fig = drawn(plot_deviation, rows)
    ax, bar = fig.axes
    (collection,) = [c for c in ax.collections if isinstance(c, LineCollection)]
    assert collection.get_array().tolist() == taus
    assert (collection.norm.vmin, collection.norm.vmax) == (taus[0], taus[-1])
    np.testing.assert_allclose(collection.get_segments()[0], [[o, 0.1 / o * 1.05] for o in (1, 2, 3)])
    assert ax.get_legend() is None and ax.get_yscale() == "log" and bar.get_ylabel() == "pilot delay τ (s)"
    assert collection.colorbar.ax is bar
    low, high = ax.get_xlim()
    assert low <= 1 and high >= 3  # autoscaled to the lines
    ten = drawn(plot_deviation, [r for r in rows if float(r["tau"]) in taus[:MAX_LEGEND]])
    assert len(ten.axes) == 1 and len(ten.axes[0].get_legend().get_texts()) == MAX_LEGEND


def test_min_order_csv_is_the_table(tmp_path):
    rows = [row(1, 0.1, 0.4), row(2, 0.1, 0.05), row(1, 0.3, 0.03)]
    table = write_min_order(rows, tmp_path / "min_order.csv", [0.1, 0.01])
    with open(tmp_path / "min_order.csv", newline="") as f:
        got = list(csv.DictReader(f))
    assert [(r["tau"], r["tolerance_deg"], r["min_order"]) for r in got] == [
        ("0.1", "0.1", "2"),
        ("0.1", "0.01", ""),
        ("0.3", "0.1", "1"),
        ("0.3", "0.01", ""),
    ]
    assert len(table) == 4
    write_min_order([], tmp_path / "empty.csv", [0.1])
    assert (tmp_path / "empty.csv").read_text().splitlines() == ["tau,tolerance_deg,min_order"]


def test_min_order_cells_are_given_to_predict_with_their_tolerance(tmp_path):
    rows = [row(1, 0.1, 0.4), row(2, 0.1, 0.05), row(1, 0.3, 0.03), row(None, 0.3, None)]
    seen = []

    def predict(cell, tol):
        seen.append((sorted(r["run_id"] for r in cell), tol))
        return {"predicted": len(cell) * 10 + tol}

    table = plots.min_order_table(rows, [0.1, 0.5], predict)
    assert seen == [
        (["p1_0.1_{}", "p2_0.1_{}"], 0.1),
        (["p1_0.1_{}", "p2_0.1_{}"], 0.5),
        (["p1_0.3_{}"], 0.1),
        (["p1_0.3_{}"], 0.5),
    ]
    assert [r["predicted"] for r in table] == [20.1, 20.5, 10.1, 10.5]


def test_titles_name_every_grid_key(drawn):
    fig = drawn(plot_heatmap, [row(1, 0.3, 0.1, Kp="0.04", speed="70")])
    assert fig.axes[0].get_title() == "Kp=0.04, speed=70"


def test_a_completed_run_without_a_number_for_its_deviation_is_a_blank_cell(drawn):
    # a completed Padé run whose baseline failed has no deviation; a damaged row has text
    rows = [row(1, 0.3, 0.2), row(2, 0.3, None), {**row(3, 0.3, None), "max_abs_dtheta_deg": "n/a"}]
    fig = drawn(plot_heatmap, rows)
    grid = np.ma.filled(fig.axes[0].images[0].get_array(), np.nan)
    np.testing.assert_array_equal(grid, [[0.2], [np.nan], [np.nan]])
    fig = drawn(plot_deviation, rows)
    assert [line.get_xydata().tolist() for line in fig.axes[0].get_lines()] == [[[1, 0.2]]]


def test_a_panel_with_nothing_to_draw_has_no_legend(drawn):
    fig = drawn(plot_deviation, [row(1, 0.3, 0.0), row(2, 0.3, 0.5, status="diverged")])
    assert fig.axes[0].get_legend() is None and not fig.axes[0].get_lines()


def test_min_order_csv_has_the_grid_keys_and_the_predicted_columns(tmp_path):
    rows = [row(1, 0.3, 0.03, Kp="0.04")]
    write_min_order(rows, tmp_path / "m.csv", [0.1], lambda cell, tol: {"predicted_order": 7})
    with open(tmp_path / "m.csv", newline="") as f:
        assert list(csv.DictReader(f)) == [
            {"Kp": "0.04", "tau": "0.3", "tolerance_deg": "0.1", "min_order": "1", "predicted_order": "7"}
        ]


def inches(fig, ax):
    """(left, right, bottom, top) of ``ax`` in inches from the figure's lower left corner."""
    width, height = fig.get_size_inches()
    box = ax.get_position()
    return box.x0 * width, box.x1 * width, box.y0 * height, box.y1 * height


@pytest.mark.parametrize("plot", [plot_heatmap, plot_deviation])
@pytest.mark.parametrize("n", [1, 2, 5])
def test_panels_sit_at_the_documented_margins_in_inches(drawn, plot, n):
    # MARGINS_IN: 0.9 in left, 0.25 in right, 0.45 in top, 0.6 in bottom, 1.1 in between panels,
    # in a figure 7 in wide and 4.5 in a panel high; a heatmap's colour bar is inside the right margin
    assert plots.MARGINS_IN == {"left": 0.9, "right": 0.25, "top": 0.45, "bottom": 0.6, "gap": 1.1}
    fig = drawn(plot, [row(1, 0.3, 0.1 * (k + 1), Kp=str(k)) for k in range(n)])
    assert tuple(fig.get_size_inches()) == pytest.approx((7.0, 4.5 * n))
    panels = [ax for ax in fig.axes if ax.get_label() != "<colorbar>"]
    bars = [ax for ax in fig.axes if ax.get_label() == "<colorbar>"]
    assert len(panels) == n and len(bars) == (n if plot is plot_heatmap else 0)
    edges = [inches(fig, ax) for ax in panels]
    assert all(left == pytest.approx(0.9) for left, _, _, _ in edges)
    right = max(inches(fig, ax)[1] for ax in fig.axes)
    assert right == pytest.approx(7.0 - 0.25)
    assert edges[0][3] == pytest.approx(4.5 * n - 0.45) and edges[-1][2] == pytest.approx(0.6)
    for upper, lower in itertools.pairwise(edges):
        assert upper[2] - lower[3] == pytest.approx(1.1)  # the gap between panels
    height = (4.5 * n - 0.45 - 0.6 - 1.1 * (n - 1)) / n  # what the margins and gaps leave
    assert all(top - bottom == pytest.approx(height) for _, _, bottom, top in edges)
    for bar, panel in zip(bars, edges if bars else [], strict=True):  # each bar beside its panel, as high
        left, _, bottom, top = inches(fig, bar)
        assert left > panel[1] and (bottom, top) == pytest.approx(panel[2:])


def test_the_images_are_100_dpi_7_inches_wide_and_4_5_a_panel_high(tmp_path):
    # read the PNG's own header (IHDR: width and height, big-endian, after the 8-byte signature)
    rows = [row(1, 0.3, 0.1, Kp="1"), row(1, 0.3, 0.2, Kp="2")]
    for plot in (plot_heatmap, plot_deviation):
        path = tmp_path / f"{plot.__name__}.png"
        plot(rows, path)
        header = path.read_bytes()[:24]
        assert header[:8] == b"\x89PNG\r\n\x1a\n" and header[12:16] == b"IHDR"
        assert (int.from_bytes(header[16:20], "big"), int.from_bytes(header[20:24], "big")) == (700, 900)


def test_the_heatmap_fills_its_panel_and_floors_its_colours_at_1e_12_deg(drawn):
    fig = drawn(plot_heatmap, [row(1, 0.1, 1e-15), row(2, 0.1, 0.5), row(1, 0.2, 0.01), row(2, 0.2, 0.02)])
    ax = fig.axes[0]
    (image,) = ax.images
    assert ax.get_aspect() == "auto"  # cells stretched to the panel, not square
    assert image.get_cmap().name == "viridis"
    assert (image.norm.vmin, image.norm.vmax) == (1e-12, 0.5)  # a deviation below 1e-12 deg: the floor
    assert np.ma.filled(image.get_array(), np.nan)[0, 0] == 1e-15  # drawn, at the floor's colour


def test_the_deviation_plot_styles(drawn):
    fig = drawn(plot_deviation, [row(1, 0.1, 0.05), row(2, 0.1, 0.001)])
    (ax,) = fig.axes
    (line,) = ax.get_lines()
    assert line.get_marker() == "o"
    assert [t.get_fontsize() for t in ax.get_legend().get_texts()] == [8.0]
    ticks = [*ax.xaxis.get_major_ticks(), *ax.yaxis.get_major_ticks(), *ax.yaxis.get_minor_ticks()]
    assert ax.yaxis.get_minor_ticks()  # the log axis has minor ticks: their grid lines are drawn too
    assert all(t.gridline.get_visible() and t.gridline.get_alpha() == 0.3 for t in ticks)
    taus = [round(0.05 * (k + 1), 2) for k in range(MAX_LEGEND + 1)]
    fig = drawn(plot_deviation, [row(o, tau, 0.1 / o) for tau in taus for o in (1, 2)])
    ax = fig.axes[0]
    (collection,) = [c for c in ax.collections if isinstance(c, LineCollection)]
    assert collection.get_linewidths().tolist() == [0.8]
    assert collection.get_cmap().name == "viridis"
    minor = ax.yaxis.get_minor_ticks()
    assert minor and all(t.gridline.get_visible() and t.gridline.get_alpha() == 0.3 for t in minor)
