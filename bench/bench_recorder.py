"""Cost of full-rate MCAP logging: the same closed-loop run with and without a recorder.

Rows: the run unlogged; with a recorder that takes the rows and writes nothing (the loop's
own logging work: the floor of any recorder); with :class:`sim.logs.recorder.McapRecorder`
(records encoded a chunk at a time by the compiled ``sim.logs._mcap_chunk``, 10 Hz poses); with
the same recorder handing each chunk's zstd, CRC-32 and write to a background thread (one
chunk in flight: the experiment of issue 24, not the library's recorder); with zstd and the
write made free (chunks stored uncompressed and discarded: the most a writer thread could
take off the loop, measured); with the recorder's numpy encoder (the fallback without a compiler); and with a naive recorder building one
protobuf object per step through mcap's writer (the approach the recorder avoids). Several
rounds, each running every variant once in a rotated order.

A second table splits the recorder's time in the same runs: the poses (numpy), the records
(compiled), zstd, CRC-32 and the write (these three release the GIL) and the rest (begin, end,
the Python between). Only the GIL-free parts can overlap the loop, whose thread holds the GIL
between its hand-backs of rows (JSBSim's step does not release it), so the best a background
thread can reach is ``1 + (floor + recorder - GIL-free) / unlogged``: that column bounds it.
"""

from __future__ import annotations

import math
import queue
import statistics
import tempfile
import threading
import time
import zlib
from pathlib import Path

from bench.common import table
from sim.engine.plan import FLUSH_EVERY_S
from sim.engine.run import run
from sim.engine.spec import RunSpec
from sim.logs.encoding import SIGNALS_SCHEMA, SIGNALS_TOPIC, signals_schema
from sim.logs.mcap_writer import McapFile
from sim.logs.recorder import McapRecorder

CASES = [
    (
        "pitch_step",
        "pade:4",
        None,
        41,
        (
            "unlogged",
            "rows only (floor)",
            "rows only, one block",
            "McapRecorder",
            "McapRecorder, writer thread",
            "McapRecorder, zstd and write free (bound)",
            "McapRecorder, numpy encoder",
            "naive protobuf",
        ),
    ),
    (
        "glide_path_c172p",
        "pade:4",
        60.0,
        41,
        (
            "unlogged",
            "rows only (floor)",
            "rows only, one block",
            "McapRecorder",
            "McapRecorder, writer thread",
            "McapRecorder, zstd and write free (bound)",
        ),
    ),
]
"""(scenario, delay, duration override, rounds, variants): a 20-s pitch step and a minute
of ILS approach (the slower case runs only the variants that matter, for more rounds). This
host's run times vary by ~20 % from run to run, so the ratios need many rounds; the time
inside the recorder (measured within each run) is the steadiest figure."""

PROFILED_RUNS = 9
"""Runs of :class:`ProfiledRecorder` per case (the median of each part is reported)."""


class NaiveRecorder:
    """One protobuf message object per step, serialised and added one by one."""

    def __init__(self, path: Path) -> None:
        self.path = path

    def begin(self, spec, columns, engine="") -> None:
        from google.protobuf import descriptor_pb2, descriptor_pool, message_factory
        from mcap.writer import Writer

        self.stream = open(self.path, "wb")
        self.writer = Writer(self.stream)
        self.writer.start()
        data = signals_schema(columns)
        pool = descriptor_pool.DescriptorPool()
        for f in descriptor_pb2.FileDescriptorSet.FromString(data).file:
            pool.Add(f)
        self.cls = message_factory.GetMessageClass(pool.FindMessageTypeByName(SIGNALS_SCHEMA))
        self.names = [n for n, _ in columns]
        sid = self.writer.register_schema(SIGNALS_SCHEMA, "protobuf", data)
        self.channel = self.writer.register_channel(SIGNALS_TOPIC, "protobuf", sid)

    def write(self, rows) -> None:
        for row in rows:
            msg = self.cls(**dict(zip(self.names, row, strict=True)))
            ns = round(row[0] * 1e9)
            self.writer.add_message(self.channel, ns, msg.SerializeToString(), ns)
        self.writer.flush()

    def end(self, status, reason, t_end, metrics) -> None:
        self.writer.finish()
        self.stream.close()


class RowsOnly:
    """Takes the rows and writes nothing: what logging costs the loop itself (the floor).

    ``flush_every_s`` above the run's duration hands all rows over in one block at the end:
    what is left is the cost of the logged pilot states, without the hand-over per block.
    """

    def __init__(self, flush_every_s: float = FLUSH_EVERY_S) -> None:
        self.flush_every_s = flush_every_s

    def begin(self, spec, columns, engine="") -> None:
        pass

    def write(self, rows) -> None:
        pass

    def end(self, status, reason, t_end, metrics) -> None:
        pass


class _ThreadedChunks(McapFile):
    """A :class:`McapFile` whose :meth:`chunk` (zstd, CRC-32, write, flush) runs on a thread.

    One chunk in flight: the next ``chunk`` call first waits for the previous one, and raises
    its error if it failed. A bench experiment, not the library's writer.
    """

    def start(self) -> None:
        self._jobs: queue.SimpleQueue = queue.SimpleQueue()
        self._done: queue.SimpleQueue = queue.SimpleQueue()
        self._in_flight = False
        self._thread = threading.Thread(target=self._serve, name="pitl-bench-chunks", daemon=True)
        self._thread.start()

    def _serve(self) -> None:
        while (job := self._jobs.get()) is not None:
            try:
                McapFile.chunk(self, *job)
            except BaseException as exc:
                self._done.put(exc)
            else:
                self._done.put(None)

    def _idle(self) -> None:
        if self._in_flight:
            self._in_flight = False
            error = self._done.get()
            if error is not None:
                raise error

    def chunk(self, data, index) -> None:
        self._idle()
        self._jobs.put((data, index))
        self._in_flight = True

    def finish(self) -> None:
        self._idle()
        self._jobs.put(None)
        self._thread.join()
        super().finish()


class ThreadedMcapRecorder(McapRecorder):
    """:class:`McapRecorder` with its chunks compressed and written by :class:`_ThreadedChunks`."""

    def _begin(self, *args) -> None:
        super()._begin(*args)
        self._file.__class__ = _ThreadedChunks  # the same file, its chunk() moved to a thread
        self._file.start()


class _Stored:
    """A compressor that stores (returns its input)."""

    def compress(self, data):
        return data


class _Discarded:
    """A file that counts what is written to it and keeps nothing."""

    def __init__(self, position: int) -> None:
        self.position = position

    def write(self, data) -> int:
        self.position += len(data)
        return len(data)

    def tell(self) -> int:
        return self.position

    def flush(self) -> None:
        pass


class FreeWritesRecorder(McapRecorder):
    """:class:`McapRecorder` whose chunks are neither compressed nor written after the header:
    what the recorder would cost if zstd and the write were free (as if a thread took them;
    the CRC-32 stays). A bound for the bench, not a log: the file keeps only its start."""

    def _begin(self, *args) -> None:
        super()._begin(*args)
        f = self._file
        f._zstd, f.stream = _Stored(), _Discarded(self._stream.tell())


PROFILE_CLOCK = time.thread_time
"""The parts are timed in CPU time of the run's thread (steadier than wall time on a busy host)."""

PARTS = ("poses", "records", "zstd", "crc32", "write", "chunk rest", "begin", "end")
GIL_FREE = ("zstd", "crc32", "write")
"""The parts that release the GIL (and so could overlap the loop on another core)."""


class _Clock:
    """Adds the time of calls to ``parts[name]``."""

    def __init__(self, parts: dict[str, float]) -> None:
        self.parts = parts

    def wrap(self, name: str, func):
        def timed(*args):
            start = PROFILE_CLOCK()
            try:
                return func(*args)
            finally:
                self.parts[name] += PROFILE_CLOCK() - start

        return timed


class _TimedZstd:
    """A compressor that times ``compress``, then the CRC-32 of the same bytes (as
    :meth:`McapFile.chunk` computes it right after)."""

    def __init__(self, inner, parts: dict[str, float]) -> None:
        self.inner, self.parts = inner, parts

    def compress(self, data):
        start = PROFILE_CLOCK()
        out = self.inner.compress(data)
        middle = PROFILE_CLOCK()
        zlib.crc32(data)
        self.parts["zstd"] += middle - start
        self.parts["crc32"] += PROFILE_CLOCK() - middle
        return out


class _TimedStream:
    """A file whose ``write`` and ``flush`` are timed while a chunk is written."""

    def __init__(self, inner, clock: _Clock) -> None:
        self.inner = inner
        self.write = clock.wrap("write", inner.write)
        self.flush = clock.wrap("write", inner.flush)
        self.tell = inner.tell


class ProfiledRecorder(McapRecorder):
    """:class:`McapRecorder` with the parts of :data:`PARTS` timed (s, summed over the run)."""

    def __init__(self, path: Path) -> None:
        super().__init__(path)
        self.parts = dict.fromkeys(PARTS, 0.0)
        self._clock = _Clock(self.parts)
        self._inside = {"chunk": 0.0, "write_chunk": 0.0}

    def begin(self, spec, columns, engine="") -> None:
        self._clock.wrap("begin", super().begin)(spec, columns, engine)
        f = self._file
        f._zstd = _TimedZstd(f._zstd, self.parts)
        f.chunk = _Clock(self._inside).wrap("chunk", f.chunk)
        f.stream = _TimedStream(f.stream, self._clock)

    def _poses(self, rows):
        return self._clock.wrap("poses", super()._poses)(rows)

    def _write_chunk(self, rows) -> None:
        _Clock(self._inside).wrap("write_chunk", super()._write_chunk)(rows)

    def end(self, *args) -> None:
        before = self.parts["write"]
        self._clock.wrap("end", super().end)(*args)
        self.parts["end"] -= self.parts["write"] - before  # the end's own writes stay in "end"
        self.parts["write"] = before
        p = self.parts
        p["records"] = self._inside["write_chunk"] - self._inside["chunk"] - p["poses"]
        # chunk() computed the CRC once itself and once more in _TimedZstd: both inside "chunk"
        p["chunk rest"] = self._inside["chunk"] - p["zstd"] - 2 * p["crc32"] - p["write"]


class Timed:
    """Wraps a recorder and adds up the wall time spent inside its calls."""

    def __init__(self, inner) -> None:
        self.inner, self.seconds = inner, 0.0

    def _call(self, name, *args):
        start = time.perf_counter()
        getattr(self.inner, name)(*args)
        self.seconds += time.perf_counter() - start

    def begin(self, *args):
        self._call("begin", *args)

    def write(self, *args):
        self._call("write", *args)

    def end(self, *args):
        self._call("end", *args)


def _time(spec: RunSpec, make_recorder) -> tuple[float, float]:
    with tempfile.TemporaryDirectory(prefix="pitl-bench-") as tmp:
        inner = make_recorder(Path(tmp) / "run.mcap")
        recorder = None if inner is None else Timed(inner)
        flush_every_s = getattr(inner, "flush_every_s", FLUSH_EVERY_S)
        start = time.perf_counter()
        run(spec, tmp, recorder, flush_every_s=flush_every_s)
        return time.perf_counter() - start, 0.0 if recorder is None else recorder.seconds


VARIANTS = {
    "unlogged": lambda p: None,
    "rows only (floor)": lambda p: RowsOnly(),
    "rows only, one block": lambda p: RowsOnly(flush_every_s=1e9),
    "McapRecorder": McapRecorder,
    "McapRecorder, writer thread": ThreadedMcapRecorder,
    "McapRecorder, zstd and write free (bound)": FreeWritesRecorder,
    "McapRecorder, numpy encoder": lambda p: McapRecorder(p, encoder="numpy"),
    "naive protobuf": NaiveRecorder,
}


def measure(
    spec: RunSpec, repeat: int, names: tuple[str, ...] = tuple(VARIANTS)
) -> dict[str, dict[str, float]]:
    """Per variant: best run time, best time inside the recorder (s) and the median of the
    ratios to the unlogged run of the same round (rounds rotate the order of the variants,
    so drifts in machine speed hit every variant alike)."""
    times = {k: [] for k in names}
    inside = {k: [] for k in names}
    _time(spec, lambda p: None)  # warm up JSBSim and imports
    names = list(names)
    for r in range(repeat):
        for name in names[r % len(names) :] + names[: r % len(names)]:
            total, rec = _time(spec, VARIANTS[name])
            times[name].append(total)
            inside[name].append(rec)
    base = times["unlogged"]
    return {
        k: {
            "best": min(v),
            "inside": min(inside[k]),
            **median_with_ci([t / b for t, b in zip(v, base, strict=True)]),
        }
        for k, v in times.items()
    }


def profile(spec: RunSpec, runs: int = PROFILED_RUNS) -> tuple[dict[str, float], float]:
    """Median over ``runs`` logged runs of each part of :data:`PARTS`, and the median CPU time
    of as many unlogged runs flown in between (s per run, :data:`PROFILE_CLOCK`)."""
    parts: dict[str, list[float]] = {k: [] for k in PARTS}
    unlogged = []
    for _ in range(runs):
        with tempfile.TemporaryDirectory(prefix="pitl-bench-") as tmp:
            start = PROFILE_CLOCK()
            run(spec, tmp)
            unlogged.append(PROFILE_CLOCK() - start)
            recorder = ProfiledRecorder(Path(tmp) / "run.mcap")
            run(spec, tmp, recorder)
        for k, v in recorder.parts.items():
            parts[k].append(v)
    return {k: statistics.median(v) for k, v in parts.items()}, statistics.median(unlogged)


def median_with_ci(values: list[float]) -> dict[str, float]:
    """Median and its distribution-free 95 % confidence interval (binomial order statistics)."""
    ordered, n = sorted(values), len(values)
    spread = 1.96 * math.sqrt(n)  # ranks (n ∓ 1.96√n)/2 (+1), 1-based
    lo, hi = max(0, math.floor((n - spread) / 2) - 1), min(n - 1, math.ceil(1 + (n + spread) / 2) - 1)
    return {"median_ratio": statistics.median(ordered), "ci_lo": ordered[lo], "ci_hi": ordered[hi]}


def main() -> str:
    rows, split = [], []
    for scenario, delay, duration, repeat, names in CASES:
        spec = RunSpec.from_scenario(scenario, delay=delay, duration=duration)
        steps = round(spec.config["duration_s"] * spec.config["rate_hz"]) + 1
        best = measure(spec, repeat, names)
        base = best["unlogged"]["best"]
        label = f"{scenario} ({delay}, {spec.config['duration_s']:g} s, {steps} steps, {repeat} rounds)"
        rows += [
            [
                label,
                name,
                f"{m['best'] * 1e3:.1f}",
                f"{m['best'] / base:.3f}",
                f"{m['median_ratio']:.3f} ({m['ci_lo']:.3f}-{m['ci_hi']:.3f})",
                f"{(m['best'] - base) / steps * 1e6:.2f}",
                f"{m['inside'] * 1e3:.1f}",
                f"{1 + m['inside'] / base:.3f}",
            ]
            for name, m in best.items()
        ]
        parts, cpu = profile(spec)
        total, free = sum(parts.values()), sum(parts[k] for k in GIL_FREE)
        floor = best["rows only (floor)"]["median_ratio"]
        split.append(
            [
                scenario,
                *(f"{parts[k] * 1e3:.2f}" for k in PARTS),
                f"{cpu * 1e3:.1f}",
                f"{total * 1e3:.2f} ({total / cpu:.1%})",
                f"{free * 1e3:.2f} ({free / cpu:.1%})",
                f"{floor:.3f}",
                f"{floor + (total - free) / cpu:.3f}",
            ]
        )
    return (
        "### MCAP logging cost (full rate; goal: logged/unlogged ≤ 1.10)\n\n"
        "'best ratio' divides best run times; 'median ratio' is the median over rounds of "
        "each run against the unlogged run of its round, with its 95 % confidence interval. "
        "'in recorder' is the time spent inside begin/write/end; the rest of the difference "
        "is the run loop's own logging work (the 'rows only' row: pilot states, and per block of "
        "a simulated second the rows turned into signal columns, kept, and handed over with "
        "the signals held; 'one block' hands them over once, at the end) and machine noise.\n\n"
        + table(
            [
                "run",
                "variant",
                "best ms",
                "best ratio",
                "median ratio (95 % CI)",
                "extra µs/step",
                "in recorder ms",
                "1 + recorder/unlogged",
            ],
            rows,
        )
        + f"\n\n### Where the recorder's time goes (CPU ms of the run's thread per run, median of {PROFILED_RUNS} runs)\n\n"
        "zstd, crc32 and write (with its flush) release the GIL; the rest holds it. Percentages "
        "are of the unlogged run's CPU time ('unlogged', median of as many runs flown in between). "
        "'floor' is the median ratio of the 'rows only' run above; 'thread bound' = floor + "
        "(recorder - GIL-free) / unlogged, the least a recorder that moves every GIL-free part "
        "to another thread, at no cost, could reach on this interpreter.\n\n"
        + table(
            ["run", *PARTS, "unlogged", "recorder", "GIL-free", "floor", "thread bound"],
            split,
        )
    )


if __name__ == "__main__":
    print(main())
