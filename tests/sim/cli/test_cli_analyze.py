"""pitl analyze: scenario and user-plant modes, JSON, crossover tuning, plots, bad input.

In this process (``pitl_main``); the console script itself is tested in ``test_cli_pade.py``.
"""

import json
import math

import numpy as np
import pytest
import scipy.optimize

pytestmark = pytest.mark.jsbsim


def test_scenario_table_and_plots(pitl_main, tmp_path):
    r = pitl_main("analyze", "pitch_step", "--orders", "1,2,4,8", "--out", tmp_path)
    assert r.returncode == 0, r.stderr
    lines = r.stdout.splitlines()
    assert any(line.split()[0] == "exact" for line in lines if line.strip())
    for n in (1, 2, 4, 8):
        assert any(line.strip().startswith(f"pade:{n}") for line in lines)
    assert "critical pilot gain (exact delay): 0.069" in r.stdout
    for kind in ("bode", "nyquist", "nichols"):
        png = tmp_path / f"pitch_step_{kind}.png"
        assert png.stat().st_size > 10_000
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_scenario_json(pitl_main, repo_root):
    r = pitl_main(
        "analyze",
        "scenarios/pitch_step.toml",
        "--orders",
        "2,8",
        "--json",
        "--no-plots",
        cwd=repo_root,
    )
    assert r.returncode == 0, r.stderr
    data = json.loads(r.stdout)
    keys = {
        "crossover_rad_s",
        "phase_margin_deg",
        "gain_margin",
        "critical_gain",
        "pio_freq_rad_s",
        "gain_margin_lower",
        "critical_gain_lower",
        "closed_loop_stable",
        "unstable_closed_loop_poles",
        "open_loop_unstable_poles",
        "gain_crossings",
        "phase_crossings",
        "phase_crossings_complete_to_rad_s",
        "warnings",
    }
    assert set(data["exact"]) == keys
    assert data["exact"]["closed_loop_stable"] is True and data["warnings"] == []
    assert set(data["orders"]) == {"2", "8"}
    assert set(data["orders"]["2"]) == keys | {"closed_loop_poles"}
    assert all(len(p) == 2 and p[0] < 0 for p in data["orders"]["8"]["closed_loop_poles"])
    assert data["exact"]["critical_gain"] == pytest.approx(data["orders"]["8"]["critical_gain"], rel=1e-6)
    assert data["plant"]["source"] == "jsbsim:c172p:cruise"


def _pade_gain_margin(order: int, gain: float, tau: float) -> float:
    """Gain margin of gain P(s)/s, P the [n/n] Padé of e^{-s tau} (closed-form coefficients).

    P(x) = D(-x)/D(x), x = s tau, D(x) = sum_k (2n-k)! n! / ((2n)! k! (n-k)!) x^k (e.g. Golub
    and Van Loan, Matrix Computations, 11.3.1). P is all-pass, so the margin is w180/gain where
    arg P(j w180) = -90 deg, i.e. arg D(j w180 tau) = 45 deg (arg D rises monotonically).
    """
    f = math.factorial
    coeffs = [f(2 * order - k) * f(order) / (f(2 * order) * f(k) * f(order - k)) for k in range(order + 1)]

    def arg_minus_45_deg(x: float) -> float:
        return float(np.angle(np.polynomial.polynomial.polyval(1j * x, coeffs))) - math.pi / 4

    return scipy.optimize.brentq(arg_minus_45_deg, 1e-9, 2.5, xtol=1e-15, rtol=1e-15) / tau / gain


def test_user_plant_closed_form(pitl_main):
    wc, tau = 2.0, 0.2
    r = pitl_main(
        "analyze",
        "--num",
        "1",
        "--den",
        "1,0",
        "--pilot",
        "P-TD",
        "--param",
        f"Kp={wc}",
        "--tau",
        tau,
        "--orders",
        "1,2,4,8",
        "--json",
        "--no-plots",
    )
    assert r.returncode == 0, r.stderr
    data = json.loads(r.stdout)
    # L = wc e^{-s tau}/s: |L(j wc)| = 1 exactly, PM = 90 deg - wc tau; the crossover is solved to
    # rounding and dPM/dw = tau rad = 11.5 deg per rad/s, so 1e-9 deg leaves room for a 1e-10 error
    assert data["exact"]["crossover_rad_s"] == pytest.approx(wc, rel=1e-12)
    assert data["exact"]["phase_margin_deg"] == pytest.approx(90 - math.degrees(wc * tau), abs=1e-9)
    assert data["exact"]["gain_margin"] == pytest.approx(math.pi / (2 * wc * tau), rel=1e-12)
    for n in (1, 2, 4, 8):
        assert data["orders"][str(n)]["gain_margin"] == pytest.approx(
            _pade_gain_margin(n, wc, tau), rel=1e-10
        )
    errors = [abs(data["orders"][n]["gain_margin"] - data["exact"]["gain_margin"]) for n in "1248"]
    assert errors == sorted(errors, reverse=True)


def test_crossover_tuning(pitl_main, tmp_path):
    r = pitl_main(
        "analyze",
        "--num",
        "3",
        "--den",
        "1,0",
        "--pilot",
        "crossover",
        "--param",
        "Kp=1",
        "--param",
        "element=rate",
        "--tau",
        "0.3",
        "--crossover",
        "2.5",
        "--out",
        tmp_path,
    )
    assert r.returncode == 0, r.stderr
    assert "Kp = 0.833333" in r.stdout
    assert (tmp_path / "plant_bode.png").exists()
    exact = next(line for line in r.stdout.splitlines() if line.strip().startswith("exact"))
    assert float(exact.split()[1]) == pytest.approx(2.5, rel=1e-5)


@pytest.mark.parametrize(
    "args, message",
    [
        (["--num", "1,0,0", "--den", "1,0"], "improper"),
        (["--num", "", "--den", "1,0"], "argument --num: no coefficient in ''"),
        (["--num", "1", "--den", "0"], "denominator is zero"),
        (
            ["--num", "1", "--den", "1,0", "--tau", "0"],
            "argument --tau: the delay must be a number in [0.0001, 10] s",
        ),
        (
            ["--num", "1", "--den", "1,0", "--tau", "-0.2"],
            "argument --tau: the delay must be a number in [0.0001, 10] s",
        ),
        (
            ["--num", "1", "--den", "1,0", "--pilot", "XX", "--param", "Kp=1"],
            "argument --pilot: invalid choice: 'XX'",
        ),
        (["--num", "1", "--den", "1,0", "--param", "Kp=1", "--orders", "0"], "orders"),
        (["--num", "1", "--den", "1,0", "--param", "Kp=1", "--orders", "a"], "orders"),
        (["--num", "x", "--den", "1,0"], "argument --num: 'x' is not a finite number"),
        (["--num", "1"], "--num and --den go together"),
        (["--num", "1", "--den", "1,0"], "needs parameter 'Kp'"),
        (["nosuch_scenario"], "not found"),
        ([], "give a SCENARIO"),
        (["pitch_step", "--tau", "0"], "argument --tau: the delay must be a number in [0.0001, 10] s"),
        (["pitch_step", "--pilot", "YY"], "argument --pilot: invalid choice: 'YY'"),
    ],
)
def test_bad_input_is_one_line_and_exit_2(pitl_main, tmp_path, args, message):
    r = pitl_main("analyze", *args, "--out", tmp_path)
    assert r.returncode == 2, (r.stdout, r.stderr)
    assert r.stderr.count("\n") == 1 and "Traceback" not in r.stderr
    assert message in r.stderr


def test_slow_crossover_is_found(pitl_main):
    # 0.5 e^{-0.01 s}/s: exact crossover 0.5 rad/s, PM 89.7135 deg (the old grid missed it)
    r = pitl_main(
        "analyze",
        "--num",
        "1",
        "--den",
        "1,0",
        "--param",
        "Kp=0.5",
        "--tau",
        "0.01",
        "--orders",
        "4",
        "--json",
        "--no-plots",
    )
    assert r.returncode == 0, r.stderr
    exact = json.loads(r.stdout)["exact"]
    assert exact["crossover_rad_s"] == pytest.approx(0.5, rel=1e-12)
    assert exact["phase_margin_deg"] == pytest.approx(90 - math.degrees(0.005), abs=1e-9)
    assert exact["gain_crossings"] == [
        {
            "omega_rad_s": pytest.approx(0.5, rel=1e-12),
            "phase_margin_deg": pytest.approx(90 - math.degrees(0.005)),
        }
    ]
    first = exact["phase_crossings"][0]
    assert first["omega_rad_s"] == pytest.approx(math.pi / 0.02, rel=1e-12)
    assert first["gain_margin"] == pytest.approx(math.pi / 0.01, rel=1e-12)


def test_unstable_loop_is_flagged_not_given_margins(pitl_main):
    # 20 e^{-0.2 s}/s: Kτ = 4 > π/2, two right-half-plane closed-loop poles
    args = [
        "analyze",
        "--num",
        "1",
        "--den",
        "1,0",
        "--param",
        "Kp=20",
        "--tau",
        "0.2",
        "--orders",
        "8",
        "--no-plots",
    ]
    r = pitl_main(*args, "--json")
    assert r.returncode == 0, r.stderr
    data = json.loads(r.stdout)
    for row in (data["exact"], data["orders"]["8"]):
        assert row["closed_loop_stable"] is False and row["unstable_closed_loop_poles"] == 2
        assert row["gain_margin"] is None and row["phase_margin_deg"] is None and row["critical_gain"] is None
    assert sum(p[0] > 0 for p in data["orders"]["8"]["closed_loop_poles"]) == 2
    assert "warning: exact delay: the closed loop is unstable at Kp = 20" in r.stderr
    table = pitl_main(*args)
    assert table.returncode == 0
    exact = next(line.split() for line in table.stdout.splitlines() if line.strip().startswith("exact"))
    assert exact[1] == "20" and exact[2:4] == ["-", "-"] and exact[7] == "no"
    assert "critical pilot gain" not in table.stdout
    assert table.stderr.count("warning:") == 2


def test_conditionally_stable_loop_reports_both_gain_limits(pitl_main):
    # (40 s² + 80 s + 40)/(0.1 s⁴ + s³): stable only for gains between two limits
    r = pitl_main(
        "analyze",
        "--num",
        "40,80,40",
        "--den",
        "0.1,1,0,0,0",
        "--param",
        "Kp=1",
        "--tau",
        "0.01",
        "--orders",
        "8",
        "--json",
        "--no-plots",
    )
    assert r.returncode == 0, r.stderr
    exact = json.loads(r.stdout)["exact"]
    assert exact["closed_loop_stable"] is True
    assert 0 < exact["gain_margin_lower"] < 1 < exact["gain_margin"]
    assert exact["critical_gain_lower"] == pytest.approx(exact["gain_margin_lower"])


def test_negative_gain_is_warned(pitl_main):
    r = pitl_main(
        "analyze",
        "--num",
        "1",
        "--den",
        "1,1",
        "--param",
        "Kp=-2",
        "--tau",
        "0.1",
        "--orders",
        "4",
        "--json",
        "--no-plots",
    )
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout)["exact"]["closed_loop_stable"] is False
    assert "Kp = -2 < 0" in r.stderr


def test_unreachable_crossover_says_so(pitl_main, tmp_path):
    # |L| is infinite at 1 rad/s for 1/(s²+1): no gain puts the crossover there
    r = pitl_main(
        "analyze", "--num", "1", "--den", "1,0,1", "--param", "Kp=1", "--crossover", "1", "--out", tmp_path
    )
    assert r.returncode == 2 and "crossover frequency 1 rad/s cannot be reached" in r.stderr
    # 5 rad/s on 3/s with τ = 0.4 needs Kp = 5/3: Kτω = 2 > π/2, unstable
    r = pitl_main(
        "analyze",
        "--num",
        "3",
        "--den",
        "1,0",
        "--param",
        "Kp=1",
        "--tau",
        "0.4",
        "--crossover",
        "5",
        "--no-plots",
    )
    assert r.returncode == 0, r.stderr
    assert (
        "--crossover 5: the gain Kp = 1.66667" in r.stderr
        and "cannot be reached with a stable loop" in r.stderr
    )
