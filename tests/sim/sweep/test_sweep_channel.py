"""``pitl sweep --channel NAME``: the orders and delays go to that channel's delay block only.

Checked against what the sweep did not compute itself: the delay tables and state columns of
the runs' own logs, a run of the scenario flown directly with the swept delay, and the
deviations recomputed here from two logs' columns.
"""

from __future__ import annotations

import csv
import math
import tomllib
from pathlib import Path

import numpy as np
import pytest

import scenarios
from pilots.delays import delay_samples
from pilots.errors import ConfigError
from sim.engine.run import run
from sim.engine.spec import RunSpec
from sim.logs.run_log import load_run
from sim.sweep.config import load_sweep_file
from sim.sweep.grid import build_points, channel_names
from sim.sweep.summary import BASE_COLUMNS, TAIL_COLUMNS, columns
from sim.sweep.worker import deviation_columns

TAU = 0.25
ORDERS = (1, 2)
DURATION = 3.0
SWEEP = ("sweep", "roll_step", "--channel", "roll", "--orders", "1,2", "--taus", str(TAU))
SWEEP_ARGS = (*SWEEP, "--duration", str(DURATION), "--workers", "2")


def rows_of(path: Path) -> tuple[list[str], list[dict[str, str]]]:
    with open(path, newline="") as f:
        reader = csv.DictReader(f)
        return list(reader.fieldnames or []), list(reader)


def states(signals, prefix: str) -> int:
    """How many ``<prefix>_state_<i>`` columns a log has (numbered from 0 without a gap)."""
    names = {n for n in signals if n.startswith(f"{prefix}_state_")}
    assert names == {f"{prefix}_state_{i}" for i in range(len(names))}
    return len(names)


@pytest.fixture(scope="module")
def roll_sweep(tmp_path_factory):
    """One roll-channel sweep of ``roll_step`` (3 runs), flown by the ``pitl`` console script."""
    from tests.conftest import run_pitl

    out = tmp_path_factory.mktemp("roll") / "sw"
    res = run_pitl(*SWEEP_ARGS, "--out", str(out))
    assert res.returncode == 0, res.stderr
    return out


# -- nothing flies --------------------------------------------------------------------------------
def test_the_channel_takes_the_delays_and_the_others_keep_the_scenarios():
    scenario = RunSpec.from_scenario("roll_step").config
    points = build_points("roll_step", [1, 3], [0.2], channel="roll", duration=2.0)
    assert [(p.order, p.channel) for p in points] == [(None, "roll"), (1, "roll"), (3, "roll")]
    for p in points:
        roll = p.spec.config["task"]["channels"]["roll"]["delay"]
        kind = "exact" if p.order is None else "pade"
        assert (roll["kind"], roll.get("order"), roll["tau"]) == (kind, p.order, 0.2)
        assert p.spec.config["pilot"]["delay"] == scenario["pilot"]["delay"]  # exact, 0.3 s
    # without --channel (or with the pitch channel) the [pilot] loop is swept, as it always was
    for channel in (None, "pitch"):
        default = build_points("roll_step", [1], [0.2], duration=2.0, channel=channel)
        for p in default:
            assert p.spec.config["pilot"]["delay"]["tau"] == 0.2
            assert p.spec.config["task"]["channels"] == scenario["task"]["channels"]
    old = [p.run_id for p in build_points("roll_step", [1], [0.2], duration=2.0)]
    assert old == [p.run_id for p in build_points("roll_step", [1], [0.2], duration=2.0, channel="pitch")]
    assert build_points("pitch_step", [1], [0.2])[0].channel is None


def test_the_glide_paths_outer_loop_is_a_channel_too():
    scenario = RunSpec.from_scenario("glide_path_c172p").config
    assert channel_names(scenario) == ["glide_path", "pitch"]
    (base, pade) = build_points("glide_path_c172p", [4], [0.35], channel="glide_path")
    outer = pade.spec.config["task"]["outer_pilot"]["delay"]
    assert (outer["kind"], outer["order"], outer["tau"]) == ("pade", 4, 0.35)
    assert base.spec.config["task"]["outer_pilot"]["delay"]["kind"] == "exact"
    assert pade.spec.config["pilot"]["delay"] == scenario["pilot"]["delay"]
    assert deviation_columns(pade.spec.config, "glide_path") == ("gs_dev_ft", "command")


def test_an_unknown_channel_names_the_scenarios_channels():
    with pytest.raises(ConfigError) as err:
        build_points("heading_change", [1], [0.2], channel="yaw")
    assert str(err.value) == (
        "--channel: 'heading_change' has no channel 'yaw'; its channels are pitch, heading, bank"
    )


def test_a_channel_measuring_an_unlogged_signal_is_refused():
    # roll rate p is read but not logged under its name: no deviation could be compared
    with pytest.raises(ConfigError, match=r"channel 'roll' measures 'p', which the log does not hold"):
        build_points("roll_step", [1], [0.2], overrides=['task.channels.roll.measured="p"'], channel="roll")


def test_the_swept_channels_delay_is_no_grid_key():
    with pytest.raises(ConfigError, match=r"'task.channels.roll.delay.tau' is swept by --orders/--taus"):
        build_points("roll_step", [1], [0.2], {"task.channels.roll.delay.tau": ["0.1"]}, channel="roll")


def test_the_summary_has_a_channel_column_only_with_channel():
    assert columns([]) == BASE_COLUMNS + TAIL_COLUMNS  # a sweep without --channel: as before
    assert columns(["k"], channel=True) == [*BASE_COLUMNS, "channel", "k", *TAIL_COLUMNS]


def test_a_sweep_file_names_the_channel(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text('[sweep]\nscenario = "roll_step"\nchannel = "roll"\norders = [1, 2]\n')
    assert load_sweep_file(path) == {"scenario": "roll_step", "channel": "roll", "orders": [1, 2]}
    path.write_text("[sweep]\nchannel = 3\n")
    with pytest.raises(ConfigError, match=r"sweep\.channel"):
        load_sweep_file(path)


# -- flown ----------------------------------------------------------------------------------------
@pytest.mark.jsbsim
def test_the_deviation_columns_are_logged_columns_of_the_channel():
    # heading_change: heading (an outer loop, no effector) -> bank -> aileron
    spec = RunSpec.from_scenario("heading_change", duration=0.5)
    flown = run(spec).signals
    assert deviation_columns(spec.config, "heading") == ("psi", "heading_output")
    assert deviation_columns(spec.config, "bank") == ("phi", "bank_aileron_change")
    assert deviation_columns(spec.config, None) == ("theta", "elevator_cmd")
    for channel in channel_names(spec.config):
        assert set(deviation_columns(spec.config, channel)) <= set(flown)


@pytest.mark.jsbsim
def test_a_roll_channel_sweep_gives_a_min_order_table_naming_the_roll_channel(roll_sweep):
    header, rows = rows_of(roll_sweep / "summary.csv")
    assert header == columns([], channel=True) and len(rows) == 1 + len(ORDERS)
    assert {r["channel"] for r in rows} == {"roll"} and {r["status"] for r in rows} == {"completed"}
    header, table = rows_of(roll_sweep / "min_order.csv")
    assert header == ["channel", "tau", "tolerance_deg", "min_order"]
    assert [(r["channel"], float(r["tau"])) for r in table] == [("roll", TAU)] * 3


@pytest.mark.jsbsim
def test_the_runs_logs_show_the_roll_delay_swept_and_the_pitch_delay_kept(roll_sweep):
    _, rows = rows_of(roll_sweep / "summary.csv")
    shipped = tomllib.loads(scenarios.resolve("roll_step").read_text())
    assert shipped["pilot"]["delay"] == {"kind": "exact", "tau": 0.3}
    dt = 1.0 / shipped["rate_hz"]
    pitch_states = delay_samples(0.3, dt)[0] + 2  # the scenario's exact 0.3-s ring on the pitch loop
    for r in rows:
        log = load_run(roll_sweep / "runs" / f"{r['run_id']}.mcap")
        roll = log.spec["task"]["channels"]["roll"]["delay"]
        if r["delay"] == "exact":
            assert (roll["kind"], roll["tau"]) == ("exact", TAU)
            assert states(log.signals, "roll") == delay_samples(TAU, dt)[0] + 2
        else:
            assert (roll["kind"], roll["order"], roll["tau"]) == ("pade", int(r["order"]), TAU)
            assert states(log.signals, "roll") == int(r["order"])  # a Padé-n block has n states
        assert log.spec["pilot"]["delay"] == {**shipped["pilot"]["delay"], "method": "foh"}  # untouched
        assert states(log.signals, "pilot") == pitch_states


@pytest.mark.jsbsim
def test_the_baseline_is_the_scenario_with_the_exact_delay_on_the_roll_channel(roll_sweep):
    _, rows = rows_of(roll_sweep / "summary.csv")
    (base,) = [r for r in rows if r["delay"] == "exact"]
    logged = load_run(roll_sweep / "runs" / f"{base['run_id']}.mcap").signals
    direct = run(
        RunSpec.from_scenario("roll_step", [f"task.channels.roll.delay.tau={TAU}"], duration=DURATION)
    ).signals
    assert set(direct) <= set(logged)
    for name in direct:
        np.testing.assert_array_equal(logged[name], direct[name])


@pytest.mark.jsbsim
def test_the_deviation_is_of_the_bank_and_the_aileron(roll_sweep):
    _, rows = rows_of(roll_sweep / "summary.csv")
    (base,) = [r for r in rows if r["delay"] == "exact"]
    b = load_run(roll_sweep / "runs" / f"{base['run_id']}.mcap").signals
    for r in (r for r in rows if r["delay"] != "exact"):
        assert r["baseline_id"] == base["run_id"]
        s = load_run(roll_sweep / "runs" / f"{r['run_id']}.mcap").signals
        n = min(s["time"].size, b["time"].size)
        dphi = s["phi"][:n] - b["phi"][:n]
        dail = s["roll_aileron_change"][:n] - b["roll_aileron_change"][:n]
        assert float(r["max_abs_dtheta_deg"]) == float(np.max(np.abs(dphi)))
        assert float(r["rms_dtheta_deg"]) == float(np.sqrt(np.mean(dphi**2)))
        assert float(r["max_abs_delevator"]) == float(np.max(np.abs(dail)))
        dtheta = np.max(np.abs(s["theta"][:n] - b["theta"][:n]))
        assert 0 < float(dtheta) != float(r["max_abs_dtheta_deg"])  # the pitch loop's is not reported
    padé = {int(r["order"]): float(r["max_abs_dtheta_deg"]) for r in rows if r["order"]}
    assert padé[2] < padé[1]  # Padé-2 is closer to the exact 0.25-s delay than Padé-1


@pytest.mark.jsbsim
def test_an_unknown_channel_is_a_one_line_usage_error(pitl_main, tmp_path):
    res = pitl_main(
        "sweep", "roll_step", "--channel", "yaw", "--orders", "1", "--taus", "0.2", "--out", tmp_path
    )
    assert res.returncode == 2
    assert (
        res.stderr
        == "pitl: error: --channel: 'roll_step' has no channel 'yaw'; its channels are pitch, roll\n"
    )
    assert not (tmp_path / "summary.csv").exists()
    res = pitl_main(*SWEEP, "--predict", "--out", tmp_path)
    assert res.returncode == 2 and "--predict: the prediction is of the pitch loop's order" in res.stderr


@pytest.mark.jsbsim
@pytest.mark.slow
def test_a_channel_sweep_resumes_and_a_resumed_padé_run_compares_to_the_roll_channel(pitl, tmp_path):
    out = tmp_path / "sw"
    assert pitl(*SWEEP_ARGS, "--out", out).returncode == 0
    path = out / "summary.csv"
    header, first = rows_of(path)
    lines = path.read_text().splitlines(keepends=True)
    dropped = first[-1]
    assert dropped["order"]  # a Padé run: on resume its baseline's signals come from the log
    path.write_text("".join(lines[:-1]))
    (out / "runs" / f"{dropped['run_id']}.mcap").unlink()
    res = pitl(*SWEEP_ARGS, "--out", out, "--resume")
    assert res.returncode == 0, res.stderr
    again_header, again = rows_of(path)
    assert again_header == header and [r["run_id"] for r in again] == [r["run_id"] for r in first]
    redone = again[-1]
    for key in ("channel", "max_abs_dtheta_deg", "rms_dtheta_deg", "max_abs_delevator"):
        assert redone[key] == dropped[key]
    assert math.isfinite(float(redone["max_abs_dtheta_deg"]))
    # the folder is the roll channel's: the pitch channel's sweep of it is refused
    other = pitl(
        *SWEEP[:2],
        "--orders",
        "1,2",
        "--taus",
        str(TAU),
        "--duration",
        str(DURATION),
        "--out",
        out,
        "--resume",
    )
    assert other.returncode == 2 and "belongs to another sweep" in other.stderr


@pytest.mark.jsbsim
def test_the_review_labels_the_channel_and_shows_its_signals(pitl, roll_sweep, tmp_path):
    from rerun.chunk import RrdReader

    from sim.review.sweep import key_signals, summary_markdown

    _, rows = rows_of(roll_sweep / "summary.csv")
    text = summary_markdown(rows, ["channel"], {("roll",): "p0"}, "")
    assert "Channel swept: **roll**" in text and "| p0 | roll |" in text
    assert "Channel swept" not in summary_markdown([{**r, "channel": ""} for r in rows], [], {(): "all"}, "")
    (base,) = [r for r in rows if r["delay"] == "exact"]
    log = load_run(roll_sweep / "runs" / f"{base['run_id']}.mcap")
    assert key_signals(base, log) == ("theta", "elevator_cmd", "phi", "roll_aileron_change")
    rrd = tmp_path / "r.rrd"
    res = pitl("review", roll_sweep, "-o", rrd)
    assert res.returncode == 0, res.stderr
    reader = RrdReader(str(rrd))
    (recording,) = reader.recordings()
    phi = []
    for c in reader.stream(store=recording).to_chunks():
        if c.entity_path == "/runs/p0/tau_0_25/exact/phi" and not c.is_static:
            batch = c.to_record_batch()
            phi += [float(v.values[0]) for v in batch.column("Scalars:scalars")]
    np.testing.assert_array_equal(phi, log.signals["phi"][::12])  # 120 Hz thinned to 10 Hz
