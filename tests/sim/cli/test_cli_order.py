"""``pitl order``: output, JSON, progress, and one-line errors with exit code 2.

Truth used: the seed paper's G0 = 10/(0.4s + 1), τ = 0.5 s, δ = 0.002 (its Table 1: signed
order 5, first error 4.764223).
"""

from __future__ import annotations

import json
import re
import subprocess
import time

import pytest

from tests.conftest import PROCESS_WAIT_S

PAPER_ARGS = ["order", "--num", "10", "--den", "0.4", "1", "--tau", "0.5", "--delta", "0.002"]


def test_order_default_is_mme(pitl_main):
    res = pitl_main(*PAPER_ARGS)
    assert res.returncode == 0, res.stderr
    out = res.stdout
    assert "criterion mme" in out and out.strip().endswith("minimum Padé order: 6")


@pytest.mark.parametrize("criterion, expected", [("signed", 5), ("abs", 6), ("mme", 6), ("bound", 8495)])
def test_order_json(pitl_main, criterion, expected):
    res = pitl_main(*PAPER_ARGS, "--criterion", criterion, "--json")
    assert res.returncode == 0, res.stderr
    data = json.loads(res.stdout)
    assert data["order"] == expected and data["criterion"] == criterion
    assert len(data["errors"]) == len(data["orders"]) and data["orders"] == sorted(set(data["orders"]))
    errors = dict(zip(data["orders"], data["errors"], strict=True))
    assert errors[expected] <= 0.002 < errors[expected - 1]  # the first order that meets delta
    # signed, abs and mme stop at the answer; bound doubles past it, then bisects back
    assert (data["orders"][-1] == expected) is (criterion != "bound")


def test_order_comma_coefficients_and_paper_grid(pitl_main):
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
    res = pitl_main(*args)
    assert res.returncode == 0, res.stderr
    data = json.loads(res.stdout)
    assert data["order"] == 5 and data["dP"][0] == pytest.approx(4.764223, rel=1e-6)


def test_order_not_reached_exits_1(pitl_main):
    res = pitl_main(*PAPER_ARGS[:-1], "1e-12", "--max-order", "2")
    assert res.returncode == 1 and "no order up to 2" in res.stdout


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
        (["--num", "1", "--den", "1", "1", "--tau", "0"], ["argument --tau", "[0.0001, 10] s", "got 0.0"]),
        # a flag is spelt out: --crit is no abbreviation of --criterion
        (["--num", "1", "--den", "1", "1", "--crit", "abs"], ["unrecognized arguments: --crit abs"]),
        (["--num", "ten", "--den", "1", "1"], ["--num", "'ten'"]),
    ],
)
def test_order_bad_input_one_line_exit_2(pitl_main, args, words):
    base = {"--tau": "0.5", "--delta": "0.01"}
    for i in range(0, len(args) - 1):
        if args[i] in base:
            base.pop(args[i])
    full = ["order"] + args + [x for kv in base.items() for x in kv]
    res = pitl_main(*full)
    assert res.returncode == 2, res.stderr
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("pitl: error:")
    for word in words:
        assert word in lines[0]
    assert res.stdout == ""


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
        (
            ["10", "--tau", "1e6", "--delta", "0.002"],
            2,
            "argument --tau: the delay must be a number in [0.0001, 10] s",
        ),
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
    proc.wait(timeout=PROCESS_WAIT_S)
    os.close(master)
    return out, seen.decode(errors="replace")


def test_order_progress_only_on_a_terminal(pitl_main, pitl_script):
    args = [*PAPER_ARGS[:-1], "1e-9"]
    out, terminal = _order_on_a_terminal(pitl_script, args)
    assert "minimum Padé order" in out
    steps = [int(n) for n in re.findall(r"n = (\d+)/500", terminal)]
    found = int(out.strip().rsplit(" ", 1)[1])
    assert steps == list(range(1, found + 1)), terminal
    piped = pitl_main(*args)  # stderr is no terminal: no progress
    assert piped.returncode == 0 and piped.stderr == "" and piped.stdout == out
