"""Timing helpers for the benchmarks (best of several repeats, like timeit)."""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path


def best_time(func: Callable[[], object], number: int, repeat: int = 5) -> float:
    """Best wall time per call of ``func`` over ``repeat`` batches of ``number`` calls (s)."""
    best = float("inf")
    for _ in range(repeat):
        start = time.perf_counter()
        for _ in range(number):
            func()
        best = min(best, (time.perf_counter() - start) / number)
    return best


def once(func: Callable[[], object]) -> tuple[float, object]:
    """Wall time of one call of ``func`` (s) and its result."""
    start = time.perf_counter()
    result = func()
    return time.perf_counter() - start, result


def table(headers: list[str], rows: list[list[str]]) -> str:
    """Markdown table."""
    lines = ["| " + " | ".join(headers) + " |", "|" + "|".join("---" for _ in headers) + "|"]
    lines += ["| " + " | ".join(row) + " |" for row in rows]
    return "\n".join(lines)


def trees_and_rounds(description: str, rounds: int, root: Path) -> tuple[dict[str, Path], int]:
    """The command line of a benchmark that can measure another checkout beside this one.

    ``--rounds N`` and ``--before DIR`` (e.g. a git worktree of an older commit): the trees are
    ``{"after": root, "before": DIR}``, or ``{"pitl": root}`` alone.
    """
    import argparse

    parser = argparse.ArgumentParser(description=description)
    parser.add_argument("--rounds", type=int, default=rounds)
    parser.add_argument(
        "--before", type=Path, help="another checkout, measured side by side (e.g. a worktree)"
    )
    args = parser.parse_args()
    trees = {"after": root, "before": args.before} if args.before else {"pitl": root}
    return trees, args.rounds
