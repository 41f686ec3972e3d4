"""Shared test helpers: the ``pitl`` console script, the repository root, sweep rows, user modules.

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
"""

from __future__ import annotations

import contextlib
import csv
import itertools
import os
import shutil
import subprocess
import sys
import tempfile
from collections.abc import Callable
from pathlib import Path

import pytest
from threadpoolctl import threadpool_limits

ROOT = Path(__file__).resolve().parent.parent
PITL = Path(sys.executable).with_name("pitl")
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
    assert PITL.exists(), f"console script missing: {PITL} (install the project first)"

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
    assert PITL.exists(), f"console script missing: {PITL} (install the project first)"
    return PITL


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
