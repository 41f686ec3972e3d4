"""Cost of full-rate MCAP logging: the same closed-loop run with and without a recorder.

Rows: the run unlogged, with :class:`sim.recorder.McapRecorder` (block-encoded protobuf,
30 Hz pose) and with a naive recorder building one protobuf object per step through
mcap's writer (the approach the recorder avoids). Best of ``REPEAT`` runs each,
interleaved so that machine noise hits all variants alike.
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

from bench.common import table
from sim.recorder import SIGNALS_SCHEMA, SIGNALS_TOPIC, McapRecorder, signals_schema
from sim.run import run
from sim.spec import RunSpec

SCENARIO = "pitch_step"
DELAY = "pade:4"
REPEAT = 5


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


def _time(spec: RunSpec, make_recorder) -> float:
    with tempfile.TemporaryDirectory(prefix="pitl-bench-") as tmp:
        recorder = make_recorder(Path(tmp) / "run.mcap")
        start = time.perf_counter()
        run(spec, tmp, recorder)
        return time.perf_counter() - start


def measure(spec: RunSpec, repeat: int = REPEAT) -> dict[str, float]:
    """Best wall time (s) of ``run(spec)`` per variant."""
    variants = {"unlogged": lambda p: None, "McapRecorder": McapRecorder, "naive protobuf": NaiveRecorder}
    best = {k: float("inf") for k in variants}
    _time(spec, lambda p: None)  # warm up JSBSim and imports
    for _ in range(repeat):
        for name, make in variants.items():
            best[name] = min(best[name], _time(spec, make))
    return best


def main() -> str:
    spec = RunSpec.from_scenario(SCENARIO, delay=DELAY)
    steps = int(round(spec.config["duration_s"] * spec.config["rate_hz"])) + 1
    best = measure(spec)
    base = best["unlogged"]
    rows = [[name, f"{t * 1e3:.1f}", f"{t / base:.3f}", f"{(t - base) / steps * 1e6:.1f}"]
            for name, t in best.items()]
    return (f"### MCAP logging cost ({SCENARIO}, {DELAY}, {steps} steps at "
            f"{spec.config['rate_hz']:g} Hz, best of {REPEAT})\n\n"
            + table(["variant", "run ms", "ratio to unlogged", "extra µs/step"], rows))


if __name__ == "__main__":
    print(main())
