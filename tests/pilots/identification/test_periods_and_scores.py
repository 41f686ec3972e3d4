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
from pilots.identification import PilotModel, describing_function, predict, vaf
from pilots.identification.fitting import identify
from pilots.identification.spectra import (
    Record,
    Window,
    _neighbour_bins,
    common_period,
    find_window,
    forcing_period,
    leakage,
    line_bins,
    signal_period,
)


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


T = np.arange(100) * 0.01  # 100 samples, 1 s


def test_a_record_converts_its_columns_and_derives_its_sample_time():
    r = Record(list(T), [0] * 100, range(100), forcing=(np.ones(100, dtype=np.float32),))
    assert r.dt == pytest.approx(0.01, rel=1e-12)
    assert all(a.dtype == np.float64 for a in (r.time, r.error, r.output, *r.forcing))
    assert r.output.tolist() == [float(k) for k in range(100)] and len(r.forcing) == 1
    assert Record(T[:8], T[:8], T[:8]).time.size == 8  # 8 samples: the fewest


@pytest.mark.parametrize(
    "arrays, shown",
    [
        ((T, T.reshape(10, 10), T), r"^run\.csv: e must be one column of numbers, got shape \(10, 10\)$"),
        (
            (T, T, np.where(T > 0.5, np.nan, T)),
            r"^run\.csv: u must be finite numbers; 49 are NaN or infinite \(first at row 51\)$",
        ),
        ((T, T, T, T[:-1]), r"^run\.csv: target has 99 samples, time has 100$"),
        ((T, T, T, T, T[:5]), r"^run\.csv: dist has 5 samples, time has 100$"),
        ((T[:7], T[:7], T[:7]), r"^run\.csv: a record needs at least 8 samples, got 7$"),
    ],
)
def test_a_bad_record_is_refused_naming_the_file_and_the_column(arrays, shown):
    time, error, output, *forcing = arrays
    with pytest.raises(ConfigError, match=shown):
        Record(time, error, output, tuple(forcing), name="run.csv", labels=("t", "e", "u", "target", "dist"))


def test_time_must_rise_in_equal_steps_to_a_thousandth_of_a_step():
    t = T.copy()
    t[50:] += 0.01 * 1e-3 * 0.99  # one step 0.1 % longer, less a little: uniform enough
    assert Record(t, T, T).dt == pytest.approx(0.01, rel=1e-12)
    t = T.copy()
    t[50:] += 0.01 * 1e-3 * 1.01
    with pytest.raises(
        ConfigError,
        match=r"^record: time must rise in equal steps \(uniform sampling\); steps range from 0\.01 to 0\.0100101 s$",
    ):
        Record(t, T, T)
    with pytest.raises(ConfigError, match="equal steps"):
        Record(T[::-1], T, T)  # falling


def test_the_window_is_whole_periods_after_one_of_run_in():
    r = Record(np.arange(1000) * 0.01 + 5.0, np.zeros(1000), np.zeros(1000))
    w = find_window(r, 300)  # 3 whole periods: the first is run-in
    assert (w.start, w.length, w.period, w.n_periods) == (300, 600, 300, 2)
    assert (w.start_s, w.end_s) == (pytest.approx(8.0), pytest.approx(14.0))
    assert find_window(r, 600).start == 0  # one whole period: no run-in
    assert find_window(r, 300, skip_periods=2).length == 300
    with pytest.raises(
        ConfigError, match=r"^--skip-periods must be in 0\.\.2 \(the record holds 3 periods\), got 3$"
    ):
        find_window(r, 300, skip_periods=3)
    with pytest.raises(
        ConfigError,
        match=r"^record: the record \(10 s\) is shorter than one common period of the forcing lines \(10\.01 s\)$",
    ):
        find_window(r, 1001)
    given = find_window(r, 300, window_s=(6.0, 9.0))
    assert (given.start, given.length, given.period) == (100, 300, 0)
    assert find_window(r, 300, window_s=(5.0, 15.0)).length == 1000  # the whole record, to its end
    for bad in [(4.99, 9.0), (6.0, 15.01), (9.0, 6.0), (6.0, 6.0), (6.0, math.inf), (math.nan, 9.0)]:
        with pytest.raises(
            ConfigError, match=r"^--window must lie inside the record \(5 \.\. 14\.99 s\) with start < end"
        ):
            find_window(r, 300, window_s=bad)


def test_line_bins_are_whole_cycles_in_the_window():
    w = Window(0, 1000, 0, 0.01)  # 10 s

    def rad_s(cycles):
        return 2 * np.pi * np.asarray(cycles, dtype=float) / 10.0

    assert line_bins(rad_s([1, 3, 499]), w).tolist() == [1, 3, 499]
    assert line_bins(rad_s([2.0199, 2.9801]), w).tolist() == [2, 3]  # within 0.02 cycle of whole
    with pytest.raises(
        ConfigError,
        match=r"^non-periodic window: the forcing line at 1\.26927 rad/s makes 2\.0201 cycles in the window "
        r"0\.\.10 s, not a whole number \(within 0\.02\); choose --window of a whole number of periods$",
    ):
        line_bins(rad_s([1, 2.0201]), w)
    for cycles in ([0.0], [1.0, 500.0]):  # DC; the Nyquist bin (500 of 1000 samples)
        with pytest.raises(
            ConfigError,
            match=r"^forcing lines must lie between DC and the Nyquist frequency 314\.159 rad/s and make at "
            r"least one cycle in the window, got \[",
        ) as caught:
            line_bins(rad_s(cycles), w)
        assert "np.float64" not in str(caught.value)


def test_identify_a_gain_and_delay_pilot_from_its_record():
    # u(t) = 0.05 e(t - 0.2) for e a sum of sines of whole cycles in 40 s, written in closed form
    t = np.arange(0.0, 80.0, 0.01)
    w = 2 * np.pi / 40.0 * np.array([2, 5, 9, 15, 26])
    phases = np.linspace(0.3, 2.9, w.size)

    def e_at(time):
        return np.sin(w[:, None] * time[None, :] + phases[:, None]).sum(axis=0)

    record = Record(t, e_at(t), 0.05 * e_at(t - 0.2), (e_at(t),))
    df = describing_function([record])
    result, score = identify([record], df, PilotModel.parse("P-TD"))
    assert result.params["Kp"] == pytest.approx(0.05, rel=1e-6)
    assert result.params["tau"] == pytest.approx(0.2, abs=1e-6)
    # the window starts after one period of run-in, long after the 0.2 s the prediction starts from rest
    assert score == pytest.approx(100.0, abs=1e-6)
    np.testing.assert_allclose(result.response(w), 0.05 * np.exp(-1j * w * 0.2), rtol=1e-6)


def test_the_remnant_is_read_at_the_nearest_bins_that_carry_no_line():
    # count free bins on each side of a line, skipping forcing bins, within 1 .. below Nyquist
    assert _neighbour_bins(10, {10, 11, 13}, 2, 20) == [12, 14, 9, 8]
    assert _neighbour_bins(2, {2}, 3, 20) == [3, 4, 5, 1]  # bin 0 (DC) is not a neighbour
    assert _neighbour_bins(18, {18}, 3, 20) == [19, 17, 16, 15]  # nor the Nyquist bin 20
    assert _neighbour_bins(5, set(range(1, 20)), 4, 20) == []


def forced_record(name="r", dt=0.01, n=8000):
    t = np.arange(n) * dt
    e = np.sin(2 * np.pi / 40.0 * 3 * t) + np.sin(2 * np.pi / 40.0 * 7 * t)
    return Record(t, e, 0.05 * e, (e,), name=name)


@pytest.mark.parametrize(
    "call, shown",
    [
        (lambda: describing_function([]), r"^no records to identify$"),
        (
            lambda: describing_function([forced_record()], neighbours=0),
            r"^neighbours must be an integer >= 1, got 0$",
        ),
        (
            lambda: describing_function([forced_record()], neighbours=2.0),
            r"^neighbours must be an integer >= 1, got 2\.0$",
        ),
        (
            lambda: describing_function([forced_record("a"), forced_record("b", dt=0.01 * (1 + 2e-6))]),
            r"^records of one task must share the sample time: a has 0\.01 s, b 0\.01 s$",
        ),
        (
            lambda: describing_function([forced_record("a"), forced_record("b", n=6000)]),
            r"^b: the record ends at 59\.99 s, before the window's end 80 s$",
        ),
        (
            lambda: describing_function([forced_record("a"), Record(*(forced_record().time,) * 3, name="c")]),
            r"^c: the record has no forcing signal 1$",
        ),
        (
            lambda: describing_function([forced_record()], [[2 * np.pi / 40 * 3], [2 * np.pi / 40 * 3]]),
            r"^two forcing lines fall on the same DFT bin of the window \(sets must interleave\)$",
        ),
    ],
)
def test_describing_function_refusals(call, shown):
    with pytest.raises(ConfigError, match=shown):
        call()


def test_records_whose_sample_times_differ_by_a_millionth_are_one_task():
    df = describing_function([forced_record("a"), forced_record("b", dt=0.01 * (1 + 0.9e-6))])
    assert df.n_records == 2 and df.values == pytest.approx(np.full(2, 0.05), rel=1e-6)


def test_a_first_order_pilot_predicts_its_ramp_response_exactly():
    # K/(T s + 1) driven by e = a t from rest: y = K a (t - T + T e^{-t/T}); then delayed by τ.
    # The first-order hold is exact for an input linear between samples.
    t = np.arange(0.0, 4.0, 0.01)
    kp, t1, tau, a = 2.0, 0.3, 0.25, 1.5
    u = predict(PilotModel.parse("P-1O-TD"), {"Kp": kp, "T1": t1, "tau": tau}, t, a * t)
    s = np.clip(t - tau, 0.0, None)
    want = np.where(t >= tau, kp * a * (s - t1 + t1 * np.exp(-s / t1)), 0.0)
    np.testing.assert_allclose(u, want, rtol=0, atol=1e-9)


def test_identify_uses_the_starts_it_is_given():
    record = forced_record()
    df = describing_function([record])
    result, _ = identify([record], df, PilotModel.parse("P-TD"), n_starts=1)
    assert result.n_starts == 1
    assert result.params["Kp"] == pytest.approx(0.05, rel=1e-6)


def test_lines_of_a_small_spectrum_and_integer_frequencies_in_messages():
    bins, fraction = leakage(np.array([0.0, 0.5, 0.0, 0.25j, 0.0]))  # amplitudes below 1 are lines too
    assert bins.tolist() == [1, 3] and fraction == 0.0
    with pytest.raises(ConfigError, match=r"got \[0\.0\]$"):
        line_bins([0], Window(0, 1000, 0, 0.01))  # an integer frequency is shown as a number of rad/s


@pytest.mark.parametrize("n, period", [(90003, 60001), (90002, 60001), (90001, 60000)])
def test_a_finely_sampled_period_between_two_lags_is_the_nearer_lag_up_to_two_thirds(n, period):
    # a sine of 60000.7 samples: lags 60000 (0.7 off) and 60001 (0.3 off) both repeat it to
    # 1e-8 of its power, and 60002 does not; the nearer, 60001, is the period when 2/3 of the
    # record reaches it (90003 and 90002 samples), else the last lag looked at, 60000
    assert signal_period(np.sin(2 * np.pi * np.arange(n) / 60000.7)) == period


def test_a_record_measures_every_column_against_time():
    with pytest.raises(ConfigError, match=r"^run\.csv: e has 99 samples, time has 100$"):
        Record(T, T[:-1], T[:-1], name="run.csv", labels=("t", "e", "u"))
    with pytest.raises(ConfigError, match="equal steps"):
        Record(np.zeros(100), T, T)  # a time that does not rise


def test_find_window_periods_of_one_and_none():
    r = Record(np.arange(1000) * 0.01 + 5.0, np.zeros(1000), np.zeros(1000))
    assert find_window(r, 1).start == 1  # 1000 one-sample periods, the first is run-in
    with pytest.raises(ConfigError, match="shorter than one common period"):
        find_window(r, 0)
    assert find_window(r, 300, window_s=(6.0, 9.0)).start_s == pytest.approx(6.0)  # on the record's time


def test_describing_function_takes_its_window_run_in_and_lines_as_given():
    r = forced_record()  # 80 s: two 40-s periods of its forcing
    assert describing_function([r]).window.start == 4000  # one period of run-in by default
    assert describing_function([r], skip_periods=0).window.start == 0
    given = describing_function([r], window_s=(20.0, 60.0)).window
    assert (given.start, given.length) == (2000, 4000)
    assert describing_function([r], neighbours=1).n_records == 1  # one neighbour is enough
    lines = [[2 * np.pi / 40.0 * 3, 2 * np.pi / 40.0 * 7]]
    assert describing_function([r], lines).frequencies.tolist() == pytest.approx(lines[0])


@pytest.mark.parametrize(
    "frequencies, window_s, shown",
    [
        ([[0.1], [0.2], [0.3]], None, r"^at most 2 forcing sets \(target, disturbance\), got 3$"),
        (
            [[2 * np.pi / 40.0 * 3], []],
            None,
            r"^no forcing lines: every forcing set needs at least one frequency$",
        ),
        (
            [[1.0, math.sqrt(2)]],
            None,
            r"^forcing frequencies 1, 1\.41421 rad/s have no common period within the record \(80 s\)",
        ),
    ],
)
def test_given_lines_that_cannot_be_measured_are_refused(frequencies, window_s, shown):
    with pytest.raises(ConfigError, match=shown):
        describing_function([forced_record()], frequencies, window_s=window_s)


def test_forcing_signals_that_cannot_be_measured_are_refused():
    t = forced_record().time
    with pytest.raises(
        ConfigError, match=r"^no forcing lines: give the forcing frequencies or a forcing signal$"
    ):
        describing_function([Record(t, t, t)])
    flat = np.where(t < 40.0, 0.0, np.sin(t))  # constant over the first 40 s
    with pytest.raises(ConfigError, match=r"^no forcing lines: forcing is constant in the window$"):
        describing_function([Record(t, flat + 1.0, flat, (flat,))], window_s=(0.0, 40.0))
    with pytest.raises(
        ConfigError,
        match=r"^non-periodic window: 0\.\d+ of the power of forcing is off its lines in the window 0\.\.33\.3 s; "
        r"choose --window of a whole number of periods$",
    ):
        describing_function([forced_record()], window_s=(0.0, 33.3))


@pytest.mark.parametrize("sigma, low, high", [(0.0, 1.0, 1.0), (0.3, 0.9, 0.99), (5.0, 0.0, 0.0)])
def test_coherence_falls_from_one_to_zero_as_the_remnant_grows(sigma, low, high):
    # lines of 0.05 × unit sines over a 4000-sample window: |U_k|² = (0.05 × 4000/2)² = 1e4;
    # white remnant of variance σ² has E|N_k|² = 4000 σ² in every bin (estimated from 8 bins):
    # coherence 1 - 4000 σ²/1e4 = 0.964 at σ = 0.3, and below 0 (shown as 0) at σ = 5
    r = forced_record()
    noisy = Record(
        r.time, r.error, r.output + sigma * np.random.default_rng(3).standard_normal(r.time.size), r.forcing
    )
    df = describing_function([noisy])
    assert np.all((low <= df.coherence) & (df.coherence <= high)), df.coherence
    expected = 4000 * sigma**2
    if sigma:
        assert np.all((expected / 2 < df.remnant_power) & (df.remnant_power < 2 * expected)), df.remnant_power
    else:
        assert np.all(df.remnant_power < 1e-20)


@pytest.mark.parametrize(
    "text, options, shown",
    [
        # the kinds of docs/pilots.md, in its order
        (
            "PID",
            {},
            "--model must be a pilot kind, optionally with +nms (P-TD, PD-TD, PD-1O-TD, P-1O-TD, "
            "PD-2O-TD, crossover, precision), got 'PID'",
        ),
        ("P-TD", {"free": ["wnm"]}, "model P-TD has no parameter 'wnm'; parameters: Kp, tau"),
        (
            "P-TD",
            {"fixed": {"element": "gain"}},
            "model P-TD has no parameter 'element'; parameters: Kp, tau",
        ),
        (
            "crossover",
            {},
            "model crossover needs its element fixed: --fix element=gain|rate|acceleration|short_period",
        ),
    ],
)
def test_a_model_that_cannot_be_fitted_is_refused_in_its_words(text, options, shown):
    with pytest.raises(ConfigError) as caught:
        PilotModel.parse(text, **options)
    assert str(caught.value) == shown


def test_a_crossover_model_with_its_element_fixed_fits_gain_and_delay():
    model = PilotModel.parse("crossover", fixed={"element": "rate"})
    assert model.free == ("Kp", "tau") and model.fixed["element"] == "rate"
