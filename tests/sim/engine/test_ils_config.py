"""The scenario keys of the ILS work: outer-loop channels (``source`` instead of ``command``, no
effector), ``[task.localizer]``, ``[wind]``; every mistake a one-line ConfigError naming the key."""

import pytest

from pilots.errors import ConfigError
from sim.engine.spec import RunSpec


def refused(scenario, overrides, *words):
    with pytest.raises(ConfigError) as info:
        RunSpec.from_scenario(scenario, overrides)
    text = str(info.value)
    assert "\n" not in text
    for word in words:
        assert word in text, text


def test_a_channel_needs_exactly_one_of_command_and_source():
    refused(
        "heading_change",
        ["task.channels.bank.command={type='step',amplitude_deg=1.0}"],
        "bank",
        "exactly one",
    )
    refused("roll_step", ["task.channels.roll.command=false"], "roll.command")
    refused("heading_change", ['task.channels.bank.source="nothing"'], "bank.source", "earlier channel")


def test_an_outer_loop_must_feed_a_channel():
    refused(
        "heading_change",
        ['task.channels.bank.effector="rudder"', "task.channels.bank.source=false"],
        "source",
    )
    text = "task.channels.spare={measured='psi',command={type='step',amplitude_deg=1.0},kind='P-TD',params={Kp=1.0}}"
    refused("roll_step", [text], "'spare'", "no effector")


def test_a_beam_is_measured_only_where_the_task_has_it():
    refused("roll_step", ['task.channels.roll.measured="loc_dots"'], "roll.measured", "loc_dots")
    refused(
        "glide_path_c172p",
        [
            "task.channels.x={measured='loc_dots',effector='aileron',command={type='step',amplitude_deg=0.0},kind='P-TD',params={Kp=0.1}}"
        ],
        "x.measured",
    )
    spec = RunSpec.from_scenario(
        "glide_path_c172p",
        [
            "task.localizer={}",
            "task.channels.x={measured='loc_dots',effector='aileron',command={type='step',amplitude_deg=0.0},kind='P-TD',params={Kp=0.1}}",
        ],
    )
    assert spec.config["task"]["localizer"] == {"antenna_beyond_ft": 1000.0, "course_width_ft": 700.0}


def test_the_localizer_and_wind_tables_are_checked():
    refused("localizer", ["task.localizer.course_width_ft=0.0"], "task.localizer.course_width_ft")
    refused("localizer", ["task.localizer.intercept_deg=120.0"], "task.localizer.intercept_deg")
    refused("localizer", ["task.localizer.nonsense=1"], "task.localizer.nonsense")
    refused("glide_path_c172p", ["task.localizer={runway={lat_deg=1.0}}"], "task.localizer.runway")
    refused("pitch_step", ["wind.speed_kts=-1.0"], "wind.speed_kts")
    refused("pitch_step", ["wind.from_deg=400.0"], "wind.from_deg")
    refused("pitch_step", ["wind.gust=3.0"], "wind.gust")
    spec = RunSpec.from_scenario("pitch_step", ["wind.speed_kts=12", "wind.from_deg=240"])
    assert spec.config["wind"] == {"speed_kts": 12.0, "from_deg": 240.0}
    assert spec.run_id != RunSpec.from_scenario("pitch_step").run_id
    assert "wind" not in RunSpec.from_scenario("pitch_step").config
