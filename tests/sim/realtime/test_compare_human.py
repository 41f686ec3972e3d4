"""``pitl run --compare human:LOG,...``: a person's run beside the model pilots of the same scenario."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from replay_helpers import write_replay

from sim.logs.run_log import load_run


@pytest.mark.jsbsim
def test_compare_puts_a_human_run_beside_the_models(tmp_path: Path, pitl) -> None:
    csv = write_replay(tmp_path)
    res = pitl(
        "fly", "pitch_sum_of_sines", "--input", f"replay:{csv}", "--duration", "1", "--no-realtime",
        "--out", tmp_path / "me", "--json",
    )  # fmt: skip
    assert res.returncode == 0, res.stderr
    human = json.loads(res.stdout)["log"]
    res = pitl(
        "run", "pitch_sum_of_sines", "--duration", "1", "--compare", f"human:{human},pade:2",
        "--out", tmp_path / "cmp", "--json",
    )  # fmt: skip
    assert res.returncode == 0, res.stderr
    data = json.loads(res.stdout)
    rows = {r["delay"]: r for r in data["runs"]}
    assert set(rows) == {"pade:2", "human:pitch_sum_of_sines_c172p_human"}
    row = rows["human:pitch_sum_of_sines_c172p_human"]
    me = load_run(human).signals
    exact = load_run(tmp_path / "cmp" / "pitch_sum_of_sines_c172p_exact.mcap").signals
    dtheta = me["theta"] - exact["theta"]
    assert row["deviation"]["max_abs_dtheta_deg"] == pytest.approx(np.abs(dtheta).max(), rel=1e-12)
    assert row["deviation"]["rms_dtheta_deg"] == pytest.approx(np.sqrt(np.mean(dtheta**2)), rel=1e-12)
    assert row["deviation"]["max_abs_dtheta_deg"] > 10 * rows["pade:2"]["deviation"]["max_abs_dtheta_deg"]
    assert Path(data["plot"]).stat().st_size > 10_000

    res = pitl("run", "pitch_step", "--duration", "1", "--compare", f"human:{human}", "--out", tmp_path)
    assert res.returncode == 2 and "'task'" in res.stderr and len(res.stderr.strip().splitlines()) == 1
