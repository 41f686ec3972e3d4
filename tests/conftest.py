"""Shared test helpers: the ``pitl`` console script and other executables, the repository root,
sweep rows, user modules, free ports, one-line errors, logs to review, runs on both executors.

Markers (registered in pyproject.toml, ``--strict-markers``):

``jsbsim``
    The test flies JSBSim, in-process or in a subprocess. Checked here: a test that creates a
    JSBSim FDM in this process or in any process it starts (``child_hook/sitecustomize.py``,
    put on ``PYTHONPATH`` for them), or calls a subcommand of ``FLYING_COMMANDS`` through the
    ``pitl`` or ``pitl_main`` fixture, fails unless it carries the marker.
``slow``
    The test takes more than ~5 s on a 2-core machine.
``blas_threads``
    The test checks BLAS thread pools, so it runs with the default pools. Every other test
    runs with one BLAS thread (:func:`_one_blas_thread`).

``pytest -m "not jsbsim"`` runs the numerics alone.

Hypothesis (the property tests) runs the ``pitl`` profile: derandomised (the same examples on
every run and machine, whatever pytest-randomly's seed), no example database, no deadline.
"""

from __future__ import annotations

import contextlib
import csv
import importlib.util
import itertools
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Iterator
from pathlib import Path

import numpy as np
import pytest
from hypothesis import settings
from threadpoolctl import threadpool_limits

settings.register_profile("pitl", derandomize=True, database=None, deadline=None, max_examples=50)
settings.load_profile("pitl")

ROOT = Path(__file__).resolve().parent.parent
PITL = Path(sys.executable).with_name("pitl")
RERUN = Path(importlib.util.find_spec("rerun_cli").origin).with_name("rerun")  # rerun-sdk's viewer binary
DASK = Path(sys.executable).with_name("dask")  # dask's CLI, a test dependency
CHILD_HOOK = Path(__file__).resolve().parent / "child_hook"  # counts FDMs in child processes

# subcommands that fly JSBSim (or may: analyze of a scenario, review of what they wrote)
FLYING_COMMANDS = frozenset({"run", "sweep", "analyze", "demo", "review", "convergence", "fly"})

_fdm_count = 0
_FDM_COUNT_AT_START = pytest.StashKey[int]()
_CHILD_FDM_LOG = pytest.StashKey[Path]()
_CHILD_FDM_LOGS = pytest.StashKey[Path]()
_test_number = itertools.count()


def run_pitl(
    *args: str | os.PathLike,
    cwd: str | os.PathLike | None = None,
    timeout: float = 600,
    env: dict | None = None,
) -> subprocess.CompletedProcess:
    """Run the installed ``pitl`` console script (the one next to this interpreter).

    Parameters
    ----------
    *args : str or path-like
        Command-line arguments after ``pitl``.
    cwd : path-like, optional
        Working directory of the process.
    timeout : float
        Seconds before the process is killed and the test fails.
    env : dict, optional
        Environment of the process (default: this one's).

    Returns
    -------
    subprocess.CompletedProcess
        With ``stdout`` and ``stderr`` as text.
    """
    return subprocess.run(
        [str(PITL), *map(str, args)], capture_output=True, text=True, cwd=cwd, timeout=timeout, env=env
    )


def _count_fdms() -> None:
    """Count every ``jsbsim.FGFDMExec`` created in this process (the marker check below)."""
    import jsbsim

    real = jsbsim.FGFDMExec
    if getattr(real, "_pitl_test_counter", False):
        return

    def counted(*args, **kwargs):
        global _fdm_count
        _fdm_count += 1
        return real(*args, **kwargs)

    counted._pitl_test_counter = True
    jsbsim.FGFDMExec = counted


def pytest_configure(config: pytest.Config) -> None:
    _count_fdms()
    # every process a test starts with this environment counts its FDMs into the test's log
    os.environ["PYTHONPATH"] = os.pathsep.join(filter(None, [str(CHILD_HOOK), os.environ.get("PYTHONPATH")]))
    config.stash[_CHILD_FDM_LOGS] = Path(tempfile.mkdtemp(prefix="pitl-test-fdms-"))


def pytest_unconfigure(config: pytest.Config) -> None:
    logs = config.stash.get(_CHILD_FDM_LOGS, None)
    if logs is not None:
        shutil.rmtree(logs, ignore_errors=True)


@pytest.hookimpl(tryfirst=True)
def pytest_runtest_setup(item: pytest.Item) -> None:
    # before any fixture of this test flies
    item.stash[_FDM_COUNT_AT_START] = _fdm_count
    log = item.config.stash[_CHILD_FDM_LOGS] / f"{next(_test_number)}.log"
    log.touch()
    item.stash[_CHILD_FDM_LOG] = log
    os.environ["PITL_TEST_FDM_LOG"] = str(log)


@pytest.fixture(autouse=True)
def _jsbsim_needs_its_marker(request: pytest.FixtureRequest):
    """Fail a test that flew JSBSim (itself, a fixture or a process they started) without ``jsbsim``."""
    yield
    here = _fdm_count - request.node.stash.get(_FDM_COUNT_AT_START, _fdm_count)
    log = request.node.stash.get(_CHILD_FDM_LOG, None)
    children = len(log.read_text().splitlines()) if log is not None else 0
    if (here or children) and request.node.get_closest_marker("jsbsim") is None:
        pytest.fail(
            f"created {here} JSBSim FDM(s) in this process and {children} in processes it started, "
            "but is not marked @pytest.mark.jsbsim",
            pytrace=False,
        )


@pytest.fixture(autouse=True)
def _one_blas_thread(request: pytest.FixtureRequest):
    """Run the test with one BLAS thread (``blas_threads`` tests keep the default pools).

    On a busy 2-core machine OpenBLAS's threads fight each other. The 500-state expm and
    eigenvalue tests of ``pilots`` ran ~10x slower with them (13.7 s against 1.4 s for
    ``test_zoh_samples_equal_continuous_step_response_high_order``). The results are the
    same; runs already use one thread of their own (``sim.engine.blas_threads``). Subprocesses
    are left alone.
    """
    if request.node.get_closest_marker("blas_threads") is not None:
        yield
        return
    with threadpool_limits(limits=1, user_api="blas"):
        yield


def _check_flying_marked(request: pytest.FixtureRequest, args: tuple) -> None:
    """Fail a test that calls a subcommand of ``FLYING_COMMANDS`` without the ``jsbsim`` marker."""
    command = str(args[0]) if args else ""
    if command in FLYING_COMMANDS and request.node.get_closest_marker("jsbsim") is None:
        pytest.fail(f"runs `pitl {command}` but is not marked @pytest.mark.jsbsim", pytrace=False)


@pytest.fixture
def pitl(request: pytest.FixtureRequest) -> Callable[..., subprocess.CompletedProcess]:
    """Callable running the ``pitl`` console script (see :func:`run_pitl`); returns CompletedProcess."""
    _executable(PITL)

    def call(*args, **kwargs) -> subprocess.CompletedProcess:
        _check_flying_marked(request, args)
        return run_pitl(*args, **kwargs)

    return call


@pytest.fixture
def pitl_main(
    request: pytest.FixtureRequest, capsys: pytest.CaptureFixture[str]
) -> Callable[..., subprocess.CompletedProcess]:
    """Callable running ``sim.cli.main(argv)`` in this process; returns a CompletedProcess.

    The console script's own entry point without a new interpreter (~0.6 s saved a call):
    ``pitl_main(*args, cwd=None)`` gives ``returncode`` (``main``'s return value, or the code
    of a ``SystemExit`` from ``--help``/``--version``), ``stdout`` and ``stderr`` (captured
    with ``capsys``). Use the ``pitl`` fixture for what only a process shows: the console
    script itself, signals, a closed stdout, a terminal, the environment.
    """
    from sim.cli import main

    def call(*args: str | os.PathLike, cwd: str | os.PathLike | None = None) -> subprocess.CompletedProcess:
        _check_flying_marked(request, args)
        argv = [str(a) for a in args]
        capsys.readouterr()  # what the test printed before is not the command's
        with contextlib.chdir(cwd) if cwd is not None else contextlib.nullcontext():
            try:
                code = main(argv)
            except SystemExit as exc:  # argparse's --help and --version
                code = exc.code if isinstance(exc.code, int) else 0 if exc.code is None else 1
        out = capsys.readouterr()
        return subprocess.CompletedProcess(["pitl", *argv], code, out.out, out.err)

    return call


@pytest.fixture
def pitl_script() -> Path:
    """Path of the installed ``pitl`` console script, for tests that start it with ``Popen``."""
    return _executable(PITL)


@pytest.fixture(scope="session")
def repo_root() -> Path:
    """The checkout's root folder (holds ``scenarios/``, ``aircraft/``, ``pyproject.toml``)."""
    return ROOT


def read_summary_rows(folder: Path) -> list[dict]:
    """Rows of ``folder/summary.csv`` (a sweep's output) as dicts."""
    with open(Path(folder) / "summary.csv", newline="") as f:
        return list(csv.DictReader(f))


@pytest.fixture
def summary_rows() -> Callable[[Path], list[dict]]:
    """:func:`read_summary_rows`: the rows of a sweep folder's ``summary.csv``."""
    return read_summary_rows


@pytest.fixture
def user_module(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Callable[[str, str], dict]:
    """Write a Python module a test's pilot (``pilot.kind="name:Class"``) is imported from.

    ``user_module(name, source)`` writes ``tmp_path/name.py``, puts ``tmp_path`` first on this
    process's ``sys.path`` and returns an environment for subprocesses with ``tmp_path`` first
    on ``PYTHONPATH``.
    """

    def write(name: str, source: str) -> dict:
        (tmp_path / f"{name}.py").write_text(source)
        monkeypatch.syspath_prepend(str(tmp_path))
        path = os.pathsep.join(filter(None, [str(tmp_path), os.environ.get("PYTHONPATH")]))
        return {**os.environ, "PYTHONPATH": path}

    return write


GAIN_PILOT_SOURCE = (
    "class Gain:\n"
    "    def __init__(self, dt, k):\n        self.k = k\n"
    "    def reset(self):\n        pass\n"
    "    def step(self, e):\n        return self.k * e\n"
)


@pytest.fixture
def gain_pilot(user_module: Callable[[str, str], dict]) -> list[str]:
    """A user pilot class u = k·e (module ``gain_pilot``): the overrides that fly it with k = 0.04.

    The same output as the built-in P-TD with Kp = 0.04 and no delay, on the Python executor.
    """
    user_module("gain_pilot", GAIN_PILOT_SOURCE)
    return ['pilot.kind="gain_pilot:Gain"', "pilot.params={k=0.04}"]


CRASH_PILOT_SOURCE = (
    "import os\n"
    "class Pilot:\n"
    "    def __init__(self, dt, Kp=0.04, die=0):\n        self.Kp, self.die = Kp, die\n"
    "    def reset(self):\n        pass\n"
    "    def step(self, error):\n"
    "        if self.die == 1:\n            os._exit(3)\n"
    "        return self.Kp * error\n"
)


@pytest.fixture
def crash_pilot(user_module: Callable[[str, str], dict]) -> dict:
    """A user pilot (``pilot.kind="crashmod:Pilot"``) whose process dies with ``pilot.params.die=1``.

    P-TD with ``Kp`` (0.04) and no delay; with ``die`` = 1 its first step ends the process
    (``os._exit(3)``: a dead worker, no exception). Returns the environment with the module on
    ``PYTHONPATH`` (see :func:`user_module`).
    """
    return user_module("crashmod", CRASH_PILOT_SOURCE)


def _executable(path: Path) -> Path:
    """``path``, or fail the test: the executable is not installed next to this interpreter."""
    assert path.exists(), f"missing: {path} (install the project with its test dependencies)"
    return path


@pytest.fixture
def rerun_cli() -> Path:
    """Path of the ``rerun`` executable (rerun-sdk's CLI) next to this interpreter."""
    return _executable(RERUN)


@pytest.fixture
def dask_cli() -> Path:
    """Path of the ``dask`` executable (``dask scheduler``, ``dask worker``) next to this interpreter."""
    return _executable(DASK)


def find_free_port() -> int:
    """A TCP port on 127.0.0.1 that nothing listens on (the OS's choice; free when asked)."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture
def free_port() -> Callable[[], int]:
    """:func:`find_free_port`: call it once per port a test needs."""
    return find_free_port


PROCESS_WAIT_S = 120.0
"""Longest a test waits for a process it asked to end to end, or for a server to listen: generous,
because a CI machine may be ~3× slower than a developer's and busy (a 20-s wait for a Rerun sink
to end after SIGINT failed once with both cores loaded); a passing test waits only as long as the
process takes."""


def wait_until_listening(port: int, process: subprocess.Popen, timeout: float = PROCESS_WAIT_S) -> None:
    """Return once something accepts connections on 127.0.0.1:``port``.

    Fails the test if ``process`` (the one meant to listen) ends first or ``timeout`` s pass.

    Parameters
    ----------
    port : int
        The TCP port.
    process : subprocess.Popen
        The server's process.
    timeout : float
        Seconds to wait at most.
    """
    deadline = time.monotonic() + timeout
    while True:
        try:
            socket.create_connection(("127.0.0.1", port), timeout=0.2).close()
            return
        except OSError:
            assert process.poll() is None, (
                f"the server ended (exit code {process.returncode}) before listening on {port}"
            )
            assert time.monotonic() < deadline, f"nothing listens on {port} after {timeout} s"
            time.sleep(0.05)


@pytest.fixture
def listening() -> Callable[..., None]:
    """:func:`wait_until_listening`: ``listening(port, process, timeout=PROCESS_WAIT_S)``."""
    return wait_until_listening


def end_processes(*processes: subprocess.Popen) -> None:
    """SIGINT to each process still running, then wait for each (15 s; then SIGKILL).

    Parameters
    ----------
    *processes : subprocess.Popen
        Servers and workers a test started.
    """
    for p in processes:
        if p.poll() is None:
            p.send_signal(signal.SIGINT)
    for p in processes:
        try:
            p.wait(timeout=15)
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait()


@pytest.fixture
def stop_processes() -> Callable[..., None]:
    """:func:`end_processes`: ``stop_processes(*processes)``, SIGINT, then SIGKILL after 15 s."""
    return end_processes


def mounted_tmpfs(folder: Path, size: str) -> Iterator[Path]:
    """A real tmpfs of ``size`` (``"64k"``) mounted on ``folder`` for the test (skipped where not allowed)."""
    folder.mkdir()
    mounted = subprocess.run(
        ["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(folder)], capture_output=True, text=True
    )
    if mounted.returncode != 0:
        pytest.skip(f"cannot mount a small tmpfs here: {mounted.stderr.strip()}")
    try:
        yield folder
    finally:
        subprocess.run(["umount", "-l", str(folder)], check=False)


@pytest.fixture
def dask_scheduler(dask_cli: Path, free_port: Callable[[], int]) -> Iterator[str]:
    """A ``dask scheduler`` process on a free port; its address (``tcp://127.0.0.1:P``) once it answers.

    No workers: start them against the address. Stopped (:func:`end_processes`) after the test.
    """
    from pilots.errors import SweepError
    from sim.sweep.pool import probe_scheduler

    address = f"tcp://127.0.0.1:{(port := free_port())}"
    quiet = {"stdout": subprocess.DEVNULL, "stderr": subprocess.DEVNULL}
    process = subprocess.Popen([dask_cli, "scheduler", "--port", str(port), "--no-dashboard"], **quiet)
    try:
        deadline = time.monotonic() + 30
        while True:
            try:
                probe_scheduler(address, 1.0)
                break
            except SweepError:
                assert process.poll() is None, f"dask scheduler ended with exit code {process.returncode}"
                assert time.monotonic() < deadline, "dask scheduler did not answer within 30 s"
                time.sleep(0.2)
        yield address
    finally:
        end_processes(process)


def check_one_line_exit_2(res: subprocess.CompletedProcess, *shown: str) -> str:
    """Assert bad input's outcome; return the message.

    Exit code 2, nothing on stdout, exactly one stderr line starting with ``pitl: error:``
    and holding each of ``shown``, no traceback.

    Parameters
    ----------
    res : subprocess.CompletedProcess
        From the ``pitl`` or ``pitl_main`` fixture.
    *shown : str
        Texts the line must contain.
    """
    assert res.returncode == 2, (res.returncode, res.stdout, res.stderr)
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("pitl: error:"), res.stderr
    assert "Traceback" not in res.stderr and res.stdout == "", (res.stdout, res.stderr)
    for text in shown:
        assert text in lines[0], (text, lines[0])
    return lines[0]


@pytest.fixture
def one_line_exit_2() -> Callable[..., str]:
    """:func:`check_one_line_exit_2`: ``one_line_exit_2(res, *shown) -> the one stderr line``."""
    return check_one_line_exit_2


def write_foreign_mcap(path: Path) -> Path:
    """An MCAP file another program wrote (library ``someone-else/1.0``, one JSON message)."""
    from mcap.writer import Writer

    with open(path, "wb") as f:
        w = Writer(f)
        w.start(profile="", library="someone-else/1.0")
        sid = w.register_schema("x", "jsonschema", b"{}")
        ch = w.register_channel("/x", "json", sid)
        w.add_message(ch, 0, b"{}", 0)
        w.finish()
    return path


@pytest.fixture
def foreign_mcap() -> Callable[[Path], Path]:
    """:func:`write_foreign_mcap`: ``foreign_mcap(path)`` writes it and returns ``path``."""
    return write_foreign_mcap


PITCH_STEP_DELAYS = ("exact", "pade:2", "pade:4")


@pytest.fixture(scope="session")
def pitch_step_logs(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A folder of three 3-s ``pitch_step`` logs (c172p), one per delay of :data:`PITCH_STEP_DELAYS`.

    Shared by the whole session (flown once, at the first test that asks; such tests carry the
    ``jsbsim`` marker). Read it, don't write to it. Files: ``pitch_step_c172p_exact.mcap``,
    ``..._pade2.mcap``, ``..._pade4.mcap``.
    """
    from sim.engine.spec import RunSpec
    from sim.logs.recorder import run_logged

    folder = tmp_path_factory.mktemp("pitch_step_logs")
    for delay in PITCH_STEP_DELAYS:
        run_logged(RunSpec.from_scenario("pitch_step", delay=delay, duration=3.0), folder)
    return folder


def pilot_p_td(kp: float, tau: float):
    """A P-TD pilot spec (``pilots.PilotSpec``): gain ``kp``, exact delay ``tau`` (s)."""
    from pilots import DelaySpec, PilotSpec

    return PilotSpec("P-TD", {"Kp": kp}, DelaySpec("exact", tau))


@pytest.fixture
def p_td() -> Callable[[float, float], object]:
    """:func:`pilot_p_td`: ``p_td(kp, tau)``, a P-TD pilot with an exact delay."""
    return pilot_p_td


def fly_on_both_executors(spec, folder: Path, logged: bool = False, atol: float = 1e-12) -> tuple:
    """Fly ``spec`` on the compiled and on the Python executor; assert the runs agree.

    Same status, reason and end time; the same signals, each within ``atol``. Metrics are the
    caller's to compare.

    Parameters
    ----------
    spec : sim.engine.spec.RunSpec
        The run.
    folder : path-like
        The runs' folder (and the logs', ``compiled.mcap`` and ``python.mcap``).
    logged : bool
        Record each run with an ``McapRecorder``.
    atol : float
        Largest difference allowed between the two runs' samples.

    Returns
    -------
    tuple of RunResult
        ``(compiled, python)``.
    """
    from sim.engine.run import run
    from sim.logs.recorder import McapRecorder

    folder = Path(folder)
    recorders = (
        (McapRecorder(folder / "compiled.mcap"), McapRecorder(folder / "python.mcap"))
        if logged
        else (None, None)
    )
    compiled = run(spec, folder, recorders[0])
    python = run(spec, folder, recorders[1], engine="python")
    assert (compiled.engine, python.engine) == ("compiled", "python")
    assert (compiled.status, compiled.reason, compiled.t_end) == (python.status, python.reason, python.t_end)
    assert compiled.signals.keys() == python.signals.keys()
    for name in compiled.signals:
        np.testing.assert_allclose(
            compiled.signals[name], python.signals[name], rtol=0, atol=atol, err_msg=name
        )
    return compiled, python


@pytest.fixture
def both_executors() -> Callable[..., tuple]:
    """:func:`fly_on_both_executors`: ``both_executors(spec, folder, logged=False, atol=1e-12)``."""
    return fly_on_both_executors
