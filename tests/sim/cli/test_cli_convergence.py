"""pitl convergence: the table, regimes and plots; JSON per method and rate; bad input."""

from __future__ import annotations

import json

import pytest

pytestmark = pytest.mark.jsbsim

PNG = b"\x89PNG\r\n\x1a\n"


def test_pitch_step_prints_regimes_prediction_and_plots(pitl, tmp_path):
    r = pitl("convergence", "pitch_step", "--orders", "1-8,12,16,24", "--duration", "4", "--out", tmp_path)
    assert r.returncode == 0, r.stderr
    out = r.stdout
    assert "τ = 0.3 s, foh, 120 Hz" in out
    rows = [line.split() for line in out.splitlines() if line.strip()[:2].strip().isdigit()]
    assert [int(row[0]) for row in rows if row[1] == "completed"] == [1, 2, 3, 4, 5, 6, 7, 8, 12, 16, 24]
    for text in (
        "fast regime (orders 1-",
        "slow regime (orders",
        "hand-over at n ≈",
        "why:",
        "stays flat until",
    ):
        assert text in out, text
    assert "max|Δθ| < 0.01 deg: measured min order 5" in out
    assert "max|Δθ| < 0.001 deg: measured min order" in out
    for name in ("pitch_step_convergence.png", "pitch_step_convergence_spectrum.png"):
        png = tmp_path / name
        assert png.read_bytes()[:8] == PNG and png.stat().st_size > 20_000


def test_json_per_method_and_rate(pitl):
    r = pitl(
        "convergence", "pitch_step", "--orders", "4,16", "--methods", "foh,zoh", "--rates", "60,120",
        "--duration", "2", "--tolerances", "0.1", "--no-linear", "--no-plots", "--json",
    )  # fmt: skip
    assert r.returncode == 0, r.stderr
    data = json.loads(r.stdout)
    cases = {(c["method"], c["rate_hz"]): c for c in data["cases"]}
    assert set(cases) == {("foh", 60.0), ("foh", 120.0), ("zoh", 60.0), ("zoh", 120.0)}
    for (_, rate), case in cases.items():
        assert case["nyquist_rad_s"] == pytest.approx(3.141592653589793 * rate)
        assert [row["order"] for row in case["rows"]] == [4, 16]
        assert all(row["linear"] is None for row in case["rows"])
    dev = {
        k: {row["order"]: row["nonlinear"]["max_abs_dtheta_deg"] for row in c["rows"]}
        for k, c in cases.items()
    }
    # FOH converges; ZOH's staircase has a jump per sample: it stops at its floor
    assert dev[("foh", 120.0)][16] < dev[("foh", 120.0)][4] / 10
    assert dev[("zoh", 120.0)][16] > dev[("zoh", 120.0)][4] / 3
    assert dev[("zoh", 120.0)][16] > 10 * dev[("foh", 120.0)][16]
    # ZOH's floor is of order ωT: halving the rate makes it larger
    assert dev[("zoh", 60.0)][16] > 1.3 * dev[("zoh", 120.0)][16]


@pytest.mark.parametrize(
    "args, message",
    [
        (["--methods", "foh,cubic"], "--methods"),
        (["--rates", "-5"], "--rates"),
        (["--rates", "1e9"], "rate_hz"),
        (["--orders", "0"], "--orders"),
        (["--orders", "4-2"], "--orders"),
        (["--taus", "abc"], "--taus"),
        (["--taus", "20"], "tau"),
        (["--tolerances", "0"], "--tolerances"),
        (["--duration", "-1"], "duration"),
        (
            ["--set", 'pilot.kind="os.path:Foo"'],
            "built-in pilot kind",
        ),  # a user class: no equaliser to rebuild
    ],
)
def test_bad_input_is_one_line_exit_2(pitl, args, message):
    r = pitl("convergence", "pitch_step", *args, "--no-plots")
    assert r.returncode == 2, (r.stdout, r.stderr)
    assert message in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1


def test_unknown_scenario_is_one_line_exit_2(pitl):
    r = pitl("convergence", "no_such_scenario", "--no-plots")
    assert r.returncode == 2, r.stderr
    assert "no_such_scenario" in r.stderr and len(r.stderr.strip().splitlines()) == 1


def test_a_diverged_run_is_reported_and_exits_1(pitl):
    """Kp = 0.09/deg is above the c172p's critical gain (≈ 0.07) with τ = 0.3 s: the exact run diverges."""
    r = pitl(
        "convergence", "pitch_step", "--set", "pilot.params.Kp=0.09", "--orders", "4,8", "--duration", "12",
        "--no-linear", "--no-plots",
    )  # fmt: skip
    assert r.returncode == 1, r.stderr
    assert "warning: the exact-delay run diverged" in r.stdout
    row = next(line.split() for line in r.stdout.splitlines() if line.strip().startswith("4 "))
    assert row[1] == "diverged"
