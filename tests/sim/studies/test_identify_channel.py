"""``pitl identify LOG --channel NAME``: each channel of one dual-axis run identified at its own lines.

Truth the code did not write:
* the pilots that flew the JSBSim run (the scenario's ``[pilot]`` and ``[task.channels.roll]``
  tables): gain within 2 % and delay within 5 ms, the bounds of the single-axis
  identification (tests/sim/studies/test_identify.py);
* the lines of each channel, in whole cycles of the 60-s base period, as the scenario's
  header lists them (pitch 2, 3, 6, 12, 21, 38; roll 4, 7, 11, 17, 27, 43), written here;
* the identification without ``--channel`` of a pitch-only log, which ``--channel pitch``
  must reproduce.

``dual_axis_sum_of_sines`` flies once, at its shipped 60 s: one base period, the shortest
record whose lines fall on the DFT's bins.
"""

from __future__ import annotations

import json
import math

import pytest

from sim.engine.spec import RunSpec
from sim.logs.recorder import run_logged
from sim.logs.run_log import identification_path

pytestmark = pytest.mark.jsbsim

BASE = 2.0 * math.pi / 60.0
CYCLES = {"pitch": (2, 3, 6, 12, 21, 38), "roll": (4, 7, 11, 17, 27, 43)}


@pytest.fixture(scope="module")
def dual(tmp_path_factory):
    """The dual-axis run's log and configuration."""
    spec = RunSpec.from_scenario("dual_axis_sum_of_sines")
    assert spec.config["duration_s"] == 60.0
    result = run_logged(spec, tmp_path_factory.mktemp("dual"), name="dual")
    assert result.status == "completed", result.reason
    return result.log_path, spec.config


def identify(pitl_main, *args):
    res = pitl_main("identify", *map(str, args), "--json", "--no-plots")
    assert res.returncode == 0, res.stderr
    return json.loads(res.stdout)


@pytest.mark.parametrize("channel", ["pitch", "roll"])
def test_each_channel_is_identified_at_its_own_lines_with_its_own_pilot(pitl_main, dual, channel):
    log, config = dual
    table = config["pilot"] if channel == "pitch" else config["task"]["channels"]["roll"]
    fit = identify(pitl_main, log, "--channel", channel)
    assert fit["channel"] == channel
    # its own lines (the roll lines were missed before: fitted at the pitch lines)
    assert fit["frequencies_rad_s"] == pytest.approx([k * BASE for k in CYCLES[channel]], rel=1e-12)
    assert fit["model"] == table["kind"] == "P-TD"
    assert fit["params"]["Kp"] == pytest.approx(table["params"]["Kp"], rel=0.02)
    assert fit["params"]["tau"] == pytest.approx(table["delay"]["tau"], abs=0.005)
    # the flown values are this channel's pilot (kind, params, delay), not the pitch pilot's
    assert fit["truth"]["kind"] == table["kind"]
    assert fit["truth"]["params"] == table["params"]
    assert fit["truth"]["delay"] == table["delay"]


def test_the_two_channels_have_different_gains_so_the_flown_column_tells_them_apart(dual):
    _, config = dual  # else the test above could not see the pitch pilot shown for roll
    assert config["pilot"]["params"]["Kp"] != config["task"]["channels"]["roll"]["params"]["Kp"]


def test_the_text_report_names_the_channel_and_shows_its_flown_values(pitl_main, dual):
    log, config = dual
    res = pitl_main("identify", str(log), "--channel", "roll", "--no-plots")
    assert res.returncode == 0, res.stderr
    lines = res.stdout.splitlines()
    assert lines[0].startswith("channel roll: P-TD fitted to 6 forcing lines")
    rows = {line.split()[0]: line.split() for line in lines if line.split()[:1] in (["Kp"], ["tau"])}
    assert float(rows["Kp"][3]) == config["task"]["channels"]["roll"]["params"]["Kp"]  # 0.025, not 0.04
    assert float(rows["tau"][3]) == config["task"]["channels"]["roll"]["delay"]["tau"]


def test_a_channel_other_than_pitch_is_stored_beside_the_pitch_result(pitl_main, dual):
    log, _ = dual
    pitch = identify(pitl_main, log, "--channel", "pitch")
    roll = identify(pitl_main, log, "--channel", "roll")
    stored = identification_path(log)
    beside = stored.with_name(stored.name.replace(".identify.json", ".roll.identify.json"))
    assert pitch.pop("stored") == [str(stored)] and roll.pop("stored") == [str(beside)]
    assert pitch.pop("plots") == roll.pop("plots") == []
    assert json.loads(stored.read_text()) == pitch  # the review's file keeps the pitch loop
    assert json.loads(beside.read_text()) == roll


def test_an_unknown_channel_is_one_line_naming_the_logs_channels(pitl_main, dual):
    log, _ = dual
    res = pitl_main("identify", str(log), "--channel", "yaw", "--no-plots")
    assert res.returncode == 2
    assert res.stdout == ""
    assert len(res.stderr.strip().splitlines()) == 1
    assert "'yaw'" in res.stderr and "pitch, roll" in res.stderr


def test_a_channel_does_not_take_signals_named_nor_a_csv(pitl_main, dual, tmp_path):
    log, _ = dual
    res = pitl_main("identify", str(log), "--channel", "roll", "--error", "error", "--no-plots")
    assert res.returncode == 2 and "--error" in res.stderr
    table = tmp_path / "run.csv"
    table.write_text("t,e,u\n0,0,0\n")
    res = pitl_main("identify", str(table), "--channel", "roll", "--no-plots")
    assert res.returncode == 2 and "CSV" in res.stderr


def test_channel_pitch_on_a_pitch_only_log_is_the_identification_without_channel(pitl_main, tmp_path):
    spec = RunSpec.from_scenario("pitch_sum_of_sines")
    assert "channels" not in spec.config["task"]
    result = run_logged(spec, tmp_path, name="pitch")
    assert result.status == "completed", result.reason
    without = identify(pitl_main, result.log_path)
    with_pitch = identify(pitl_main, result.log_path, "--channel", "pitch")
    assert "channel" not in without  # a result without --channel keeps its keys
    assert with_pitch.pop("channel") == "pitch"
    assert with_pitch == without
