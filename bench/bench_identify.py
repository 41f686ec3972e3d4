"""Pilot identification (`pitl identify`): time per record, and the Padé-order bias table.

Time: the wall time of :func:`sim.studies.identify.identify_inputs` on one 81.92-s record
at 100 Hz (8192 samples, 10 forcing lines on harmonics of 1/81.92 Hz, the record one
period): describing function, multi-start fit and the time-domain VAF check. The record
is the periodic response of a PD-1O-TD pilot with an exact delay of 0.3 s (and, for the
+nms model, a neuromuscular mode at 12 rad/s), written in closed form; best of 5 after
one warm-up call (target: ≤ 1 s). Bias: ``pitch_sum_of_sines`` flown for two base
periods with a Padé-n pilot delay (τ = 0.2, 0.3 s; n = 1..8; the scenario's P-TD pilot,
K_p = 0.04) and identified with the exact-delay model P-TD (K_p and τ free) over the
second period (:func:`sim.studies.identify.pade_bias`).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from bench.common import best_time, table

SAMPLES, RATE = 8192, 100.0
HARMONICS = np.array([3, 5, 8, 13, 19, 29, 43, 61, 89, 131])  # of 2π/81.92 s: 0.23 .. 10 rad/s


def record_source(nms: bool = False):
    """A closed-form 81.92-s record of a PD-1O-TD pilot (Kp 0.02, Tp 0.5, T1 0.1, τ 0.3 s).

    With ``nms`` the pilot has a neuromuscular mode too (ω_nm 12 rad/s, ζ_nm 0.3).
    """
    from pilots.identification import Record
    from sim.studies.identify import Source

    t = np.arange(SAMPLES) / RATE
    w = 2 * np.pi * RATE / SAMPLES * HARMONICS
    phases = np.random.default_rng(0).uniform(0, 2 * np.pi, w.size)
    s = 1j * w
    g = 0.02 * (1 + 0.5 * s) / (1 + 0.1 * s) * np.exp(-0.3 * s)
    if nms:
        g = g * 144.0 / (s * s + 2 * 0.3 * 12.0 * s + 144.0)
    e = np.sin(np.outer(t, w) + phases).sum(axis=1)
    u = (np.abs(g) * np.sin(np.outer(t, w) + phases + np.angle(g))).sum(axis=1)
    return Source(Path("bench.csv"), Record(t, e, u, (e,)), [w])


def timing() -> list[list[str]]:
    from sim.studies.identify import identify_inputs

    rows = []
    for model in ("PD-1O-TD", "PD-1O-TD+nms"):
        source = record_source(nms=model.endswith("+nms"))
        identify_inputs([source], model)
        t = best_time(lambda m=model, s=source: identify_inputs([s], m), 1)
        rows.append([f"81.92 s at 100 Hz, {model}", f"{t * 1e3:.0f}"])
    return rows


def main() -> str:
    from sim.studies.identify import pade_bias, pade_bias_table

    speed = table(["identification (describing function, fit, VAF)", "time (ms)"], timing())
    return speed + "\n\n" + pade_bias_table(pade_bias())


if __name__ == "__main__":
    print(main())
