"""pilots.margins: its documented comparisons at their ties.

- "degenerate: a neutral delay loop": a biproper loop behind a delay, k(s + a)/(s + b)·e^{-sτ},
  has a closed loop whose characteristic roots tend to Re s = ln|k|/τ (1 + k e^{-sτ} = 0 at
  high frequency: the neutral delay equation). |k| = 1 is the tie: the roots crowd onto the
  imaginary axis, so it is degenerate; |k| just below 1 is not (roots to the left), |k| just
  above is (roots to the right, infinitely many).
- "ω = 0 is a phase crossing when L(0) is finite and negative": its margin is 1/|L(0)|.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from pilots.margins import RationalDelayLoop, crossings


@pytest.mark.parametrize(
    "gain, degenerate",
    [
        (1.0, True),
        (math.nextafter(1.0, 0.0), False),
        (math.nextafter(1.0, 2.0), True),
        (-1.0, True),
        (0.5, False),
    ],
)
def test_a_biproper_delay_loop_is_degenerate_from_unit_high_frequency_gain(gain, degenerate):
    # L = k (s + 1)/(s + 2) e^{-0.1 s}: |L(j∞)| = |k|, |L(0)| = |k|/2
    result = crossings(RationalDelayLoop([-1.0], [-2.0], gain, 0.1))
    assert result.degenerate is degenerate


def test_a_strictly_proper_delay_loop_with_a_large_gain_is_not_degenerate():
    # rolloff 1: the neutral rule does not apply whatever the gain (|L| → 0)
    assert crossings(RationalDelayLoop([], [-2.0], 50.0, 0.1)).degenerate is False


def test_a_negative_dc_gain_makes_omega_0_a_phase_crossing():
    # L = -3/(s + 1): L(0) = -3 on the negative real axis; margin 1/3
    result = crossings(RationalDelayLoop([], [-1.0], -3.0))
    assert result.phase[0] == 0.0 and result.gain_margins[0] == pytest.approx(1 / 3, rel=1e-15)
    # ... and a positive one does not
    assert 0.0 not in crossings(RationalDelayLoop([], [-1.0], 3.0)).phase.tolist()
    # with a delay, L(0) = -3 still (e^0 = 1): ω = 0 and the delay's crossings above it
    delayed = crossings(RationalDelayLoop([], [-1.0], -3.0, 0.2))
    assert delayed.phase[0] == 0.0 and delayed.gain_margins[0] == pytest.approx(1 / 3, rel=1e-15)
    assert np.all(np.diff(delayed.phase) > 0)
