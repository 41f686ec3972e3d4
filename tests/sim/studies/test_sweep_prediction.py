"""min_order.csv's predicted order (sim.studies.sweep_prediction) against the orders the sweep measured."""

import csv

import pytest

pytestmark = pytest.mark.jsbsim


def _cells(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def test_predicted_min_order_matches_the_measured_one(pitl, tmp_path):
    """The prediction (one exact baseline and one linearisation per cell, no Padé run) equals
    the smallest order the sweep's own Padé runs needed, wherever one of orders 1-8 sufficed;
    c172p at τ = 0.3 s needs more than 8 for 0.001° (docs/convergence.md), and so does the
    prediction."""
    out = tmp_path / "sw"
    res = pitl(
        "sweep", "pitch_step", "--orders", "1-8", "--taus", "0.2,0.3", "--duration", "8",
        "--workers", "2", "--out", out, "--predict",
    )  # fmt: skip
    assert res.returncode == 0, res.stderr
    cells = _cells(out / "min_order.csv")
    assert len(cells) == 6
    measured = [c for c in cells if c["min_order"]]
    assert len(measured) >= 3
    for c in measured:
        assert int(c["predicted_min_order"]) == int(c["min_order"]), c
        assert c["limiting_regime"] in ("fast", "slow", "floor")
        assert c["prediction_note"] == ""
    for c in cells:
        if not c["min_order"]:  # no order up to 8 was enough: the prediction says so too
            assert int(c["predicted_min_order"]) > 8, c


def test_no_predict_and_a_missing_baseline(pitl, tmp_path):
    """Without --predict (the default; --no-predict says so) the columns are left out; a cell
    whose baseline log is gone says why."""
    from sim.studies.sweep_prediction import SweepPredictor

    out = tmp_path / "sw"
    args = ("sweep", "pitch_step", "--orders", "1,2", "--taus", "0.3", "--duration", "2", "--workers", "1")
    res = pitl(*args, "--out", out, "--no-predict")
    assert res.returncode == 0, res.stderr
    assert list(_cells(out / "min_order.csv")[0]) == ["tau", "tolerance_deg", "min_order"]
    rows = list(csv.DictReader(open(out / "summary.csv", newline="")))
    pade = [r for r in rows if r["order"]]
    (out / "runs" / f"{pade[0]['baseline_id']}.mcap").unlink()
    cell = SweepPredictor(out / "runs")(pade, 0.01)
    assert cell["predicted_min_order"] == "" and cell["limiting_regime"] == ""
    assert pade[0]["baseline_id"] in cell["prediction_note"]
