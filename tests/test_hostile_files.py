"""Hostile user files: sweep TOML, CSV input, an identification beside a log, a sweep folder.

Every file is written here, as a user (or a stranger handing over a folder) would leave it:
real UTF-16, Latin-1 and binary bytes, real deeply nested JSON, a FIFO, a symlink, a copied
row in the ``summary.csv`` of a real sweep. Each ends in one line and exit 2, or, for a file
pitl only reads beside what was asked for, in a warning while the rest goes on.
"""

from __future__ import annotations

import dataclasses
import json
import os
import shutil
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest

from sim.logs.run_log import identification_path, load_run
from sim.review.recording import IdentificationWarning, identification
from sim.studies.identify import (
    Identification,
    Source,
    check_result,
    csv_source,
    identify_inputs,
    store_beside_logs,
)
from sim.sweep.config import load_sweep_file
from sim.sweep.summary import DuplicateRowWarning, read_rows

DEEP = "[" * 200_000
"""JSON nested 200 000 deep: the standard parser recurses once per level (RecursionError)."""

SWEEP_HEAD = '[sweep]\nscenario = "pitch_step"\norders = "1-2"\ntaus = [0.3]\n'


def text_file(path: Path, data: bytes | str, encoding: str = "utf-8") -> Path:
    """Write ``data`` (text in ``encoding``, or bytes as they are) to ``path``."""
    path.write_bytes(data if isinstance(data, bytes) else data.encode(encoding))
    return path


# -- sweep files -------------------------------------------------------------------------------
SWEEP_CASES = [
    ("a string for a number", SWEEP_HEAD + 'duration_s = "abc"\n', ["'sweep.duration_s'", "got 'abc'"]),
    ("sweep not a table", "sweep = 5\n", ["'sweep' must be a table", "got 5"]),
    ("scenario a number", "[sweep]\nscenario = 5\n", ["'sweep.scenario' must be a string", "got 5"]),
    ("orders a number", SWEEP_HEAD.replace('"1-2"', "4"), ["'sweep.orders'", "a string or a list"]),
    ("a boolean order", SWEEP_HEAD.replace('"1-2"', "[1, true]"), ["'sweep.orders[1]'", "an integer"]),
    ("a fraction order", SWEEP_HEAD.replace('"1-2"', "[1, 2.5]"), ["'sweep.orders[1]'", "got 2.5"]),
    ("a reversed range", SWEEP_HEAD.replace('"1-2"', '"4-2"'), ["'sweep.orders'", "reversed"]),
    ("a string delay", SWEEP_HEAD.replace("[0.3]", '["a"]'), ["'sweep.taus[0]'", "got 'a'"]),
    ("an infinite delay", SWEEP_HEAD.replace("[0.3]", "[inf]"), ["'sweep.taus[0]'", "got inf"]),
    ("a negative delay", SWEEP_HEAD.replace("[0.3]", "[-1]"), ["'sweep.taus'", "> 0"]),
    ("a huge range", SWEEP_HEAD.replace("[0.3]", '"0.1:1e9:0.0001"'), ["'sweep.taus'", "100000 allowed"]),
    ("a negative duration", SWEEP_HEAD + "duration_s = -1\n", ["'sweep.duration_s'", "> 0", "-1.0"]),
    ("a NaN duration", SWEEP_HEAD + "duration_s = nan\n", ["'sweep.duration_s'", "got nan"]),
    ("an infinite duration", SWEEP_HEAD + "duration_s = inf\n", ["'sweep.duration_s'", "got inf"]),
    ("set a string", SWEEP_HEAD + 'set = "x=1"\n', ["'sweep.set' must be a list", "'x=1'"]),
    ("a number in set", SWEEP_HEAD + "set = [1]\n", ["'sweep.set[0]'", "'key=value' string"]),
    ("a boolean tolerance", SWEEP_HEAD + "tolerances = [true]\n", ["'sweep.tolerances[0]'", "True"]),
    ("a word tolerance", SWEEP_HEAD + 'tolerances = "abc"\n', ["'sweep.tolerances'", "'abc'"]),
    ("grid a number", SWEEP_HEAD + "grid = 5\n", ["'sweep.grid' must be a table", "got 5"]),
    ("a list in the grid", SWEEP_HEAD + "[sweep.grid]\nk = [[1]]\n", ["'sweep.grid.k'", "got [1]"]),
    ("a date in the grid", SWEEP_HEAD + "[sweep.grid]\nk = 1979-05-27\n", ["'sweep.grid.k'", "datetime"]),
    ("an empty grid key", SWEEP_HEAD + "[sweep.grid]\nk = []\n", ["'sweep.grid'", "empty value list"]),
    (
        "a delay grid key",
        SWEEP_HEAD + '[sweep.grid]\n"pilot.delay.tau" = [1]\n',
        ["'sweep.grid'", "swept by --orders/--taus"],
    ),
    (
        "an unknown key",
        SWEEP_HEAD + "foo = 1\n",
        ["unknown key 'sweep.foo'", "allowed: ", "channel", "duration_s"],
    ),
    ("a key beside [sweep]", "duration_s = 3\n" + SWEEP_HEAD, ["unknown key 'duration_s'", "allowed: sweep"]),
    ("deep arrays", SWEEP_HEAD + "x = " + "[" * 100_000 + "\n", ["invalid TOML", "nested too deeply"]),
    ("Latin-1 text", (SWEEP_HEAD + "# café\n").encode("latin-1"), ["not a TOML file", "not UTF-8"]),
    ("UTF-16 text", SWEEP_HEAD.encode("utf-16"), ["not a TOML file", "UTF-16 text"]),
    ("UTF-32 text", SWEEP_HEAD.encode("utf-32"), ["not a TOML file", "pitl reads UTF-8 text"]),
    ("NUL bytes", b"[sweep]\x00\x00\x00\n", ["not a TOML file", "NUL byte"]),
    ("a binary file", bytes(range(256)) * 8, ["not a TOML file", "not UTF-8"]),
]


@pytest.mark.parametrize(("label", "content", "shown"), SWEEP_CASES, ids=[c[0] for c in SWEEP_CASES])
@pytest.mark.jsbsim  # the marker check counts every `pitl sweep` as flying; these are refused first
def test_a_bad_sweep_file_is_one_line_naming_the_file_and_key(
    pitl_main, one_line_exit_2, tmp_path, label, content, shown
):
    path = text_file(tmp_path / "s.toml", content)
    res = pitl_main("sweep", path, "--workers", "1", "--out", tmp_path / "sw")
    line = one_line_exit_2(res, str(path), *shown)
    assert "Traceback" not in res.stderr and "codec" not in line, line
    assert not (tmp_path / "sw").exists()  # refused before the sweep folder is made


def test_a_sweep_file_is_read_as_the_options_it_stands_for(tmp_path):
    scenario = shutil.copy(
        Path(__file__).parents[1] / "scenarios" / "pitch_step.toml", tmp_path / "mine.toml"
    )
    path = text_file(
        tmp_path / "s.toml",
        '[sweep]\nscenario = "mine.toml"\norders = [1, 3]\ntaus = "0.1:0.3:0.1"\nduration_s = 2\n'
        'set = ["pilot.params.Kp=0.05"]\ntolerances = [0.5, 0.1]\n'
        '[sweep.grid]\n"pilot.params.Kp" = [0.04, 3]\n"pilot.kind" = "P-TD"\n',
    )
    assert load_sweep_file(path) == {
        "scenario": str(scenario),  # relative to the sweep file
        "orders": [1, 3],
        "taus": [0.1, 0.2, 0.3],
        "duration": 2.0,
        "set": ["pilot.params.Kp=0.05"],
        "tolerances": "0.5,0.1",
        "grid": ["pilot.params.Kp=0.04,3", 'pilot.kind="P-TD"'],  # an integer stays one
    }
    assert load_sweep_file(text_file(tmp_path / "scenario.toml", "duration_s = 3\n")) is None


# -- CSV input -----------------------------------------------------------------------------------
CSV_TEXT = "t,e,u\n" + "".join(f"{i / 100},{np.sin(i / 10):.6f},{np.cos(i / 10):.6f}\n" for i in range(50))
CSV_CASES = [
    ("UTF-16", CSV_TEXT.encode("utf-16"), "UTF-16 text at byte 0"),
    ("UTF-16-LE without a BOM", CSV_TEXT.encode("utf-16-le"), "NUL byte"),
    ("UTF-32", CSV_TEXT.encode("utf-32"), "pitl reads UTF-8 text"),
    ("Latin-1", ("t,e,u,é\n" + CSV_TEXT).encode("latin-1"), "not UTF-8 text at byte 6"),
    ("Shift-JIS", ("時間,e,u\n" + CSV_TEXT).encode("shift-jis"), "not UTF-8 text at byte 0"),
    ("a binary file", bytes(range(256)) * 64, "not UTF-8 text"),
    ("NUL bytes", CSV_TEXT.encode() + b"\x00\x01\x02", "NUL byte"),
    ("a field past the csv limit", ('t,e,u\n"' + "a" * 200_000 + '",1,2\n').encode(), "field larger than"),
]


@pytest.mark.parametrize(("label", "content", "reason"), CSV_CASES, ids=[c[0] for c in CSV_CASES])
def test_a_csv_that_is_not_utf8_text_is_one_line(
    pitl_main, one_line_exit_2, tmp_path, label, content, reason
):
    path = text_file(tmp_path / "run.csv", content)
    res = pitl_main(
        "identify", path, "--time", "t", "--error", "e", "--output", "u", "--frequencies", "1", "--no-plots"
    )
    one_line_exit_2(res, f"{path}: not a CSV file (", reason)


def test_a_utf8_csv_with_a_bom_is_read(tmp_path):
    path = text_file(tmp_path / "run.csv", "\ufeff" + CSV_TEXT)
    source = csv_source(path, "t", "e", "u", frequencies=[[1.0]])
    assert source.record.time.size == 50 and source.record.error[1] == pytest.approx(np.sin(0.1), abs=1e-6)


# -- an identification beside a log ------------------------------------------------------------------
def identified(tmp_path: Path) -> Identification:
    """A real identification: a gain and delay pilot's closed-form response to a sum of sines (CSV)."""
    t = np.arange(4000) / 100
    w = 2 * np.pi / 20 * np.array([2, 3, 5, 8, 13])
    e = np.sum(np.sin(np.outer(t, w)), axis=1)
    u = 0.05 * np.sum(np.sin(np.outer(t - 0.25, w)), axis=1)
    path = tmp_path / "run.csv"
    np.savetxt(path, np.column_stack([t, e, u]), delimiter=",", header="t,e,u", comments="", fmt="%.15g")
    return identify_inputs([csv_source(path, "t", "e", "u", frequencies=[list(w)])], "P-TD", n_starts=2)


@pytest.fixture(scope="module")
def ident(tmp_path_factory) -> Identification:
    """A real identification (of a CSV), made once."""
    out = identified(tmp_path_factory.mktemp("identified"))
    assert out.result["params"]["tau"] == pytest.approx(0.25, abs=1e-3)
    return out


@pytest.fixture
def result(ident) -> dict:
    """What ``pitl identify`` stores beside a log, from a real identification."""
    return ident.result


@pytest.fixture
def log_copy(pitch_step_logs, tmp_path) -> Path:
    """A real pitl log in this test's folder (the shared ones are read-only)."""
    return Path(shutil.copy(pitch_step_logs / "pitch_step_c172p_exact.mcap", tmp_path))


def changed(result: dict, key: str, value) -> dict:
    out = json.loads(json.dumps(result))
    parent, _, leaf = key.rpartition(".")
    (out[parent] if parent else out)[leaf] = value
    return out


UNFIT_RESULTS = [
    ("a string gain", lambda r: changed(r, "params.Kp", "x"), "'params.Kp' must be a finite number, got 'x'"),
    ("a boolean gain", lambda r: changed(r, "params.Kp", True), "'params.Kp'"),
    ("an element number", lambda r: changed(r, "params.element", 1), "'params.element' must be a string"),
    ("lines a number", lambda r: changed(r, "frequencies_rad_s", 5), "'frequencies_rad_s' must be a list"),
    (
        "ragged pairs",
        lambda r: changed(r, "describing_function", [[1, 2]] * 4 + [[1]]),
        "'describing_function[4]'",
    ),
    ("a short list", lambda r: changed(r, "describing_function", [[1, 2]]), "has 1 items, expected 5"),
    ("a short coherence", lambda r: changed(r, "coherence", [1.0]), "'coherence' has 1 items"),
    ("a zero line", lambda r: changed(r, "frequencies_rad_s", [0, 1, 2, 3, 4]), "'frequencies_rad_s[0]'"),
    ("a huge line", lambda r: changed(r, "frequencies_rad_s", [1e300] * 5), "'frequencies_rad_s[0]'"),
    ("a boolean line", lambda r: changed(r, "frequencies_rad_s", [True] * 5), "'frequencies_rad_s[0]'"),
    (
        "a string pair",
        lambda r: changed(r, "describing_function", [["1", 2]] * 5),
        "'describing_function[0]'",
    ),
    ("model a number", lambda r: changed(r, "model", 3), "'model' must be a string"),
    ("params a list", lambda r: changed(r, "params", [1]), "'params' must be a table"),
    ("stderr a list", lambda r: changed(r, "stderr", [1]), "'stderr' must be a table"),
    ("a string VAF", lambda r: changed(r, "vaf_pct", "high"), "'vaf_pct' must be a number"),
    ("sets of numbers", lambda r: changed(r, "sets", [1] * 5), "'sets[0]' must be a string"),
    ("a short window", lambda r: changed(r, "window_s", [0]), "'window_s' has 1 items"),
    ("truth a string", lambda r: changed(r, "truth", "P-TD"), "'truth' must be a table"),
    ("an unknown key", lambda r: changed(r, "extra", 1), "unknown key 'extra'"),
    ("a missing key", lambda r: {k: v for k, v in r.items() if k != "model"}, "missing key 'model'"),
    ("a list", lambda r: [r], "top level must be a table"),
]
UNFIT_FILES = [
    ("deep JSON", DEEP.encode(), "JSON nested 200000 deep (at most 32 accepted)"),
    ("deep objects", ('{"a":' * 50_000).encode(), "JSON nested 50000 deep"),
    ("UTF-16 JSON", json.dumps({"model": "P-TD"}).encode("utf-16"), "UTF-16 text"),
    ("Latin-1 JSON", '{"model": "é"}'.encode("latin-1"), "not UTF-8 text"),
    ("a binary file", bytes(range(256)) * 4, "not UTF-8 text"),
    ("NUL bytes", b'{"model": "\x00"}', "NUL byte"),
    ("not JSON", b"{model: 1}", "not valid JSON"),
    ("an integer past the digit limit", b'{"model": ' + b"9" * 5000 + b"}", "not valid JSON"),
    ("NaN lines", None, "'frequencies_rad_s[0]'"),
]


def expect_skipped(log_path: Path, *shown: str) -> None:
    """``identification`` of the log is None, with one IdentificationWarning naming the file and ``shown``."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        assert identification(load_run(log_path)) is None
    messages = [str(w.message) for w in caught if issubclass(w.category, IdentificationWarning)]
    assert len(messages) == 1, [str(w.message) for w in caught]
    for text in (str(identification_path(log_path)), *shown):
        assert text in messages[0], (text, messages[0])


@pytest.mark.jsbsim
def test_a_result_pitl_writes_fits_its_own_check(result, log_copy):
    assert check_result(json.loads(json.dumps(result)), "x") == result
    identification_path(log_copy).write_text(json.dumps(result))
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no warning for a fit result
        assert identification(load_run(log_copy))["params"] == result["params"]


@pytest.mark.jsbsim
@pytest.mark.parametrize(("label", "unfit", "shown"), UNFIT_RESULTS, ids=[c[0] for c in UNFIT_RESULTS])
def test_an_identification_that_does_not_fit_is_skipped_with_a_warning(result, log_copy, label, unfit, shown):
    identification_path(log_copy).write_text(json.dumps(unfit(result)))
    expect_skipped(log_copy, shown)


@pytest.mark.jsbsim
@pytest.mark.parametrize(("label", "content", "shown"), UNFIT_FILES, ids=[c[0] for c in UNFIT_FILES])
def test_an_identification_file_that_is_not_json_is_skipped_with_a_warning(
    result, log_copy, label, content, shown
):
    if content is None:  # JSON's NaN, as Python's json module writes and reads it
        content = json.dumps(changed(result, "frequencies_rad_s", [float("nan")] * 5)).encode()
    identification_path(log_copy).write_bytes(content)
    expect_skipped(log_copy, shown)


@pytest.mark.jsbsim
@pytest.mark.parametrize(
    ("kind", "why"),
    [
        ("fifo", "not a regular file"),
        ("folder", "a folder, not a JSON file"),
        ("dangling symlink", "no such file"),
    ],
)
def test_an_identification_path_that_is_no_file_is_skipped_at_once(log_copy, kind, why):
    path = identification_path(log_copy)
    {"fifo": os.mkfifo, "folder": os.mkdir, "dangling symlink": lambda p: os.symlink(p.parent / "gone", p)}[
        kind
    ](path)
    expect_skipped(log_copy, why)  # a FIFO is opened without waiting for a writer: nothing blocks


@pytest.mark.jsbsim
def test_review_of_a_log_beside_a_deep_json_reviews_the_log(pitl_main, log_copy, result, tmp_path):
    from rerun.chunk import RrdReader

    identification_path(log_copy).write_text(DEEP)
    rrd = tmp_path / "review.rrd"
    res = pitl_main("review", log_copy, "-o", rrd)
    assert res.returncode == 0 and "Traceback" not in res.stderr, res.stderr
    # the CLI shows pitl's warnings as one line each (sim.cli.common.one_line_warnings)
    warned = [line for line in res.stderr.splitlines() if "warning" in line]
    assert len(warned) == 1 and warned[0].startswith("pitl review: warning: skipped"), res.stderr
    assert "JSON nested 200000 deep" in warned[0]
    name = log_copy.name.removesuffix(".mcap")

    def entities() -> set[str]:
        reader = RrdReader(str(rrd))
        return {c.entity_path for rec in reader.recordings() for c in reader.stream(store=rec).to_chunks()}

    assert f"/run/{name}/spec" in entities() and f"/run/{name}/identification" not in entities()
    identification_path(log_copy).write_text(json.dumps(result))  # a fit one is shown
    assert pitl_main("review", log_copy, "-o", rrd).returncode == 0
    assert f"/run/{name}/identification" in entities()


@pytest.mark.parametrize("kind", ["symlink", "fifo"])
def test_identify_replaces_what_is_at_its_result_path_never_writes_through_it(ident, tmp_path, kind):
    log = tmp_path / "run.mcap"  # store_beside_logs writes beside it; it reads nothing there
    ident = dataclasses.replace(ident, sources=[Source(log, ident.sources[0].record)])
    path = identification_path(log)
    victim = text_file(tmp_path / "victim.txt", "keep me\n")
    os.symlink(victim, path) if kind == "symlink" else os.mkfifo(path)
    assert store_beside_logs(ident) == [path]
    assert victim.read_text() == "keep me\n" and path.is_file() and not path.is_symlink()
    assert check_result(json.loads(path.read_text()), str(path))["params"] == ident.result["params"]
    assert [p.name for p in tmp_path.iterdir() if p.name.endswith(".tmp")] == []


# -- a sweep folder on --resume ------------------------------------------------------------------------
SWEEP_ARGS = ("pitch_step", "--orders", "1", "--taus", "0.3", "--duration", "0.2", "--workers", "1")


@pytest.fixture(scope="module")
def finished_sweep(tmp_path_factory) -> Path:
    """A real finished sweep folder (one baseline and one Padé run), flown once by ``pitl sweep``."""
    out = tmp_path_factory.mktemp("sweep") / "sw"
    res = subprocess.run(
        [
            str(Path(sys.executable).with_name("pitl")),
            "sweep",
            *SWEEP_ARGS,
            "--no-predict",
            "--out",
            str(out),
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert res.returncode == 0, res.stderr
    return out


@pytest.fixture
def sweep_copy(finished_sweep, tmp_path) -> Path:
    return Path(shutil.copytree(finished_sweep, tmp_path / "sw"))


def resume(pitl, folder: Path) -> subprocess.CompletedProcess:
    """``pitl sweep ... --resume`` in a process (a regression that blocks on a FIFO times out)."""
    return pitl("sweep", *SWEEP_ARGS, "--no-predict", "--out", folder, "--resume", timeout=120)


@pytest.mark.jsbsim
def test_a_copied_summary_row_is_reported_and_dropped_on_resume(pitl, sweep_copy):
    summary = sweep_copy / "summary.csv"
    lines = summary.read_text().splitlines(keepends=True)
    summary.write_text("".join([*lines, lines[1], lines[2], lines[1]]))
    logs = {p: p.stat().st_mtime_ns for p in (sweep_copy / "runs").iterdir()}
    res = resume(pitl, sweep_copy)
    assert res.returncode == 0, res.stderr
    assert "sweep: 2 runs (0 not completed)" in res.stdout
    warned = [line for line in res.stderr.splitlines() if "warning" in line]
    run_id = lines[1].split(",")[0]
    assert len(warned) == 1 and warned[0].startswith("pitl sweep: warning: "), res.stderr
    assert "3 duplicate row(s) dropped, of 2 run id(s)" in warned[0] and run_id in warned[0]
    assert {p: p.stat().st_mtime_ns for p in (sweep_copy / "runs").iterdir()} == logs  # nothing flew again


def test_read_rows_keeps_the_first_row_of_each_run(tmp_path):
    path = text_file(tmp_path / "summary.csv", "run_id,status\na,completed\nb,error\na,error\n")
    with pytest.warns(DuplicateRowWarning, match=r"1 duplicate row\(s\) dropped.*e\.g\. a"):
        header, rows = read_rows(path)
    assert header == ["run_id", "status"] and rows == [
        {"run_id": "a", "status": "completed"},
        {"run_id": "b", "status": "error"},
    ]


MANIFESTS = [
    ("UTF-16", json.dumps({"settings": {}, "run_ids": []}).encode("utf-16"), ["sweep.json", "UTF-16 text"]),
    ("Latin-1", b'{"settings": {"scenario": "\xe9"}, "run_ids": []}', ["sweep.json", "not UTF-8 text"]),
    ("binary", bytes(range(256)) * 4, ["sweep.json", "not UTF-8 text"]),
    ("deep JSON", DEEP.encode(), ["sweep.json", "JSON nested 200000 deep"]),
    ("not JSON", b"{settings", ["sweep.json", "not valid JSON"]),
    ("run ids a string", b'{"settings": {}, "run_ids": "abc"}', ["sweep.json is not a sweep record"]),
    ("settings a list", b'{"settings": [], "run_ids": []}', ["sweep.json is not a sweep record"]),
    ("a list", b"[]", ["sweep.json is not a sweep record"]),
    ("numbers for ids", b'{"settings": {}, "run_ids": [1, 2]}', ["sweep.json is not a sweep record"]),
]


@pytest.mark.jsbsim
@pytest.mark.parametrize(("label", "content", "shown"), MANIFESTS, ids=[c[0] for c in MANIFESTS])
def test_a_damaged_sweep_record_is_one_line_on_resume(
    pitl_main, one_line_exit_2, sweep_copy, label, content, shown
):
    (sweep_copy / "sweep.json").write_bytes(content)
    res = pitl_main("sweep", *SWEEP_ARGS, "--no-predict", "--out", sweep_copy, "--resume")
    one_line_exit_2(res, "--resume:", *shown)


@pytest.mark.jsbsim
@pytest.mark.parametrize(
    ("name", "kind", "why"),
    [
        ("sweep.json", "fifo", "not a regular file"),
        ("summary.csv", "fifo", "not a regular file"),
        ("sweep.json", "folder", "a folder, not a JSON file"),
    ],
)
def test_a_sweep_file_that_is_no_file_is_one_line_on_resume(
    pitl, one_line_exit_2, sweep_copy, name, kind, why
):
    (sweep_copy / name).unlink()
    (os.mkfifo if kind == "fifo" else os.mkdir)(sweep_copy / name)
    one_line_exit_2(resume(pitl, sweep_copy), f"{sweep_copy / name}", why)


# -- a replayed stick (pitl fly --input replay:FILE) ------------------------------------------
@pytest.mark.jsbsim  # counted as flying, though the file is refused before JSBSim starts
@pytest.mark.parametrize(
    ("label", "make", "why"),
    [
        ("utf16", lambda p: p.write_bytes("time,stick\n0,0\n".encode("utf-16")), "UTF-16 text at byte 0"),
        ("binary", lambda p: p.write_bytes(bytes(range(256)) * 4), "not UTF-8 text"),
        ("nul", lambda p: p.write_bytes(b"time,stick\n0,\x000\n"), "NUL byte"),
        ("fifo", os.mkfifo, "not a regular file"),
    ],
)
def test_a_replay_file_that_is_not_a_csv_is_one_line(pitl, one_line_exit_2, tmp_path, label, make, why):
    path = tmp_path / "stick.csv"
    make(path)
    res = pitl("fly", "pitch_step", "--input", f"replay:{path}", "--live", "none", "--out", tmp_path / "o")
    one_line_exit_2(res, "replay file", str(path), why)


# -- no code from data ------------------------------------------------------------------------
TRIPWIRE = "tripwire_pilot"


@pytest.mark.jsbsim
def test_code_named_inside_a_log_is_never_imported(user_module, pitl, tmp_path):
    """A log names its pilot class (``tripwire_pilot:Gain``); reading the log never imports it.

    The module is importable (on ``PYTHONPATH``) and, once the log is written, replaced by one
    that leaves a marker file when imported: review, identify and ``run --compare human:LOG``
    read the log and its spec, and the marker must not appear.
    """
    from tests.conftest import GAIN_PILOT_SOURCE

    env = user_module(TRIPWIRE, GAIN_PILOT_SOURCE)
    logs = tmp_path / "logs"
    flown = pitl(
        "run", "pitch_step", "--duration", "0.3", "--out", logs,
        "--set", f'pilot.kind="{TRIPWIRE}:Gain"', "--set", "pilot.params={k=0.04}", env=env,
    )  # fmt: skip
    assert flown.returncode == 0, flown.stderr
    (log,) = logs.glob("*.mcap")
    marker = tmp_path / "imported"
    (tmp_path / f"{TRIPWIRE}.py").write_text(f"open({str(marker)!r}, 'w').close()\n" + GAIN_PILOT_SOURCE)
    for cache in tmp_path.glob("__pycache__"):
        shutil.rmtree(cache)
    commands = [
        ("review", log, "-o", tmp_path / "r.rrd"),
        ("identify", log, "--frequencies", "1,2", "--no-plots", "--out", tmp_path / "id"),
        (
            "run",
            "pitch_step",
            "--compare",
            f"exact,human:{log}",
            "--duration",
            "0.3",
            "--out",
            tmp_path / "c",
        ),
    ]
    for args in commands:
        res = pitl(*args, env=env)
        assert res.returncode in (0, 1, 2), (args, res.stderr)  # never a bug, whatever the log holds
        assert not marker.exists(), f"pitl {args[0]} imported the pilot module a log names"
    # the tripwire works: a run that names the class itself does import it
    direct = pitl("run", "pitch_step", "--duration", "0.1", "--no-log",
                  "--set", f'pilot.kind="{TRIPWIRE}:Gain"', "--set", "pilot.params={k=0.04}", env=env)  # fmt: skip
    assert direct.returncode == 0 and marker.exists(), direct.stderr
