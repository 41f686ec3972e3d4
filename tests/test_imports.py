"""Each command's cheapest path imports only what it uses: ``sys.modules`` of a fresh interpreter.

The command runs in a new ``python`` process, as the ``pitl`` script runs it
(``sys.exit(sim.cli.main())``), and writes the sorted names of ``sys.modules`` at exit
(``atexit``). An eager import of numerics (a subcommand module importing the engine, scipy or
matplotlib at module level) shows here as a module that should be absent.

Truth used: what each path needs. ``--version`` and ``--help`` need no numerics at all;
``COMMAND --help`` builds that command's parser only, whose choices may need the aircraft
catalogue (which imports numpy) but no engine, scipy or plotting; a run with an exact delay and
a static pilot (``pitch_step``) discretises nothing, so it imports no scipy; one with a Padé
delay needs ``scipy.linalg`` (``expm``), never ``scipy.signal`` or ``scipy.stats``; an unlogged
run needs no MCAP writer, and a run without ``--live`` no live-view module.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

from sim.cli import COMMANDS

# the child: pitl's entry point, then the names of every module loaded, written at exit
CHILD = (
    "import atexit, json, os, sys\n"
    "def _write():\n"
    "    with open(os.environ['PITL_TEST_MODULES'], 'w') as f:\n"
    "        json.dump(sorted(sys.modules), f)\n"
    "atexit.register(_write)\n"
    "from sim.cli import main\n"
    "sys.exit(main())\n"
)

NUMERICS = ("numpy", "scipy", "jsbsim", "mcap", "matplotlib", "rerun", "dask", "control")
NO_ENGINE = ("scipy", "jsbsim", "mcap", "matplotlib", "rerun", "dask", "control", "sim.engine.run")
RUN = ("scipy", "matplotlib", "rerun", "dask", "distributed", "control", "pandas", "sim.studies.compare")
LOGGED_RUN = (*RUN, "sim.realtime.live")  # --live none needs no live-view module
UNLOGGED_RUN = (*LOGGED_RUN, "mcap", "google.protobuf", "sim.logs.recorder")  # nor a log writer
PADE_RUN = ("scipy.signal", "scipy.stats", "scipy.optimize", *UNLOGGED_RUN[1:])
NUMERICS_ONLY = ("scipy.signal", "scipy.stats", "jsbsim", "mcap", "matplotlib", "rerun", "dask", "control")

# a study draws in a side process (sim.side_process): its main process never imports matplotlib,
# nor Rerun for demo's recording, nor python-control for analyze's linearised loop
STUDY_MAIN = ("matplotlib", "rerun", "control", "scipy.signal")


def modules_of(tmp_path, *argv: str) -> set[str]:
    """The modules a fresh ``pitl ARGV`` has loaded when it exits (it must exit 0)."""
    out = tmp_path / "modules.json"
    env = {**os.environ, "PITL_TEST_MODULES": str(out)}
    res = subprocess.run(
        [sys.executable, "-c", CHILD, *argv],
        cwd=tmp_path,
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert res.returncode == 0, res.stderr
    return set(json.loads(out.read_text()))


def loaded(modules: set[str], names: tuple[str, ...]) -> list[str]:
    """The ``names`` (packages count with their submodules) among ``modules``."""
    return sorted(m for m in modules if any(m == n or m.startswith(n + ".") for n in names))


@pytest.mark.parametrize(
    "argv, absent",
    [
        (["--version"], NUMERICS),
        (["--help"], (*NUMERICS, "importlib.metadata")),
        (["aircraft"], NO_ENGINE),
        (["pade", "--tau", "0.3", "--order", "2"], NUMERICS_ONLY),
        (["order", "--num", "10", "--den", "0.4", "1", "--tau", "0.5", "--delta", "0.002"], NUMERICS_ONLY),
    ],
    ids=["version", "help", "aircraft", "pade", "order"],
)
def test_cheap_commands_import_no_heavy_modules(tmp_path, argv, absent):
    modules = modules_of(tmp_path, *argv)
    assert "sim.cli" in modules  # the child ran pitl
    assert loaded(modules, absent) == []


@pytest.mark.parametrize("command", list(COMMANDS))
def test_command_help_builds_only_its_parser(tmp_path, command):
    modules = modules_of(tmp_path, command, "--help")
    assert loaded(modules, NO_ENGINE) == []
    others = {module.lstrip(".") for name, (module, _) in COMMANDS.items() if name != command}
    # run and fly share their --live flags through sim.cli.flying, not through each other
    assert sorted(m for m in modules if m.removeprefix("sim.cli.") in others) == []


@pytest.mark.jsbsim
@pytest.mark.parametrize(
    "argv, absent",
    [
        (["run", "pitch_step", "--no-log", "--duration", "0.05"], UNLOGGED_RUN),
        (["run", "pitch_step", "--duration", "0.05"], LOGGED_RUN),
        (["run", "pitch_step", "--no-log", "--duration", "0.05", "--delay", "pade:4"], PADE_RUN),
    ],
    ids=["exact-unlogged", "exact-logged", "pade4-unlogged"],
)
def test_a_run_imports_no_scipy_it_does_not_use(tmp_path, argv, absent):
    modules = modules_of(tmp_path, *argv)
    assert {"numpy", "jsbsim", "sim.engine.run"} <= modules  # it flew
    assert loaded(modules, absent) == []
    if "pade:4" in argv:
        assert "scipy.linalg" in modules  # the Padé block's expm: the scipy a run may need


@pytest.mark.jsbsim
@pytest.mark.parametrize(
    "argv",
    [
        ["analyze", "pitch_step"],
        ["hq", "pitch_step", "--orders", "2"],
        ["demo", "--out", "demo"],
        ["convergence", "pitch_step", "--orders", "2", "--duration", "2", "--no-linear"],
    ],
    ids=["analyze", "hq", "demo", "convergence"],
)
def test_a_study_draws_beside_its_main_process(tmp_path, argv):
    modules = modules_of(tmp_path, *argv)
    assert "sim.side_process" in modules
    assert loaded(modules, STUDY_MAIN) == []
    assert list(tmp_path.rglob("*.png"))  # the figures were drawn (in the side process)
