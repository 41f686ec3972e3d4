"""sim.studies.paper: Table 1 against the printed paper, orders, the high-order study, figures."""

from __future__ import annotations

import csv
import math

import numpy as np
import pytest

from pilots import PadeApproximant
from sim.studies.paper.figures import PD_1O_TD, TEST_INPUTS, fig_nyquist, simulate
from sim.studies.paper.highorder import compare_order, matched_relative_error, mpmath_poles
from sim.studies.paper.report import step_stats
from sim.studies.paper.tables import (
    PAPER_TABLE1,
    at_printed_precision,
    orders_table,
    relative_difference,
    table1,
    write_table1,
)


@pytest.fixture(scope="module")
def table1_csv(tmp_path_factory):
    path = tmp_path_factory.mktemp("t1") / "table1.csv"
    write_table1(path, table1())
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


def test_table1_csv_columns(table1_csv):
    assert list(table1_csv[0]) == ["n", "dP", "dQ", "dP_abs", "dQ_abs", "mme"]
    assert [int(r["n"]) for r in table1_csv] == [1, 2, 3, 4, 5, 6]


def test_table1_matches_paper_at_printed_precision(table1_csv):
    exact, misses = 0, []
    for row in table1_csv:
        for column, printed in zip(("dP", "dQ"), PAPER_TABLE1[int(row["n"])], strict=True):
            value = float(row[column])
            if at_printed_precision(value, printed) == at_printed_precision(float(printed), printed):
                exact += 1
            else:
                misses.append((row["n"], column, relative_difference(value, printed)))
    assert exact >= 11
    assert all(diff < 1e-3 for _, _, diff in misses)
    assert [(n, c) for n, c, _ in misses] == [("5", "dQ")]  # 3.1679e-5 printed 3.1697e-5


def test_table1_abs_and_mme_dominate_signed(table1_csv):
    for row in table1_csv:
        dP, dQ, mme = float(row["dP"]), float(row["dQ"]), float(row["mme"])
        assert float(row["dP_abs"]) >= dP - 1e-12 and float(row["dQ_abs"]) >= dQ - 1e-12
        assert mme >= max(float(row["dP_abs"]), float(row["dQ_abs"])) - 1e-12
    assert float(table1_csv[4]["mme"]) == pytest.approx(0.0063742, rel=1e-4)


def test_printed_precision_formatting():
    assert at_printed_precision(3.167919e-5, "3.1697e-5") == "3.1679e-5"
    assert at_printed_precision(0.0204368, "0.0204") == "0.0204"


def test_orders_table():
    rows = {r.delta: r for r in orders_table((0.02, 0.002))}
    assert (rows[0.02].signed, rows[0.02].abs, rows[0.02].mme) == (5, 5, 5)
    assert (rows[0.002].signed_paper_grid, rows[0.002].signed, rows[0.002].abs, rows[0.002].mme) == (
        5,
        5,
        6,
        6,
    )
    assert rows[0.002].bound == 8495
    for r in rows.values():
        assert r.bound >= r.mme


def test_high_order_low_n_agrees():
    row = compare_order(10)
    assert row.control_status == "ok"
    assert row.control_pole_error < 1e-9 and row.control_rhp_poles == 0
    assert row.control_step_error < 1e-6 and row.control_freq_error < 1e-12
    assert row.pitl_norm <= 1 + 1e-12 and row.pitl_spectral_radius < 1


def test_high_order_failures_are_reported_not_raised():
    row = compare_order(20)
    assert "c2d" in row.control_status and math.isnan(row.control_step_error)
    assert row.control_freq_error < 1e-11  # the frequency response hides the failure
    assert row.control_pole_error > 1e-9  # the coefficient route has lost digits
    row = compare_order(200)
    assert row.control_status.startswith("pade:") and row.control_rhp_poles == -1
    assert row.pitl_max_real < 0 and row.pitl_norm <= 1 + 1e-12


def test_pitl_poles_against_mpmath():
    assert matched_relative_error(PadeApproximant(0.5, 20).poles, mpmath_poles(20)) < 1e-14


def test_step_response_closed_form():
    t, y = simulate("PD-1O-TD", PD_1O_TD, "exact", TEST_INPUTS["step"])
    after = t >= 0.5
    s = t[after] - 0.5
    expected = 10 * (1 + (1.0 - 0.4) / 0.4 * np.exp(-s / 0.4))  # Kp(1 + (Tp-T1)/T1 e^{-t/T1})
    np.testing.assert_allclose(y[after], expected, rtol=1e-9)
    assert np.all(y[~after] == 0)


def test_ramp_response_closed_form_foh():
    t, y = simulate("PD-1O-TD", PD_1O_TD, "exact", TEST_INPUTS["ramp"])
    s = np.maximum(t - 0.5, 0.0)
    expected = 10 * (s + (1.0 - 0.4) * (1 - np.exp(-s / 0.4)))
    np.testing.assert_allclose(y, expected, atol=1e-9)


def test_figure6_numbers():
    stats = {s.delay: s for s in step_stats()}
    assert stats["exact"].peak_after_tau == pytest.approx(25.0)
    for n in (1, 4, 7):
        s = stats[f"pade:{n}"]
        assert s.initial == pytest.approx(25.0 * (-1) ** n)  # feedthrough (-1)^n · Kp·Tp/T1
        assert s.sign_changes == n
    assert stats["pade:1"].peak_after_tau == pytest.approx(15.44, abs=0.01)
    assert stats["pade:7"].peak_after_tau == pytest.approx(22.37, abs=0.01)


def test_figure_writes_png(tmp_path):
    path = fig_nyquist(tmp_path / "n.png")
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and path.stat().st_size > 20_000
