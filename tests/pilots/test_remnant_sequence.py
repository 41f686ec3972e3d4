"""The pilot remnant against the closed forms of filtered white noise.

White noise through ``1/(Tn s + 1)``, sampled every ``dt``, is stationary with variance
σ², autocorrelation ``σ² exp(-|k| dt / Tn)`` and the spectrum of an AR(1) sequence,
``∝ 1/(1 + (ω Tn)²)`` at low frequency; the estimates below (numpy/scipy) are checked
against those formulas, not against the recursion the module runs.
"""

import numpy as np
import pytest
from scipy.signal import welch

from pilots.errors import ConfigError, ConfigTypeError
from pilots.remnant import remnant_sequence

DT, TN, RMS = 0.01, 0.1, 0.05


@pytest.fixture(scope="module")
def long_sequence():
    return remnant_sequence(1_000_000, DT, TN, RMS, seed=7)


def test_stationary_rms(long_sequence):
    assert abs(long_sequence.mean()) < 0.01 * RMS
    assert np.sqrt(np.mean(long_sequence**2)) == pytest.approx(RMS, rel=0.02)


def test_it_starts_stationary():
    # over many seeds, the first and the 30th samples both have variance σ² (a start at 0 would not)
    starts = np.array([remnant_sequence(30, DT, TN, RMS, seed)[[0, 29]] for seed in range(3000)])
    variance = np.mean(starts**2, axis=0) / RMS**2
    np.testing.assert_allclose(variance, 1.0, atol=0.1)  # standard error ~0.026


def test_autocorrelation_is_exponential(long_sequence):
    x = long_sequence
    lags = np.arange(1, 31)
    measured = np.array([np.mean(x[:-k] * x[k:]) for k in lags]) / np.mean(x * x)
    np.testing.assert_allclose(measured, np.exp(-lags * DT / TN), atol=0.015)


def test_spectrum_is_first_order(long_sequence):
    f, psd = welch(long_sequence, fs=1 / DT, nperseg=1024, detrend=False)
    f, psd = f[1:-1], psd[1:-1]  # welch's one-sided PSD does not double DC and Nyquist
    w = 2 * np.pi * f
    a = np.exp(-DT / TN)
    # one-sided PSD of a sampled first-order (AR(1)) process of variance σ²
    closed = 2 * DT * RMS**2 * (1 - a**2) / np.abs(1 - a * np.exp(-1j * w * DT)) ** 2
    ratio = psd / closed
    assert np.mean(ratio) == pytest.approx(1.0, abs=0.01)
    assert np.all(np.abs(ratio - 1) < 0.15)
    # and well below Nyquist its shape is the continuous filter's 1/(1 + (ω Tn)²)
    low = w < 10.0
    shape = psd[low] / psd[0]
    continuous = (1 + (w[0] * TN) ** 2) / (1 + (w[low] * TN) ** 2)
    np.testing.assert_allclose(shape, continuous, rtol=0.12)


def test_seeded_and_bit_identical():
    a, b = remnant_sequence(500, DT, TN, RMS, 3), remnant_sequence(500, DT, TN, RMS, 3)
    assert a.tobytes() == b.tobytes()
    assert not np.array_equal(a, remnant_sequence(500, DT, TN, RMS, 4))
    # the first samples do not depend on the length asked for
    assert remnant_sequence(100, DT, TN, RMS, 3).tobytes() == a[:100].tobytes()


def test_zero_rms_and_empty():
    assert not np.any(remnant_sequence(50, DT, TN, 0.0, 1))
    assert remnant_sequence(0, DT, TN, RMS, 1).shape == (0,)


@pytest.mark.parametrize(
    "args, error",
    [
        ((-1, DT, TN, RMS, 0), ConfigError),
        ((10, 0.0, TN, RMS, 0), ConfigError),
        ((10, DT, 0.0, RMS, 0), ConfigError),
        ((10, DT, TN, -0.1, 0), ConfigError),
        ((10, DT, TN, float("nan"), 0), ConfigError),
        ((10, DT, TN, RMS, -1), ConfigError),
        ((10, DT, TN, RMS, 1.5), ConfigTypeError),
        ((10, DT, "0.1", RMS, 0), ConfigTypeError),
    ],
)
def test_bad_arguments(args, error):
    with pytest.raises(error):
        remnant_sequence(*args)
