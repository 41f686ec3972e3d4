"""What a wheel of pitl carries, built by pip from a clean copy of the sources.

Two wheels, because compiling the two Cython extensions is most of the cost (~15 of ~20 s):

* a pure one (``PITL_NO_EXT=1``, built with this environment's setuptools, ~1 s, in the fast
  subset): every module, the scenario and aircraft data files and the ``pitl`` entry point,
  used from the unpacked wheel;
* the full one (``slow``, ``jsbsim``: it flies): the compiled extensions are in it; installed
  by pip, they import from the install and its ``pitl`` console script flies a run with them.

The sources are copied without ``build/``, generated C or built extensions, so nothing left
over from an earlier build can stand in for what the build itself must produce.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import tomllib
import zipfile
from pathlib import Path

import pytest

EXTENSIONS = ("sim/engine/_fastloop", "sim/logs/_mcap_chunk")  # the compiled run loop, the MCAP encoder


def _packages(repo_root: Path) -> list[str]:
    """Top-level packages the project ships ([tool.setuptools.packages.find] include)."""
    project = tomllib.loads((repo_root / "pyproject.toml").read_text())
    return [name.rstrip("*") for name in project["tool"]["setuptools"]["packages"]["find"]["include"]]


def _copy_sources(repo_root: Path, dest: Path) -> Path:
    """The files a build reads, without build products (``build/``, ``*.c``, ``*.so``, caches)."""
    dest.mkdir()
    for name in ("pyproject.toml", "setup.py", "README.md"):
        shutil.copy2(repo_root / name, dest / name)
    skip = shutil.ignore_patterns("__pycache__", "*.pyc", "*.so", "*.c")
    for package in _packages(repo_root):
        shutil.copytree(repo_root / package, dest / package, ignore=skip)
    return dest


def _wheel(tmp: Path, repo_root: Path, isolated: bool = True, **env: str) -> tuple[Path, Path]:
    """Build a wheel of a clean copy of the sources with ``pip wheel``: (wheel, sources).

    ``isolated=False`` builds with this environment's setuptools (``--no-build-isolation``)
    instead of installing ``[build-system] requires`` into a fresh build environment.
    """
    sources = _copy_sources(repo_root, tmp / "src")
    isolation = [] if isolated else ["--no-build-isolation"]
    pip_wheel = [sys.executable, "-m", "pip", "wheel", "--no-deps", "--quiet", *isolation]
    build = subprocess.run(
        [*pip_wheel, "-w", str(tmp / "dist"), str(sources)],
        capture_output=True,
        text=True,
        env={**os.environ, **env},
    )
    assert build.returncode == 0, build.stderr[-3000:]
    (wheel,) = (tmp / "dist").glob("pitl-*.whl")
    return wheel, sources


def _install(wheel: Path, target: Path) -> dict:
    """``pip install --target`` the wheel; an environment that imports pitl from there."""
    install = subprocess.run(
        [
            sys.executable,
            "-m",
            "pip",
            "install",
            "--no-deps",
            "--no-index",
            "--quiet",
            "--target",
            target,
            wheel,
        ],
        capture_output=True,
        text=True,
    )
    assert install.returncode == 0, install.stderr[-3000:]
    return {**os.environ, "PYTHONPATH": str(target)}


def _python(code: str, env: dict, cwd: Path) -> str:
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, cwd=cwd)
    assert out.returncode == 0, out.stderr[-3000:]
    return out.stdout


@pytest.fixture(scope="module")
def pure_wheel(tmp_path_factory, repo_root) -> tuple[Path, Path]:
    return _wheel(tmp_path_factory.mktemp("pure"), repo_root, isolated=False, PITL_NO_EXT="1")


def test_the_wheel_carries_every_module_and_data_file(pure_wheel, repo_root):
    wheel, sources = pure_wheel
    names = set(zipfile.ZipFile(wheel).namelist())
    shipped = {
        p.relative_to(sources).as_posix()
        for package in _packages(repo_root)
        for p in (sources / package).rglob("*")
        if p.suffix in (".py", ".toml")
    }
    assert {n for n in names if n.endswith((".py", ".toml"))} == shipped
    assert {"scenarios/pitch_step.toml", "scenarios/glide_path_737.toml", "aircraft/c172p.toml"} <= shipped
    assert not [n for n in names if n.endswith((".so", ".c", ".pyx"))]  # PITL_NO_EXT: pure Python
    (entry_points,) = [n for n in names if n.endswith(".dist-info/entry_points.txt")]
    script = tomllib.loads((repo_root / "pyproject.toml").read_text())["project"]["scripts"]["pitl"]
    text = zipfile.ZipFile(wheel).read(entry_points).decode()
    assert f"[console_scripts]\npitl = {script}\n" in text


def test_an_unpacked_wheel_finds_its_data_and_runs_its_entry_point(pure_wheel, tmp_path):
    """Unpacked as pip installs a pure wheel (pip's own install, with ``bin/pitl``, is the slow test's)."""
    wheel, _ = pure_wheel
    target = tmp_path / "site"
    zipfile.ZipFile(wheel).extractall(target)
    (entry_points,) = target.glob("pitl-*.dist-info/entry_points.txt")
    module, func = entry_points.read_text().split("\npitl = ", 1)[1].split()[0].split(":")
    import aircraft
    import scenarios

    lines = _python(
        "import importlib, json, sys, aircraft, scenarios; print(aircraft.__file__);"
        "print(json.dumps([sorted(aircraft.names()), sorted(scenarios.names())]), flush=True);"
        f"sys.argv = ['pitl', 'aircraft', '--json']; importlib.import_module({module!r}).{func}()",
        {**os.environ, "PYTHONPATH": str(target)},
        tmp_path,
    ).splitlines()
    assert lines[0].startswith(str(target))  # imported from the wheel, not the checkout
    assert json.loads(lines[1]) == [sorted(aircraft.names()), sorted(scenarios.names())]
    assert [a["name"] for a in json.loads("\n".join(lines[2:]))] == list(aircraft.names())


@pytest.mark.slow
@pytest.mark.jsbsim
def test_the_full_wheel_carries_the_compiled_extensions_and_flies_with_them(tmp_path, repo_root):
    wheel, _ = _wheel(tmp_path, repo_root)
    names = zipfile.ZipFile(wheel).namelist()
    for module in EXTENSIONS:
        assert [n for n in names if n.startswith(module + ".cpython-") and n.endswith(".so")], module
    target = tmp_path / "site"
    env = _install(wheel, target)
    modules = [m.replace("/", ".") for m in EXTENSIONS]
    files = _python(
        f"import importlib; [print(importlib.import_module(m).__file__) for m in {modules}]", env, tmp_path
    )
    assert all(f.startswith(str(target)) for f in files.splitlines()) and len(files.splitlines()) == 2
    run = ["run", "pitch_step", "--duration", "0.2", "--delay", "pade:2", "--no-log", "--json"]
    flown = subprocess.run(
        [target / "bin" / "pitl", *run, "--out", tmp_path / "out"],
        capture_output=True,
        text=True,
        env=env,
        cwd=tmp_path,
    )
    assert flown.returncode == 0, flown.stderr
    result = json.loads(flown.stdout)
    assert result["status"] == "completed" and result["engine"] == "compiled"
