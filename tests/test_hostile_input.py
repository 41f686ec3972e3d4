"""Hostile input: every bad value is one line and exit 2 (or a pitl error from the API).

Each case names the key or flag and the value in its message; no raw library text reaches the user. Nothing here flies
JSBSim for more than half a second: validation happens before anything is flown.
The commands run in this process (``pitl_main``); a closed stdout needs a real process.
"""

from __future__ import annotations

import math
import os
import re
import subprocess

import pytest

from pilots import DelaySpec, ExactDelay, LinearBlock, PadeApproximant, PadeDelay, PilotSpec, discretise
from pilots.errors import ConfigError, ConfigTypeError, PitlError

RAW_TEXTS = (
    "Traceback",
    "MemoryError",
    "Maximum allowed size exceeded",
    "codec can't decode",
    "object is not iterable",
    "could not convert string to float",
    "embedded null byte",
    "Unable to allocate",
    "OverflowError",
    "Numerical result out of range",
)


@pytest.fixture
def bad_input(one_line_exit_2):
    """``bad_input(out, *shown)``: ``one_line_exit_2``, and no raw library text (:data:`RAW_TEXTS`)."""

    def check(out: subprocess.CompletedProcess, *shown: str) -> str:
        line = one_line_exit_2(out, *shown)
        for raw in RAW_TEXTS:
            assert raw not in out.stderr, (raw, out.stderr)
        return line

    return check


# -- scenario keys overridden on the command line -------------------------------------------
# (scenario, overrides, texts the one-line message must contain: key, allowed range, value)
SET_CASES = [
    ("pitch_step", ["duration_s=inf"], ["'duration_s'", "(0, 3600] s", "got inf"]),
    ("pitch_step", ["duration_s=1e400"], ["'duration_s'", "(0, 3600] s", "got inf"]),
    ("pitch_step", ["duration_s=1e10"], ["'duration_s'", "(0, 3600] s", "got 10000000000.0"]),
    ("pitch_step", ["duration_s=nan"], ["'duration_s'", "(0, 3600] s", "got nan"]),
    ("pitch_step", ["duration_s=" + "9" * 5000], ["'duration_s'", "must be a number"]),
    ("pitch_step", ["rate_hz=inf"], ["'rate_hz'", "[10, 1000] Hz", "got inf"]),
    ("pitch_step", ["rate_hz=1e300"], ["'rate_hz'", "[10, 1000] Hz", "got 1e+300"]),
    (
        "pitch_step",
        ["rate_hz=10", "duration_s=0.05"],
        ["pilot step", "pilot_divisor/rate_hz = 0.1 s", "'duration_s' = 0.05"],
    ),
    (
        "pitch_step",
        ["pilot_divisor=100", "duration_s=0.5"],
        ["pilot step", "0.833333 s", "'duration_s' = 0.5"],
    ),
    ("pitch_step", ["pilot_divisor=10000000"], ["'pilot_divisor'", "1..100", "got 10000000"]),
    ("pitch_step", ["pilot.delay.tau=1e9"], ["'pilot.delay.tau'", "[0.0001, 10] s", "got 1000000000.0"]),
    (
        "pitch_step",
        ['pilot.delay.kind="pade"', "pilot.delay.order=2", "pilot.delay.tau=1e-310"],
        ["'pilot.delay.tau'", "[0.0001, 10] s", "got 1e-310"],
    ),
    (
        "pitch_step",
        ['pilot.delay.kind="pade"', "pilot.delay.order=100000"],
        ["'pilot.delay.order'", "1..500", "got 100000"],
    ),
    ("pitch_step", ["pilot.params={Kp=1e200}"], ["'pilot'", "Kp", "[-10000, 10000]", "got 1e+200"]),
    (
        "pitch_step",
        ['pilot.kind="PD-2O-TD"', "pilot.params={Kp=0.04,Tp=1,wn=1e200,zeta=0.7}"],
        ["'pilot'", "wn", "[0.001, 10000] rad/s", "got 1e+200"],
    ),
    ("pitch_step", ['pilot.params.Kp="abc"'], ["'pilot'", "Kp", "got 'abc'"]),
    (
        "pitch_sum_of_sines",
        ["task.command.n_sines=100000000"],
        ["'task.command.n_sines'", "1..100", "got 100000000"],
    ),
    (
        "pitch_sum_of_sines",
        ["task.command.w_min_rad_s=5.0", "task.command.w_max_rad_s=1.0"],
        ["'task.command.w_min_rad_s' (5.0)", "'task.command.w_max_rad_s' (1.0)"],
    ),
    (
        "pitch_step",
        ["task.command.amplitude_deg=1e300"],
        ["'task.command.amplitude_deg'", "[-90, 90] deg", "got 1e+300"],
    ),
    ("pitch_step", ["seed=-1"], ["'seed'", "0..2147483647", "got -1"]),
    (
        "pitch_step",
        ["trim_overrides.altitude_ft=1e9"],
        ["'trim_overrides.altitude_ft'", "[-1000, 60000] ft", "got 1000000000.0"],
    ),
    (
        "glide_path_c172p",
        ["task.start_distance_nmi=1e12"],
        ["'task.start_distance_nmi'", "(0, 100] nmi", "got 1000000000000.0"],
    ),
    (
        "glide_path_c172p",
        ["task.outer_pilot.params={Kp=0.08,T1=1e-300}"],
        ["'task.outer_pilot'", "T1", "[0.0001, 1000] s", "got 1e-300"],
    ),
    ("glide_path_c172p", ["task.autothrottle.kp=inf"], ["'task.autothrottle.kp'", "[0, 100]", "got inf"]),
    ("pitch_step", ['name="../../escaped"'], ["'name'", "plain file name", "got '../../escaped'"]),
    ("pitch_step", ['name="' + "n" * 300 + '"'], ["'name'", "at most 100 bytes", "got 300 bytes"]),
    ("pitch_step", ['aircraft="../aircraft/c172p"'], ["unknown aircraft '../aircraft/c172p'"]),
]


@pytest.mark.parametrize(
    "scenario, overrides, shown", SET_CASES, ids=[f"{s}:{' '.join(o)[:40]}" for s, o, _ in SET_CASES]
)
@pytest.mark.jsbsim
def test_hostile_set_overrides(bad_input, pitl_main, tmp_path, scenario, overrides, shown):
    args = ["run", scenario, "--out", tmp_path, "--no-log"]
    for o in overrides:
        args += ["--set", o]
    out = pitl_main(*args)
    bad_input(out, *shown)
    assert not list(tmp_path.glob("**/*.mcap"))


# -- command-line flags -------------------------------------------------------------------------
FLAG_CASES = [
    (["run", "pitch_step", "--duration", "inf"], ["'duration_s'", "(0, 3600] s", "got inf"]),
    (["run", "pitch_step", "--duration", "1e400"], ["'duration_s'", "got inf"]),
    (
        ["run", "pitch_step", "--tau", "1e9"],
        ["argument --tau: the delay must be a number in [0.0001, 10] s", "got 1000000000.0"],
    ),
    (["run", "pitch_step", "--tau", "abc"], ["argument --tau: 'abc' is not a number"]),
    (["run", "pitch_step", "--delay", "pade:0"], ["'pade:0'", "1..500", "got '0'"]),
    (["run", "pitch_step", "--delay", "pade:1e9"], ["'pade:1e9'", "1..500", "got '1e9'"]),
    (
        ["pade", "--tau", "1e-310", "--order", "2", "--json"],
        ["argument --tau: the delay must be a number in [0.0001, 10] s", "got 1e-310"],
    ),
    (["pade", "--tau", "0.5", "--order", "2", "--dt", "1e-300"], ["dt", "[1e-06, 10] s", "got 1e-300"]),
    (["pade", "--tau", "0.5", "--order", "2", "--dt", "inf"], ["dt", "[1e-06, 10] s", "got inf"]),
    (
        ["order", "--num", "1", "--den", "1", "1", "--tau", "1e-310", "--delta", "0.01"],
        ["argument --tau: the delay must be a number in [0.0001, 10] s", "got 1e-310"],
    ),
    # below 1e-12 the order search never ends (the error is rounding noise): stated range instead
    (
        ["order", "--num", "10", "--den", "0.4", "1", "--tau", "0.5", "--delta", "1e-300"],
        ["delta", "[1e-12, 1e+06]", "got 1e-300"],
    ),
    (
        ["order", "--num", "1e308", "--den", "1e-308", "1", "--tau", "0.5", "--delta", "0.01"],
        ["G0 coefficients", "gain num[0]/den[0] = inf"],
    ),
]


@pytest.mark.parametrize(
    "args, shown",
    [pytest.param(a, s, marks=[pytest.mark.jsbsim] if a[0] == "run" else []) for a, s in FLAG_CASES],
    ids=[" ".join(a)[:50] for a, _ in FLAG_CASES],
)
def test_hostile_flags(bad_input, pitl_main, tmp_path, args, shown):
    if args[0] == "run":
        args = [*args, "--out", tmp_path, "--no-log"]
    bad_input(pitl_main(*args), *shown)


# -- scenario files written here ----------------------------------------------------------------
STEP_TASK = '[task]\ntype = "pitch"\ncommand = { type = "step" }\n'
FILE_CASES = [
    ("utf8", b'name = "\xff\xfe"\n' + STEP_TASK.encode(), ["not UTF-8 text"]),
    ("inf", ("duration_s = inf\n" + STEP_TASK).encode(), ["'duration_s'", "(0, 3600] s", "got inf"]),
    (
        "nul",
        ('aircraft = "c172p\\u0000"\n' + STEP_TASK).encode(),
        ["'aircraft'", "unknown aircraft 'c172p\\x00'"],
    ),
    (
        "sines",
        b'[task]\ntype = "pitch"\ncommand = { type = "sum_of_sines", n_sines = 100000000 }\n',
        ["'task.command.n_sines'", "1..100", "got 100000000"],
    ),
    (
        "bigint",
        ("duration_s = " + "9" * 30 + "\n" + STEP_TASK).encode(),
        ["'duration_s'", "(0, 3600] s", "got 1e+30"],
    ),
    ("nested", b"x = " + b"[" * 5000 + b"]" * 5000 + b"\n", ["invalid TOML"]),
    ("name", ('name = "a/b"\n' + STEP_TASK).encode(), ["'name'", "plain file name", "got 'a/b'"]),
]


@pytest.mark.parametrize("label, content, shown", FILE_CASES, ids=[c[0] for c in FILE_CASES])
@pytest.mark.jsbsim
def test_hostile_scenario_files(bad_input, pitl_main, tmp_path, label, content, shown):
    path = tmp_path / f"{label}.toml"
    path.write_bytes(content)
    out = pitl_main("run", path, "--out", tmp_path / "out", "--no-log")
    bad_input(out, str(path), *shown)


@pytest.mark.jsbsim
def test_a_missing_scenario_path_is_an_error_not_the_shipped_one(bad_input, pitl_main, tmp_path):
    missing = tmp_path / "nowhere" / "pitch_step.toml"
    out = pitl_main("run", missing, "--out", tmp_path, "--duration", "0.2", "--no-log")
    bad_input(out, f"scenario '{missing}' not found")
    out = pitl_main(
        "run", "pitch_step.toml", "--out", tmp_path, "--duration", "0.2", "--no-log", cwd=tmp_path
    )  # a path relative to the cwd, which has no such file
    bad_input(out, "scenario 'pitch_step.toml' not found")


@pytest.mark.jsbsim
def test_scenario_name_never_writes_outside_out(bad_input, pitl_main, tmp_path):
    out_dir = tmp_path / "a" / "b"
    out = pitl_main(
        "run",
        "pitch_step",
        "--out",
        out_dir,
        "--duration",
        "0.2",
        "--set",
        'name="../../escaped"',
    )
    bad_input(out, "'name'", "'../../escaped'")
    assert not [p for p in tmp_path.rglob("*") if p.is_file()]


@pytest.mark.jsbsim
def test_default_name_from_a_hostile_file_name_is_rejected(bad_input, pitl_main, tmp_path):
    path = tmp_path / (".hidden" + ".toml")
    path.write_text(STEP_TASK)
    out = pitl_main("run", path, "--out", tmp_path / "out", "--no-log")
    bad_input(out, "'name'", "defaults to the file name", "got '.hidden'")


# -- OS errors on outputs ------------------------------------------------------------------------
@pytest.mark.jsbsim
def test_outputs_in_the_way_are_one_line_naming_the_path(bad_input, pitl_main, tmp_path):
    a_file = tmp_path / "a_file"
    a_file.write_text("x")
    bad_input(
        pitl_main("run", "pitch_step", "--out", a_file, "--duration", "0.2"),
        f"--out '{a_file}' is a file, not a folder",
    )
    bad_input(
        pitl_main("run", "pitch_step", "--out", a_file / "sub", "--duration", "0.2"),
        f"'{a_file / 'sub'}'",
        "Not a directory",
    )
    out_dir = tmp_path / "out"
    (out_dir / "pitch_step_c172p_exact.mcap").mkdir(parents=True)  # a folder where the log goes
    out = pitl_main("run", "pitch_step", "--out", out_dir, "--duration", "0.2")
    bad_input(out, str(out_dir / "pitch_step_c172p_exact.mcap"), "Is a directory")


@pytest.mark.jsbsim
def test_review_output_in_the_way(bad_input, pitl_main, tmp_path):
    assert pitl_main("run", "pitch_step", "--out", tmp_path, "--duration", "0.2").returncode == 0
    bad_input(pitl_main("review", tmp_path, "-o", tmp_path), f"-o '{tmp_path}' is a folder, not a file")
    blocker = tmp_path / "blocker"
    blocker.write_text("x")
    bad_input(pitl_main("review", tmp_path, "-o", blocker / "r.rrd"), f"'{blocker}' is a file, not a folder")


# -- closed stdout and internal errors ----------------------------------------------------------
def test_closed_stdout_exits_141_quietly(pitl_script):
    read_end, write_end = os.pipe()
    os.close(read_end)  # nobody will read: the first write fails with EPIPE
    try:
        out = subprocess.run(
            [str(pitl_script), "pade", "--tau", "0.5", "--order", "4", "--json"],
            stdout=write_end,
            stderr=subprocess.PIPE,
            text=True,
            timeout=60,
        )
    finally:
        os.close(write_end)
    assert out.returncode == 141 and out.stderr == ""


INJECTED = "injected: an internal invariant failed"


@pytest.fixture
def broken_pade(monkeypatch):
    """``broken_pade(exc_type)``: ``pitl pade``'s report raises ``exc_type(INJECTED)`` from inside."""
    import sim.cli.pade_cmd as pade_cmd

    def install(exc_type: type[BaseException]) -> list[str]:
        def broken(*args, **kwargs):
            raise exc_type(INJECTED)

        monkeypatch.setattr(pade_cmd, "report", broken)
        return ["pade", "--tau", "0.5", "--order", "2"]

    return install


# an OSError naming no path is pitl's own failure (a socket, a pipe, a worker), not the user's
@pytest.mark.parametrize("exc", [TypeError, ValueError, KeyError, OSError, ConnectionResetError])
def test_internal_errors_are_a_traceback_and_exit_3(pitl_main, broken_pade, exc):
    out = pitl_main(*broken_pade(exc))
    assert out.returncode == 3, out.stderr
    assert "Traceback (most recent call last)" in out.stderr
    assert f"{exc.__name__}: " in out.stderr and INJECTED in out.stderr
    last = out.stderr.strip().splitlines()[-1]
    assert last == "pitl: internal error (a bug): please report it with the traceback above"


def test_a_pitl_error_from_inside_a_command_stays_exit_2(pitl_main, broken_pade):
    out = pitl_main(*broken_pade(ConfigError))
    assert out.returncode == 2 and out.stderr == f"pitl: error: {INJECTED}\n"


def test_an_os_error_on_a_path_is_exit_2_naming_it(pitl_main, broken_pade, tmp_path):
    """The user's file or folder (``filename`` set): one line with the path and the reason."""
    missing = tmp_path / "nowhere" / "input.csv"

    def not_found(_message: str) -> OSError:
        return FileNotFoundError(2, "No such file or directory", str(missing))

    out = pitl_main(*broken_pade(not_found))  # type: ignore[arg-type]
    assert out.returncode == 2 and out.stdout == ""
    assert out.stderr == f"pitl: error: {str(missing)!r}: No such file or directory\n"

    def renamed(_message: str) -> OSError:
        return IsADirectoryError(21, "Is a directory", "a.partial", None, str(tmp_path))

    out = pitl_main(*broken_pade(renamed))  # type: ignore[arg-type]
    assert out.returncode == 2
    assert out.stderr == f"pitl: error: 'a.partial' -> {str(tmp_path)!r}: Is a directory\n"


def test_a_missing_input_file_is_one_line_naming_it(bad_input, pitl_main, tmp_path):
    missing = tmp_path / "nowhere" / "run.csv"
    out = pitl_main("identify", missing, "--model", "P-TD", "--no-plots")
    bad_input(out, str(missing), "no such file")


# -- the API checks too -----------------------------------------------------------------------
API_CASES = [
    (
        lambda: ExactDelay(1e9, 0.01),
        ConfigError,
        r"tau must be a number in \[0.0001, 10\] s, got 1000000000.0",
    ),
    (lambda: ExactDelay(10.0, 1e-6), ConfigError, r"keeps 1e\+07 samples; at most 1000000"),
    (lambda: ExactDelay(0.3, 1e-300), ConfigError, r"dt must be a number in \[1e-06, 10\] s, got 1e-300"),
    (lambda: PadeApproximant(1e-310, 2), ConfigError, r"tau must be .*got 1e-310"),
    (lambda: PadeApproximant(0.5, 10**30), ConfigError, r"order must be an integer in 1..500"),
    (
        lambda: PadeApproximant(10**400, 2),
        ConfigError,
        r"tau must be a finite number, got an integer of about 401 digits",
    ),
    (lambda: PadeDelay(0.3, 2, math.inf), ConfigError, r"dt must be .*got inf"),
    (lambda: DelaySpec("exact", 1e9), ConfigError, r"tau must be .*got 1000000000.0"),
    (lambda: DelaySpec("exact", "0.3"), ConfigTypeError, r"tau must be a real number, got '0.3'"),
    (
        lambda: PilotSpec("PD-2O-TD", {"Kp": 1, "Tp": 1, "wn": 1e200, "zeta": 0.7}),
        ConfigError,
        r"PD-2O-TD parameter wn must be a number in \[0.001, 10000\] rad/s, got 1e\+200",
    ),
    (lambda: PilotSpec("P-TD", 3), ConfigTypeError, r"parameters must be a mapping"),
    (lambda: PilotSpec("P-TD", {"Kp": 1}, "exact"), ConfigTypeError, r"delay must be a DelaySpec"),
    (
        lambda: discretise([["a"]], [[1.0]], [[1.0]], [[0.0]], 0.1),
        ConfigTypeError,
        r"matrix A must hold real numbers",
    ),
    (
        lambda: LinearBlock([[math.nan]], [[1.0]], [[1.0]], [[0.0]], 0.1),
        ConfigError,
        r"matrix Ad must hold finite numbers, got nan",
    ),
]


@pytest.mark.parametrize("call, exc, match", API_CASES, ids=[m[:40] for _, _, m in API_CASES])
def test_api_checks(call, exc, match):
    with pytest.raises(exc, match=match) as info:
        call()
    assert isinstance(info.value, PitlError)
    assert not any(raw in str(info.value) for raw in RAW_TEXTS)


def _runspec_config(**changes):
    import scenarios

    config = scenarios.load("pitch_step")
    for key, value in changes.items():
        node = config
        *parents, last = key.split(".")
        for k in parents:
            node = node[k]
        node[last] = value
    return config


@pytest.mark.parametrize(
    "key, value, shown",
    [
        ("rate_hz", 1e300, r"'rate_hz' must be in \[10, 1000\] Hz, got 1e\+300"),
        ("duration_s", math.inf, r"'duration_s' must be in \(0, 3600\] s, got inf"),
        ("pilot.delay.tau", 1e9, r"'pilot.delay.tau' must be in \[0.0001, 10\] s"),
        ("name", "../x", r"'name' must be a plain file name"),
        ("pilot.params", {"Kp": 1e200}, r"'pilot': P-TD parameter Kp must be a number in \[-10000, 10000\]"),
    ],
)
def test_runspec_from_config_checks(key, value, shown):
    from sim.engine.spec import RunSpec

    with pytest.raises(ConfigError, match=shown):
        RunSpec.from_config(_runspec_config(**{key: value}))


def test_runspec_from_scenario_checks_the_api_numbers():
    from sim.engine.spec import RunSpec

    with pytest.raises(ConfigTypeError, match="duration must be a real number, got 'long'"):
        RunSpec.from_scenario("pitch_step", duration="long")
    with pytest.raises(ConfigError, match=r"'duration_s' must be in \(0, 3600\] s, got inf"):
        RunSpec.from_scenario("pitch_step", duration=math.inf)


def test_every_numeric_scenario_key_has_a_stated_range():
    """The range table covers every number and integer key of every schema (one table)."""
    import scenarios
    from scenarios import commands
    from scenarios.schema import Field

    def numeric_keys(schema, prefix):
        for key, sub in schema.items():
            if isinstance(sub, dict):
                yield from numeric_keys(sub, f"{prefix}{key}.")
            elif isinstance(sub, Field) and (float in sub.types or int in sub.types) and str not in sub.types:
                yield f"{prefix}{key}"

    keys = set(numeric_keys(scenarios.TOP_SCHEMA, ""))
    keys |= set(numeric_keys(scenarios.GLIDE_PATH_SCHEMA, "task."))
    for schema in commands.SCHEMAS.values():
        keys |= set(numeric_keys(schema, "task.command."))
    missing = sorted(keys - set(scenarios.RANGES))
    assert not missing, missing
    for key, allowed in scenarios.RANGES.items():  # bounded: inf and nan never pass
        assert not allowed.test(math.inf) and not allowed.test(-math.inf) and not allowed.test(math.nan), key
    assert re.fullmatch(r"in \(0, 3600\] s", scenarios.RANGES["duration_s"].describe())


def test_a_broken_pipe_elsewhere_is_not_taken_for_a_closed_stdout(broken_pade, capfd):
    """Only a stdout nobody reads exits 141 quietly; another pipe's EPIPE (a worker, a socket:
    no path of the user's) is a bug of pitl's: traceback and exit 3, not bad input.

    ``capfd``: stdout is a real file descriptor (a file someone reads), as in a process.
    """
    from sim.cli import main

    assert main(broken_pade(BrokenPipeError)) == 3
    err = capfd.readouterr().err
    assert "Traceback (most recent call last)" in err and f"BrokenPipeError: {INJECTED}" in err
    assert err.strip().splitlines()[-1].startswith("pitl: internal error (a bug)")
    assert "pitl: error:" not in err


def test_a_bare_shipped_name_wins_over_a_folder_of_that_name(tmp_path):
    """``pitl run pitch_step --out pitch_step`` twice: the second run still finds the scenario."""
    import scenarios

    (tmp_path / "pitch_step").mkdir()
    cwd = os.getcwd()
    os.chdir(tmp_path)
    try:
        assert scenarios.resolve("pitch_step") == scenarios.folder() / "pitch_step.toml"
        with pytest.raises(ConfigError, match="scenario 'pitch_step/' is a folder"):
            scenarios.resolve("pitch_step/")
        with pytest.raises(ConfigError, match=re.escape("scenario './pitch_step.toml' not found")):
            scenarios.resolve("./pitch_step.toml")
    finally:
        os.chdir(cwd)
