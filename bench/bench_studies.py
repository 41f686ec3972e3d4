"""Studies end to end: `demo`, `hq`, `analyze`, `convergence` and `paper` against the import floor.

Each command runs in a fresh interpreter (``python -c``, as the ``pitl`` script runs
``sim.cli.main``), timed from the parent, wall clock, with bytecode caching on (every module's
``.pyc`` read from a warmed ``PYTHONPYCACHEPREFIX``). The floor is ``python -c "import numpy,
jsbsim, mcap"``, measured in every round. Each round runs the floor and every command once, in
a rotated order; the ratio is taken within the round; medians over the rounds with their
distribution-free 95 % confidence intervals. The commands' CPU time (user + system, the
command and every process it waited for, from ``RUSAGE_CHILDREN``) is shown beside, against the
floor's own CPU time (which hardly moves with the machine's load; wall ratios do), and the
host's ceiling: on N cores no command can end before its CPU time / N, so CPU / N over the
floor's wall time is the lowest wall ratio this host allows (a command that draws in a side
process uses more CPU than wall time; the floor's own CPU exceeds its wall time, as OpenBLAS
starts its threads).
Targets (issue 24): demo ≤ 8, hq ≤ 8, analyze ≤ 12, convergence ≤ 15, paper ≤ 25× the floor.
"""

from __future__ import annotations

import os
import resource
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
ROUNDS = 5
FLOOR = "import numpy, jsbsim, mcap"
MAIN = "import sys; from sim.cli import main; sys.exit(main())"
COMMANDS = {
    "pitl demo": ["demo", "--out", "demo"],
    "pitl hq pitch_step": ["hq", "pitch_step"],
    "pitl analyze pitch_step": ["analyze", "pitch_step"],
    "pitl convergence pitch_step": ["convergence", "pitch_step"],
    "pitl paper": ["paper", "--out", "paper"],
}
TARGETS = {
    "pitl demo": 8,
    "pitl hq pitch_step": 8,
    "pitl analyze pitch_step": 12,
    "pitl convergence pitch_step": 15,
    "pitl paper": 25,
}


def _environment(tree: Path, cache: Path) -> dict[str, str]:
    env = {**os.environ, "PYTHONPATH": str(tree), "PYTHONPYCACHEPREFIX": str(cache)}
    env.pop("PYTHONDONTWRITEBYTECODE", None)
    return env


def _time(argv: list[str] | None, env: dict[str, str], cwd: Path) -> tuple[float, float]:
    """(wall, CPU) of ``python -c MAIN argv`` in s; the floor's import line when ``argv`` is None."""
    command = [sys.executable, "-c", FLOOR] if argv is None else [sys.executable, "-c", MAIN, *argv]
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    res = subprocess.run(command, env=env, cwd=cwd, capture_output=True)
    wall = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if res.returncode not in (0, 1):  # 1: a study whose run did not complete (still timed)
        raise RuntimeError(f"{argv}: exit {res.returncode}: {res.stderr.decode()[-500:]}")
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return wall, cpu


def measure(trees: dict[str, Path], rounds: int = ROUNDS) -> dict[tuple[str, str], dict[str, list[float]]]:
    """Per (tree, command): the wall and CPU times and the floors of each round."""
    samples: dict[tuple[str, str], dict[str, list[float]]] = {}
    with tempfile.TemporaryDirectory(prefix="pitl-bench-studies-") as tmp:
        cache = Path(tmp) / "pyc"
        scratch = {t: Path(tmp) / t for t in trees}
        for tree, folder in scratch.items():
            folder.mkdir()
            env = _environment(trees[tree], cache)
            _time(None, env, folder)  # warm the bytecode cache
            for argv in COMMANDS.values():
                _time(argv, env, folder)
        jobs: list[tuple[str, str | None]] = [(t, c) for t in trees for c in [None, *COMMANDS]]
        for k in range(rounds):
            rotated = jobs[k % len(jobs) :] + jobs[: k % len(jobs)]
            floors: dict[str, tuple[float, float]] = {}
            results: dict[tuple[str, str], tuple[float, float]] = {}
            for tree, command in rotated:
                env = _environment(trees[tree], cache)
                if command is None:
                    floors[tree] = _time(None, env, scratch[tree])
                else:
                    results[tree, command] = _time(COMMANDS[command], env, scratch[tree])
            for (tree, command), (wall, cpu) in results.items():
                s = samples.setdefault((tree, command), {"wall": [], "cpu": [], "floor": [], "floor_cpu": []})
                s["wall"].append(wall)
                s["cpu"].append(cpu)
                s["floor"].append(floors[tree][0])
                s["floor_cpu"].append(floors[tree][1])
        for folder in scratch.values():
            shutil.rmtree(folder, ignore_errors=True)
    return samples


def rows(samples: dict[tuple[str, str], dict[str, list[float]]]) -> list[list[str]]:
    """Table rows: wall and CPU against the floor of the same round, and the host's ceiling."""
    cores = os.cpu_count() or 1
    out = []
    for (tree, command), s in samples.items():
        ratio = median_with_ci([w / f for w, f in zip(s["wall"], s["floor"], strict=True)])
        cpu = statistics.median(c / f for c, f in zip(s["cpu"], s["floor_cpu"], strict=True))
        ceiling = statistics.median(c / cores / f for c, f in zip(s["cpu"], s["floor"], strict=True))
        out.append(
            [
                tree,
                command,
                f"{statistics.median(s['floor']) * 1e3:.0f}",
                f"{statistics.median(s['wall']):.2f}",
                f"{ratio['median_ratio']:.1f} ({ratio['ci_lo']:.1f}-{ratio['ci_hi']:.1f})",
                f"{cpu:.1f}",
                f"{ceiling:.1f}",
                f"≤ {TARGETS[command]}",
            ]
        )
    return out


HEADERS = [
    "tree",
    "command",
    "floor ms",
    "wall s",
    "wall / floor, median (95 % CI)",
    "CPU / floor's CPU",
    "ceiling: CPU / cores / floor",
    "target",
]


def main(rounds: int = ROUNDS) -> str:
    samples = measure({"pitl": ROOT}, rounds)
    return (
        f"### Studies end to end against the import floor (median of {rounds} rounds, "
        f"bytecode cache on, {os.cpu_count()} cores)\n\n" + table(HEADERS, rows(samples))
    )


if __name__ == "__main__":
    trees, rounds = trees_and_rounds(__doc__.partition("\n")[0], ROUNDS, ROOT)
    print(table(HEADERS, rows(measure(trees, rounds))))
