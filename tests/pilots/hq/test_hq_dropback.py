"""Gibson's dropback (pilots.hq.dropback) against the closed-form step response of
q/q_c = ω²(T s + 1)/(s² + 2ζω s + ω²): its peak where the impulse response is zero, and the
dropback T - 2ζ/ω, to rounding; the augmented (A, B, C) against its transfer functions."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pilots.hq.dropback import dropback, rate_response_matrices


def closed_form_peak(t2: float, zeta: float, w: float) -> float:
    """max q/q_ss of the step response (1 when it never overshoots).

    Underdamped (σ = ζω, ω_d = ω√(1 - ζ²)): q(t) = 1 - e^{-σt}(cos ω_d t + (σ - Tω²)/ω_d sin ω_d t),
    whose derivative ω² e^{-σt}(T cos ω_d t + (1 - Tσ)/ω_d sin ω_d t) is first zero at
    ω_d t = atan2(T ω_d, Tσ - 1) (mod π, the first positive root); the first peak is the
    largest (the envelope decays). Overdamped (β = ω√(ζ² - 1)): the derivative
    T cosh βt + (1 - Tσ)/β sinh βt has a root only if tanh βt = Tβ/(Tσ - 1) < 1.
    """
    s = zeta * w
    if zeta < 1:
        wd = w * math.sqrt(1 - zeta * zeta)
        t = math.atan2(t2 * wd, t2 * s - 1) / wd
        if t <= 0:
            t += math.pi / wd
        return 1 - math.exp(-s * t) * (math.cos(wd * t) + (s - t2 * w * w) / wd * math.sin(wd * t))
    b = w * math.sqrt(zeta * zeta - 1)
    if t2 * s - 1 <= 0 or t2 * b / (t2 * s - 1) >= 1:
        return 1.0
    t = math.atanh(t2 * b / (t2 * s - 1)) / b
    return 1 - math.exp(-s * t) * (math.cosh(b * t) + (s - t2 * w * w) / b * math.sinh(b * t))


CASES = [
    (0.8, 0.6, 4.0),
    (1.5, 0.25, 3.0),
    (0.3, 1.6, 2.0),  # overdamped, never overshoots
    (2.0, 1.2, 1.5),  # overdamped, the zero makes it overshoot
    (1.0, 0.03, 5.0),  # lightly damped: many cycles in the search window
    (0.5, 0.3, 0.5),  # slow: the peak ~7 s after the step
    (4.0, 0.7, 8.0),  # fast rise, peak early
    (0.05, 0.5, 2.0),  # almost no zero: overshoot e^{-ζπ/√(1-ζ²)} nearly
    (0.8, 1.5, 4.0),  # inside Gibson's box: Level 1
    (0.2, 0.3, 20.0),  # dropback inside the box, q_pk/q_ss 3.37 above it: Level 2
    (40.0, 10.0, 1.0),  # heavily overdamped with a slow zero: the peak (0.34 s) in the first sample step
]
# Gibson's satisfactory box (AGARD-CP-333, as docs/handling_qualities.md states it):
# 0 <= DB/q_ss <= 0.25 s and q_pk/q_ss <= 3; Level 1 inside, 2 outside
BOX_DB_S, BOX_QPK = (0.0, 0.25), 3.0


@pytest.mark.parametrize("t2, zeta, w", CASES)
def test_dropback_and_peak_against_the_closed_form(t2, zeta, w):
    r = dropback(t2, zeta, w)
    assert r["qpk_qss"] == pytest.approx(closed_form_peak(t2, zeta, w), rel=1e-12, abs=0)
    db, qpk = t2 - 2 * zeta / w, closed_form_peak(t2, zeta, w)
    assert r["db_qss_s"] == pytest.approx(db, rel=1e-9, abs=1e-12)
    inside = BOX_DB_S[0] <= db <= BOX_DB_S[1] and qpk <= BOX_QPK
    assert r["level"] == (1 if inside else 2)


def test_overshoot_of_the_plain_second_order():
    """T → 0: the overshoot is e^{-ζπ/√(1 - ζ²)} (here T = 1e-9: to 1e-8)."""
    zeta = 0.5
    r = dropback(1e-9, zeta, 3.0)
    assert r["qpk_qss"] == pytest.approx(1 + math.exp(-zeta * math.pi / math.sqrt(1 - zeta**2)), rel=1e-8)


@pytest.mark.parametrize("t2, zeta, w", [(0.8, 0.6, 4.0), (2.0, 1.2, 1.5)])
def test_rate_response_matrices_are_q_and_its_integral(t2, zeta, w):
    """C (sI - A)⁻¹ B: row 0 is q/q_c = ω²(T s + 1)/(s² + 2ζω s + ω²), row 1 that over s."""
    A, B, C = rate_response_matrices(t2, zeta, w)
    for s in (0.3j, 1.0 + 2.0j, 7.0j):
        x = np.linalg.solve(s * np.eye(3) - A, B)
        q = w * w * (t2 * s + 1) / (s * s + 2 * zeta * w * s + w * w)
        assert C[0] @ x == pytest.approx(q, rel=1e-12)
        assert C[1] @ x == pytest.approx(q / s, rel=1e-12)
