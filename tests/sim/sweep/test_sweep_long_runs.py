"""Local workers with long runs: a Padé task carries its baseline's time, θ and δe (~350 kB
for 120 s at 120 Hz), more than a pipe holds, while the worker is sending its rows."""

import math

import pytest

pytestmark = pytest.mark.jsbsim


def test_a_sweep_of_long_runs_on_local_workers_completes(pitl, tmp_path, summary_rows):
    """The client must not block sending a batch to a worker that is blocked sending it rows
    (this sweep deadlocked both when the worker read its next batch only between batches)."""
    res = pitl(
        "sweep", "pitch_step", "--orders", "1-8", "--taus", "0.2,0.3", "--duration", "120",
        "--workers", "2", "--no-predict", "--out", tmp_path / "sw", timeout=240,
    )  # fmt: skip
    assert res.returncode == 0, res.stderr
    rows = summary_rows(tmp_path / "sw")
    assert len(rows) == 18 and {r["status"] for r in rows} == {"completed"}
    deviations = [float(r["max_abs_dtheta_deg"]) for r in rows if r["order"]]
    assert len(deviations) == 16 and all(0 < d < math.inf for d in deviations), deviations
