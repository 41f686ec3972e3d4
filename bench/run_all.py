"""`make bench`: run every benchmark and print its table (markdown)."""

from __future__ import annotations

import importlib
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

BENCHMARKS = ["bench.bench_pade", "bench.bench_recorder", "bench.bench_reader", "bench.bench_loop", "bench.bench_sweep"]


def main() -> None:
    for name in BENCHMARKS:
        print(importlib.import_module(name).main())
        print()


if __name__ == "__main__":
    main()
