"""Start-up: `pitl --version`, `pitl --help` and `pitl run pitch_step --no-log` against the import floor.

Each command runs in a fresh interpreter (``python -c``, as the ``pitl`` script runs
``sim.cli.main``), timed from the parent, wall clock. The floor is ``python -c "import numpy,
jsbsim, mcap"``: what any pitl run must import. A run's own time, a call of
:func:`sim.engine.run.run` on the same spec (JSBSim load, trim and the 20-s flight) in this
already-started process, is measured in every round and taken off the run's wall time: the
ratio is what the user waits for besides the simulation.
Targets (issue 24): ``--version`` ≤ 1.5× the floor; the run ≤ 2.5× the floor plus its own time.

Bytecode caching **on**: every module's ``.pyc`` read from a warmed ``PYTHONPYCACHEPREFIX``
(what a user who installed pitl normally has). **Off**: ``PYTHONDONTWRITEBYTECODE=1`` with the
installed packages' bytecode kept but pitl's own modules compiled from source at every start
(how the development machines run). Each round runs every command once, in a rotated order,
and the ratio is taken within the round; medians over the rounds with their distribution-free
95 % confidence intervals.
"""

from __future__ import annotations

import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from bench.bench_recorder import median_with_ci
from bench.common import table, trees_and_rounds

ROOT = Path(__file__).resolve().parent.parent
ROUNDS = 21
FLOOR = "import numpy, jsbsim, mcap"
MAIN = "import sys; from sim.cli import main; sys.exit(main())"
COMMANDS = {
    "pitl --version": ["--version"],
    "pitl --help": ["--help"],
    "pitl run pitch_step --no-log": ["run", "pitch_step", "--no-log"],
}
RUN_COMMAND = "pitl run pitch_step --no-log"
MODES = ("on", "off")


def _environment(tree: Path, mode: str, cache: Path, scratch: Path) -> dict[str, str]:
    env = {**os.environ, "PYTHONPATH": str(tree)}
    env["PYTHONPYCACHEPREFIX"] = str(cache / mode)
    if mode == "off":
        env["PYTHONDONTWRITEBYTECODE"] = "1"
    else:
        env.pop("PYTHONDONTWRITEBYTECODE", None)
    return env


def _time(argv: list[str] | None, env: dict[str, str], cwd: Path) -> float:
    """Wall time of ``python -c MAIN argv`` (s); the floor's import line when ``argv`` is None."""
    command = [sys.executable, "-c", FLOOR] if argv is None else [sys.executable, "-c", MAIN, *argv]
    start = time.perf_counter()
    res = subprocess.run(command, env=env, cwd=cwd, capture_output=True)
    wall = time.perf_counter() - start
    if res.returncode != 0:
        raise RuntimeError(f"{argv}: exit {res.returncode}: {res.stderr.decode()[-500:]}")
    return wall


def _own_run_time(scratch: Path) -> float:
    """The run's own time: ``run(spec)`` of ``pitl run pitch_step --no-log``, here (imports done)."""
    from sim.engine.run import run
    from sim.engine.spec import RunSpec

    spec = RunSpec.from_scenario("pitch_step")
    start = time.perf_counter()
    run(spec, scratch / "jsbsim")
    return time.perf_counter() - start


def _warm(trees: dict[str, Path], cache: Path, scratch: Path) -> None:
    """Fill both bytecode caches; then drop the trees' own modules from the 'off' one."""
    for mode in MODES:
        for tree in trees.values():
            env = _environment(tree, mode, cache, scratch)
            env.pop("PYTHONDONTWRITEBYTECODE", None)
            _time(None, env, scratch)
            for argv in COMMANDS.values():
                _time(argv, env, scratch)
    for tree in trees.values():  # the prefix mirrors absolute paths; keep the installed packages'
        mirror = cache / "off" / tree.resolve().relative_to("/")
        for entry in mirror.iterdir() if mirror.is_dir() else ():
            if entry.name != ".venv":
                shutil.rmtree(entry) if entry.is_dir() else entry.unlink()


def measure(
    trees: dict[str, Path], rounds: int = ROUNDS
) -> dict[tuple[str, str, str], dict[str, list[float]]]:
    """Per (tree, mode, command): the wall times, the run's own times and the floors of each round."""
    samples: dict[tuple[str, str, str], dict[str, list[float]]] = {}
    with tempfile.TemporaryDirectory(prefix="pitl-bench-startup-") as tmp:
        cache, scratch = Path(tmp) / "pyc", Path(tmp) / "scratch"
        scratch.mkdir()
        _warm(trees, cache, scratch)
        _own_run_time(scratch)  # this process's own first run (imports, JSBSim's first load)
        jobs: list[tuple[str, str, str | None] | None] = [
            (t, m, c) for t in trees for m in MODES for c in [None, *COMMANDS]
        ]
        jobs.append(None)  # the run's own time, in this process
        for k in range(rounds):
            floors: dict[tuple[str, str], float] = {}
            rotated = jobs[k % len(jobs) :] + jobs[: k % len(jobs)]
            results = {}
            own = 0.0
            for job in rotated:
                if job is None:
                    own = _own_run_time(scratch)
                    continue
                tree, mode, command = job
                env = _environment(trees[tree], mode, cache, scratch)
                if command is None:
                    floors[tree, mode] = _time(None, env, scratch)
                else:
                    results[tree, mode, command] = _time(COMMANDS[command], env, scratch)
            for (tree, mode, command), wall in results.items():
                own_time = own if command == RUN_COMMAND else 0.0
                s = samples.setdefault((tree, mode, command), {"wall": [], "own": [], "floor": []})
                s["wall"].append(wall)
                s["own"].append(own_time)
                s["floor"].append(floors[tree, mode])
    return samples


def rows(samples: dict[tuple[str, str, str], dict[str, list[float]]]) -> list[list[str]]:
    """Table rows: ratio to the floor of the same round, without the run's own time."""
    out = []
    for (tree, mode, command), s in samples.items():
        ratio = median_with_ci([(w - o) / f for w, o, f in zip(s["wall"], s["own"], s["floor"], strict=True)])
        raw = statistics.median(w / f for w, f in zip(s["wall"], s["floor"], strict=True))
        out.append(
            [
                tree,
                mode,
                command,
                f"{statistics.median(s['floor']) * 1e3:.0f}",
                f"{statistics.median(s['wall']) * 1e3:.0f}",
                f"{statistics.median(s['own']) * 1e3:.0f}" if any(s["own"]) else "-",
                f"{ratio['median_ratio']:.2f} ({ratio['ci_lo']:.2f}-{ratio['ci_hi']:.2f})",
                f"{raw:.2f}",
            ]
        )
    return out


HEADERS = [
    "tree",
    "bytecode cache",
    "command",
    "floor ms",
    "wall ms",
    "run's own ms",
    "(wall − own) / floor, median (95 % CI)",
    "wall / floor",
]


def main(rounds: int = ROUNDS) -> str:
    samples = measure({"pitl": ROOT}, rounds)
    return (
        f"### Start-up against the import floor (median of {rounds} rounds; "
        "targets: --version ≤ 1.5, run ≤ 2.5)\n\n" + table(HEADERS, rows(samples))
    )


if __name__ == "__main__":
    trees, rounds = trees_and_rounds(__doc__.partition("\n")[0], ROUNDS, ROOT)
    print(table(HEADERS, rows(measure(trees, rounds))))
