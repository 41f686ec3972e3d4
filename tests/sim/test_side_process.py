"""sim.side_process: a forked child that runs a command's jobs beside it, and ends with it."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from sim.side_process import SideProcess, SideProcessDied, figure_process
from tests.conftest import PROCESS_WAIT_S


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    return True


def _until(condition, timeout: float = PROCESS_WAIT_S) -> bool:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if condition():
            return True
        time.sleep(0.01)
    return condition()


def _sleep_then_write(path: str, seconds: float) -> None:
    from sim.atomic_file import atomic_write

    with atomic_write(Path(path), "w") as fh:
        fh.write("begun")
        time.sleep(seconds)


def _modules(names: list[str]) -> list[str]:
    return [n for n in names if n in sys.modules]


def test_jobs_run_in_the_child_in_order_and_their_values_come_back():
    with SideProcess() as side:
        pid = side.submit(os.getpid)
        values = [side.submit(pow, 2, k) for k in range(5)]
        assert pid.result() != os.getpid()
        assert [v.result() for v in reversed(values)] == [16, 8, 4, 2, 1]  # asked in any order


def test_a_jobs_exception_is_raised_here_with_its_type_and_the_next_job_still_runs():
    with SideProcess() as side:
        bad = side.submit(int, "twelve")
        good = side.submit(int, "12")
        with pytest.raises(ValueError, match="twelve"):
            bad.result()
        assert good.result() == 12


def test_an_os_error_keeps_its_file_name_for_the_command_lines_one_line(tmp_path):
    missing = tmp_path / "no" / "such" / "folder" / "f.txt"
    with SideProcess() as side:
        job = side.submit(_sleep_then_write, str(missing), 0.0)
        with pytest.raises(FileNotFoundError) as info:
            job.result()
    assert Path(info.value.filename).parent == missing.parent


def test_preloaded_modules_are_imported_in_the_child_only():
    with SideProcess(["colorsys", "no_such_module_pitl"]) as side:  # a failing import is left to the job
        assert side.submit(_modules, ["colorsys"]).result() == ["colorsys"]
    assert "no_such_module_pitl" not in sys.modules


def test_a_child_killed_under_a_job_is_reported_not_waited_for():
    side = SideProcess()
    pid = side.submit(os.getpid).result()
    job = side.submit(time.sleep, 60)
    os.kill(pid, signal.SIGKILL)
    with pytest.raises(SideProcessDied, match="job 2"):
        job.result()
    side.close()
    assert not _alive(pid)


def test_leaving_with_an_exception_stops_the_child_and_its_half_written_file_is_removed(tmp_path):
    target = tmp_path / "figure.png"
    with pytest.raises(KeyboardInterrupt):
        with SideProcess() as side:
            pid = side.submit(os.getpid).result()
            side.submit(_sleep_then_write, str(target), 60)
            assert _until(lambda: any(tmp_path.iterdir()))  # the partial file exists
            raise KeyboardInterrupt
    assert not _alive(pid)
    assert list(tmp_path.iterdir()) == []  # neither the image nor its .partial


def test_the_child_ignores_sigint_which_the_main_process_handles():
    with SideProcess() as side:
        pid = side.submit(os.getpid).result()
        os.kill(pid, signal.SIGINT)
        assert side.submit(pow, 3, 2).result() == 9


def test_close_reads_results_no_one_asked_for_instead_of_hanging():
    side = SideProcess()
    for _ in range(4):
        side.submit(bytes, 1 << 20)  # 4 MiB of replies: more than a pipe holds
    pid = side.submit(os.getpid)
    side.close()
    assert not _alive(pid.result())


def test_figure_process_off_forks_nothing():
    with figure_process(False) as figures:
        assert figures is None


def test_the_child_ends_when_its_parent_is_killed(tmp_path):
    script = (
        "import os, sys, time\n"
        "from sim.side_process import SideProcess\n"
        "side = SideProcess()\n"
        "print(side.submit(os.getpid).result(), flush=True)\n"
        "time.sleep(600)\n"
    )
    parent = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, text=True)
    try:
        child = int(parent.stdout.readline())
        assert _alive(child)
        parent.kill()
        parent.wait(PROCESS_WAIT_S)
        assert _until(lambda: not _alive(child) or _zombie(child))
    finally:
        parent.kill()
        parent.stdout.close()


def _zombie(pid: int) -> bool:
    """An ended child of init not yet reaped shows as a zombie for a moment."""
    try:
        return Path(f"/proc/{pid}/stat").read_text().split()[2] == "Z"
    except OSError:
        return True


BOMB = """
import os, signal, time


class Bomb:
    def __del__(self):
        os.kill(os.getpid(), signal.SIGTERM)  # its SystemExit is raised here, where Python cannot
        for _ in range(1000):
            pass


Bomb()
time.sleep(60)  # an exit that was swallowed goes on importing
"""


def test_a_sigterm_where_python_cannot_raise_ends_the_child_silently(tmp_path):
    """A SIGTERM landing in a __del__ or an import-lock callback ends the child, printing nothing."""
    (tmp_path / "pitl_bomb.py").write_text(BOMB)
    script = (
        "import sys, time\n"
        f"sys.path.insert(0, {str(tmp_path)!r})\n"
        "from sim.side_process import SideProcess, SideProcessDied\n"
        "side = SideProcess(['pitl_bomb'])\n"
        "t0 = time.monotonic()\n"
        "try:\n"
        "    side.submit(int, '1').result()\n"
        "except SideProcessDied:\n"
        "    print('died', time.monotonic() - t0)\n"
        "side.close()\n"
    )
    res = subprocess.run(
        [sys.executable, "-c", script], capture_output=True, text=True, timeout=PROCESS_WAIT_S
    )
    assert res.stderr == ""
    word, seconds = res.stdout.split()
    assert word == "died" and float(seconds) < 30  # not the 60 s the import would have slept
