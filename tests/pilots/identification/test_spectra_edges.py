"""The describing function's remnant, coherence and variance in closed form, and the edges of its steps.

Records are written here from sines of whole cycles in a 4000-sample window (40 s at 100 Hz), so
that a sine of amplitude a at bin k has |X_k| = 2000·a (4000·a at the Nyquist bin) and every
other bin is zero; the remnant is put at chosen bins. The pilot of a broadband record is a
complex gain applied to the error's DFT in the test. Nothing is measured back from the code under
test.
"""

from __future__ import annotations

import numpy as np
import pytest

from pilots.errors import ConfigError
from pilots.identification import Record, describing_function
from pilots.identification.spectra import common_period, forcing_period, line_bins, signal_period

N = 4000
DT = 0.01
SAMPLES = np.arange(N)
T = SAMPLES * DT


def tone(k: float, amplitude: float = 1.0, phase: float = 0.0) -> np.ndarray:
    """A sine of ``k`` whole cycles in the 4000-sample window."""
    return amplitude * np.sin(2 * np.pi * k * SAMPLES / N + phase)


def rad_s(bins) -> list[float]:
    return [2 * np.pi * b / (N * DT) for b in bins]


def lines_record(bins, amplitudes=None, remnant=None) -> Record:
    amplitudes = np.ones(len(bins)) if amplitudes is None else amplitudes
    e = sum(tone(b, a, 0.3 * j) for j, (b, a) in enumerate(zip(bins, amplitudes, strict=True)))
    u = 0.05 * e + (0.0 if remnant is None else remnant)
    return Record(T, e, u)


def test_the_remnant_next_to_the_nyquist_bin_is_read_below_it():
    # lines at bins 1 and 1999 of 4000, one neighbour a side: bin 1's is bin 2 only (no DC),
    # bin 1999's is 1998 only (the Nyquist bin 2000 is no neighbour): a tone at Nyquist is not seen
    nyquist_tone = 0.1 * (-1.0) ** SAMPLES
    df = describing_function(
        [lines_record([1, 1999], remnant=nyquist_tone)], [rad_s([1, 1999])], neighbours=1
    )
    assert df.window.length == N
    np.testing.assert_allclose(df.remnant_power, [0.0, 0.0], rtol=0, atol=1e-12)
    # a line at 1998: its neighbour above is 1999, the last bin below Nyquist
    df = describing_function(
        [lines_record([1, 1998], remnant=tone(1999, 0.01))], [rad_s([1, 1998])], neighbours=1
    )
    assert df.remnant_power[1] == pytest.approx((2000 * 0.01) ** 2 / 2, rel=1e-9)  # mean of 1999, 1997
    assert df.remnant_power[0] == pytest.approx(0.0, abs=1e-12)


def test_coherence_and_variance_at_each_line_from_its_own_neighbours():
    # lines at 10 (amplitude 1) and 31 (0.5); remnant tones of 0.01 at 11 and 32, one neighbour a
    # side: σ²_N = (2000·0.01)²/2 = 200 at both; |U_k|² = (0.05·2000·A)² = 1e4, 2500;
    # coherence 1 - 200/|U_k|² = 0.98, 0.92; variance σ²_N/|E_k|² = 200/(2000 A)² = 5e-5, 2e-4
    record = lines_record([10, 31], [1.0, 0.5], remnant=tone(11, 0.01) + tone(32, 0.01))
    df = describing_function([record], [rad_s([10, 31])], neighbours=1)
    np.testing.assert_allclose(df.remnant_power, [200.0, 200.0], rtol=1e-9)
    np.testing.assert_allclose(df.coherence, [0.98, 0.92], rtol=1e-9)
    np.testing.assert_allclose(df.variance, [5e-5, 2e-4], rtol=1e-9)
    np.testing.assert_allclose(df.values, [0.05, 0.05], rtol=1e-9)


def test_the_remnant_is_read_at_four_neighbours_a_side_by_default():
    # a remnant tone at bin 15, the fifth free bin above the line at 10
    record = lines_record([10, 31], remnant=tone(15, 0.01))
    assert describing_function([record], [rad_s([10, 31])]).remnant_power[0] == pytest.approx(0.0, abs=1e-12)
    five = describing_function([record], [rad_s([10, 31])], neighbours=5).remnant_power[0]
    assert five == pytest.approx((2000 * 0.01) ** 2 / 10, rel=1e-9)  # one of ten neighbours


def test_lines_on_every_bin_leave_no_neighbour_for_any_line():
    t = np.arange(16) * 0.5  # 8 s: bins 1..7 below the Nyquist bin 8
    bins = range(1, 8)
    e = sum(np.sin(2 * np.pi * k * np.arange(16) / 16 + k) for k in bins)
    df = describing_function([Record(t, e, 0.05 * e)], [[2 * np.pi * k / 8.0 for k in bins]])
    assert df.remnant_power.size == 7 and np.all(np.isnan(df.remnant_power))
    assert np.all(np.isnan(df.variance)) and np.all(np.isnan(df.coherence))


@pytest.mark.parametrize("gain", ["constant", "linear in log frequency"])
def test_the_pilot_between_lines_is_interpolated_from_the_lines(gain):
    # an error with power at every bin; the pilot a complex gain g(k) on its DFT, no remnant. With g
    # constant, or linear in log k between the lines, the interpolated H is g at every neighbour
    # bin inside the lines' span, so the remnant there is zero
    rng = np.random.default_rng(8)
    lines = [5, 17, 40, 90]
    e = sum(tone(b, 1.0, b) for b in lines) + 0.05 * rng.standard_normal(N)
    k = np.arange(N // 2 + 1)
    logk = np.log(np.maximum(k, 1))
    if gain == "constant":
        g = np.full(k.size, 0.3 - 0.4j)
    else:
        g = (0.2 + 0.1 * logk) + 1j * (-0.3 + 0.05 * logk)
    g[0], g[-1] = g[0].real, g[-1].real
    u = np.fft.irfft(g * np.fft.rfft(e), N)
    df = describing_function([Record(T, e, u)], [rad_s(lines)])
    np.testing.assert_allclose(df.values, g[lines], rtol=1e-9)
    inside = slice(None) if gain == "constant" else slice(1, 3)  # the lines whose neighbours are inside
    scale = np.abs(np.fft.rfft(u)[lines]) ** 2
    assert np.all(df.remnant_power[inside] < 1e-20 * scale[inside]), df.remnant_power


def test_an_error_without_power_at_a_line_is_refused():
    with pytest.raises(
        ConfigError,
        match=r"^the error has no power at a forcing line: the describing function is undefined$",
    ):
        describing_function([Record(T, np.zeros(N), tone(3))], [rad_s([3])])


def test_given_lines_take_the_run_in_given():
    t = np.arange(2 * N) * DT  # two 40-s periods
    e = np.sin(2 * np.pi * 3 * t / 40.0) + np.sin(2 * np.pi * 7 * t / 40.0)
    record = Record(t, e, 0.05 * e)
    assert describing_function([record], [rad_s([3, 7])]).window.start == N  # one period of run-in
    assert describing_function([record], [rad_s([3, 7])], skip_periods=0).window.start == 0


def test_more_than_two_forcing_signals_are_refused():
    e = tone(3)
    with pytest.raises(ConfigError, match=r"^at most 2 forcing signals \(target, disturbance\)$"):
        describing_function([Record(T, e, e, (e, e, e))])


def test_a_period_of_float32_samples_is_found_in_double_precision():
    # 300 samples of a period of 200, stored in single precision: the repeat is exact in the
    # samples; computed in single precision its mismatch would be ~1e-7, above the 1e-8 match
    i = np.arange(200)
    one = (np.sin(2 * np.pi * i / 200) + 0.5 * np.sin(2 * np.pi * 3 * i / 200)).astype(np.float32)
    x = np.concatenate([one, one[:100]])
    assert signal_period(x) == 200


def test_the_shortest_signals_that_repeat():
    # [1, -2, 1]: lag 1 is far from a match (decorrelated), lag 2 = 2/3 of 3 samples repeats exactly
    assert signal_period(np.array([1.0, -2.0, 1.0])) == 2
    assert signal_period(np.array([1.0, -2.0, 1.5])) is None


def test_a_spike_train_decorrelates_at_once_without_anticorrelating():
    # a spike every 50 samples, mean removed: x·x shifted is slightly negative at every other lag
    # (rel just above 1, never near 2), and exact at 50
    x = np.zeros(300)
    x[::50] = 1.0
    assert signal_period(x) == 50


def test_a_tiny_spike_at_the_end_is_a_signal_not_a_constant():
    # its energy, (n-1)/n·s² ≈ 1e-298, is above 1e-300; all of it but the last sample's holds 1e-301
    x = np.zeros(1000)
    x[-1] = 1e-149
    assert signal_period(x) is None
    with pytest.raises(ConfigError, match="constant"):
        signal_period(np.full(1000, 1e-149))


def test_a_common_period_at_the_end_of_the_records_slack_is_inside_it():
    # the record's length is taken with 1e-9 of slack (rounding of t = n·dt): a period of exactly
    # the record and its slack is within it, the next float above it is not
    record = 10.0
    w = 2 * np.pi / (record * (1 + 1e-9))
    for _ in range(200):  # the ω whose period 2π/ω is the slack's end, to the last bit
        if 2 * np.pi / w == record * (1 + 1e-9):
            break
        w = np.nextafter(w, 0.0 if 2 * np.pi / w < record * (1 + 1e-9) else np.inf)
    assert 2 * np.pi / w == record * (1 + 1e-9)
    assert common_period([w], max_period=record) == pytest.approx(record, rel=2e-9)
    above = np.nextafter(w, 0.0)
    with pytest.raises(ConfigError, match="no common period"):
        common_period([above], max_period=record)


def test_a_line_of_0_02_cycles_is_refused_as_at_dc():
    # 0.02 cycles is within the tolerance of 0 whole cycles: the line is at DC, not off its bin
    from pilots.identification import Window

    window = Window(0, 1000, 0, 0.01)
    f = 2 * np.pi * 0.02 / 10.0
    for _ in range(200):
        cycles = np.float64(f) * window.length * window.dt / (2 * np.pi)
        if cycles == 0.02:
            break
        f = np.nextafter(f, np.inf if cycles < 0.02 else 0.0)
    with pytest.raises(ConfigError, match=r"^forcing lines must lie between DC and the Nyquist"):
        line_bins([f], window)


def test_a_float32_forcing_signal_has_the_period_of_its_samples():
    x = np.tile(np.sin(2 * np.pi * np.arange(100) / 100).astype(np.float32), 3)
    assert forcing_period(x) == 100


def test_the_forcing_is_the_instrument_over_several_records():
    # two records of one forcing f: e = f ± g, u = 0.05 e ± m. The remnant m cancels in Σ U F̄
    # (the instrument: Ĥ = 0.05 exactly); against the error itself (Σ U Ē / Σ |E|²) it does not
    f = tone(10) + tone(31, 1.0, 0.7)
    g = tone(10, 0.5, 1.0) + tone(31, 0.5, 2.0)
    m = tone(10, 0.1, 0.4) + tone(31, 0.1, 2.5)
    with_forcing = [Record(T, f + g, 0.05 * (f + g) + m, (f,)), Record(T, f - g, 0.05 * (f - g) - m, (f,))]
    df = describing_function(with_forcing)
    assert df.window.length == N and df.n_records == 2
    np.testing.assert_allclose(df.values, [0.05, 0.05], rtol=1e-9)
    without = [Record(r.time, r.error, r.output) for r in with_forcing]
    biased = describing_function(without, [rad_s([10, 31])]).values
    assert np.all(np.abs(biased - 0.05) > 1e-3), biased


def test_frequencies_of_any_number_type_are_counted_in_double_precision():
    # this float32 ω makes 399.980006 cycles in 10 s (within 0.02 of 400, in double precision);
    # in single precision the count rounds to 399.97998, outside
    from pilots.identification import Window

    w = np.array([251.31484985351562], dtype=np.float32)
    assert abs(float(w[0]) * 10.0 / (2 * np.pi) - 400) == pytest.approx(0.019994, abs=1e-6)
    assert line_bins(w, Window(0, 1000, 0, 0.01)).tolist() == [400]
    # integer frequencies are shown as numbers of rad/s in a refusal
    with pytest.raises(ConfigError, match=r"got \[0\.0, 1\.0\]$"):
        common_period([0, 1])


def test_a_period_with_a_weak_fast_ripple_is_the_first_matching_lag():
    # a sine of 400 samples with a tenth of one of 8: rel dips every 8 lags before it reaches 0
    # at 400, so the search must start at the first lag that matches, not before it
    i = np.arange(600)
    x = np.sin(2 * np.pi * i / 400) + 0.1 * np.sin(2 * np.pi * i / 8 + 0.3)
    assert signal_period(x) == 400
    assert signal_period(x[:599]) is None  # 2/3 of 599 is 399: the period is not looked at


def test_a_signal_of_energy_1e_300_is_constant_and_one_just_above_it_alternates():
    x = np.array([5e-151, -5e-151] * 2)  # energy 4 × 2.5e-301 = 1e-300 exactly
    assert np.sum(x * x) == 1e-300
    with pytest.raises(ConfigError, match=r"^no forcing lines: the forcing signal is constant$"):
        signal_period(x)
    assert signal_period(x * (1 + 1e-6)) == 2


def test_a_step_longer_by_exactly_a_thousandth_is_uniform_enough():
    # steps of 125 s, one of them 125.125 s: 1e-3 of a step, exactly (0.125 is a binary fraction)
    t = 125.0 * np.arange(8)
    t[4:] += 0.125
    assert Record(t, t, t).dt == 125.0
    t[4:] += 2.0**-20
    with pytest.raises(ConfigError, match="equal steps"):
        Record(t, t, t)
