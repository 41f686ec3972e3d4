"""``detect_pio``'s documented comparisons at their ties.

"its median half-cycle peak must reach ``min_amplitude_deg``" (≥: the tie is a PIO) and "the
growth rate ... must be above ``-max_decay_per_s``" (>: the tie is not). Each threshold is set to
the value the function reports for the signal, then to the next float on either side.
"""

import math

import numpy as np
import pytest

from sim.engine.metrics import detect_pio

T = np.arange(0.0, 20.0, 0.01)


def oscillation(growth_per_s):
    return 2.0 * np.exp(growth_per_s * T) * np.sin(2 * np.pi * 0.5 * T)


def test_an_amplitude_equal_to_the_minimum_is_a_pio():
    err = oscillation(0.0)
    found = detect_pio(T, err)
    assert found["detected"] and found["period_s"] == pytest.approx(2.0, rel=1e-2)
    amplitude = found["amplitude_deg"]
    assert detect_pio(T, err, min_amplitude_deg=amplitude)["detected"] is True
    assert detect_pio(T, err, min_amplitude_deg=math.nextafter(amplitude, math.inf))["detected"] is False


def test_a_decay_equal_to_the_allowed_one_is_not_a_pio():
    err = oscillation(-0.05)
    growth = detect_pio(T, err, max_decay_per_s=1.0)["growth_rate_per_s"]
    assert growth < 0
    assert detect_pio(T, err, max_decay_per_s=-growth)["detected"] is False  # growth > growth: no
    assert detect_pio(T, err, max_decay_per_s=math.nextafter(-growth, math.inf))["detected"] is True


def test_too_few_crossings_is_no_pio():
    # 2 × min_cycles + 1 = 7 zero crossings are needed in the last half: 2.5 cycles give 5
    short = T < 10.0
    err = 2.0 * np.sin(2 * np.pi * 0.5 * (T[short] - 5.0 - 0.25)) * (T[short] >= 5.0)
    assert detect_pio(T[short], err)["detected"] is False
    assert detect_pio(T[:19], oscillation(0.0)[:19])["detected"] is False  # fewer than 20 samples
