"""pitl hq (in this process): scenario table and plots, --num/--den JSON against closed forms, bad input."""

from __future__ import annotations

import json
import math

import pytest


@pytest.mark.jsbsim
def test_scenario_737_table_and_plots(pitl_main, tmp_path):
    r = pitl_main(
        "hq", "pitch_step", "--aircraft", "737", "--fcs-delay", "0.1", "--orders", "1,4", "--out", tmp_path
    )
    assert r.returncode == 0, r.stderr
    out = r.stdout
    assert "jsbsim:737:cruise" in out
    for crit in ("bandwidth", "loes", "cap", "dropback", "neal_smith", "smith_geddes"):
        assert f"\n{crit} (min order" in out
    rows = [line.split()[0] for line in out.splitlines() if line.strip()]
    assert rows.count("exact") == 6 and rows.count("pade:1") == 6 and rows.count("pade:4") == 6
    assert "every criterion:" in out
    for kind in ("bandwidth", "neal_smith", "smith_geddes", "loes"):
        png = tmp_path / f"pitch_step_hq_{kind}.png"
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 10_000


def test_transfer_function_json_closed_form(pitl_main):
    """2 e^{-0.2 s}/s: w_BW = pi/0.8 from both definitions, tau_p = 0.1 s, exactly."""
    r = pitl_main(
        "hq", "--num", "2", "--den", "1,0", "--fcs-delay", "0.2", "--orders", "2,8", "--json", "--no-plots"
    )
    assert r.returncode == 0, r.stderr
    data = json.loads(r.stdout)
    assert set(data) >= {"exact", "orders", "min_order"}
    bw = data["exact"]["bandwidth"]
    assert bw["w_bw_phase_rad_s"] == pytest.approx(math.pi / 0.8, rel=1e-12)
    assert bw["w_bw_gain_rad_s"] == pytest.approx(math.pi / 0.8, rel=1e-12)
    assert bw["tau_p_s"] == pytest.approx(0.1, rel=1e-12)
    assert "cap" not in data["exact"]  # no airspeed and no --n-alpha
    assert data["min_order"]["bandwidth"] == 8
    assert data["orders"]["2"]["bandwidth"]["tau_p_s"] < 0.095  # Padé-2: 0.086 s


def test_no_phase_crossing_is_null_with_a_note(pitl_main):
    r = pitl_main("hq", "--num", "2.4,3", "--den", "1,3,9,0", "--orders", "2", "--json", "--no-plots")
    assert r.returncode == 0, r.stderr
    bw = json.loads(r.stdout)["exact"]["bandwidth"]
    assert bw["w_180_rad_s"] is None and bw["tau_p_s"] is None and "-180" in bw["note"]


@pytest.mark.parametrize(
    "args, message",
    [
        (["--num", "1", "--den", "1,-1"], "stable"),
        (["--num", "1,0,0", "--den", "1,1"], "improper"),
        (["--num", "1", "--den", "1,0", "--category", "D"], "--category"),
        (["--num", "1", "--den", "1,0", "--fcs-delay", "-0.1"], "--fcs-delay"),
        (["--num", "1", "--den", "1,0", "--tau", "-1"], "argument --tau: the delay must be"),
        # inside 0..10 s but below pitl's stated delay range: a subnormal delay overflowed
        (
            ["--num", "1", "--den", "1,0", "--tau", "1e-310"],
            "argument --tau: the delay must be a number in [0.0001, 10] s, got 1e-310",
        ),
        (
            ["--num", "1", "--den", "1,0", "--fcs-delay", "1e-320"],
            "--fcs-delay must be a number in [0.0001, 10] s",
        ),
        (["--num", "1", "--den", "1,0", "--tau", "nan"], "argument --tau: the delay must be"),
        # a flag is spelt out: --pilot is no abbreviation of the Neal-Smith delay --tau (was --pilot-delay)
        (["--num", "1", "--den", "1,0", "--pilot", "0.2"], "unrecognized arguments: --pilot"),
        (["--num", "1", "--den", "1,0", "--pilot-delay", "0.2"], "unrecognized arguments: --pilot-delay"),
        (["pitch_step", "--aircraft", "nosuch"], "argument --aircraft: invalid choice: 'nosuch'"),
        (["--num", "1", "--den", "1,0", "--orders", "0"], "--orders"),
        pytest.param(
            ["pitch_step", "--set", "trim_overrides.speed_kts=25.0"], "trim", marks=pytest.mark.jsbsim
        ),
    ],
)
def test_bad_input_is_one_line_exit_2(pitl_main, args, message):
    r = pitl_main("hq", *args, "--no-plots")
    assert r.returncode == 2, (r.stdout, r.stderr)
    assert message in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1
