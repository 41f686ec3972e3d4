"""What counts as a periodic window and as a repeat: broadband windows, and lags that compare nothing.

The signals are written here with known properties: white noise and a sum of sines cut at 0.85
of its period (no window of them is periodic), spectra with a chosen number of lines, and a
signal that is zero outside its middle third (it never repeats: at 2/3 of the record the
samples compared are zeros, 0/0). Nothing is measured back from the code under test.
"""

from __future__ import annotations

import numpy as np
import pytest

from pilots.errors import ConfigError
from pilots.identification import Record, describing_function
from pilots.identification.spectra import (
    COMPARED_ENERGY,
    LINE_SHARE,
    forcing_period,
    leakage,
    signal_period,
)

NON_PERIODIC = (
    r"^non-periodic window: the forcing signal neither repeats within the record nor is periodic "
    r"over it; give --window T0:T1 or --frequencies$"
)


def cut_sines(n: int) -> np.ndarray:
    """n samples of a sum of two sines whose common period is n / 0.85 samples."""
    i = np.arange(n)
    period = n / 0.85
    return np.sin(2 * np.pi * i / period) + 0.5 * np.sin(2 * np.pi * 3 * i / period + 1.0)


@pytest.mark.parametrize(
    "signal",
    [np.random.default_rng(5).standard_normal(400), cut_sines(50), cut_sines(200), cut_sines(400)],
    ids=["white noise", "cut sines 50", "cut sines 200", "cut sines 400"],
)
def test_a_broadband_window_has_no_lines_and_all_its_power_off_them(signal):
    # every bin of these is above 1e-3 of the largest: they were counted as all lines, no leakage
    amp = np.abs(np.fft.rfft(signal)[1:])
    assert np.count_nonzero(amp > 1e-3 * amp.max()) > 0.5 * amp.size
    bins, fraction = leakage(np.fft.rfft(signal))
    assert bins.dtype.kind == "i" and bins.tolist() == [] and fraction == 1.0
    with pytest.raises(ConfigError, match=NON_PERIODIC):
        forcing_period(signal)  # neither repeats nor is periodic over the record


def test_lines_in_half_the_bins_are_lines_and_in_more_the_window_is_broadband():
    assert LINE_SHARE == 0.5
    # 4 bins past DC (a window of 8 samples): 2 lines are half of them
    bins, fraction = leakage(np.array([9.0, 1.0, 0.0, 2.0j, 0.0]))
    assert bins.tolist() == [1, 3] and fraction == 0.0
    bins, fraction = leakage(np.array([9.0, 1.0, 1e-4, 2.0j, 0.0]))  # a bin below 1e-3 of 2: leakage
    assert bins.tolist() == [1, 3] and fraction == pytest.approx(1e-8 / (1.0 + 4.0 + 1e-8), rel=1e-12)
    bins, fraction = leakage(np.array([9.0, 1.0, 0.5, 2.0j, 0.0]))  # 3 of 4: broadband
    assert bins.tolist() == [] and fraction == 1.0
    # 5 bins past DC: 2 lines are fewer than half, 3 are more
    assert leakage(np.array([0.0, 1.0, 0.0, 1.0, 0.0, 0.0]))[0].tolist() == [1, 3]
    assert leakage(np.array([0.0, 1.0, 0.0, 1.0, 0.0, 1.0]))[1] == 1.0


def test_a_record_of_broadband_forcing_is_refused_with_or_without_a_window():
    t = np.arange(2000) * 0.01
    noise = np.random.default_rng(2).standard_normal(t.size)
    record = Record(t, noise, 0.5 * noise, (noise,))
    with pytest.raises(ConfigError, match=NON_PERIODIC):
        describing_function([record])
    with pytest.raises(
        ConfigError,
        match=r"^non-periodic window: 1 of the power of forcing is off its lines in the window 2\.\.12 s; "
        r"choose --window of a whole number of periods$",
    ):
        describing_function([record], window_s=(2.0, 12.0))


def middle_third(n: int, signal) -> np.ndarray:
    x = np.zeros(n)
    x[n // 3 : 2 * (n // 3)] = signal(np.arange(n // 3) / (n // 3))
    return x


@pytest.mark.parametrize("n", [300, 900, 1200, 3002])
@pytest.mark.parametrize(
    "signal",
    [
        lambda s: np.sin(2 * np.pi * s),
        lambda s: np.sin(2 * np.pi * 3 * s),
        lambda s: np.sin(2 * np.pi * s) + 0.5 * np.sin(2 * np.pi * 5 * s + 1.0),
    ],
    ids=["1 cycle", "3 cycles", "two sines"],
)
def test_a_signal_zero_outside_its_middle_third_does_not_repeat(n, signal):
    # at 2/3 of the record the samples compared are the zeros of the first and last thirds:
    # 0/0, no match (it was found as the period, 2/3 of the record, for some n and signals)
    x = middle_third(n, signal)
    assert abs(x.mean()) < 1e-15
    assert signal_period(x) is None
    with pytest.raises(ConfigError, match=NON_PERIODIC):
        forcing_period(x)  # and it is not periodic over the record either


@pytest.mark.parametrize(
    "m, energy, factor, found",
    [
        (1000, None, 1.02, 2000),
        (1000, None, 0.98, None),
        (1000, 0.6, 0.98, None),  # a signal of energy 0.6: the floor is 1e-4 of 2·0.6
        (10, None, 1 + 8e-6, 20),  # 10-sample thirds: the floor is 1e-4 of all the energy, to 1e-5
        (10, None, 1 - 8e-6, None),
    ],
)
def test_a_repeat_counts_only_over_samples_that_hold_the_signal(m, energy, factor, found):
    # thirds a, b, a: b a large sine, a a small one (ε cos), the same in the first and last thirds,
    # so the signal repeats after 2/3 of the record over samples holding `share` of its energy.
    # Sines of whole cycles: the energy is m/2 (b) + 2·m/2·ε² (a, a); the samples compared at lag
    # 2m hold 2·m/2·ε² of 2·(m/2)(1 + 2ε²): share = ε²/(1 + 2ε²)
    assert COMPARED_ENERGY == 1e-4
    share = COMPARED_ENERGY * factor
    eps = np.sqrt(share / (1 - 2 * share))
    s = np.arange(m) / m
    a = eps * np.cos(2 * np.pi * (7 if m > 10 else 1) * s)
    b = np.sin(2 * np.pi * 3 * s + 0.4)
    x = np.concatenate([a, b, a])
    if energy is not None:
        x *= np.sqrt(energy / (m / 2 * (1 + 2 * eps**2)))
        assert np.sum(x * x) == pytest.approx(energy, rel=1e-12)
    assert signal_period(x) == found
