"""Run metrics against a second-order step response whose overshoot and settling times are known.

y(t) = A [1 - e^{-ζω t} (cos ω_d t + ζ/√(1-ζ²) sin ω_d t)], ω_d = ω √(1-ζ²): the overshoot is
e^{-ζπ/√(1-ζ²)} of the step; the settling time in a band b is the last time |y/A - 1| = b,
found here by root-finding on the exact response (scipy's brentq), not from an envelope.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import brentq

from sim.engine import metrics
from sim.engine.metrics import step_metrics

DT = 1e-4


def error(t, zeta, w):
    """y/A - 1 of the exact second-order step response."""
    wd = w * math.sqrt(1.0 - zeta**2)
    return -np.exp(-zeta * w * t) * (np.cos(wd * t) + zeta / math.sqrt(1.0 - zeta**2) * np.sin(wd * t))


def exact_settling(zeta, w, band, t_end):
    """The last time |y/A - 1| crosses ``band``: the last sign change on a fine grid, then brentq."""
    t = np.linspace(0.0, t_end, 200_001)
    g = np.abs(error(t, zeta, w)) - band
    last = np.nonzero(np.diff(np.signbit(g)))[0][-1]
    return brentq(lambda s: abs(error(s, zeta, w)) - band, t[last], t[last + 1], xtol=1e-13)


@pytest.mark.parametrize("band", [0.05, 0.02])
@pytest.mark.parametrize("zeta, w", [(0.2, 3.0), (0.45, 2.0), (0.7, 4.0)])
@pytest.mark.parametrize("amplitude, start", [(2.0, 1.0), (-3.0, 0.5)])
def test_overshoot_and_settling_of_a_second_order_step(monkeypatch, band, zeta, w, amplitude, start):
    monkeypatch.setattr(metrics, "SETTLING_BAND", band)
    t_end = start + 40.0 / (zeta * w)  # the final second's mean is the final value to < 1e-12
    t = np.arange(0.0, t_end, DT)
    after = t >= start
    y = np.where(after, amplitude * (1.0 + error(np.where(after, t - start, 0.0), zeta, w)), 0.0)
    out = step_metrics(t, y, amplitude, start)
    overshoot = 100.0 * math.exp(-zeta * math.pi / math.sqrt(1.0 - zeta**2))
    # the peak is sampled: at most ~(ω_d DT)²/2 of the step below the true peak
    assert out["overshoot_pct"] == pytest.approx(overshoot, abs=100.0 * (w * DT) ** 2)
    assert out["final_value_deg"] == pytest.approx(amplitude, abs=1e-9)
    settling = exact_settling(zeta, w, band, t_end - start)
    # the metric is the first sample after the last one outside the band: within one sample after it
    assert settling <= out["settling_time_s"] <= settling + DT + 1e-9, (out["settling_time_s"], settling)


def test_the_settling_band_is_five_percent():
    # the documented band ("a ±5 %-of-step band"); the test above runs the metric at 5 % and 2 %
    assert metrics.SETTLING_BAND == 0.05


def tie(final, width):
    """A value v with v - final == width exactly (the band's edge, in float)."""
    v = final + width
    while v - final > width:
        v = np.nextafter(v, -np.inf)
    while v - final < width:
        v = np.nextafter(v, np.inf)
    assert v - final == width
    return float(v)


def test_a_sample_on_the_band_edge_is_inside_and_just_beyond_it_is_outside():
    # "last leaves a ±5 % band": |y - final| > band is outside, the tie is inside
    amp = 20.0  # 5 % of it is 1.0 in float, so a tie exists: 21.0 - 20.0 == 0.05 * 20.0
    t = np.arange(0.0, 5.0, 0.01)
    y = np.full(t.size, amp)  # settled at the step's size: final value exactly amp
    k = 100  # t = 1.0 s
    y[k] = tie(amp, metrics.SETTLING_BAND * amp)
    assert step_metrics(t, y, amp, 0.0)["settling_time_s"] == 0.0  # the tie is inside: never outside
    y[k] = np.nextafter(y[k], np.inf)
    assert step_metrics(t, y, amp, 0.0)["settling_time_s"] == pytest.approx(t[k + 1])


def test_no_overshoot_is_zero_and_a_response_still_outside_at_the_end_has_no_settling_time():
    t = np.arange(0.0, 5.0, 0.01)
    ramp_up = np.minimum(t, 1.0)
    out = step_metrics(t, ramp_up, 1.0, 0.0)
    assert out["overshoot_pct"] == 0.0
    # outside while 1 - t > 0.05: t[94] = 0.94 is the last sample outside, t[95] the settling time
    assert abs(1.0 - t[94]) > 0.05 >= abs(1.0 - t[95])
    assert out["settling_time_s"] == t[95]
    diverging = np.exp(t)
    assert step_metrics(t, diverging, 1.0, 0.0)["settling_time_s"] is None
    # samples before the step do not count, and no step has no step metrics
    assert step_metrics(t, np.where(t >= 2.0, 1.0, 50.0), 1.0, 2.0)["overshoot_pct"] == 0.0
    assert step_metrics(t, ramp_up, 0.0, 0.0)["settling_time_s"] is None
    assert step_metrics(t, ramp_up, 1.0, 4.995)["overshoot_pct"] is None  # one sample after the start
