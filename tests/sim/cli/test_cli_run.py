"""`pitl run` and `pitl aircraft` through the console script."""

import json

import pytest

pytestmark = pytest.mark.jsbsim


def test_compare_json_and_png(pitl, tmp_path):
    out = pitl(
        "run",
        "pitch_step",
        "--compare",
        "exact,pade:1,pade:2,pade:4,pade:8",
        "--duration",
        "10",
        "--out",
        tmp_path,
        "--json",
    )
    assert out.returncode == 0, out.stderr
    data = json.loads(out.stdout)
    assert data["baseline"] == "exact"
    assert [r["delay"] for r in data["runs"]] == ["pade:1", "pade:2", "pade:4", "pade:8"]
    devs = [r["deviation"]["max_abs_dtheta_deg"] for r in data["runs"]]
    assert devs == sorted(devs, reverse=True)
    for r in data["runs"]:
        assert set(r["deviation"]) == {"max_abs_dtheta_deg", "rms_dtheta_deg", "max_abs_delevator"}
    png = tmp_path / "pitch_step_compare.png"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_single_run_json(pitl, tmp_path):
    out = pitl(
        "run",
        "pitch_step",
        "--delay",
        "pade:3",
        "--tau",
        "0.25",
        "--duration",
        "5",
        "--out",
        tmp_path,
        "--json",
    )
    assert out.returncode == 0, out.stderr
    data = json.loads(out.stdout)
    assert set(data) >= {"status", "reason", "metrics", "spec"}
    assert data["spec"]["pilot"]["delay"] == {"kind": "pade", "order": 3, "tau": 0.25, "method": "foh"}


def test_glide_path_json_has_gates(pitl, tmp_path):
    out = pitl("run", "glide_path_c172p", "--out", tmp_path, "--json")
    assert out.returncode == 0, out.stderr
    gates = json.loads(out.stdout)["metrics"]["glide_dev_ft_at_agl"]
    assert set(gates) == {"1000", "500", "200", "100"}
    assert all(abs(v) < 15 for v in gates.values())


def test_failed_run_exits_1(pitl, tmp_path):
    out = pitl("run", "pitch_step", "--set", "pilot.params.Kp=0.12", "--duration", "30", "--out", tmp_path)
    assert out.returncode == 1
    assert "diverged" in out.stdout


def test_aircraft_list(pitl):
    out = pitl("aircraft")
    assert out.returncode == 0
    for name in ("c172p", "c172x", "f16", "737", "global5000"):
        assert name in out.stdout


@pytest.mark.parametrize(
    "args, shown",
    [
        (["--aircraft", "b52"], "argument --aircraft: invalid choice: 'b52'"),
        (["--set", "task.command.amplitud=3"], "unknown key 'task.command.amplitud'"),
        (["--set", 'duration_s="long"'], "'duration_s' must be a number"),
        (["--pilot", "PID"], "unknown pilot kind 'PID'"),
        (["--pilot", "nosuchmodule:Pilot"], "cannot import module 'nosuchmodule'"),
        (["--delay", "pade:0"], "'pade:0'"),
        (["--delay", "pade:x"], "'pade:x'"),
        (["--delay", "fast"], "'fast'"),
        (["--duration", "-5"], "--duration must be > 0 s, got -5"),
        (["--tau", "0"], "argument --tau: the delay must be a number in [0.0001, 10] s, got 0.0"),
        (["--set", "trim_overrides.speed_kts=25"], "cannot be trimmed"),
        (["--compare", "pade:1,pade:1"], "twice"),
    ],
)
def test_bad_input_is_one_line_exit_2(pitl, tmp_path, args, shown):
    out = pitl("run", "pitch_step", "--out", tmp_path, *args)
    assert out.returncode == 2, out.stdout + out.stderr
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and shown in lines[0], out.stderr
    assert out.stdout == ""


def test_unknown_scenario_file(pitl, tmp_path):
    out = pitl("run", tmp_path / "nope.toml", "--out", tmp_path)
    assert out.returncode == 2 and "not found" in out.stderr


def test_bad_turbulence_is_one_line(pitl, tmp_path):
    out = pitl("run", "pitch_step", "--out", tmp_path, "--set", 'turbulence.type="storm"')
    assert out.returncode == 2 and "'turbulence.type' must be one of" in out.stderr
    out = pitl("run", "pitch_step", "--out", tmp_path, "--set", "turbulence.severity=9")
    assert out.returncode == 2 and "'turbulence.severity' must be an integer in 0..7, got 9" in out.stderr


def test_run_logs_to_mcap_by_default(pitl, tmp_path):
    from sim.logs.run_log import load_run

    out = pitl("run", "pitch_step", "--delay", "pade:2", "--duration", "4", "--out", tmp_path, "--json")
    assert out.returncode == 0, out.stderr
    log = json.loads(out.stdout)["log"]
    assert log.endswith("pitch_step_c172p_pade2.mcap")
    run_log = load_run(log)
    assert run_log.status == "completed" and run_log.signals["time"][-1] == 4.0
    quiet = pitl("run", "pitch_step", "--duration", "2", "--out", tmp_path / "q", "--no-log", "--json")
    assert json.loads(quiet.stdout)["log"] is None and not list((tmp_path / "q").glob("*.mcap"))


@pytest.mark.parametrize(
    "scenario, override, shown",
    [
        (
            "pitch_step",
            "task.command.start_s=-1.0",
            "'task.command.start_s' must be in [0, 3600] s, got -1.0",
        ),
        ("pitch_step", "pilot_divisor=0", "'pilot_divisor' must be an integer in 1..100, got 0"),
        ("pitch_step", "trim_overrides.flaps=2.0", "'trim_overrides.flaps' must be in [0, 1], got 2.0"),
        ("pitch_step", "duration_s=0.0", "'duration_s' must be in (0, 3600] s, got 0.0"),
        (
            "glide_path_c172p",
            "task.glide_slope_deg=-3.0",
            "'task.glide_slope_deg' must be in (0, 10] deg, got -3.0",
        ),
        (
            "glide_path_c172p",
            "task.runway.lat_deg=95.0",
            "'task.runway.lat_deg' must be in [-90, 90] deg, got 95.0",
        ),
        (
            "glide_path_c172p",
            "task.runway.width_ft=0.0",
            "'task.runway.width_ft' must be in (0, 1000] ft, got 0.0",
        ),
        (
            "glide_path_c172p",
            "task.start_distance_nmi=0.0",
            "'task.start_distance_nmi' must be in (0, 100] nmi, got 0.0",
        ),
    ],
)
def test_out_of_range_values_are_named(pitl, tmp_path, scenario, override, shown):
    out = pitl("run", scenario, "--out", tmp_path, "--set", override)
    assert out.returncode == 2 and shown in out.stderr and len(out.stderr.strip().splitlines()) == 1


PILOTS = """
class Fainting:
    def __init__(self, dt, after):
        self.after = int(after)
        self.reset()
    def reset(self):
        self.k = 0
    def step(self, error):
        self.k += 1
        if self.k > self.after:
            raise ZeroDivisionError("the pilot fainted")
        return 0.04 * error

class Dreaming(Fainting):
    def step(self, error):
        self.k += 1
        return float("nan") if self.k > self.after else 0.04 * error
"""


@pytest.mark.parametrize(
    "kind, reason, traceback",
    [
        ("Fainting", "ZeroDivisionError: the pilot fainted at t = 0.992 s", True),
        ("Dreaming", "pilot 'my_pilots:Dreaming' returned nan", False),
    ],
)
def test_a_pilot_class_that_fails_mid_run_exits_1_with_the_reason(
    pitl, user_module, tmp_path, kind, reason, traceback
):
    from sim.logs.run_log import load_run

    env = user_module("my_pilots", PILOTS)  # a real process: the module is found on PYTHONPATH
    out = pitl(
        "run",
        "pitch_step",
        "--pilot",
        f"my_pilots:{kind}",
        "--set",
        "pilot.params={after=120}",
        "--duration",
        "5",
        "--out",
        tmp_path / "out",
        env=env,
    )
    assert out.returncode == 1, out.stderr
    assert out.stdout.startswith(f"pitch_step: error ({reason}")
    assert "pitl: error" not in out.stderr  # not reported as bad input
    if traceback:  # the user's own frame, with the line that raised
        assert out.stderr.startswith("Traceback (most recent call last):")
        assert "my_pilots.py" in out.stderr and 'raise ZeroDivisionError("the pilot fainted")' in out.stderr
    else:
        assert out.stderr == ""
    log = load_run(tmp_path / "out" / "pitch_step_c172p_exact.mcap")
    assert log.status == "error" and reason.split(" at t")[0] in log.reason


@pytest.mark.parametrize("module, other", [("run_cmd", "fly_cmd"), ("fly_cmd", "run_cmd")])
def test_run_and_fly_commands_do_not_import_each_other(module, other):
    """What they share lives in sim.cli.flying: no import of the other, at the top or in a function."""
    import ast
    import subprocess
    import sys
    from pathlib import Path

    import sim.cli

    source = Path(sim.cli.__file__).with_name(f"{module}.py").read_text()
    imported = set()
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            imported |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom):
            imported.add(node.module or "")
            imported |= {f"{node.module}.{a.name}" for a in node.names}
    assert "sim.cli.flying" in imported  # the walk sees the imports
    assert not {f"sim.cli.{other}", f".{other}"} & imported, sorted(imported)
    code = f"import sys, sim.cli.{module}; print('sim.cli.{other}' in sys.modules)"
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert res.returncode == 0 and res.stdout.strip() == "False", res
