"""``pitl paper``: every table, figure and REPORT.md of the seed paper, and an unwritable folder.

Truth used: the paper's Table 1 orders for δ = 0.002 (signed 5, mme 6) and its reported
numbers (11 of 12 orders, 3.1697e-5).
"""

from __future__ import annotations

import csv
import json
import time

import pytest


def test_paper_unwritable_dir_one_line_exit_2(pitl_main, tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("not a directory")
    proc = pitl_main("paper", "--out", blocker / "out")
    assert proc.returncode == 2 and proc.stdout == ""
    assert proc.stderr.startswith(f"pitl: error: --out {str(blocker / 'out')!r} ")
    assert proc.stderr.count("\n") == 1 and "(Not a directory)" in proc.stderr
    assert not (tmp_path / "out").exists() and blocker.read_text() == "not a directory"


@pytest.mark.slow
def test_paper_writes_everything_fast(pitl_main, tmp_path):
    start = time.perf_counter()
    res = pitl_main("paper", "--out", tmp_path / "paper", "--json")
    elapsed = time.perf_counter() - start
    assert res.returncode == 0, res.stderr
    data = json.loads(res.stdout)
    out = tmp_path / "paper"
    names = {p.name for p in out.iterdir()}
    expected = {"table1.csv", "orders.csv", "high_order.csv", "REPORT.md"} | {
        f"fig{i:02d}" for i in range(6, 16)
    }
    for name in expected:
        assert any(n.startswith(name) for n in names), name
    assert len([n for n in names if n.endswith(".png")]) == 10
    assert len(data["files"]) == 14
    assert elapsed < 60
    with open(out / "orders.csv", newline="") as fh:
        rows = {float(r["delta"]): r for r in csv.DictReader(fh)}
    assert rows[0.002]["signed"] == "5" and rows[0.002]["mme"] == "6"
    report = (out / "REPORT.md").read_text(encoding="utf-8")
    assert "**11 of 12**" in report and "3.1697e-5" in report and "3.16792e-05" in report
    assert "δ = 0.002" in report and "0.02" in report
