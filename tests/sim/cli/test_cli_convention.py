"""One command-line convention: every subcommand takes the same spellings.

The parser itself is walked (``build_parser``): every value has a ``type=`` or ``choices=``,
one flag is one kind of value, no abbreviations. Those tests need no JSBSim; the ones that
fly (or call a flying subcommand) carry the ``jsbsim`` marker.

In this process through ``sim.cli.main`` (``pitl_main``); real `pitl` processes where only a
process shows it (``sweep``'s workers, ``--version`` from the metadata on the path, ``review``).

Truth used: for L(s) = Kp·e^{-sτ}/s the gain crossover is ω_c = Kp, the phase margin
90° - Kp·τ (rad → deg) and the critical gain π/(2τ); for the paper's G0 = 10/(0.4s + 1),
τ = 0.5 s, δ = 0.002 the signed criterion on the paper's grid gives order 5 (its Table 1).
"""

from __future__ import annotations

import argparse
import csv
import importlib.metadata
import json
import math
import os
import subprocess

import pytest

import aircraft as catalogue
from pilots import KINDS
from pilots.order import CRITERIA, GRIDS
from sim.cli import build_parser
from sim.cli.arguments import parameter_values
from sim.cli.common import UsageError
from sim.review.recording import APP_ID

os.environ.setdefault("RERUN_ANALYTICS", "0")


def _json(res: subprocess.CompletedProcess) -> dict:
    assert res.returncode == 0, res.stderr
    return json.loads(res.stdout)


# -- polynomials: --num 10 --den 0.4 1 and --den 0.4,1 ------------------------------------
ANALYZE = "analyze --param Kp=2 --tau 0.3 --orders 2 --no-plots --json".split()
ORDER = "order --tau 0.5 --delta 0.002 --criterion signed --freq-grid paper --json".split()


def _check_analyze(data: dict) -> None:
    exact = data["exact"]
    assert exact["crossover_rad_s"] == pytest.approx(2.0, rel=1e-9)
    assert exact["phase_margin_deg"] == pytest.approx(90 - math.degrees(2 * 0.3), rel=1e-9)
    assert exact["critical_gain"] == pytest.approx(math.pi / (2 * 0.3), rel=1e-9)
    assert data["plant"]["num"] == [1.0] and data["plant"]["den"] == [1.0, 0.0]


def _check_order(data: dict) -> None:
    assert data["order"] == 5 and data["criterion"] == "signed"


@pytest.mark.jsbsim
@pytest.mark.parametrize(
    "command, spellings, check",
    [
        (ANALYZE, (["--num", "1", "--den", "1", "0"], ["--num", "1", "--den", "1,0"]), _check_analyze),
        (ORDER, (["--num", "10", "--den", "0.4", "1"], ["--num", "10", "--den", "0.4,1"]), _check_order),
        (ORDER, (["--num", "10", "--den", "0.4,", "1"], ["--num=10", "--den", "4e-1, 1"]), _check_order),
    ],
    ids=["analyze", "order", "order-mixed"],
)
def test_polynomial_spellings_are_the_same_everywhere(pitl_main, tmp_path, command, spellings, check):
    outputs = []
    for spelling in spellings:
        data = _json(pitl_main(*command[:1], *spelling, *command[1:], cwd=tmp_path))
        check(data)
        outputs.append(data)
    assert outputs[0] == outputs[1]


# -- Padé orders: ranges and lists ----------------------------------------------------------
@pytest.mark.jsbsim
@pytest.mark.parametrize("spelling", ["1-3,8", "1,2,3,8", "8,1-3", "3,2,1,8,8"])
def test_analyze_orders_ranges_and_lists(pitl_main, tmp_path, spelling):
    args = "analyze --num 1 --den 1 0 --param Kp=2 --no-plots --json".split()
    data = _json(pitl_main(*args, "--orders", spelling, cwd=tmp_path))
    assert list(data["orders"]) == ["1", "2", "3", "8"]


def _refused(one_line_exit_2, pitl_main, tmp_path, args, *words) -> None:
    """``pitl ARGS`` is one line naming the words, exit 2, before a (missing) scenario is read."""
    line = one_line_exit_2(pitl_main(*args, cwd=tmp_path))
    for word in words:
        assert word in line, line
    assert "not found" not in line


def _sweep_rows(pitl, out, orders: str) -> tuple[list[dict], dict]:
    res = pitl(
        "sweep",
        "pitch_step",
        "--orders",
        orders,
        "--taus",
        "0.3",
        "--duration",
        "1",
        "--set",
        "pilot.params.Kp=0.05",
        "--workers",
        "1",
        "--out",
        out,
        timeout=300,
    )
    assert res.returncode == 0, res.stderr
    with open(out / "summary.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    return rows, json.loads((out / "sweep.json").read_text())["settings"]


@pytest.mark.jsbsim
def test_orders_ranges_and_lists_in_analyze_and_sweep(one_line_exit_2, pitl, pitl_main, tmp_path):
    for i, spelling in enumerate(["1-2", "1,2"]):
        args = "analyze --num 1 --den 1,0 --param Kp=2 --no-plots --json".split()
        data = _json(pitl_main(*args, "--orders", spelling, cwd=tmp_path))
        assert list(data["orders"]) == ["1", "2"]
        rows, settings = _sweep_rows(pitl, tmp_path / f"sweep{i}", spelling)
        assert sorted(r["order"] for r in rows) == ["", "1", "2"]  # the exact baseline has no order
        assert settings["orders"] == [1, 2] and settings["set"] == ["pilot.params.Kp=0.05"]
    for command in (["analyze", "nosuch"], ["sweep", "nosuch", "--out", "x"]):
        _refused(
            one_line_exit_2,
            pitl_main,
            tmp_path,
            [*command, "--orders", "2-1"],
            "argument --orders",
            "'2-1' is reversed",
        )
    assert not (tmp_path / "x").exists()


# -- delays: exact, none, pade:N in --delay and --compare ---------------------------------------
@pytest.mark.jsbsim
def test_delay_spellings_in_run_and_compare(one_line_exit_2, pitl_main, tmp_path):
    common = ["--duration", "0.5", "--no-log", "--out", tmp_path, "--json"]
    for text, kind, order in (("pade:2", "pade", 2), ("exact", "exact", None), ("none", "none", None)):
        delay = _json(pitl_main("run", "pitch_step", "--delay", text, *common))["spec"]["pilot"]["delay"]
        assert delay["kind"] == kind and delay.get("order") == order
    data = _json(pitl_main("run", "pitch_step", "--compare", "pade:1,none", *common))
    assert data["baseline"] == "exact" and [r["delay"] for r in data["runs"]] == ["pade:1", "none"]
    for flag in ("--delay", "--compare"):
        _refused(
            one_line_exit_2,
            pitl_main,
            tmp_path,
            ["run", "nosuch", flag, "pade:x"],
            f"argument {flag}",
            "'pade:x'",
        )


# -- key=value overrides: --set in run, sweep and analyze ---------------------------------------
@pytest.mark.jsbsim
def test_set_in_run_and_analyze(one_line_exit_2, pitl_main, tmp_path):
    args = ["run", "pitch_step", "--set", "pilot.params.Kp=0.05", "--duration", "0.5", "--no-log", "--json"]
    run = _json(pitl_main(*args, "--out", tmp_path))
    assert run["spec"]["pilot"]["params"]["Kp"] == 0.05
    args = "analyze pitch_step --set pilot.params.Kp=0.05 --orders 1 --no-plots --json".split()
    analysis = _json(pitl_main(*args, cwd=tmp_path))
    assert analysis["pilot"]["params"]["Kp"] == 0.05
    for command in (["run", "nosuch"], ["analyze", "nosuch"], ["sweep", "nosuch", "--out", "x"]):
        _refused(
            one_line_exit_2,
            pitl_main,
            tmp_path,
            [*command, "--set", "pilot.params.Kp"],
            "argument --set",
            "key=value",
        )
    assert not (tmp_path / "x").exists()


# -- a bad spelling: one line naming the flag, found before anything is loaded -----------------
# "nosuch" is no scenario: the flag's error must come first (argparse), not "not found".
@pytest.mark.jsbsim
@pytest.mark.parametrize(
    "args, words",
    [
        (["run", "nosuch", "--delay", "pade:x"], ["argument --delay", "'pade:x'"]),
        (["run", "nosuch", "--delay", "fast"], ["argument --delay", "'fast'", "pade:N"]),
        (["run", "nosuch", "--compare", "exact,pade:0"], ["argument --compare", "'pade:0'"]),
        (["run", "nosuch", "--compare", "pade:1,pade:1"], ["argument --compare", "twice"]),
        (["run", "nosuch", "--set", "pilot.params.Kp"], ["argument --set", "key=value"]),
        (["sweep", "nosuch", "--out", "x", "--set", "=1"], ["argument --set", "key=value"]),
        (["analyze", "nosuch", "--set", "Kp"], ["argument --set", "key=value"]),
        (["analyze", "nosuch", "--orders", "4-2"], ["argument --orders", "reversed"]),
        (["analyze", "nosuch", "--orders", "1,x"], ["argument --orders", "'x'"]),
        (["sweep", "nosuch", "--out", "x", "--orders", "0-3"], ["argument --orders", ">= 1"]),
        (["sweep", "nosuch", "--out", "x", "--taus", "0.1:0.3:0"], ["argument --taus", "step"]),
        (["analyze", "nosuch", "--num", "1", "--den", "1,s"], ["argument --den", "'s'"]),
        (["analyze", "nosuch", "--num", "nan", "--den", "1"], ["argument --num", "'nan'"]),
    ],
)
def test_bad_spelling_names_the_flag_before_the_scenario(one_line_exit_2, pitl_main, tmp_path, args, words):
    line = one_line_exit_2(pitl_main(*args, cwd=tmp_path))
    for word in words:
        assert word in line, line
    assert "not found" not in line
    assert not (tmp_path / "x").exists()


# -- renamed flag: order's frequency grid is --freq-grid, --grid is the sweep's -----------------
def test_order_frequency_grid_is_freq_grid(one_line_exit_2, pitl_main):
    base = "order --num 10 --den 0.4 1 --tau 0.5 --delta 0.002 --criterion signed".split()
    data = _json(pitl_main(*base, "--freq-grid", "paper", "--json"))
    assert data["order"] == 5 and data["grid"] == "paper"
    assert data["dP"][0] == pytest.approx(4.764223, rel=1e-6)  # the paper's Table 1, n = 1
    line = one_line_exit_2(pitl_main(*base, "--grid", "paper"))
    assert "unrecognized arguments: --grid paper" in line
    assert "--grid" not in pitl_main("order", "--help").stdout


# -- every value is parsed when the command line is, by a type= or choices= ----------------
def _parsers() -> dict[str, argparse.ArgumentParser]:
    """Every subcommand's parser (``pitl SUB``), walked from the real ``pitl`` parser."""
    parser = build_parser()
    (sub,) = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    return dict(sub.choices)


def _value_actions(parser: argparse.ArgumentParser) -> list[argparse.Action]:
    """The options and positionals that take a value (not flags, not --help)."""
    return [a for a in parser._actions if a.nargs != 0 and not isinstance(a, argparse._HelpAction)]


def _name(action: argparse.Action) -> str:
    return action.option_strings[-1] if action.option_strings else action.dest


# free text, judged when it is used: paths, names the inputs define, an address, an import path
FREE_TEXT = {
    **{(c, "scenario"): "scenario file or shipped name" for c in ("run", "analyze", "sweep", "hq")},
    **{(c, "scenario"): "scenario file or shipped name" for c in ("convergence", "fly")},
    ("review", "paths"): "log files and folders",
    ("identify", "inputs"): "log and CSV files",
    **{(c, "--out"): "output folder" for c in ("run", "demo", "paper", "analyze", "sweep", "hq")},
    **{(c, "--out"): "output folder" for c in ("convergence", "identify", "fly")},
    ("review", "--save"): "output file",
    ("run", "--pilot"): "a built-in kind or package.module:Class (imported when the run starts)",
    ("sweep", "--scheduler"): "a Dask scheduler's address (probed when the sweep starts)",
    **{("identify", f): "a column of the CSV inputs" for f in ("--time", "--error", "--output", "--forcing")},
    ("identify", "--free"): "parameter names of the --model",
    **{(c, "--channel"): "a channel the scenario or log names" for c in ("sweep", "identify")},
}


def test_every_value_is_parsed_on_the_command_line():
    """A flag (or positional) that takes a value has a ``type=`` or ``choices=``: its spelling is
    refused before anything is read. A new flag without either fails here unless it is free text."""
    unparsed = sorted(
        (command, _name(a))
        for command, parser in _parsers().items()
        for a in _value_actions(parser)
        if a.choices is None and a.type in (None, str) and (command, _name(a)) not in FREE_TEXT
    )
    assert unparsed == []
    listed = {(c, _name(a)) for c, parser in _parsers().items() for a in _value_actions(parser)}
    assert set(FREE_TEXT) <= listed  # no stale entry


def test_a_flag_has_one_parser_in_every_subcommand():
    """The same flag is the same kind of value everywhere (``--grid`` was a frequency grid in
    ``order`` and scenario keys in ``sweep``; ``--tau`` is one delay parser)."""
    seen: dict[str, dict[tuple, list[str]]] = {}
    for command, parser in _parsers().items():
        for a in parser._actions:
            for flag in a.option_strings:
                key = (a.type, None if a.choices is None else tuple(a.choices), a.nargs, type(a))
                seen.setdefault(flag, {}).setdefault(key, []).append(command)
    # analyze takes the built-in kinds only (it linearises them); run also a package.module:Class
    differing = {flag: sorted(map(sorted, kinds.values())) for flag, kinds in seen.items() if len(kinds) > 1}
    assert differing == {"--pilot": [["analyze"], ["run"]]}
    assert set(seen["--grid"][next(iter(seen["--grid"]))]) == {"sweep"}


CHOICES = [
    pytest.param(command, a, id=f"{command} {_name(a)}")
    for command, parser in _parsers().items()
    for a in _value_actions(parser)
    if a.choices is not None
]


@pytest.mark.parametrize("command, action", CHOICES)
def test_enumerations_are_choices(command, action):
    """Every enumeration refuses an unknown value in one line listing what is allowed, and
    ``--help`` shows the choices (argparse's ``{a,b,c}``)."""
    flag = _name(action)
    with pytest.raises(UsageError) as refused:
        build_parser().parse_args([command, flag, "nosuch"])
    line = str(refused.value)
    shown = "nosuch" if action.type is None else action.type("nosuch")  # hq --category: upper case
    assert "\n" not in line and f"argument {flag}: invalid choice: '{shown}'" in line, line
    for choice in action.choices:  # argparse quotes the choices in some Python versions only
        assert repr(choice) in line or f" {choice}" in line, (choice, line)
    assert "{" + ",".join(action.choices) + "}" in _parsers()[command].format_help()


def test_the_known_enumerations_are_among_them():
    """The audit's list: a walk that found none of these would prove nothing."""
    found = {(c, _name(a)) for c, a in (p.values for p in CHOICES)}
    expected = {
        ("order", "--criterion"),
        ("order", "--freq-grid"),
        ("analyze", "--pilot"),
        ("hq", "--category"),
    }
    expected |= {(c, "--aircraft") for c in ("run", "analyze", "hq", "convergence", "fly")}
    expected |= {("identify", "--model")}
    assert expected <= found
    by_name = {(c, _name(a)): a for c, a in (p.values for p in CHOICES)}
    assert tuple(by_name[("order", "--criterion")].choices) == CRITERIA
    assert tuple(by_name[("order", "--freq-grid")].choices) == GRIDS
    assert tuple(by_name[("analyze", "--pilot")].choices) == tuple(KINDS)
    assert list(by_name[("run", "--aircraft")].choices) == list(catalogue.names())


@pytest.mark.jsbsim  # the marker check counts every `pitl convergence` as flying; it is refused first
def test_an_unknown_aircraft_is_refused_before_the_scenario_is_read(one_line_exit_2, pitl_main, tmp_path):
    for command in ("hq", "convergence"):
        line = one_line_exit_2(pitl_main(command, "pitch_step", "--aircraft", "nosuch", cwd=tmp_path))
        assert f"pitl {command}: argument --aircraft: invalid choice: 'nosuch'" in line
        assert "scenario" not in line


# -- a flag is spelt out: no abbreviations ------------------------------------------------------
def test_every_parser_refuses_abbreviations():
    assert build_parser().allow_abbrev is False
    assert [c for c, parser in _parsers().items() if parser.allow_abbrev] == []


@pytest.mark.parametrize(
    "argv, word",
    [
        # was accepted as --pilot-delay (exit 0), while --pilot is the pilot kind in run and analyze
        (["hq", "--num", "10", "--den", "0.4", "1", "--pilot", "0.2", "--no-plots"], "--pilot"),
        (
            ["order", "--num", "1", "--den", "1", "1", "--tau", "0.5", "--delta", "0.1", "--crit", "abs"],
            "--crit",
        ),
        (["run", "pitch_step", "--dur", "1"], "--dur"),
        (["review", "out", "--sav", "x.rrd"], "--sav"),
    ],
)
def test_an_abbreviation_is_refused_with_exit_2(argv, word):
    with pytest.raises(UsageError, match=f"unrecognized arguments: {word}"):
        build_parser().parse_args(argv)


def test_an_abbreviation_through_main_is_one_line_exit_2(one_line_exit_2, pitl_main):
    line = one_line_exit_2(
        pitl_main("hq", "--num", "10", "--den", "0.4", "1", "--pilot", "0.2", "--no-plots")
    )
    assert line == "pitl: error: pitl: unrecognized arguments: --pilot"  # (0.2 is taken for the SCENARIO)
    assert pitl_main("hq", "--num", "10", "--den", "0.4", "1", "--tau", "0.2", "--no-plots").returncode == 0


# -- lists of numbers: spaces or commas, as --num/--den -------------------------------------------
@pytest.mark.parametrize(
    "argv, dest, value",
    [
        (["convergence", "s", "--rates", "60 120"], "rates", [60.0, 120.0]),
        (["convergence", "s", "--rates", "60,120"], "rates", [60.0, 120.0]),
        (["convergence", "s", "--rates", "60", "120"], "rates", [60.0, 120.0]),
        (["convergence", "s", "--tolerances", "0.01,", "0.001"], "tolerances", [0.01, 0.001]),
        (["convergence", "s", "--methods", "foh zoh", "tustin"], "methods", ["foh", "zoh", "tustin"]),
        (["sweep", "s", "--out", "x", "--tolerances", "0.1 0.01"], "tolerances", [0.1, 0.01]),
        (["sweep", "s", "--out", "x", "--tolerances", "0.1", "0.01"], "tolerances", [0.1, 0.01]),
        (["analyze", "--num", "1", "--den", "1 0"], "den", [1.0, 0.0]),
    ],
)
def test_number_lists_take_spaces_or_commas_everywhere(argv, dest, value):
    assert getattr(build_parser().parse_args(argv), dest) == value


@pytest.mark.parametrize(
    "argv, words",
    [
        (["convergence", "s", "--rates", "60 x"], ["argument --rates", "'x' is not a rate > 0"]),
        (["convergence", "s", "--tolerances", "0"], ["argument --tolerances", "'0' is not a tolerance > 0"]),
        (["sweep", "s", "--out", "x", "--tolerances", "-1"], ["argument --tolerances", "'-1'"]),
        (["sweep", "s", "--out", "x", "--tolerances", ""], ["argument --tolerances", "no tolerance in ''"]),
        (["convergence", "s", "--methods", "foh,abc"], ["argument --methods", "got 'abc'"]),
        (["sweep", "s", "--out", "x", "--grid", "pilot.params.Kp"], ["argument --grid", "key=v1,v2"]),
        (
            ["sweep", "s", "--out", "x", "--grid", "pilot.delay.tau=0.1,0.2"],
            ["argument --grid", "--orders/--taus"],
        ),
        (["sweep", "s", "--out", "x", "--exact"], ["unrecognized arguments: --exact"]),
        (["run", "s", "--live", "spawn:1"], ["argument --live", "takes no argument"]),
        (["fly", "s", "--input", "mouse"], ["argument --input", "joystick[:N]"]),
        (["review", "out", "--select", "order"], ["argument --select", "key=value"]),
        (["review", "out", "--headless"], ["unrecognized arguments: --headless"]),
        (["identify", "in.csv", "--fix", "Tf"], ["argument --fix", "key=value"]),
        (["identify", "in.csv", "--model", "P-TD+nmss"], ["argument --model", "invalid choice: 'P-TD+nmss'"]),
        (["hq", "--tau", "0"], ["argument --tau", "[0.0001, 10] s"]),
        (["pade", "--tau", "20", "--order", "2"], ["argument --tau", "[0.0001, 10] s", "got 20.0"]),
    ],
)
def test_a_bad_value_is_refused_by_the_parser(argv, words):
    with pytest.raises(UsageError) as refused:
        build_parser().parse_args(argv)
    for word in words:
        assert word in str(refused.value), str(refused.value)


def test_identify_fix_is_the_override_parser():
    """``--fix`` reads VALUE as ``--set``/``--param`` do (a TOML literal, bare words strings)."""
    args = build_parser().parse_args(["identify", "in.csv", "--fix", "Tf=0.01", "--fix", "element=rate"])
    assert parameter_values(args.fix) == {"Tf": 0.01, "element": "rate"}
    assert parameter_values(["T1=1", "on=true", 'label="1"']) == {"T1": 1.0, "on": True, "label": "1"}


def test_review_o_is_the_short_form_of_save():
    review = _parsers()["review"]
    (save,) = [a for a in review._actions if a.dest == "save"]
    assert save.option_strings == ["-o", "--save"]
    assert "-o PATH, --save PATH" in review.format_help()
    for flag in ("-o", "--save"):
        args = build_parser().parse_args(["review", "out", flag, "r.rrd"])
        assert (args.save, args.save_flag) == ("r.rrd", flag)


# -- --version from the package metadata ------------------------------------------------------
def test_version_is_the_installed_metadata(pitl, tmp_path):
    res = pitl("--version")
    assert res.returncode == 0 and res.stdout.strip() == f"pitl {importlib.metadata.version('pitl')}"
    # a distribution found first on the path is what importlib.metadata reports: pitl must follow it
    dist = tmp_path / "pitl-99.0.0.dev7.dist-info"
    dist.mkdir()
    (dist / "METADATA").write_text("Metadata-Version: 2.1\nName: pitl\nVersion: 99.0.0.dev7\n")
    env = {**os.environ, "PYTHONPATH": str(tmp_path)}
    assert pitl("--version", env=env).stdout.strip() == "pitl 99.0.0.dev7"


# -- review: Rerun's output options -------------------------------------------------------------
RUNS = {"pitch_step_c172p_exact", "pitch_step_c172p_pade2", "pitch_step_c172p_pade4"}  # pitch_step_logs


def _runs_in(path) -> set[str]:
    from rerun.chunk import RrdReader

    reader = RrdReader(str(path))
    recordings = reader.recordings()
    assert len(recordings) == 1 and recordings[0].application_id == APP_ID
    assert len(reader.blueprints()) == 1
    chunks = [c for r in recordings for c in reader.stream(store=r).to_chunks()]
    return {c.entity_path.split("/")[2] for c in chunks if c.entity_path.startswith("/run/")}


@pytest.mark.jsbsim
def test_review_save_o_and_default_write_a_readable_rrd(pitl, pitch_step_logs, tmp_path):
    for flag, name in (("--save", "sub/saved.rrd"), ("-o", "sub/short.rrd"), (None, "review.rrd")):
        args = [] if flag is None else [flag, tmp_path / name]
        res = pitl("review", pitch_step_logs, *args, cwd=tmp_path, timeout=120)
        assert res.returncode == 0, res.stderr
        assert f"wrote {name if flag is None else tmp_path / name}" in res.stdout
        assert _runs_in(tmp_path / name) == RUNS


@pytest.mark.jsbsim
def test_review_stdout_writes_rrd_bytes_to_a_pipe(pitl_script, pitch_step_logs, tmp_path):
    res = subprocess.run(
        [str(pitl_script), "review", str(pitch_step_logs), "--stdout"],
        capture_output=True,
        cwd=tmp_path,
        timeout=120,
    )
    assert res.returncode == 0, res.stderr
    assert res.stdout[:4] == b"RRF2"  # an .rrd stream, and nothing of pitl's own text in it
    assert b"2 runs" not in res.stdout and b"pitch_step_c172p_exact: completed" in res.stderr
    (tmp_path / "piped.rrd").write_bytes(res.stdout)
    assert _runs_in(tmp_path / "piped.rrd") == RUNS
    assert not (tmp_path / "review.rrd").exists()


@pytest.mark.jsbsim
@pytest.mark.parametrize(
    "args, words",
    [
        (["--save", "a.rrd", "--stdout"], ["--save and --stdout"]),
        (["-o", "a.rrd", "--spawn"], ["-o and --spawn"]),
        (["--stdout", "--url", "rerun+http://127.0.0.1:1/proxy"], ["--connect/--url and --stdout"]),
    ],
)
def test_review_one_output_only(one_line_exit_2, pitl, pitch_step_logs, tmp_path, args, words):
    line = one_line_exit_2(pitl("review", pitch_step_logs, *args, cwd=tmp_path, timeout=120))
    for word in words:
        assert word in line
    assert not list(tmp_path.iterdir())
