"""`pitl review SWEEPDIR`: overview on non-time axes, every run thinned, full rate for chosen runs.

A real sweep (JSBSim, local worker processes) reviewed by the `pitl` console script; the
.rrd is read back with rerun.chunk.RrdReader.
"""

from __future__ import annotations

import math
import os

import numpy as np
import pytest

from sim.logs.run_log import load_run
from sim.sweep.grid import build_points
from sim.sweep.pool import LocalPool
from sim.sweep.runner import run_sweep

pytestmark = pytest.mark.jsbsim

os.environ.setdefault("RERUN_ANALYTICS", "0")
DURATION = 30.0


@pytest.fixture(scope="module")
def sweep(tmp_path_factory):
    out = tmp_path_factory.mktemp("sweep") / "sw"
    pool = LocalPool(2)
    try:
        rows = run_sweep(build_points("pitch_step", [1, 2], [0.2, 0.3], duration=DURATION), out, pool)
    finally:
        pool.close()
    assert len(rows) == 6 and all(r["status"] == "completed" for r in rows)
    return out, rows


def _chunks(path):
    from rerun.chunk import RrdReader

    reader = RrdReader(str(path))
    (recording,) = reader.recordings()
    return list(reader.stream(store=recording).to_chunks())


def _series(chunks, entity):
    """Index columns (ints; durations in ns) and flattened values of each temporal chunk of ``entity``."""
    import pyarrow as pa

    out = []
    for c in chunks:
        if c.entity_path != entity or c.is_static:
            continue
        batch = c.to_record_batch()
        cols = {}
        for name in batch.schema.names:
            column = batch.column(name)
            if pa.types.is_list(column.type):
                cols[name] = [np.asarray(v.values) for v in column]
            elif pa.types.is_duration(column.type) or pa.types.is_integer(column.type):
                cols[name] = column.cast(pa.int64()).to_numpy()
        out.append(cols)
    assert out, entity
    return out


@pytest.mark.slow
def test_sweep_review_opens_on_overview_and_stays_small(pitl, sweep, tmp_path):
    out, rows = sweep
    rrd = tmp_path / "sweep.rrd"
    res = pitl("review", out, "-o", rrd)
    assert res.returncode == 0, res.stderr
    chunks = _chunks(rrd)
    entities = {c.entity_path for c in chunks}
    # the overview: log10 max|Δθ| against the order, one series per τ, from summary.csv
    for tau in (0.2, 0.3):
        (batch,) = _series(chunks, f"/overview/all/by_order/tau_{str(tau).replace('.', '_')}")
        want = sorted(
            (int(r["order"]), math.log10(float(r["max_abs_dtheta_deg"])))
            for r in rows
            if r["order"] != "" and float(r["tau"]) == tau
        )
        assert list(batch["pade_order"]) == [o for o, _ in want]
        assert np.allclose([v[0] for v in batch["Scalars:scalars"]], [v for _, v in want], rtol=0, atol=1e-12)
    assert {"/overview/all/by_tau/order_1", "/overview/all/by_tau/order_2", "/overview/summary"} <= entities
    # every run's key signals at about 10 Hz
    base = next(r for r in rows if r["order"] == "" and float(r["tau"]) == 0.2)
    log = load_run(base["log"])
    (theta,) = _series(chunks, "/runs/all/tau_0_2/exact/theta")
    assert len(theta["sim_time"]) == math.ceil(log.signals["time"].size / 12)  # 120 Hz / 12
    assert np.array_equal(np.array([v[0] for v in theta["Scalars:scalars"]]), log.signals["theta"][::12])
    # up to 20 runs: all at full rate, one multi-component series per group
    (attitude,) = _series(chunks, "/run/all_tau_0_2_exact/attitude")
    assert len(attitude["sim_time"]) == log.signals["time"].size
    assert np.allclose(
        [v[0] for v in attitude["Scalars:scalars"]], log.signals["theta"], rtol=1e-6, atol=1e-9
    )
    assert sum(e.startswith("/run/") and e.endswith("/attitude") for e in entities) == 6
    mcap = sum(os.path.getsize(r["log"]) for r in rows)
    assert rrd.stat().st_size <= mcap, (rrd.stat().st_size, mcap)


@pytest.mark.slow
def test_sweep_review_select_picks_the_full_rate_runs(pitl, sweep, tmp_path):
    out, _ = sweep
    rrd = tmp_path / "sel.rrd"
    res = pitl("review", out, "--select", "order=2", "-o", rrd)
    assert res.returncode == 0, res.stderr
    entities = {c.entity_path for c in _chunks(rrd)}
    assert {e for e in entities if e.endswith("/attitude")} == {
        "/run/all_tau_0_2_pade_2/attitude",
        "/run/all_tau_0_3_pade_2/attitude",
    }
    assert sum(e.startswith("/runs/") and e.endswith("/theta") for e in entities) == 6  # still every run
    # runs picked by name get everything, their pilot states included
    assert "/run/all_tau_0_2_pade_2/pilot_state" in entities
    bad = pitl("review", out, "--select", "nosuch=1", "-o", tmp_path / "x.rrd")
    assert bad.returncode == 2 and "unknown key 'nosuch'" in bad.stderr, bad.stderr


@pytest.mark.slow
def test_a_sweep_of_short_runs_reviews_smaller_than_its_logs(pitl, tmp_path):
    """16 runs of 10 s (all at full rate): the fixed cost per run weighs more than for long
    runs, and the pilot states (Padé-7 has 8) were the largest group: 1.10x the logs with
    them. The automatic full-rate set leaves them out; the .rrd is smaller than the logs."""
    out = tmp_path / "sw"
    pool = LocalPool(2)
    try:
        rows = run_sweep(build_points("pitch_step", range(1, 8), [0.2, 0.3], duration=10.0), out, pool)
    finally:
        pool.close()
    assert len(rows) == 16 and all(r["status"] == "completed" for r in rows)
    rrd = tmp_path / "short.rrd"
    res = pitl("review", out, "-o", rrd)
    assert res.returncode == 0, res.stderr
    entities = {c.entity_path for c in _chunks(rrd)}
    assert sum(e.startswith("/run/") and e.endswith("/attitude") for e in entities) == 16
    assert not any(e.endswith("/pilot_state") for e in entities)
    mcap = sum(os.path.getsize(r["log"]) for r in rows)
    assert rrd.stat().st_size <= mcap, (rrd.stat().st_size, mcap)


def test_full_rate_for_all_of_a_small_sweep_only_and_select_on_summary_columns():
    from pilots.errors import ConfigError
    from sim.review.sweep import FULL_RATE_RUNS, chosen

    def rows(n):
        return [
            {"run_id": f"r{i}", "order": str(i % 4 or ""), "tau": "0.2", "status": "completed"}
            for i in range(n)
        ]

    assert chosen(rows(FULL_RATE_RUNS), []) == rows(FULL_RATE_RUNS)
    assert chosen(rows(FULL_RATE_RUNS + 1), []) == []
    picked = chosen(rows(40), [("order", ["2", "3"])])
    assert [r["run_id"] for r in picked] == [f"r{i}" for i in range(40) if i % 4 in (2, 3)]
    with pytest.raises(ConfigError, match="unknown key 'delay_order'"):
        chosen(rows(3), [("delay_order", ["2"])])
