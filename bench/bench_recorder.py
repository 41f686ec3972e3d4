"""Cost of full-rate MCAP logging: the same closed-loop run with and without a recorder.

Rows: the run unlogged, with :class:`sim.logs.recorder.McapRecorder` (records encoded a chunk
at a time by the compiled ``sim.logs._mcap_chunk``, 10 Hz poses), with the same recorder on its
numpy encoder (the fallback without a compiler), and with a naive recorder building one
protobuf object per step through mcap's writer (the approach the recorder avoids).
Several rounds, each running every variant once in a rotated order.
"""

from __future__ import annotations

import math
import statistics
import tempfile
import time
from pathlib import Path

from bench.common import table
from sim.engine.run import run
from sim.engine.spec import RunSpec
from sim.logs.encoding import SIGNALS_SCHEMA, SIGNALS_TOPIC, signals_schema
from sim.logs.recorder import McapRecorder

CASES = [
    (
        "pitch_step",
        "pade:4",
        None,
        41,
        ("unlogged", "McapRecorder", "McapRecorder, numpy encoder", "naive protobuf"),
    ),
    ("glide_path_c172p", "pade:4", 60.0, 41, ("unlogged", "McapRecorder")),
]
"""(scenario, delay, duration override, rounds, variants): a 20-s pitch step and a minute
of ILS approach (the slower case runs only the two variants that matter, for more rounds). This host's run times vary by ~20 % from run to run, so the ratios need many
rounds; the time inside the recorder (measured within each run) is the steadiest figure."""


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


def median_with_ci(values: list[float]) -> dict[str, float]:
    """Median and its distribution-free 95 % confidence interval (binomial order statistics)."""
    ordered, n = sorted(values), len(values)
    spread = 1.96 * math.sqrt(n)  # ranks (n ∓ 1.96√n)/2 (+1), 1-based
    lo, hi = max(0, math.floor((n - spread) / 2) - 1), min(n - 1, math.ceil(1 + (n + spread) / 2) - 1)
    return {"median_ratio": statistics.median(ordered), "ci_lo": ordered[lo], "ci_hi": ordered[hi]}


def main() -> str:
    rows = []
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
    return (
        "### MCAP logging cost (full rate; goal: logged/unlogged ≤ 1.10)\n\n"
        "'best ratio' divides best run times; 'median ratio' is the median over rounds of "
        "each run against the unlogged run of its round, with its 95 % confidence interval. 'in recorder' is the time spent "
        "inside begin/write/end; the rest of the difference is the run loop's own logging "
        "work (pilot states, keeping the rows) and machine noise.\n\n"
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
    )


if __name__ == "__main__":
    print(main())
