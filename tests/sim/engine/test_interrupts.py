"""SIGINT/SIGTERM at any moment of ``pitl run``: real processes, real signals, real logs.

The rule checked after every signal: the command exits 0 (it had finished: one ``.mcap``,
status ``completed``) or 130 (interrupted: no log if the signal came before the log
existed, else exactly one finished ``.mcap`` whose status is ``interrupted``); never a
``.partial`` left, never a traceback.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time
import warnings
from pathlib import Path

import pytest

from sim.engine.interrupts import interrupts_as_keyboard_interrupt, interrupts_held
from sim.engine.run import InterruptedAfterRun, run
from sim.engine.spec import RunSpec
from sim.logs.recorder import McapRecorder
from sim.logs.run_log import TruncatedLogWarning, load_run
from tests.conftest import PROCESS_WAIT_S

# Runs `pitl run` in-process (sim.cli.main, the console script's own entry) once per line
# of stdin, so that runs after the first start in ~15 ms and many signals fit in seconds.
DRIVER = textwrap.dedent("""
    import contextlib, io, os, signal, sys
    from sim.cli import main

    outside = []  # signals that arrived while main() was not running
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda s, f: outside.append(s))
    devnull = open(os.devnull, "w")
    for line in sys.stdin:
        out, duration, delay = line.split()
        err = io.StringIO()
        print("go", flush=True)
        with contextlib.redirect_stdout(devnull), contextlib.redirect_stderr(err):
            try:
                code = main(["run", "pitch_step", "--duration", duration, "--delay", delay,
                             "--out", out])
            except BaseException as exc:
                code = "raised-" + type(exc).__name__
        print("code", code, "traceback" if "Traceback" in err.getvalue() else "clean", flush=True)
""")


class Driver:
    def __init__(self, tmp: Path) -> None:
        script = tmp / "driver.py"
        script.write_text(DRIVER)
        self.proc = subprocess.Popen(
            [sys.executable, str(script)], stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True, cwd=tmp
        )
        self.tmp, self.count = tmp, 0

    def fly(self, duration: float, delay: str, after_s: float | None, sig=signal.SIGINT):
        """One `pitl run`; the signal ``after_s`` seconds after it starts. -> (code, out dir)."""
        self.count += 1
        out = self.tmp / f"run{self.count}"
        self.proc.stdin.write(f"{out} {duration} {delay}\n")
        self.proc.stdin.flush()
        assert self.proc.stdout.readline() == "go\n"
        start = time.perf_counter()
        if after_s is not None:
            while time.perf_counter() - start < after_s:  # a busy wait: sub-millisecond timing
                pass
            self.proc.send_signal(sig)
        _, code, tb = self.proc.stdout.readline().split()
        assert tb == "clean", f"a traceback after a signal at {after_s} s"
        return code, out, time.perf_counter() - start

    def close(self) -> None:
        self.proc.stdin.close()
        self.proc.wait(timeout=PROCESS_WAIT_S)


def outcome(code: str, out: Path, duration: float) -> str:
    """Check the rule for one command; name what happened."""
    assert code in ("0", "130"), code
    assert not list(out.glob("*.partial")), "a .partial was left"
    logs = list(out.glob("*.mcap"))
    if code == "130" and not logs:
        return "before the log"
    assert len(logs) == 1, logs
    with warnings.catch_warnings():
        warnings.simplefilter("error", TruncatedLogWarning)  # a finished file, not a recovered one
        log = load_run(logs[0])
    assert log.complete
    if code == "0":
        assert log.status == "completed" and log.t_end == duration, (log.status, log.reason)
        return "completed"
    assert log.status == "interrupted", (log.status, log.reason)
    # signals after the last step (while the metrics are computed, the log is finished)
    return "after the loop" if log.t_end == duration else "in the loop"


@pytest.mark.parametrize("delay", ["exact", "pade:4"])  # the Python loop and the compiled one
@pytest.mark.jsbsim
@pytest.mark.slow
def test_a_signal_at_any_moment_of_a_run_gives_a_finished_log(tmp_path, delay):
    duration = 10.0
    driver = Driver(tmp_path)
    seen: dict[str, int] = {}
    try:
        driver.fly(duration, delay, None)  # the first run in a process pays the imports
        wall = max(driver.fly(duration, delay, None)[2] for _ in range(3))
        # spread over the whole command (start-up, loop, finishing, after it), with room for
        # the load of the machine
        spread = [wall * 2.0 * i / 20 for i in range(21)]
        results = []
        for i, after in enumerate(spread):
            code, out, _ = driver.fly(duration, delay, after, (signal.SIGINT, signal.SIGTERM)[i % 2])
            what = outcome(code, out, duration)
            seen[what] = seen.get(what, 0) + 1
            results.append((after, what))
        # then close in on the end of the run: between the last interrupted and first completed
        lo = max(a for a, w in results if w in ("in the loop", "after the loop"))
        later = [a for a, w in results if w == "completed" and a > lo]
        hi = min(later) if later else 2 * lo
        while not later:  # the machine was slow: wait longer until a run finishes first
            code, out, _ = driver.fly(duration, delay, hi)
            what = outcome(code, out, duration)
            seen[what] = seen.get(what, 0) + 1
            later, hi = ([hi], hi) if what == "completed" else ([], 2 * hi)
        for i in range(24):
            after = (lo + hi) / 2 if i < 8 else lo + (hi - lo) * ((i - 8) / 15 * 2.0 - 0.5)
            code, out, _ = driver.fly(
                duration, delay, max(after, 0.0), (signal.SIGINT, signal.SIGTERM)[i % 2]
            )
            what = outcome(code, out, duration)
            seen[what] = seen.get(what, 0) + 1
            if i < 8:
                lo, hi = (after, hi) if what != "completed" else (lo, after)
    finally:
        driver.close()
    print(f"{delay}: command {wall * 1e3:.0f} ms; outcomes {seen}")
    assert seen.get("in the loop", 0) and seen.get("completed", 0) and seen.get("before the log", 0)


def _start_pitl(pitl_script: Path, out: Path, duration: float) -> subprocess.Popen:
    return subprocess.Popen(
        [str(pitl_script), "run", "pitch_step", "--duration", str(duration), "--out", str(out)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        cwd=out.parent,
    )


@pytest.mark.jsbsim
def test_signals_across_start_up_of_the_console_script(pitl_script, tmp_path):
    """Real `pitl run` processes: a signal while Python imports pitl, parses, trims, opens the log."""
    duration = 30.0
    out = tmp_path / "measure"
    proc, start = _start_pitl(pitl_script, out, duration), time.perf_counter()
    while not list(out.glob("*.partial")):  # when does the log appear?
        assert proc.poll() is None, "the run ended before its log was seen"
        time.sleep(0.002)
    opened = time.perf_counter() - start
    proc.communicate(timeout=60)
    assert proc.returncode == 0
    # start-up times vary from process to process by ~0.2 s on a busy machine: spread around it
    points = [opened * f for f in (0.25, 0.4, 0.55, 0.7, 0.8, 0.85, 0.9, 0.95, 1.0, 1.05, 1.1)]
    seen = []
    for i, after in enumerate(points):
        out = tmp_path / f"start{i}"
        proc = _start_pitl(pitl_script, out, duration)
        time.sleep(after)
        proc.send_signal((signal.SIGTERM, signal.SIGINT)[i % 2])
        _stdout, stderr = proc.communicate(timeout=60)
        assert "Traceback" not in stderr, stderr
        code = str(proc.returncode)
        if out.exists():
            seen.append(outcome(code, out, duration))
        else:  # still importing or parsing: no folder, no log
            assert code == "130", (after, code, stderr)
            seen.append("before the log")
        if seen[-1] == "before the log":
            assert stderr.strip() == "pitl: interrupted", stderr
    print(f"log opened after {opened:.3f} s; {seen}")
    assert "before the log" in seen


@pytest.mark.jsbsim
def test_ctrl_c_during_compare_stops_the_whole_command(pitl_script, tmp_path):
    # the second variant is the slow exact-delay one (Python loop, ~0.4 s for 120 s)
    proc = subprocess.Popen(
        [
            str(pitl_script),
            "run",
            "pitch_step",
            "--compare",
            "pade:1,exact,pade:2,pade:4",
            "--duration",
            "120",
            "--out",
            str(tmp_path),
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    first, second = tmp_path / "pitch_step_c172p_pade1.mcap", tmp_path / "pitch_step_c172p_exact.mcap"
    deadline = time.monotonic() + 60
    while not (first.exists() and second.with_name(second.name + ".partial").exists()):
        assert proc.poll() is None and time.monotonic() < deadline, "the second variant never started"
        time.sleep(0.001)
    time.sleep(0.05)
    proc.send_signal(signal.SIGINT)
    _stdout, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 130, stderr
    assert stderr.strip() == "pitl: interrupted"
    assert sorted(p.name for p in tmp_path.glob("*.mcap*")) == sorted([first.name, second.name])
    assert load_run(first).status == "completed"
    interrupted = load_run(second)
    assert interrupted.complete and interrupted.status == "interrupted"
    assert 0 < interrupted.t_end < 120
    assert not (tmp_path / "pitch_step_compare.png").exists()


def test_held_signals_wait_for_the_end_of_the_block():
    with interrupts_as_keyboard_interrupt():
        with pytest.raises(KeyboardInterrupt):
            with interrupts_held():
                os.kill(os.getpid(), signal.SIGTERM)
                time.sleep(0.01)
                reached = True  # the signal did not cut the block short
        assert reached
        with interrupts_held() as held:  # taken: it is the caller's, nothing is raised
            os.kill(os.getpid(), signal.SIGINT)
            time.sleep(0.01)
            assert held.take() and not held.take()
        with pytest.raises(KeyboardInterrupt):  # nested: the inner block hands it to the outer
            with interrupts_held() as outer:
                with interrupts_held():
                    os.kill(os.getpid(), signal.SIGINT)
                    time.sleep(0.01)
                assert outer.signal_numbers == [signal.SIGINT]


class SignalledRecorder(McapRecorder):
    """A real recorder that sends itself a real signal at one moment of the log's life."""

    def __init__(self, path, when: str, sig=signal.SIGTERM) -> None:
        super().__init__(path)
        self.when, self.sig, self.writes = when, sig, 0

    def _signal(self, moment: str) -> None:
        if moment == self.when:
            os.kill(os.getpid(), self.sig)

    def begin(self, spec, columns, engine=""):
        self._signal("begin")
        super().begin(spec, columns, engine)

    def write(self, rows):
        self.writes += 1
        self._signal(f"write {self.writes}")
        super().write(rows)

    def end(self, status, reason, t_end, metrics):
        self._signal("end")
        super().end(status, reason, t_end, metrics)


@pytest.mark.parametrize("engine", ["auto", "python"])
@pytest.mark.parametrize("when, rows", [("begin", 0), ("write 2", 240), ("write 1", 120)])
@pytest.mark.jsbsim
def test_a_signal_while_the_log_is_written_ends_the_run_interrupted(tmp_path, when, rows, engine):
    spec = RunSpec.from_scenario("pitch_step", delay="pade:2", duration=5.0)
    rec = SignalledRecorder(tmp_path / "run.mcap", when)
    with interrupts_as_keyboard_interrupt():
        result = run(spec, tmp_path, rec, engine=engine)
    assert result.status == "interrupted" and result.signals["time"].size == rows
    assert not rec.partial_path.exists()
    log = load_run(rec.path)
    assert log.complete and log.status == "interrupted" and log.signals["time"].size == rows


@pytest.mark.jsbsim
def test_a_signal_after_the_outcome_is_written_keeps_it(tmp_path):
    spec = RunSpec.from_scenario("pitch_step", delay="pade:2", duration=2.0)
    rec = SignalledRecorder(tmp_path / "run.mcap", "end", signal.SIGINT)
    with interrupts_as_keyboard_interrupt(), pytest.raises(InterruptedAfterRun) as late:
        run(spec, tmp_path, rec)
    assert late.value.result.status == "completed" and late.value.result.t_end == 2.0
    log = load_run(rec.path)
    assert log.complete and log.status == "completed" and not rec.partial_path.exists()


@pytest.mark.jsbsim
def test_keep_outcome_holds_a_signal_after_a_run_until_the_next_one_starts(tmp_path):
    spec = RunSpec.from_scenario("pitch_step", delay="pade:2", duration=1.0)
    with interrupts_as_keyboard_interrupt(keep_outcome=True):
        first = run(spec, tmp_path, McapRecorder(tmp_path / "first.mcap"))
        os.kill(os.getpid(), signal.SIGTERM)  # after the first run's log is finished
        time.sleep(0.01)  # nothing is raised: the first run's outcome stands
        with pytest.raises(KeyboardInterrupt):
            run(spec, tmp_path, McapRecorder(tmp_path / "second.mcap"))
        third = run(spec, tmp_path, McapRecorder(tmp_path / "third.mcap"))  # the signal was used once
    assert first.status == third.status == "completed"
    assert load_run(tmp_path / "first.mcap").status == "completed"
    assert not list(tmp_path.glob("second.mcap*"))  # stopped before its log existed
    with interrupts_as_keyboard_interrupt():  # without keep_outcome a signal raises at once
        run(spec, tmp_path)
        with pytest.raises(KeyboardInterrupt):
            os.kill(os.getpid(), signal.SIGTERM)
            time.sleep(0.01)
