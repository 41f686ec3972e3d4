"""Describing function at the forcing lines, against closed forms written here.

Truth: the periodic steady-state response of an LTI system to a sum of sines is the sum
of the sines scaled by |G(jω)| and shifted by ∠G(jω) (G evaluated by python-control,
not by pitl), so the describing function must be G(jω_k)·e^{-jω_kτ} at the lines.
"""

from __future__ import annotations

import control
import numpy as np
import pytest

from pilots.errors import ConfigError
from pilots.identification import Record, common_period, describing_function
from pilots.identification.spectra import find_window, forcing_period, signal_period

DT = 0.01
BASE = 2 * np.pi / 40.0  # 40-s base period
TARGET = np.array([2, 5, 9, 15, 26, 41, 63, 97])
DISTURBANCE = TARGET + 1


def sines(t, harmonics, seed=0, amplitudes=None, system=None, tau=0.0):
    """Sum of sines at harmonics of BASE; with ``system`` the periodic response of system·e^{-sτ}."""
    w = harmonics * BASE
    phases = np.random.default_rng(seed).uniform(0, 2 * np.pi, w.size)
    amps = np.ones(w.size) if amplitudes is None else amplitudes
    if system is not None:
        g = np.array([complex(system(1j * x)) for x in w]) * np.exp(-1j * w * tau)
        amps, phases = amps * np.abs(g), phases + np.angle(g)
    return np.sum(amps[:, None] * np.sin(w[:, None] * t[None, :] + phases[:, None]), axis=0)


def pilot_tf():
    return control.tf([0.02 * 0.5, 0.02], [0.1, 1.0])  # 0.02 (1 + 0.5 s)/(1 + 0.1 s)


def test_describing_function_equals_the_systems_response_at_the_lines():
    t = np.arange(2 * 4000) * DT  # two base periods: the first is run-in
    e = sines(t, TARGET)
    u = sines(t, TARGET, system=pilot_tf(), tau=0.3)
    df = describing_function([Record(t, e, u)], [TARGET * BASE])
    truth = np.array([complex(pilot_tf()(1j * w)) for w in TARGET * BASE]) * np.exp(-0.3j * TARGET * BASE)
    assert df.window.start == 4000 and df.window.length == 4000
    np.testing.assert_allclose(df.frequencies, TARGET * BASE, rtol=1e-12)
    np.testing.assert_allclose(df.values, truth, rtol=1e-9)
    np.testing.assert_allclose(df.coherence, 1.0, atol=1e-9)
    assert np.all(df.stderr < 1e-9 * np.abs(truth))


def test_lines_found_from_the_forcing_signal_equal_the_given_ones():
    t = np.arange(2 * 4000) * DT
    f = sines(t, TARGET, seed=3)
    e = 0.7 * f  # any error signal with the lines in it
    u = sines(t, TARGET, seed=3, amplitudes=0.7 * np.ones(8), system=pilot_tf(), tau=0.25)
    given = describing_function([Record(t, e, u, (f,))], [TARGET * BASE])
    found = describing_function([Record(t, e, u, (f,))])
    assert signal_period(f) == 4000
    np.testing.assert_allclose(found.frequencies, TARGET * BASE, rtol=1e-12)
    np.testing.assert_allclose(found.values, given.values, rtol=1e-12)


def test_one_period_record_with_its_closing_sample():
    """pitl logs end at t = duration: one period plus the sample that closes it."""
    t = np.arange(4001) * DT
    f = sines(t, TARGET)
    assert signal_period(f) is None
    assert forcing_period(f) == 4000
    u = sines(t, TARGET, system=pilot_tf(), tau=0.3)
    df = describing_function([Record(t, f, u, (f,))])
    assert (df.window.start, df.window.length) == (0, 4000)
    truth = np.array([complex(pilot_tf()(1j * w)) for w in TARGET * BASE]) * np.exp(-0.3j * TARGET * BASE)
    np.testing.assert_allclose(df.values, truth, rtol=1e-9)


def test_target_and_disturbance_lines_interleaved():
    t = np.arange(4000) * DT
    ft, fd = sines(t, TARGET, seed=1), sines(t, DISTURBANCE, seed=2, amplitudes=0.5 * np.ones(8))
    e = ft - 0.3 * fd  # the error holds both sets
    u = sines(t, TARGET, seed=1, system=pilot_tf(), tau=0.3) - 0.3 * sines(
        t, DISTURBANCE, seed=2, amplitudes=0.5 * np.ones(8), system=pilot_tf(), tau=0.3
    )
    df = describing_function([Record(t, e, u, (ft, fd))])
    w = np.sort(np.concatenate([TARGET, DISTURBANCE])) * BASE
    np.testing.assert_allclose(df.frequencies, w, rtol=1e-12)
    assert df.sets == tuple("target" if round(x / BASE) in TARGET else "disturbance" for x in w)
    truth = np.array([complex(pilot_tf()(1j * x)) for x in w]) * np.exp(-0.3j * w)
    np.testing.assert_allclose(df.values, truth, rtol=1e-9)


def test_remnant_variance_and_coherence_are_calibrated():
    """u = H e + white noise (open loop): |Ĥ - H|² / var averages 1; coherence drops with noise."""
    t = np.arange(4000) * DT
    e = sines(t, TARGET)
    clean = sines(t, TARGET, system=pilot_tf(), tau=0.3)
    truth = np.array([complex(pilot_tf()(1j * w)) for w in TARGET * BASE]) * np.exp(-0.3j * TARGET * BASE)
    errors, variances, coherence = [], [], {}
    rng = np.random.default_rng(12)
    for level in (0.002, 0.02):
        for _ in range(100):
            u = clean + level * rng.standard_normal(t.size)
            df = describing_function([Record(t, e, u)], [TARGET * BASE])
            if level == 0.002:
                errors.append(np.abs(df.values - truth) ** 2)
                variances.append(df.variance)
            coherence.setdefault(level, []).append(df.coherence)
    # mean squared error over mean estimated variance: 800 exponential terms, std ~0.05
    ratio = float(np.sum(errors) / np.sum(variances))
    assert 0.85 < ratio < 1.15, ratio
    c_low, c_high = (np.mean(coherence[level]) for level in (0.002, 0.02))
    assert 0.9 < c_low < 1.0 and c_high < c_low


def test_averaging_records_shrinks_the_variance():
    t = np.arange(4000) * DT
    e = sines(t, TARGET)
    clean = sines(t, TARGET, system=pilot_tf(), tau=0.3)
    rng = np.random.default_rng(5)
    records = [Record(t, e, clean + 0.01 * rng.standard_normal(t.size)) for _ in range(4)]
    one = describing_function(records[:1], [TARGET * BASE])
    four = describing_function(records, [TARGET * BASE])
    assert four.n_records == 4
    ratio = np.median(four.variance / one.variance)
    assert 0.15 < ratio < 0.4  # 1/4 in expectation


def test_common_period():
    assert common_period(TARGET * BASE) == pytest.approx(40.0, rel=1e-12)
    assert common_period([0.5, 0.75]) == pytest.approx(2 * np.pi / 0.25, rel=1e-12)
    with pytest.raises(ConfigError, match="no common period"):
        common_period([1.0, np.sqrt(2)], max_period=100.0)
    with pytest.raises(ConfigError, match="no forcing lines"):
        common_period([])


def test_non_periodic_window_is_refused():
    t = np.arange(4000) * DT
    e = sines(t, TARGET)
    with pytest.raises(ConfigError, match="non-periodic window"):
        describing_function([Record(t, e, e)], [TARGET * BASE], window_s=(0.0, 33.3))
    chirp = np.sin(0.5 * t + 0.02 * t**2)
    with pytest.raises(ConfigError, match="non-periodic window"):
        describing_function([Record(t, chirp, chirp, (chirp,))])


def test_bad_records_are_refused():
    t = np.arange(4000) * DT
    e = sines(t, TARGET)
    bad = e.copy()
    bad[17] = np.nan
    with pytest.raises(ConfigError, match=r"output must be finite.*row 17"):
        Record(t, e, bad)
    with pytest.raises(ConfigError, match="samples"):
        Record(t, e, e[:-1])
    with pytest.raises(ConfigError, match="equal steps"):
        Record(np.r_[t[:100], t[100:] + 0.005], e, e)
    with pytest.raises(ConfigError, match="no forcing lines"):
        describing_function([Record(t, e, e)])
    with pytest.raises(ConfigError, match="no forcing lines: the forcing signal is constant"):
        describing_function([Record(t, e, e, (np.ones(t.size),))])
    with pytest.raises(ConfigError, match="shorter than one common period"):
        find_window(Record(t[:100], e[:100], e[:100]), 4000)
