"""The heading, localizer and crosswind-ILS runs: both executors bit for bit, each loop ends
where its command is, and a steady crosswind's crab at the decision height is the wind
triangle's, asin(V_wind / V_true), with the sign of the metric's convention (nose into a wind
from the right: positive)."""

import math
from pathlib import Path

import numpy as np
import pytest

import scenarios
from sim.engine.run import run
from sim.engine.spec import RunSpec
from sim.engine.wind import KT_TO_FPS, wind_components_fps

RUNWAY_HEADING = 297.9


def exact(both_executors, spec, tmp_path, logged=False):
    """Both executors' runs: every signal the same bits, metrics equal."""
    compiled, python = both_executors(spec, tmp_path, logged=logged, atol=0.0)
    for name, values in compiled.signals.items():
        assert values.tobytes() == python.signals[name].tobytes(), name
    assert compiled.metrics == python.metrics
    return compiled


def ils_scenario(folder: Path) -> Path:
    """glide_path_c172p with the runway's localizer and the localizer scenario's lateral loops
    (course -> heading -> bank), the course loop with an integral for the crab."""
    approach = scenarios.resolve("glide_path_c172p").read_text()
    lateral = scenarios.resolve("localizer").read_text()
    channels = lateral[lateral.index("[task.channels.course]") : lateral.index("[pilot]")]
    channels = channels.replace("bias = 297.9", "bias = 297.9\nki = 0.2")
    text = approach.replace('name = "glide_path_c172p"', 'name = "ils_crosswind"').replace(
        "[task.outer_pilot]",
        "[task.localizer]\n\n" + channels + "[task.outer_pilot]",
    )
    text = text.replace(
        "decision_height_ft = 200.0\n", "decision_height_ft = 200.0\nwings_leveller = false\n"
    )
    path = folder / "ils_crosswind.toml"
    path.write_text(text)
    return path


@pytest.mark.jsbsim
def test_the_heading_change_captures_its_heading(both_executors, tmp_path):
    spec = RunSpec.from_scenario("heading_change")
    s = exact(both_executors, spec, tmp_path, logged=True).signals
    target = 280.0 + 30.0
    assert abs(s["psi"][-1] - target) < 1.0, s["psi"][-1]
    assert abs(s["phi"][-1]) < 1.0  # wings level again
    assert np.max(s["psi"]) < target + 3.0  # no more than a few degrees past it
    assert np.max(s["phi"]) > 15.0  # the bank loop did the turn
    # the bank loop's command is the heading loop's output
    assert s["bank_command"].tobytes() == s["heading_output"].tobytes()


@pytest.mark.jsbsim
def test_the_localizer_is_captured_from_a_30_deg_intercept(both_executors, tmp_path):
    spec = RunSpec.from_scenario("localizer")
    result = exact(both_executors, spec, tmp_path, logged=True)
    s = result.signals
    loc = spec.config["task"]["localizer"]
    # the start: 2500 ft right of the course, 8 nmi before the aim point, the antenna 11,870 ft past it
    to_antenna = loc["start_distance_nmi"] * 6076.115485564304 + 11870.0
    deg_per_dot = 0.5 * math.degrees(math.atan(350.0 / 12870.0))
    assert s["loc_dots"][0] == pytest.approx(
        math.degrees(math.atan(2500.0 / to_antenna)) / deg_per_dot, rel=1e-3
    )
    assert s["psi"][0] == pytest.approx(RUNWAY_HEADING - 30.0, abs=0.05)
    assert abs(s["loc_dots"][-1]) < 1.0 and abs(s["loc_dots"][-1]) < 0.05
    assert abs(s["psi"][-1] - RUNWAY_HEADING) < 1.0
    assert result.metrics["localizer_dots_final"] == s["loc_dots"][-1]
    assert result.metrics["localizer_dots_at_dh"] is None  # cruise height: no decision height


def test_the_wind_blows_from_its_direction():
    north, east = wind_components_fps(10.0, 270.0)  # from the west: towards the east
    assert north == pytest.approx(0.0, abs=1e-12) and east == pytest.approx(10.0 * KT_TO_FPS)
    north, east = wind_components_fps(12.0, 0.0)  # from the north: towards the south
    assert north == pytest.approx(-12.0 * KT_TO_FPS) and east == pytest.approx(0.0, abs=1e-12)
    assert KT_TO_FPS == pytest.approx(1852.0 / 3600.0 / 0.3048, rel=1e-15)


@pytest.mark.jsbsim
@pytest.mark.parametrize("speed, side", [(10.0, 90.0), (12.0, -90.0)])
def test_a_crosswind_approach_crabs_into_the_wind_and_stays_within_a_dot(tmp_path, speed, side):
    path = ils_scenario(tmp_path)
    wind_from = (RUNWAY_HEADING + side) % 360.0
    spec = RunSpec.from_scenario(str(path), [f"wind.speed_kts={speed}", f"wind.from_deg={wind_from}"])
    result = run(spec, tmp_path)
    m, s = result.metrics, result.signals
    assert result.status == "completed", result.reason
    assert abs(m["localizer_dots_at_dh"]) < 1.0 and abs(m["glideslope_dots_at_dh"]) < 1.0
    assert m["localizer_dots_max_abs_below_1000ft"] < 1.0 and m["glideslope_dots_max_abs_below_1000ft"] < 1.0
    assert abs(m["bank_deg_at_dh"]) < 2.0
    # the wind triangle: a crosswind V_w square to the track needs asin(V_w / V_true) of crab;
    # V_true from the logged calibrated airspeed and the standard atmosphere's density at the DH
    i = int(np.nonzero(s["agl"] <= 200.0)[0][0])
    sigma = (1.0 - 6.8755856e-6 * s["altitude"][i]) ** 4.2558797  # ISA density ratio (troposphere)
    v_true = s["airspeed"][i] / math.sqrt(sigma)
    crab = math.degrees(math.asin(speed / v_true)) * (1.0 if side > 0 else -1.0)
    assert m["crab_deg_at_dh"] == pytest.approx(crab, abs=0.3), (m["crab_deg_at_dh"], crab)


@pytest.mark.jsbsim
def test_turbulence_goes_on_top_of_the_wind(tmp_path):
    wind = ["wind.speed_kts=12", "wind.from_deg=240"]
    steady = run(RunSpec.from_scenario("heading_change", wind, duration=10.0))
    rough = run(
        RunSpec.from_scenario(
            "heading_change", [*wind, 'turbulence.type="milspec"', "turbulence.severity=3"], duration=10.0
        )
    )
    calm = run(RunSpec.from_scenario("heading_change", duration=10.0))
    assert steady.status == rough.status == calm.status == "completed"
    assert not np.array_equal(steady.signals["airspeed"], calm.signals["airspeed"])
    assert not np.array_equal(steady.signals["airspeed"], rough.signals["airspeed"])
    assert (
        "wind" not in RunSpec.from_scenario("heading_change").config
    )  # absent unless given: run ids as before


@pytest.mark.jsbsim
def test_a_heading_loop_turns_the_short_way_across_north(both_executors, tmp_path):
    # runway 010 from a 340 start: psi reads 340..360 then 0..10; the heading error is wrapped
    spec = RunSpec.from_scenario(
        "localizer", ["task.localizer.runway.heading_deg=10.0", "task.channels.course.bias=10.0"]
    )
    s = exact(both_executors, spec, tmp_path).signals
    assert s["psi"][0] == pytest.approx(340.0, abs=0.05) and abs(s["psi"][-1] - 10.0) < 1.0
    assert np.min(s["heading_error"]) > -180.0 and np.max(s["heading_error"]) < 180.0
    assert np.max(np.abs(s["heading_error"])) < 35.0  # never the long way round
    assert abs(s["loc_dots"][-1]) < 0.05
