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


def _imported_names(path) -> set[str]:
    """Every module an ``import`` or ``from ... import`` names in ``path`` (relative ones resolved
    against its package), at the top level or inside a function."""
    import ast
    from pathlib import Path

    path = Path(path)
    package = ".".join(path.relative_to(Path(__file__).parents[1]).with_suffix("").parts[:-1])
    names: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            names |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                parts = package.split(".")
                base = ".".join([*parts[: len(parts) - node.level + 1], *([base] if base else [])])
            names.add(base)
            names |= {f"{base}.{a.name}" for a in node.names}
    return names


def test_the_engine_imports_nothing_from_realtime():
    """The seam: a person's stick is handed to the engine (run(..., user_pilot=...)), never imported
    by it; no sim.realtime import in any sim/engine module, at the top or in a function."""
    from pathlib import Path

    import sim.engine

    engine = Path(sim.engine.__file__).parent
    files = sorted(engine.glob("*.py"))
    assert {"run.py", "spec.py", "plan.py", "loop.py"} <= {f.name for f in files}
    seen = {f.name: _imported_names(f) for f in files}
    assert "sim.engine.plan" in seen["run.py"] and "sim.engine.spec.RunSpec" in seen["remnant.py"]
    assert "sim.engine.spec" in _imported_names(
        Path(sim.engine.__file__).parents[1] / "realtime" / "pilot.py"
    )
    realtime = {
        name: sorted(m for m in mods if m == "sim.realtime" or m.startswith("sim.realtime."))
        for name, mods in seen.items()
    }
    assert {name: mods for name, mods in realtime.items() if mods} == {}


def test_importing_the_engine_and_building_a_human_spec_loads_no_realtime_module():
    """At run time too: every sim.engine module, and a person's RunSpec (its device name checked),
    in a fresh interpreter without one sim.realtime module loaded."""
    code = (
        "import pkgutil, importlib, sys, sim.engine\n"
        "for m in pkgutil.iter_modules(sim.engine.__path__):\n"
        "    importlib.import_module('sim.engine.' + m.name)\n"
        "from sim.engine.spec import RunSpec\n"
        "s = RunSpec.from_scenario('pitch_step', ['pilot.kind=\"human\"', 'pilot.input.device=\"keyboard\"'])\n"
        "assert s.is_human_pilot\n"
        "print(sorted(n for n in sys.modules if n.startswith('sim.realtime')))\n"
    )
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr
    assert res.stdout.strip() == "[]"


def test_the_engine_does_not_call_its_own_run_to_resolve_a_remnant():
    """The seam: a remnant ratio's reference flight is the entry point's (sim.engine.run's
    resolve_remnant_rms); the plan, the executors and the remnant module never import run."""
    from pathlib import Path

    import sim.engine

    engine = Path(sim.engine.__file__).parent
    for name in ("remnant.py", "plan.py", "loop.py", "spec.py", "setup.py", "tasks.py"):
        imported = _imported_names(engine / name)
        assert any(m.startswith(("sim.", "pilots")) for m in imported), name  # the walk sees imports
        assert not {m for m in imported if m == "sim.engine.run" or m.startswith("sim.engine.run.")}, name
    assert "sim.engine.remnant.record_remnant_rms" in _imported_names(engine / "run.py")
