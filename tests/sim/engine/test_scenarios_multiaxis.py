"""The multi-axis scenarios of issue 25 as shipped: the crosswind ILS approaches end stabilised
(within 1 dot on both beams at the decision height; the c172p's in steady crosswinds of 0-15 kt
from either side too), the roll doublet and sum of sines are tracked with pitch held, and the
dual-axis run's two sums of sines sit on the disjoint lines its file states (the logged
commands' and attitudes' spectra, numpy's FFT)."""

import json
import math

import numpy as np
import pytest

from sim.engine.run import run
from sim.engine.spec import RunSpec

pytestmark = pytest.mark.jsbsim

RUNWAY_HEADING = 297.9
BASE_PERIOD_S = 60.0  # the sums of sines' base period: their lines are whole cycles of it
PITCH_CYCLES = [2, 3, 6, 12, 21, 38]  # as stated in scenarios/dual_axis_sum_of_sines.toml
ROLL_CYCLES = [4, 7, 11, 17, 27, 43]  # and in roll_sum_of_sines.toml


def flown(pitl_main, name, tmp_path, *sets):
    """``pitl run NAME --json`` in this process: the printed result."""
    args = [a for s in sets for a in ("--set", s)]
    res = pitl_main("run", name, "--json", "--no-log", "--out", str(tmp_path), *args)
    assert res.returncode == 0, res.stderr
    return json.loads(res.stdout)


def assert_stabilised(metrics):
    """The approach's success criterion: within 1 dot on both beams at the decision height."""
    assert metrics["localizer_dots_at_dh"] is not None, "never reached the decision height"
    assert abs(metrics["localizer_dots_at_dh"]) < 1.0, metrics["localizer_dots_at_dh"]
    assert abs(metrics["glideslope_dots_at_dh"]) < 1.0, metrics["glideslope_dots_at_dh"]
    assert metrics["localizer_dots_max_abs_below_1000ft"] < 1.0
    assert metrics["glideslope_dots_max_abs_below_1000ft"] < 1.0


def exact(both_executors, spec, tmp_path):
    """Both executors' runs: every signal the same bits, metrics equal."""
    compiled, python = both_executors(spec, tmp_path, atol=0.0)
    for name, values in compiled.signals.items():
        assert values.tobytes() == python.signals[name].tobytes(), name
    assert compiled.metrics == python.metrics
    return compiled


def spectrum(signal, n):
    """One-sided amplitude spectrum of the first ``n`` samples (one base period), mean removed."""
    x = np.asarray(signal[:n], dtype=float)
    return np.abs(np.fft.rfft(x - x.mean())) * 2.0 / n


def power_fraction(amplitude, lines):
    """Share of the signal's (non-constant) power at the given FFT bins."""
    power = amplitude[1:] ** 2
    return float(np.sum(amplitude[lines] ** 2) / np.sum(power))


@pytest.mark.parametrize(
    "name, aircraft, start_nmi, vc_kts",
    [("ils_approach_c172p", "c172p", 8.0, 70.0), ("ils_approach_737", "737", 10.0, 135.0)],
)
def test_the_ils_approach_ends_stabilised_in_its_crosswind(
    pitl_main, tmp_path, name, aircraft, start_nmi, vc_kts
):
    result = flown(pitl_main, name, tmp_path)
    config = RunSpec.from_scenario(name).config
    assert config["aircraft"] == aircraft and config["task"]["start_distance_nmi"] == start_nmi
    assert config["task"]["decision_height_ft"] == 200.0
    wind = config["wind"]  # the shipped crosswind: square to the runway, from the right
    assert wind["speed_kts"] == 10.0 and (wind["from_deg"] - RUNWAY_HEADING) % 360.0 == pytest.approx(90.0)
    assert result["status"] == "completed" and "100 ft AGL" in result["reason"]
    m = result["metrics"]
    assert_stabilised(m)
    # flown crabbed into the wind: near the ground TAS ~ CAS, so the wind triangle's crab is
    # about asin(10 kt / V_c) (true airspeed a little higher at 200 ft: a little less crab)
    crab = math.degrees(math.asin(10.0 / vc_kts))
    assert m["crab_deg_at_dh"] == pytest.approx(crab, abs=0.5), (m["crab_deg_at_dh"], crab)
    assert abs(m["bank_deg_at_dh"]) < 2.0


@pytest.mark.parametrize(
    "speed, side", [(0.0, 90.0), (5.0, -90.0), (15.0, 90.0), (15.0, -90.0), (15.0, 45.0)]
)
def test_the_c172p_approach_is_stabilised_in_steady_crosswinds_to_15_kt(tmp_path, speed, side):
    wind_from = (RUNWAY_HEADING + side) % 360.0
    spec = RunSpec.from_scenario(
        "ils_approach_c172p", [f"wind.speed_kts={speed}", f"wind.from_deg={wind_from}"]
    )
    result = run(spec)
    assert result.status == "completed", result.reason
    assert_stabilised(result.metrics)
    cross = speed * math.sin(math.radians(side))  # the wind's component square to the runway
    if cross != 0.0:  # crabbed into it, the nose on the wind's side
        assert math.copysign(1.0, result.metrics["crab_deg_at_dh"]) == math.copysign(1.0, cross)
    else:
        assert abs(result.metrics["crab_deg_at_dh"]) < 0.2


def test_the_roll_doublet_is_tracked_with_pitch_held(both_executors, tmp_path):
    s = exact(both_executors, RunSpec.from_scenario("roll_doublet"), tmp_path).signals
    t, phi = s["time"], s["phi"]
    # the command, written out: +10 deg on [1, 4) s, -10 deg on [4, 7) s, level otherwise
    doublet = np.where((t >= 1.0) & (t < 4.0), 10.0, np.where((t >= 4.0) & (t < 7.0), -10.0, 0.0))
    assert np.array_equal(s["roll_command"], doublet)
    # each half's last 2 s: on the command, give or take the Dutch roll the ailerons excite
    # (a ~2-s wobble: no rudder channel), and on it on average
    up, down = (t >= 2.0) & (t < 4.0), (t >= 5.0) & (t < 7.0)
    assert np.all(np.abs(phi[up] - 10.0) < 1.5) and np.all(np.abs(phi[down] + 10.0) < 3.0)
    assert abs(np.mean(phi[up]) - 10.0) < 1.0 and abs(np.mean(phi[down]) + 10.0) < 1.0
    assert np.max(phi) < 12.0 and np.min(phi) > -13.0
    assert np.all(np.abs(phi[t >= 12.0]) < 0.5)  # level again
    assert np.max(np.abs(s["theta"] - s["theta"][0])) < 1.0  # the pitch channel holds the attitude


def test_the_roll_sum_of_sines_is_tracked_at_its_own_lines():
    result = run(RunSpec.from_scenario("roll_sum_of_sines"))
    s = result.signals
    n = round(BASE_PERIOD_S / (s["time"][1] - s["time"][0]))
    assert s["time"][n] == pytest.approx(BASE_PERIOD_S)
    command, phi = spectrum(s["roll_command"], n), spectrum(s["phi"], n)
    assert power_fraction(command, ROLL_CYCLES) > 1.0 - 1e-12
    assert power_fraction(phi, ROLL_CYCLES) > 0.99
    # amplitudes flat below 1.5 rad/s and a tenth above, 3 deg RMS: sqrt(0.5 (3 a^2 + 3 (a/10)^2)) = 3
    a = 3.0 / math.sqrt(0.5 * (3.0 + 3.0 * 0.01))
    assert command[ROLL_CYCLES] == pytest.approx([a, a, a, a / 10, a / 10, a / 10], rel=1e-9)
    # below the crossover the closed loop follows its command: |phi / command| near 1
    gain = phi[ROLL_CYCLES[:3]] / command[ROLL_CYCLES[:3]]
    assert np.all(np.abs(gain - 1.0) < 0.1), gain
    assert np.max(np.abs(s["theta"] - s["theta"][0])) < 1.0


def test_the_dual_axis_channels_are_forced_on_disjoint_lines(both_executors, tmp_path):
    spec = RunSpec.from_scenario("dual_axis_sum_of_sines")
    assert spec.config["pilot"]["delay"]["kind"] == "exact" and spec.config["pilot"]["delay"]["tau"] == 0.3
    roll_delay = spec.config["task"]["channels"]["roll"]["delay"]
    assert roll_delay["kind"] == "exact" and roll_delay["tau"] == 0.3
    assert not set(PITCH_CYCLES) & set(ROLL_CYCLES)
    s = exact(both_executors, spec, tmp_path).signals
    n = round(BASE_PERIOD_S / (s["time"][1] - s["time"][0]))
    pitch_command, roll_command = spectrum(s["command"], n), spectrum(s["roll_command"], n)
    # each command is all at its own lines (the largest six bins are those lines) ...
    assert sorted(np.argsort(pitch_command)[-6:]) == PITCH_CYCLES
    assert sorted(np.argsort(roll_command)[-6:]) == ROLL_CYCLES
    assert power_fraction(pitch_command, PITCH_CYCLES) > 1.0 - 1e-12
    assert power_fraction(roll_command, ROLL_CYCLES) > 1.0 - 1e-12
    # ... and nothing at the other's
    assert np.max(pitch_command[ROLL_CYCLES]) < 1e-9 and np.max(roll_command[PITCH_CYCLES]) < 1e-9
    # each attitude answers at its own channel's lines, little at the other's
    theta, phi = spectrum(s["theta"], n), spectrum(s["phi"], n)
    assert power_fraction(theta, PITCH_CYCLES) > 0.97 and power_fraction(theta, ROLL_CYCLES) < 0.01
    assert power_fraction(phi, ROLL_CYCLES) > 0.97 and power_fraction(phi, PITCH_CYCLES) < 0.01
    for response, command, lines in ((theta, pitch_command, PITCH_CYCLES), (phi, roll_command, ROLL_CYCLES)):
        gain = response[lines[:3]] / command[lines[:3]]  # tracked below the crossover
        assert np.all(np.abs(gain - 1.0) < 0.15), gain


def test_each_dual_axis_channel_is_identified_from_the_one_run(pitl_main, tmp_path):
    # the bounds of today's single-axis identification (tests/sim/studies/test_identify.py):
    # gain within 2 %, delay within 5 ms; each channel at its own lines, the other's forcing off them
    res = pitl_main("run", "dual_axis_sum_of_sines", "--json", "--out", str(tmp_path))
    assert res.returncode == 0, res.stderr
    log = str(tmp_path / "dual_axis_sum_of_sines_c172p_exact.mcap")
    base = 2.0 * math.pi / BASE_PERIOD_S
    fits = {}
    for name, args, cycles in (
        ("pitch", [], PITCH_CYCLES),
        ("roll", ["--error", "roll_error", "--output", "roll_pilot_output"], ROLL_CYCLES),
    ):
        lines = ",".join(repr(k * base) for k in cycles)
        res = pitl_main(
            "identify", log, *args, "--frequencies", lines, "--json", "--no-plots", "--out", str(tmp_path)
        )
        assert res.returncode == 0, res.stderr
        fits[name] = json.loads(res.stdout)
        assert fits[name]["frequencies_rad_s"] == pytest.approx([k * base for k in cycles], rel=1e-12)
    flown = RunSpec.from_scenario("dual_axis_sum_of_sines").config  # the gains the run flew
    assert fits["pitch"]["params"]["Kp"] == pytest.approx(flown["pilot"]["params"]["Kp"], rel=0.02)
    assert fits["roll"]["params"]["Kp"] == pytest.approx(
        flown["task"]["channels"]["roll"]["params"]["Kp"], rel=0.02
    )
    for fit in fits.values():
        assert fit["params"]["tau"] == pytest.approx(0.3, abs=0.005)
