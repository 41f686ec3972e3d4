"""``pitl identify`` through the console script: a flown log, CSV files, bad input -> one line, exit 2.

Truth: the pilot that flew the log (its spec), and CSV records written here in closed form
(the periodic steady-state response of a transfer function evaluated by python-control).
"""

from __future__ import annotations

import json

import control
import numpy as np
import pytest

PILOT = control.tf([0.02 * 0.5, 0.02], [0.1, 1.0])  # PD-1O-TD: Kp 0.02, Tp 0.5, T1 0.1
TAU = 0.3
HARMONICS = np.array([2, 3, 5, 8, 13, 21, 34, 55])  # of 2π/40 s


def write_csv(path, duration=80.0, nan_at=None, forcing_scale=1.0):
    """t, e, u, f at 100 Hz: u the periodic response of PILOT·e^{-sτ} to the sum of sines e = f."""
    t = np.arange(round(duration * 100)) / 100
    w = 2 * np.pi / 40 * HARMONICS
    phases = np.random.default_rng(1).uniform(0, 2 * np.pi, w.size)
    g = np.array([complex(PILOT(1j * x)) for x in w]) * np.exp(-1j * w * TAU)
    e = np.sum(np.sin(np.outer(t, w) + phases), axis=1)
    u = np.sum(np.abs(g) * np.sin(np.outer(t, w) + phases + np.angle(g)), axis=1)
    f = forcing_scale * e
    table = np.column_stack([t, e, u, f])
    if nan_at is not None:
        table[nan_at, 1] = np.nan
    np.savetxt(path, table, delimiter=",", header="t,e,u,f", comments="", fmt="%.15g")
    return w


CSV_FLAGS = ["--time", "t", "--error", "e", "--output", "u"]


def test_a_csv_is_identified_with_lines_from_its_forcing_column(pitl_main, tmp_path):
    path = tmp_path / "run.csv"
    w = write_csv(path)
    proc = pitl_main(
        "identify",
        path,
        *CSV_FLAGS,
        "--forcing",
        "f",
        "--model",
        "PD-1O-TD",
        "--json",
        "--out",
        tmp_path / "plots",
    )
    assert proc.returncode == 0, proc.stderr
    r = json.loads(proc.stdout)
    assert r["frequencies_rad_s"] == pytest.approx(list(w), rel=1e-9)
    assert r["params"]["Kp"] == pytest.approx(0.02, rel=1e-4)
    assert r["params"]["tau"] == pytest.approx(TAU, abs=1e-4)
    assert r["vaf_pct"] > 99.9 and len(r["describing_function"]) == len(r["coherence"]) == 8
    assert sorted(p.name for p in (tmp_path / "plots").iterdir()) == [
        "run_identify_bode.png",
        "run_identify_time.png",
    ]
    assert r["stored"] == []  # nothing is written beside a CSV file


def test_a_csv_with_given_frequencies_and_a_fixed_parameter(pitl_main, tmp_path):
    path = tmp_path / "run.csv"
    w = write_csv(path)
    freqs = ",".join(f"{x:.12g}" for x in w)
    proc = pitl_main(
        "identify",
        path,
        *CSV_FLAGS,
        "--frequencies",
        freqs,
        "--model",
        "PD-1O-TD",
        "--fix",
        "T1=0.1",
        "--no-plots",
    )
    assert proc.returncode == 0, proc.stderr
    assert "Kp" in proc.stdout and "fixed" in proc.stdout  # T1 is shown as fixed
    assert "VAF" in proc.stdout


@pytest.mark.parametrize(
    ("case", "extra", "expected"),
    [
        ("no forcing lines", ["--forcing", "zero", "--model", "P-TD"], "no forcing lines"),
        (
            "non-periodic window",
            ["--forcing", "f", "--window", "0:33.3", "--model", "P-TD"],
            "non-periodic window",
        ),
        ("missing column", ["--forcing", "nope", "--model", "P-TD"], "no column 'nope'"),
        (
            "too few lines",
            ["--frequencies", "0.314159265359,0.471238898038", "--model", "PD-1O-TD"],
            "forcing lines",
        ),
        ("unknown model", ["--forcing", "f", "--model", "PID"], "argument --model: invalid choice: 'PID'"),
        (
            "bad --fix",
            ["--forcing", "f", "--model", "P-TD", "--fix", "tau"],
            "argument --fix: override 'tau'",
        ),
    ],
)
def test_bad_input_is_one_line_and_exit_2(pitl_main, tmp_path, case, extra, expected):
    path = tmp_path / "run.csv"
    write_csv(path)
    if case == "no forcing lines":
        text = path.read_text().splitlines()
        rows = [text[0] + ",zero"] + [line + ",0" for line in text[1:]]
        path.write_text("\n".join(rows) + "\n")
    proc = pitl_main("identify", path, *CSV_FLAGS, *extra, "--no-plots")
    assert proc.returncode == 2, (proc.returncode, proc.stderr)
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("pitl: error:"), proc.stderr
    assert expected in lines[0]


@pytest.mark.parametrize(
    "extra, expected",
    [
        (["--model", "PID"], "argument --model: invalid choice: 'PID'"),
        (["--model", "P-TD+nm"], "argument --model: invalid choice: 'P-TD+nm'"),
        (["--fix", "Tf"], "argument --fix: override 'Tf' must look like key=value"),
    ],
)
def test_model_and_fix_are_checked_before_the_inputs_are_read(pitl_main, tmp_path, extra, expected):
    proc = pitl_main("identify", tmp_path / "missing.csv", *extra, "--no-plots")
    assert proc.returncode == 2 and proc.stdout == ""
    assert proc.stderr.count("\n") == 1 and expected in proc.stderr, proc.stderr
    assert "missing.csv" not in proc.stderr


def test_nan_in_a_column_is_refused(pitl_main, tmp_path):
    path = tmp_path / "run.csv"
    write_csv(path, nan_at=123)
    proc = pitl_main("identify", path, *CSV_FLAGS, "--forcing", "f", "--model", "P-TD", "--no-plots")
    assert proc.returncode == 2
    assert proc.stderr.count("\n") == 1 and "NaN" in proc.stderr and "row 123" in proc.stderr


@pytest.mark.jsbsim
def test_pitl_run_then_identify_gives_back_the_pilot(pitl_main, tmp_path):
    run = pitl_main("run", "pitch_sum_of_sines", "--out", tmp_path)
    assert run.returncode == 0, run.stderr
    (log,) = tmp_path.glob("*.mcap")
    proc = pitl_main("identify", log, "--json", "--no-plots")
    assert proc.returncode == 0, proc.stderr
    r = json.loads(proc.stdout)
    flown = r["truth"]
    assert r["model"] == flown["kind"] == "P-TD"
    assert r["params"]["Kp"] == pytest.approx(flown["params"]["Kp"], rel=0.02)
    assert r["params"]["tau"] == pytest.approx(flown["delay"]["tau"], abs=0.005)
    stored = log.with_name(log.name.removesuffix(".mcap") + ".identify.json")
    assert r["stored"] == [str(stored)] and json.loads(stored.read_text())["params"] == r["params"]
    # pitl review shows the stored result beside the run: its table and |H|, ∠H at the lines
    rrd = tmp_path / "review.rrd"
    review = pitl_main("review", log, "-o", rrd)
    assert review.returncode == 0, review.stderr
    from rerun.chunk import RrdReader

    reader = RrdReader(str(rrd))
    chunks = [c for rec in reader.recordings() for c in reader.stream(store=rec).to_chunks()]
    base = f"/run/{log.name.removesuffix('.mcap')}/identification"
    by_entity = {c.entity_path: c for c in chunks}
    assert {base, f"{base}/gain_db", f"{base}/phase_deg"} <= set(by_entity)
    gain = [c for c in chunks if c.entity_path == f"{base}/gain_db" and not c.is_static]
    assert sum(c.num_rows for c in gain) == len(r["frequencies_rad_s"])
    text = str(by_entity[base].to_record_batch().to_pydict())
    assert f"{r['params']['tau']:.6g}" in text and r["model"] in text
