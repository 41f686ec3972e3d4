"""``pitl order`` and ``pitl paper``: output, JSON, and one-line errors with exit code 2."""

from __future__ import annotations

import csv
import json
import subprocess
import time

import pytest

from sim.cli import main

PAPER_ARGS = ["order", "--num", "10", "--den", "0.4", "1", "--tau", "0.5", "--delta", "0.002"]


def test_order_default_is_mme(capsys):
    assert main(PAPER_ARGS) == 0
    out = capsys.readouterr().out
    assert "criterion mme" in out and out.strip().endswith("minimum Padé order: 6")


@pytest.mark.parametrize("criterion, expected", [("signed", 5), ("abs", 6), ("mme", 6), ("bound", 8495)])
def test_order_json(capsys, criterion, expected):
    assert main([*PAPER_ARGS, "--criterion", criterion, "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["order"] == expected and data["criterion"] == criterion
    assert len(data["errors"]) == len(data["orders"]) and data["orders"] == sorted(set(data["orders"]))
    errors = dict(zip(data["orders"], data["errors"], strict=True))
    assert errors[expected] <= 0.002 < errors[expected - 1]  # the first order that meets delta
    # signed, abs and mme stop at the answer; bound doubles past it, then bisects back
    assert (data["orders"][-1] == expected) is (criterion != "bound")


def test_order_comma_coefficients_and_paper_grid(capsys):
    args = [
        "order",
        "--num",
        "10",
        "--den",
        "0.4,1",
        "--tau",
        "0.5",
        "--delta",
        "0.002",
        "--criterion",
        "signed",
        "--freq-grid",
        "paper",
        "--json",
    ]
    assert main(args) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["order"] == 5 and data["dP"][0] == pytest.approx(4.764223, rel=1e-6)


def test_order_not_reached_exits_1(capsys):
    assert main([*PAPER_ARGS[:-1], "1e-12", "--max-order", "2"]) == 1
    assert "no order up to 2" in capsys.readouterr().out


@pytest.mark.parametrize(
    "args, words",
    [
        (["--num", "1", "1", "--den", "1", "1"], ["strictly proper"]),
        (["--num", "1", "--den", "1", "-1"], ["stable", "pole 1"]),
        (["--num", "1", "--den", "1", "1", "--delta", "0"], ["--delta", "> 0", "got 0"]),
        (["--num", "1", "--den", "1", "1", "--delta", "-0.1"], ["--delta"]),
        (["--num", "1", "--den", "1", "1", "--w-max", "0"], ["--w-max", "> 0"]),
        (["--num", "1", "--den", "1", "1", "--w-max", "-3"], ["--w-max"]),
        (
            ["--num", "1", "--den", "1", "1", "--criterion", "exact"],
            ["--criterion", "invalid choice", "'exact'", "signed", "bound"],
        ),
        (["--num", "1", "--den", "1", "1", "--tau", "0"], ["--tau"]),
        (["--num", "ten", "--den", "1", "1"], ["--num", "'ten'"]),
    ],
)
def test_order_bad_input_one_line_exit_2(capsys, args, words):
    base = {"--tau": "0.5", "--delta": "0.01"}
    for i in range(0, len(args) - 1):
        if args[i] in base:
            base.pop(args[i])
    full = ["order"] + args + [x for kv in base.items() for x in kv]
    assert main(full) == 2
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("pitl: error:")
    for word in words:
        assert word in lines[0]
    assert captured.out == ""


def test_paper_unwritable_dir_one_line_exit_2(pitl_main, tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("not a directory")
    proc = pitl_main("paper", "--out", blocker / "out")
    assert proc.returncode == 2 and proc.stdout == ""
    assert proc.stderr.startswith(f"pitl: error: --out {str(blocker / 'out')!r} ")
    assert proc.stderr.count("\n") == 1 and "(Not a directory)" in proc.stderr
    assert not (tmp_path / "out").exists() and blocker.read_text() == "not a directory"


@pytest.mark.slow
def test_paper_writes_everything_fast(tmp_path, capsys):
    start = time.perf_counter()
    assert main(["paper", "--out", str(tmp_path / "paper"), "--json"]) == 0
    elapsed = time.perf_counter() - start
    data = json.loads(capsys.readouterr().out)
    out = tmp_path / "paper"
    names = {p.name for p in out.iterdir()}
    expected = {"table1.csv", "orders.csv", "high_order.csv", "REPORT.md"} | {
        f"fig{i:02d}" for i in range(6, 16)
    }
    for name in expected:
        assert any(n.startswith(name) for n in names), name
    assert len([n for n in names if n.endswith(".png")]) == 10
    assert len(data["files"]) == 14
    assert elapsed < 60
    with open(out / "orders.csv", newline="") as fh:
        rows = {float(r["delta"]): r for r in csv.DictReader(fh)}
    assert rows[0.002]["signed"] == "5" and rows[0.002]["mme"] == "6"
    report = (out / "REPORT.md").read_text(encoding="utf-8")
    assert "**11 of 12**" in report and "3.1697e-5" in report and "3.16792e-05" in report
    assert "δ = 0.002" in report and "0.02" in report


@pytest.mark.parametrize(
    "extra, code, message",
    [
        (
            ["10", "--tau", "0.5", "--delta", "1e-300"],
            2,
            "delta must be a number in [1e-12, 1e+06], got 1e-300",
        ),
        # inside the stated range but below what rounding lets the error show (1e-13 × max|G0| = 1e-9)
        (["1e4", "--tau", "0.5", "--delta", "1e-10", "--criterion", "signed"], 2, "rounding noise"),
        (["10", "--tau", "1e6", "--delta", "0.002"], 2, "tau must be a number in [0.0001, 10] s"),
        # the longest delay allowed: orders with (n+1)π/τ < W are ruled out without a search
        (
            ["10", "--tau", "10", "--delta", "1e-12", "--max-order", "40"],
            1,
            "no order up to 40 meets delta = 1e-12",
        ),
    ],
)
def test_order_hopeless_searches_stop_at_once(pitl_main, extra, code, message):
    t0 = time.monotonic()
    gain, *extra = extra
    res = pitl_main("order", "--num", gain, "--den", "0.4", "1", *extra)
    assert time.monotonic() - t0 < 15
    assert res.returncode == code, res.stderr
    assert message in (res.stderr if code == 2 else res.stdout), res.stdout + res.stderr
    if code == 2:
        assert len(res.stderr.strip().splitlines()) == 1
    assert "Traceback" not in res.stderr


def _order_on_a_terminal(pitl_script, args):
    """Run ``pitl order`` with stderr on a real pseudo-terminal; return (stdout, terminal)."""
    import os
    import pty

    master, slave = pty.openpty()
    proc = subprocess.Popen([str(pitl_script), *args], stdout=subprocess.PIPE, stderr=slave)
    os.close(slave)
    seen = b""
    while True:
        try:
            chunk = os.read(master, 4096)
        except OSError:  # the terminal closed: the process ended
            break
        if not chunk:
            break
        seen += chunk
    out = proc.stdout.read().decode()
    proc.wait(timeout=30)
    os.close(master)
    return out, seen.decode(errors="replace")


def test_order_progress_only_on_a_terminal(pitl_main, pitl_script):
    args = [*PAPER_ARGS[:-1], "1e-9"]
    out, terminal = _order_on_a_terminal(pitl_script, args)
    assert "minimum Padé order" in out
    steps = [int(n) for n in __import__("re").findall(r"n = (\d+)/500", terminal)]
    found = int(out.strip().rsplit(" ", 1)[1])
    assert steps == list(range(1, found + 1)), terminal
    piped = pitl_main(*args)  # stderr is no terminal: no progress
    assert piped.returncode == 0 and piped.stderr == "" and piped.stdout == out
