"""Cost of full-rate MCAP logging: the same closed-loop run with and without a recorder.

Rows: the run unlogged, with :class:`sim.recorder.McapRecorder` (records encoded a chunk
at a time by the compiled ``sim._mcap_chunk``, 10 Hz poses), with the same recorder on its
numpy encoder (the fallback without a compiler), and with a naive recorder building one
protobuf object per step through mcap's writer (the approach the recorder avoids).
``REPEAT`` rounds, each running every variant once in a rotated order.
"""

from __future__ import annotations

import statistics
import tempfile
import time
from pathlib import Path

from bench.common import table
from sim.recorder import SIGNALS_SCHEMA, SIGNALS_TOPIC, McapRecorder, signals_schema
from sim.run import run
from sim.spec import RunSpec

CASES = [("pitch_step", "pade:4", None), ("glide_path_c172p", "pade:4", 60.0)]
"""(scenario, delay, duration override): a 20-s pitch step and a minute of ILS approach."""
REPEAT = 15


class NaiveRecorder:
    """One protobuf message object per step, serialised and added one by one."""

    def __init__(self, path: Path) -> None:
        self.path = path

    def begin(self, spec, columns) -> None:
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
            msg = self.cls(**dict(zip(self.names, row)))
            ns = int(round(row[0] * 1e9))
            self.writer.add_message(self.channel, ns, msg.SerializeToString(), ns)
        self.writer.flush()

    def end(self, status, reason, t_end, metrics) -> None:
        self.writer.finish()
        self.stream.close()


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
        start = time.perf_counter()
        run(spec, tmp, recorder)
        return time.perf_counter() - start, 0.0 if recorder is None else recorder.seconds


VARIANTS = {
    "unlogged": lambda p: None,
    "McapRecorder": McapRecorder,
    "McapRecorder, numpy encoder": lambda p: McapRecorder(p, encoder="numpy"),
    "naive protobuf": NaiveRecorder,
}


def measure(spec: RunSpec, repeat: int = REPEAT) -> dict[str, dict[str, float]]:
    """Per variant: best run time, best time inside the recorder (s) and the median of the
    ratios to the unlogged run of the same round (rounds rotate the order of the variants,
    so drifts in machine speed hit every variant alike)."""
    times = {k: [] for k in VARIANTS}
    inside = {k: [] for k in VARIANTS}
    _time(spec, lambda p: None)  # warm up JSBSim and imports
    names = list(VARIANTS)
    for r in range(repeat):
        for name in names[r % len(names):] + names[:r % len(names)]:
            total, rec = _time(spec, VARIANTS[name])
            times[name].append(total)
            inside[name].append(rec)
    base = times["unlogged"]
    return {k: {"best": min(v), "inside": min(inside[k]),
                "median_ratio": statistics.median(t / b for t, b in zip(v, base))}
            for k, v in times.items()}


def main() -> str:
    rows = []
    for scenario, delay, duration in CASES:
        spec = RunSpec.from_scenario(scenario, delay=delay, duration=duration)
        steps = int(round(spec.config["duration_s"] * spec.config["rate_hz"])) + 1
        best = measure(spec)
        base = best["unlogged"]["best"]
        label = f"{scenario} ({delay}, {spec.config['duration_s']:g} s, {steps} steps)"
        rows += [[label, name, f"{m['best'] * 1e3:.1f}", f"{m['best'] / base:.3f}",
                  f"{m['median_ratio']:.3f}", f"{(m['best'] - base) / steps * 1e6:.2f}",
                  f"{m['inside'] * 1e3:.1f}", f"{1 + m['inside'] / base:.3f}"]
                 for name, m in best.items()]
    return (f"### MCAP logging cost (full rate, {REPEAT} rounds; goal: logged/unlogged ≤ 1.15)\n\n"
            "'best ratio' divides best run times; 'median ratio' is the median over rounds of "
            "each run against the unlogged run of its round. 'in recorder' is the time spent "
            "inside begin/write/end; the rest of the difference is the run loop's own logging "
            "work (pilot states, keeping the rows) and machine noise.\n\n"
            + table(["run", "variant", "best ms", "best ratio", "median ratio", "extra µs/step",
                     "in recorder ms", "1 + recorder/unlogged"], rows))


if __name__ == "__main__":
    print(main())
