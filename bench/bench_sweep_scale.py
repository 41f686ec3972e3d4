"""Sweep machinery at scale: 231 short runs end to end, its own cost per run, a 10,000-run sweep, a 100,000-row resume.

231 runs end to end: ``pitl sweep pitch_step --orders 1-20 --taus 0.1:0.2:0.01 --set
duration_s=0.05 --workers 2`` as a process (interpreter start, worker start, set-ups,
runs, summary and plots: all of it), against the same 231 logged runs each set up fresh and
flown one after another in this already-started process (``run_logged``), per core: the
sweep's runs/s over 2 cores divided by the sequential runs/s (target >= 0.5). The same
sweep in this process (``run_sweep`` on a warmed-up ``LocalPool(2)``) with set-up reuse
(``sim.sweep.reuse``) and without it shows what the reuse changes, in wall time and in CPU
time and page faults per run of every process (``getrusage`` of this process and its
waited-for children, less the same for a pool started, warmed up and closed). The variants
alternate within each round; ratios are per round (median and range).

Machinery per run: a sweep of short runs on one worker (local process, or one Dask worker
whose logs come back as bytes), its wall time less the time its runs took inside the
worker (set-up, flying, logging and the deviation, as each row's ``elapsed_s`` says), per
run. That is scheduling, batching, IPC, writing logs and ``summary.csv`` rows. Worker
start-up is excluded (each pool is warmed up with a short sweep first).

10,000 runs: 0.05-s runs (Padé 1-9 and the baseline at 1,000 delays) on 2 local workers;
the client's RSS is sampled at every progress call.

100,000 rows: a synthetic ``summary.csv`` of 99,000 finished runs (10 orders + baseline,
1,000 delays, 9 grid values); ``run_sweep(..., resume=True)`` with nothing left to fly,
then ``min_order.csv`` and both plots from its rows. Expanding the grid
(``build_points``) is timed apart.
"""

from __future__ import annotations

import csv
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import psutil

from bench.common import table
from sim.logs.recorder import run_logged
from sim.sweep.grid import build_points
from sim.sweep.plots import plot_deviation, plot_heatmap, write_min_order
from sim.sweep.pool import DaskPool, LocalPool
from sim.sweep.runner import manifest, run_sweep, write_manifest
from sim.sweep.summary import columns, read_rows

SHORT_S = 0.05
MACHINERY_TAUS = [round(0.1 + 0.01 * i, 6) for i in range(30)]  # 30 × (8 + 1) = 270 runs
BIG_TAUS = [round(0.1 + 0.0003 * i, 6) for i in range(1000)]  # × (9 + 1) = 10,000 runs
RESUME_TAUS = [round(0.1 + 0.0003 * i, 6) for i in range(1000)]
RESUME_GRID = {"pilot.params.Kp": [f"{0.04 + 0.005 * i:.3f}" for i in range(9)]}


def _warm(pool, tmp: Path) -> None:
    run_sweep(build_points("pitch_step", [1], [0.11, 0.12], duration=SHORT_S), tmp / "warm", pool)


def machinery(pool, tmp: Path) -> tuple[float, int, float]:
    """(ms of sweep machinery per run, runs, ms of run time per run) on a warmed-up ``pool``."""
    _warm(pool, tmp)
    points = build_points("pitch_step", range(1, 9), MACHINERY_TAUS, duration=SHORT_S)
    t0 = time.perf_counter()
    rows = run_sweep(points, tmp / "sweep", pool)
    wall = time.perf_counter() - t0
    assert len(rows) == len(points) and all(r["status"] == "completed" for r in rows)
    inside = sum(float(r["elapsed_s"]) for r in rows)
    return (wall - inside) / len(rows) * 1e3, len(rows), inside / len(rows) * 1e3


def big_sweep(tmp: Path) -> dict:
    """The 10,000-run sweep on 2 local workers: wall time, rows, RSS samples."""
    points = build_points("pitch_step", range(1, 10), BIG_TAUS, duration=SHORT_S)
    me = psutil.Process()
    rss: list[tuple[int, float]] = []

    def sample(p) -> None:
        rss.append((p.done, me.memory_info().rss / 2**20))

    pool = LocalPool(2)
    try:
        _warm(pool, tmp)
        t0 = time.perf_counter()
        run_sweep(points, tmp / "big", pool, progress=sample, progress_every_s=1.0)
        wall = time.perf_counter() - t0
    finally:
        pool.close()
    _, written = read_rows(tmp / "big" / "summary.csv")
    ids = [r["run_id"] for r in written]
    assert len(ids) == len(points) == len(set(ids)) and set(ids) == {p.run_id for p in points}
    assert all(r["status"] == "completed" for r in written)
    assert len(list((tmp / "big" / "runs").glob("*.mcap"))) == len(points)
    return {"runs": len(points), "wall": wall, "rss": rss, "batches": pool.batches}


def synthetic_resume(tmp: Path) -> dict[str, float]:
    """Seconds to expand the grid, resume a finished 99,000-row sweep and write its outputs."""
    t0 = time.perf_counter()
    points = build_points("pitch_step", range(1, 11), RESUME_TAUS, RESUME_GRID, duration=SHORT_S)
    times = {"build_points": time.perf_counter() - t0}
    out = tmp / "resume"
    out.mkdir()
    with open(out / "summary.csv", "w", newline="") as f:
        w = csv.writer(f, lineterminator="\n")
        w.writerow(columns(list(RESUME_GRID)))
        for p in points:
            dev = "" if p.order is None else 1e-3 / p.order**2 / p.tau
            delay = "exact" if p.order is None else f"pade:{p.order}"
            log = f"{out}/runs/{p.run_id}.mcap"
            tail = ["completed", "done", dev, "", "", p.baseline_id or "", "0.0100", log, "{}"]
            w.writerow([p.run_id, delay, p.order or "", p.tau, *p.grid.values(), *tail])
    write_manifest(out, manifest(points, {}))

    class Idle:  # nothing is left to fly: the pool is never asked
        writes_logs, capacity, busy = True, 1, 0

    t0 = time.perf_counter()
    rows = run_sweep(points, out, Idle(), resume=True, settings={})  # type: ignore[arg-type]
    times["resume"] = time.perf_counter() - t0
    assert len(rows) == len(points)
    for name, make in (
        ("min_order.csv", lambda: write_min_order(rows, out / "min_order.csv", [0.1, 0.01, 0.001])),
        ("heatmap.png", lambda: plot_heatmap(rows, out / "heatmap.png")),
        ("deviation.png", lambda: plot_deviation(rows, out / "deviation.png")),
    ):
        t0 = time.perf_counter()
        make()
        times[name] = time.perf_counter() - t0
    times["rows"] = len(rows)
    return times


E2E_ARGS = ["pitch_step", "--orders", "1-20", "--taus", "0.1:0.2:0.01", "--set", "duration_s=0.05"]
E2E_ROUNDS = 3


def _e2e_points():
    return build_points(
        "pitch_step", range(1, 21), [round(0.1 + 0.01 * i, 6) for i in range(11)], duration=SHORT_S
    )


def _cpu() -> tuple[float, int]:
    """CPU s and minor page faults of this process and its ended, waited-for children."""
    me, kids = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return me.ru_utime + me.ru_stime + kids.ru_utime + kids.ru_stime, me.ru_minflt + kids.ru_minflt


def _pool_sweep(reuse: bool, points, folder: Path) -> tuple[float, float, int]:
    """(wall s of run_sweep, CPU s and faults of it all) on a new warmed-up LocalPool(2), closed after."""
    c0, f0 = _cpu()
    pool = LocalPool(2, reuse_setups=reuse)
    try:
        _warm(pool, folder / "warm")
        t0 = time.perf_counter()
        if points:
            rows = run_sweep(points, folder / "sweep", pool)
            assert len(rows) == len(points) and all(r["status"] == "completed" for r in rows)
        wall = time.perf_counter() - t0
    finally:
        pool.close()
    c1, f1 = _cpu()
    return wall, c1 - c0, f1 - f0


def end_to_end(tmp: Path) -> dict[str, list[float]]:
    """Per round: wall s of the CLI sweep, of the same runs fresh in this process, of run_sweep
    with and without reuse; and CPU ms and page faults per run of the latter two (every process)."""
    pitl = Path(sys.executable).with_name("pitl")
    points = _e2e_points()
    run_logged(points[0].spec, tmp / "warm", name="warm")  # this process is already started
    times: dict[str, list[float]] = {"cli": [], "sequential": []}
    for label in ("reuse", "no reuse"):
        times.update({label: [], f"{label} cpu": [], f"{label} faults": []})
    n = len(points)
    for i in range(E2E_ROUNDS):
        out = tmp / f"cli{i}"
        t0 = time.perf_counter()
        subprocess.run(
            [str(pitl), "sweep", *E2E_ARGS, "--workers", "2", "--out", str(out)],
            check=True,
            capture_output=True,
        )
        times["cli"].append(time.perf_counter() - t0)
        _, written = read_rows(out / "summary.csv")
        assert len(written) == n and all(r["status"] == "completed" for r in written)
        t0 = time.perf_counter()
        for p in points:
            run_logged(p.spec, tmp / f"seq{i}", name=p.run_id)
        times["sequential"].append(time.perf_counter() - t0)
        for label, reuse in (("reuse", True), ("no reuse", False)):
            folder = tmp / f"{label.replace(' ', '_')}{i}"
            _, idle_cpu, idle_faults = _pool_sweep(reuse, [], folder / "idle")  # start, warm-up, close
            wall, cpu, faults = _pool_sweep(reuse, points, folder)
            times[label].append(wall)
            times[f"{label} cpu"].append((cpu - idle_cpu) / n * 1e3)
            times[f"{label} faults"].append((faults - idle_faults) / n)
    return times


def _e2e_table(times: dict[str, list[float]]) -> str:
    n = len(_e2e_points())
    cores = 2

    def spread(values: list[float]) -> str:
        values = sorted(values)
        return f"{statistics.median(values):.2f} ({values[0]:.2f} to {values[-1]:.2f})"

    rows = []
    for label, what in (
        ("sequential", "fresh set-up per run, one after another in this process"),
        ("cli", "`pitl sweep ... --workers 2`, end to end (fresh set-ups)"),
        ("reuse", "run_sweep in this process, 2 workers, set-up reuse (fork per run)"),
        ("no reuse", "run_sweep in this process, 2 workers, fresh set-up per run"),
    ):
        per_core = [t_seq / t / cores for t, t_seq in zip(times[label], times["sequential"], strict=True)]
        rate = n / statistics.median(times[label])
        cpu = f"{statistics.median(times[label + ' cpu']):.1f}" if label + " cpu" in times else "-"
        faults = f"{statistics.median(times[label + ' faults']):.0f}" if label + " faults" in times else "-"
        rows.append([what, f"{rate:.1f}", "-" if label == "sequential" else spread(per_core), cpu, faults])
    return f"### {n} runs of {SHORT_S:g} s, end to end (median of {E2E_ROUNDS} rounds)\n\n" + table(
        [
            "mode",
            "runs/s",
            "per core / sequential (target >= 0.5)",
            "CPU ms per run, all processes",
            "page faults per run",
        ],
        rows,
    )


def main() -> str:
    with tempfile.TemporaryDirectory() as name:
        tmp = Path(name)
        e2e = _e2e_table(end_to_end(tmp / "e2e"))
        rows = []
        for label, make in (
            ("1 local worker", lambda: LocalPool(1)),
            ("1 Dask worker", lambda: DaskPool(None, 1)),
        ):
            pool = make()
            try:
                ms, n, inside = machinery(pool, tmp / label.replace(" ", "_"))
            finally:
                pool.close()
            rows.append([label, str(n), f"{inside:.1f}", f"{ms:.2f}"])
        out = (
            e2e
            + "\n\n### Sweep machinery per run (0.05-s runs)\n\n"
            + table(["pool", "runs", "run time in the worker (ms/run)", "machinery (ms/run)"], rows)
        )
        big = big_sweep(tmp)
        rss = big["rss"]
        steps = [rss[0], rss[len(rss) // 4], rss[len(rss) // 2], rss[3 * len(rss) // 4], rss[-1]]
        out += (
            f"\n\n### {big['runs']:,} runs of {SHORT_S:g} s on 2 local workers\n\n"
            f"{big['wall']:.1f} s wall ({big['wall'] / big['runs'] * 1e3:.2f} ms/run), "
            f"{big['batches']} batches; every id once in summary.csv, every log in runs/.\n\n"
            + table(["runs done", "client RSS (MiB)"], [[str(d), f"{m:.1f}"] for d, m in steps])
        )
        res = synthetic_resume(tmp)
    out += f"\n\n### Resume of a finished {res['rows']:,}-row sweep\n\n" + table(
        ["step", "s"],
        [[k, f"{v:.2f}"] for k, v in res.items() if k != "rows"],
    )
    return out


if __name__ == "__main__":
    print(main())
