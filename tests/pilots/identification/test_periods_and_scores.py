"""Periods, leakage, the gain model's prediction and the VAF, against values worked out by hand.

A forcing signal is written here with a known period in samples (a sum of sines of whole
cycles); a spectrum is built from chosen line amplitudes; frequencies are picked whose common
period is known (multiples of 0.1π rad/s, 1 and 1.25 times 0.5 rad/s). Nothing is measured
back from the code under test.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from pilots.errors import ConfigError
from pilots.identification import PilotModel, predict, vaf
from pilots.identification.spectra import common_period, forcing_period, leakage, signal_period


def periodic(n: int, period: int, amplitude: float = 1.0) -> np.ndarray:
    """n samples of a sum of sines repeating every ``period`` samples, starting at 0."""
    i = np.arange(n)
    return amplitude * (np.sin(2 * np.pi * i / period) + 0.5 * np.sin(2 * np.pi * 3 * i / period))


def test_the_common_period_is_the_first_one_every_line_fits():
    # 0.1π and 0.3π rad/s: 1 and 3 cycles in 20 s (not 40 s, which also fits)
    assert common_period([0.1 * math.pi, 0.3 * math.pi]) == pytest.approx(20.0, rel=1e-12)
    assert common_period([0.3 * math.pi, 0.1 * math.pi]) == pytest.approx(20.0, rel=1e-12)  # any order
    assert common_period([0.5, 0.625]) == pytest.approx(2 * math.pi / 0.125, rel=1e-12)  # 4 and 5 cycles


def test_no_common_period_within_the_record_is_refused():
    # 0.5 and 0.625 rad/s fit first in 50.27 s: a 45-s record holds no whole period of both
    with pytest.raises(
        ConfigError,
        match=r"^forcing frequencies 0\.5, 0\.625 rad/s have no common period within the record \(45 s\): "
        r"the record holds no whole number of periods of every line$",
    ):
        common_period([0.5, 0.625], max_period=45.0)
    assert common_period([0.5, 0.625], max_period=51.0) == pytest.approx(50.26548245743669, rel=1e-12)


def test_a_period_equal_to_the_record_is_within_it():
    period = 2 * math.pi / 0.5
    assert common_period([0.5], max_period=period) == pytest.approx(period, rel=1e-15)
    with pytest.raises(ConfigError, match="no common period"):
        common_period([0.5], max_period=period * (1 - 1e-6))


@pytest.mark.parametrize(
    "frequencies, shown",
    [
        ([], r"^no forcing lines: give at least one forcing frequency \(rad/s\)$"),
        ([0.0, 1.0], r"^forcing frequencies must be finite numbers > 0 rad/s, got \[0\.0, 1\.0\]$"),
        ([-1.0], r"^forcing frequencies must be finite numbers > 0 rad/s, got \[-1\.0\]$"),
        ([1.0, math.inf], r"^forcing frequencies must be finite numbers > 0 rad/s, got \[1\.0, inf\]$"),
    ],
)
def test_frequencies_that_are_no_forcing_lines_are_refused(frequencies, shown):
    with pytest.raises(ConfigError, match=shown):
        common_period(frequencies)


@pytest.mark.parametrize("amplitude", [1.0, 0.01, 300.0])
def test_a_repeating_signal_has_its_period_whatever_its_size(amplitude):
    assert signal_period(periodic(1000, 200, amplitude)) == 200
    assert signal_period(periodic(1000, 200, amplitude) + 7.0) == 200  # and whatever its mean


def test_a_period_of_two_thirds_of_the_record_is_found_and_a_longer_one_is_not():
    assert signal_period(periodic(300, 200)) == 200  # 2/3 of 300: the longest lag looked at
    assert signal_period(periodic(299, 200)) is None  # 2/3 of 299 is 199


def test_noise_has_no_period_and_a_constant_is_no_forcing():
    assert signal_period(np.random.default_rng(1).standard_normal(600)) is None
    with pytest.raises(ConfigError, match=r"^no forcing lines: the forcing signal is constant$"):
        signal_period(np.full(100, 3.0))


def test_leakage_is_the_power_off_the_lines():
    spectrum = np.zeros(9, dtype=complex)
    spectrum[0] = 50.0  # DC: neither a line nor leakage
    spectrum[2], spectrum[5] = 3.0, 4.0j  # lines
    spectrum[7] = 4.0 * 1e-3  # 1e-3 of the largest line: not above it, so leakage
    bins, fraction = leakage(spectrum)
    assert bins.tolist() == [2, 5]
    assert fraction == pytest.approx(16e-6 / (9.0 + 16.0 + 16e-6), rel=1e-12)
    spectrum[7] = 4.0 * 1e-3 * (1 + 1e-9)  # just above: a line
    bins, fraction = leakage(spectrum)
    assert bins.tolist() == [2, 5, 7] and fraction == 0.0
    bins, fraction = leakage(np.array([5.0, 0.0, 0.0]))  # no power but DC
    assert bins.dtype.kind == "i" and bins.tolist() == [] and fraction == 0.0
    assert leakage(np.array([5.0]))[0].tolist() == []


def test_a_record_of_one_period_is_one_period_with_or_without_its_closing_sample():
    one = periodic(200, 200)  # 200 samples: one period, no repeat inside
    assert forcing_period(one) == 200
    assert forcing_period(np.append(one, 0.0)) == 200  # the sample that closes the period
    with pytest.raises(
        ConfigError,
        match=r"^non-periodic window: the forcing signal neither repeats within the record nor is periodic "
        r"over it; give --window T0:T1 or --frequencies$",
    ):
        forcing_period(np.sin(0.005 * np.arange(4000.0) + 2e-6 * np.arange(4000.0) ** 2))  # a chirp


def test_a_gain_pilot_predicts_its_gain_times_the_delayed_error():
    t = np.arange(0.0, 3.0, 0.01)
    u = predict(PilotModel.parse("P-TD"), {"Kp": 0.04, "tau": 0.3}, t, 2.0 * t)
    want = np.where(t >= 0.3, 0.04 * 2.0 * (t - 0.3), 0.0)  # u(t) = Kp e(t - τ), 0 before τ
    np.testing.assert_allclose(u, want, rtol=0, atol=1e-15)


def test_the_vaf_of_a_scaled_prediction():
    u = np.array([1.0, -1.0, 1.0, -1.0])  # variance 1 exactly
    assert vaf(u, 0.5 * u) == 75.0  # 1 - 0.25
    assert vaf(3 * u, 3 * u) == 100.0
    assert math.isnan(vaf(np.full(4, 2.0), u))  # no variance to account for
