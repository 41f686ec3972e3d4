r"""Describing function of a pilot at the forcing lines of a periodic (sum-of-sines) task.

A record holds the tracking error e(t) and the pilot output u(t), uniformly sampled, and
optionally the forcing signals (target, disturbance). The measurement window holds a whole
number of periods of every forcing line, so each line falls on one DFT bin and leaks into
no other. At each line k

.. math:: \hat H_k = \frac{\sum_r U_{rk}\,\overline{W_{rk}}}{\sum_r E_{rk}\,\overline{W_{rk}}}

over the records r of the same task, with the instrument W the forcing signal's DFT when
the forcing is known (else W = E, the cross-spectral estimate); for one record both are
U_k/E_k. With remnant n the pilot gives U = H E + N at every bin, so the error of
:math:`\hat H_k` is :math:`\sum_r N_{rk}\overline{W_{rk}}/\sum_r E_{rk}\overline{W_{rk}}`.
Its variance uses the remnant power :math:`\sigma_N^2` at the line estimated from the
neighbouring non-forcing bins j, where :math:`N_j = U_j - H(\omega_j) E_j` (H between the
lines interpolated from the line estimates):

.. math:: \operatorname{var}\hat H_k = \sigma_{N,k}^2 \frac{\sum_r |W_{rk}|^2}{|\sum_r E_{rk}\overline{W_{rk}}|^2}

The coherence at a line is the fraction of the output power there that the linear response
to the error explains, :math:`\gamma_k^2 = 1 - \sigma_{N,k}^2 / \overline{|U_{rk}|^2}`
(1 without remnant).

Without given frequencies the lines and the window come from the forcing signals. A signal's
period is the first lag at which it repeats (:func:`signal_period`): its mean-square difference
from itself shifted is below :data:`PERIOD_MATCH`, over compared samples that hold the signal
(a lag at which they are zero, 0/0, is not a match). A signal that does not repeat within the
record must be periodic over the whole of it (:func:`forcing_period`). A window is periodic for a
forcing signal if its DFT has lines (bins above :data:`LINE_THRESHOLD` of the largest) in at
most :data:`LINE_SHARE` of its bins and at most :data:`LEAKAGE_LIMIT` of the power off them
(:func:`leakage`): a broadband window (noise, or a sum of sines cut off its period, whose
leakage fills every bin) has no lines and all of its power off them; it is never leak-free.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from ..errors import ConfigError

CYCLE_TOLERANCE = 0.02
"""A forcing line fits the window if it makes a whole number of cycles in it within this."""
LINE_THRESHOLD = 1e-3
"""A bin of a forcing signal's DFT is a forcing line if its amplitude exceeds this times the largest."""
LEAKAGE_LIMIT = 1e-6
"""A forcing signal is periodic over a window if at most this fraction of its power leaks off its lines."""
LINE_SHARE = 0.5
"""At most this share of a window's bins (DC excluded) are lines: a DFT above the line threshold in
more is broadband (noise, or a signal cut off its period, whose leakage spreads over every bin)."""
PERIOD_MATCH = 1e-8
"""Relative mean-square difference below which a signal repeats after a lag (its period)."""
COMPARED_ENERGY = 1e-4
"""A lag is compared only if the samples compared hold more than this fraction of the signal's
energy: a signal that is zero there would match itself (0/0), and below it the FFT's round-off in
the correlation (~1e-16 of the energy) is no longer small beside :data:`PERIOD_MATCH` of theirs."""
SET_NAMES = ("target", "disturbance")
"""Names of the first and second forcing set."""


@dataclass(frozen=True)
class Record:
    """One tracking record, uniformly sampled: time, error, pilot output, forcing signals.

    Attributes
    ----------
    time : ndarray
        Sample times in s, uniformly spaced.
    error : ndarray
        The pilot's input e (the tracking error).
    output : ndarray
        The pilot's output u.
    forcing : tuple of ndarray
        The forcing signals (target, then disturbance), if known; used to find the lines
        (without given frequencies) and as the instrument of the estimate.
    name : str
        Name used in messages (a file name).
    labels : tuple of str
        Names of time, error, output and the forcing signals in messages (column names).
    dt : float
        Sample time in s (derived from ``time``).
    """

    time: np.ndarray
    error: np.ndarray
    output: np.ndarray
    forcing: tuple[np.ndarray, ...] = ()
    name: str = "record"
    labels: tuple[str, ...] = ("time", "error", "output", "forcing", "disturbance")
    dt: float = field(init=False)

    def __post_init__(self) -> None:
        arrays = [self.time, self.error, self.output, *self.forcing]
        labels = list(self.labels) + [f"forcing {i}" for i in range(len(arrays))]
        converted = []
        for label, values in zip(labels, arrays, strict=False):
            a = np.asarray(values, dtype=float)
            if a.ndim != 1:
                raise ConfigError(f"{self.name}: {label} must be one column of numbers, got shape {a.shape}")
            bad = np.flatnonzero(~np.isfinite(a))
            if bad.size:
                raise ConfigError(
                    f"{self.name}: {label} must be finite numbers; {bad.size} are NaN or infinite "
                    f"(first at row {bad[0]})"
                )
            converted.append(a)
        n = converted[0].size
        for label, a in zip(labels, converted, strict=False):
            if a.size != n:
                raise ConfigError(f"{self.name}: {label} has {a.size} samples, time has {n}")
        if n < 8:
            raise ConfigError(f"{self.name}: a record needs at least 8 samples, got {n}")
        object.__setattr__(self, "time", converted[0])
        object.__setattr__(self, "error", converted[1])
        object.__setattr__(self, "output", converted[2])
        object.__setattr__(self, "forcing", tuple(converted[3:]))
        object.__setattr__(self, "dt", _sample_time(converted[0], self.name, labels[0]))


def _sample_time(t: np.ndarray, name: str, label: str) -> float:
    steps = np.diff(t)
    dt = float(np.median(steps))
    if not dt > 0 or np.max(np.abs(steps - dt)) > 1e-3 * dt:
        raise ConfigError(
            f"{name}: {label} must rise in equal steps (uniform sampling); steps range from "
            f"{steps.min():.6g} to {steps.max():.6g} s"
        )
    return dt


@dataclass(frozen=True)
class Window:
    """The samples used: ``length`` samples from ``start``, a whole number of common periods.

    Attributes
    ----------
    start : int
        First sample.
    length : int
        Number of samples.
    period : int
        Samples in one common period of the forcing lines (0 if the window was given).
    dt : float
        Sample time in s.
    t0 : float
        Time of the record's first sample, s.
    """

    start: int
    length: int
    period: int
    dt: float
    t0: float = 0.0

    @property
    def start_s(self) -> float:
        """Time of the window's first sample, s."""
        return self.t0 + self.start * self.dt

    @property
    def end_s(self) -> float:
        """Time just after the window's last sample, s (start + length·dt)."""
        return self.t0 + (self.start + self.length) * self.dt

    @property
    def n_periods(self) -> int:
        """Whole common periods in the window (0 if the window was given)."""
        return self.length // self.period if self.period else 0

    @property
    def slice(self) -> slice:
        """The window's samples."""
        return slice(self.start, self.start + self.length)


def common_period(frequencies: Sequence[float] | np.ndarray, max_period: float = math.inf) -> float:
    """The longest period in which every frequency makes a whole number of cycles.

    Parameters
    ----------
    frequencies : sequence of float
        Forcing frequencies in rad/s (> 0).
    max_period : float
        Longest period to consider, s (the record's length).

    Returns
    -------
    float
        T0 in s: each ω_k·T0/2π is an integer within :data:`CYCLE_TOLERANCE`.

    Raises
    ------
    ConfigError
        No frequencies, one not a finite number > 0, or no common period up to ``max_period``.

    Examples
    --------
    >>> round(common_period([0.2 * 3.14159265, 0.3 * 3.14159265]), 6)
    20.0
    """
    w = np.sort(np.asarray(frequencies, dtype=float))
    if w.size == 0:
        raise ConfigError("no forcing lines: give at least one forcing frequency (rad/s)")
    if not np.all(np.isfinite(w)) or w[0] <= 0:
        raise ConfigError(f"forcing frequencies must be finite numbers > 0 rad/s, got {w.tolist()}")
    m0 = 1
    while 2 * np.pi * m0 / w[0] <= max_period * (1 + 1e-9):
        w0 = w[0] / m0
        harmonics = np.round(w / w0)
        if np.all(np.abs(w / w0 - harmonics) < CYCLE_TOLERANCE):
            w0 = float(np.dot(harmonics, w) / np.dot(harmonics, harmonics))  # least squares
            return 2 * np.pi / w0
        m0 += 1
    raise ConfigError(
        f"forcing frequencies {', '.join(f'{x:g}' for x in w)} rad/s have no common period "
        f"within the record ({max_period:g} s): the record holds no whole number of periods of every line"
    )


def signal_period(signal: np.ndarray) -> int | None:
    """The period (in samples) of a signal that repeats within the record, or None.

    The smallest lag L (past the signal's first decorrelation, at most 2/3 of the record)
    at which the signal repeats: its mean-square difference from itself shifted by L is
    below :data:`PERIOD_MATCH` of its mean square, over samples that hold more than
    :data:`COMPARED_ENERGY` of the signal's energy (a lag at which the compared samples are
    zero, 0/0, is no match). Of a run of matching lags, the one that matches best.

    Parameters
    ----------
    signal : ndarray
        A forcing signal, uniformly sampled.

    Raises
    ------
    ConfigError
        The signal is constant (it has no forcing lines).
    """
    x = np.asarray(signal, dtype=float)
    x = x - x.mean()
    n = x.size
    energy = np.concatenate([[0.0], np.cumsum(x * x)])
    if energy[-1] <= 1e-300:
        raise ConfigError("no forcing lines: the forcing signal is constant")
    nfft = 1 << (2 * n - 1).bit_length()
    spectrum = np.fft.rfft(x, nfft)
    corr = np.fft.irfft(spectrum * np.conj(spectrum), nfft)[:n]  # corr[L] = Σ x[i+L] x[i]
    lags = np.arange(n)
    both = energy[n - lags] + (energy[n] - energy[lags])  # Σ_{i<n-L} x[i]² + Σ_{i>=L} x[i]²
    compared = both > COMPARED_ENERGY * both[0]
    rel = np.full(n, np.nan)  # NaN: not compared, neither apart nor a match
    rel[compared] = (both[compared] - 2 * corr[compared]) / both[compared]
    limit = (2 * n) // 3
    apart = np.flatnonzero(rel[1 : limit + 1] > 0.1)
    if apart.size == 0:
        return None
    candidates = np.flatnonzero(rel[apart[0] + 1 : limit + 1] < PERIOD_MATCH) + apart[0] + 1
    if candidates.size == 0:
        return None
    first = int(candidates[0])
    run = first  # the best lag in the run of matching lags (interpolation noise)
    while run + 1 <= limit and rel[run + 1] < rel[run]:
        run += 1
    return run


def leakage(spectrum: np.ndarray) -> tuple[np.ndarray, float]:
    """Line bins of a forcing spectrum and the fraction of its power that is off them.

    Parameters
    ----------
    spectrum : ndarray
        ``rfft`` of a forcing signal over a window.

    Returns
    -------
    bins : ndarray of int
        Bins (DC excluded) whose amplitude exceeds :data:`LINE_THRESHOLD` of the largest; none
        if they are more than :data:`LINE_SHARE` of the bins (a broadband spectrum has no lines).
    fraction : float
        Power outside those bins (DC excluded) over the total: 1 for a broadband spectrum,
        0 for one with no power but at DC.
    """
    amp = np.abs(spectrum[1:])
    if amp.size == 0 or amp.max() <= 0:
        return np.zeros(0, dtype=int), 0.0
    on = amp > LINE_THRESHOLD * amp.max()
    if np.count_nonzero(on) > LINE_SHARE * amp.size:
        return np.zeros(0, dtype=int), 1.0
    power = amp**2
    return np.flatnonzero(on) + 1, float(power[~on].sum() / power.sum())


def forcing_period(signal: np.ndarray) -> int:
    """Samples per period of a forcing signal: found by repetition, else the whole record.

    A record shorter than two periods is taken as one period (its last sample may close
    the period, as pitl's logs end at t = duration); it must then be periodic over it.

    Parameters
    ----------
    signal : ndarray
        The forcing signal.

    Raises
    ------
    ConfigError
        The signal is constant, or neither repeats nor is periodic over the record.
    """
    found = signal_period(signal)
    if found is not None:
        return found
    x = np.asarray(signal, dtype=float)
    for n in (x.size, x.size - 1):
        if leakage(np.fft.rfft(x[:n]))[1] <= LEAKAGE_LIMIT:
            return n
    raise ConfigError(
        "non-periodic window: the forcing signal neither repeats within the record nor is periodic "
        "over it; give --window T0:T1 or --frequencies"
    )


def find_window(
    record: Record, period: int, skip_periods: int | None = None, window_s: tuple[float, float] | None = None
) -> Window:
    """The measurement window: whole periods after the run-in, or the given times.

    Parameters
    ----------
    record : Record
        The record (its length and sample time).
    period : int
        Samples per common period of the forcing lines.
    skip_periods : int, optional
        Periods dropped at the start as run-in (default: 1 if the record holds at least
        two periods, else 0).
    window_s : (float, float), optional
        Start and end time (s, on the record's time axis) instead; its length is checked
        against the lines by :func:`line_bins`.

    Raises
    ------
    ConfigError
        The record is shorter than one period, ``skip_periods`` leaves no period, or the
        window is outside the record.
    """
    n, dt, t0 = record.time.size, record.dt, float(record.time[0])
    if window_s is not None:
        lo, hi = window_s
        finite = math.isfinite(lo) and math.isfinite(hi)  # round() of inf or NaN raises: check first
        start, end = (round((lo - t0) / dt), round((hi - t0) / dt)) if finite else (0, 0)
        if not (0 <= start < end <= n):
            raise ConfigError(
                f"--window must lie inside the record ({t0:g} .. {t0 + (n - 1) * dt:g} s) with "
                f"start < end, got {lo:g}:{hi:g}"
            )
        return Window(start, end - start, 0, dt, t0)
    whole = n // period if period > 0 else 0
    if whole < 1:
        raise ConfigError(
            f"{record.name}: the record ({n * dt:g} s) is shorter than one common period of the "
            f"forcing lines ({period * dt:g} s)"
        )
    skip = (1 if whole >= 2 else 0) if skip_periods is None else skip_periods
    if not 0 <= skip < whole:
        raise ConfigError(
            f"--skip-periods must be in 0..{whole - 1} (the record holds {whole} periods), got {skip}"
        )
    return Window(skip * period, (whole - skip) * period, period, dt, t0)


def line_bins(frequencies: np.ndarray, window: Window) -> np.ndarray:
    """DFT bins of the forcing frequencies in ``window``; each must be a whole number of cycles.

    Parameters
    ----------
    frequencies : ndarray
        Forcing frequencies in rad/s.
    window : Window
        The measurement window.

    Raises
    ------
    ConfigError
        A line does not make a whole number of cycles in the window (non-periodic window),
        or lies at DC or above the Nyquist frequency.
    """
    cycles = np.asarray(frequencies, dtype=float) * window.length * window.dt / (2 * np.pi)
    bins = np.round(cycles).astype(int)
    off = np.abs(cycles - bins)
    if np.any(off > CYCLE_TOLERANCE):
        k = int(np.argmax(off))
        raise ConfigError(
            f"non-periodic window: the forcing line at {frequencies[k]:g} rad/s makes {cycles[k]:.4f} "
            f"cycles in the window {window.start_s:g}..{window.end_s:g} s, not a whole number "
            f"(within {CYCLE_TOLERANCE}); choose --window of a whole number of periods"
        )
    if np.any(bins < 1) or np.any(2 * bins >= window.length):
        raise ConfigError(
            f"forcing lines must lie between DC and the Nyquist frequency {np.pi / window.dt:g} rad/s "
            f"and make at least one cycle in the window, got {np.asarray(frequencies, dtype=float).tolist()}"
        )
    return bins


@dataclass(frozen=True)
class DescribingFunction:
    """The pilot's describing function at the forcing lines, with its variance and coherence.

    Attributes
    ----------
    frequencies : ndarray
        Forcing lines in rad/s, ascending.
    values : ndarray of complex
        H(jω_k) = U/E at the lines.
    variance : ndarray
        E|Ĥ_k − H_k|² (complex variance) from the remnant at neighbouring bins.
    coherence : ndarray
        Fraction of the output power at each line explained by the linear response (0..1).
    sets : tuple of str
        Forcing set of each line (``target`` or ``disturbance``).
    window : Window
        The measurement window.
    n_records : int
        Records averaged.
    remnant_power : ndarray
        Remnant power |N|² per record at each line (from the neighbouring bins).
    """

    frequencies: np.ndarray
    values: np.ndarray
    variance: np.ndarray
    coherence: np.ndarray
    sets: tuple[str, ...]
    window: Window
    n_records: int
    remnant_power: np.ndarray

    @property
    def stderr(self) -> np.ndarray:
        """Standard deviation of Ĥ_k (complex), sqrt of :attr:`variance`."""
        return np.sqrt(self.variance)


def describing_function(
    records: Sequence[Record],
    frequencies: Sequence[Sequence[float] | np.ndarray] | None = None,
    *,
    skip_periods: int | None = None,
    window_s: tuple[float, float] | None = None,
    neighbours: int = 4,
) -> DescribingFunction:
    """Estimate H = U/E at the forcing lines of one or several records of the same task.

    Parameters
    ----------
    records : sequence of Record
        Records of the same task (same sample time; the window is the same in each).
    frequencies : sequence of sequence of float, optional
        The forcing lines in rad/s, one sequence per forcing set (target, disturbance).
        Default: found from each record's forcing signals (their DFT lines).
    skip_periods : int, optional
        Periods dropped as run-in (see :func:`find_window`).
    window_s : (float, float), optional
        Window start and end in s instead of the automatic one.
    neighbours : int
        Non-forcing bins used on each side of a line to estimate the remnant (≥ 1).

    Returns
    -------
    DescribingFunction

    Raises
    ------
    ConfigError
        No records or forcing lines, records with different sample times or too short,
        a non-periodic window, or lines of two sets on the same bin.
    """
    if not records:
        raise ConfigError("no records to identify")
    if not isinstance(neighbours, int) or neighbours < 1:
        raise ConfigError(f"neighbours must be an integer >= 1, got {neighbours!r}")
    first = records[0]
    for rec in records[1:]:
        if abs(rec.dt - first.dt) > 1e-6 * first.dt:
            raise ConfigError(
                f"records of one task must share the sample time: {first.name} has {first.dt:g} s, "
                f"{rec.name} {rec.dt:g} s"
            )
    window, set_bins = _window_and_lines(first, frequencies, skip_periods, window_s)
    for rec in records:
        if rec.time.size < window.start + window.length:
            raise ConfigError(
                f"{rec.name}: the record ends at {rec.time[-1]:g} s, before the window's end {window.end_s:g} s"
            )
        if frequencies is None and len(rec.forcing) < len(set_bins):
            raise ConfigError(f"{rec.name}: the record has no forcing signal {len(rec.forcing) + 1}")
    bins = np.concatenate(set_bins)
    sets = np.concatenate([np.full(b.size, i) for i, b in enumerate(set_bins)])
    if np.unique(bins).size != bins.size:
        raise ConfigError("two forcing lines fall on the same DFT bin of the window (sets must interleave)")
    order = np.argsort(bins)
    bins, sets = bins[order], sets[order]
    return _estimate(records, window, bins, sets, neighbours, use_forcing=len(first.forcing) > 0)


def _window_and_lines(
    record: Record,
    frequencies: Sequence[Sequence[float] | np.ndarray] | None,
    skip_periods: int | None,
    window_s: tuple[float, float] | None,
) -> tuple[Window, list[np.ndarray]]:
    n, dt = record.time.size, record.dt
    if frequencies is not None:
        groups = [np.asarray(f, dtype=float).ravel() for f in frequencies]
        if len(groups) > len(SET_NAMES):
            raise ConfigError(
                f"at most {len(SET_NAMES)} forcing sets (target, disturbance), got {len(groups)}"
            )
        if any(g.size == 0 for g in groups) or not groups:
            raise ConfigError("no forcing lines: every forcing set needs at least one frequency")
        every = np.concatenate(groups)
        period = 0
        if window_s is None:
            t0 = common_period(every, max_period=n * dt)
            period = round(t0 / dt)
        window = find_window(record, period, skip_periods, window_s)
        return window, [line_bins(g, window) for g in groups]
    if not record.forcing:
        raise ConfigError("no forcing lines: give the forcing frequencies or a forcing signal")
    if len(record.forcing) > len(SET_NAMES):
        raise ConfigError(f"at most {len(SET_NAMES)} forcing signals (target, disturbance)")
    period = 0
    if window_s is None:
        period = math.lcm(*(forcing_period(f) for f in record.forcing))
    window = find_window(record, period, skip_periods, window_s)
    set_bins = []
    for label, f in zip(record.labels[3:], record.forcing, strict=False):
        found, leak = leakage(np.fft.rfft(f[window.slice]))
        if leak > LEAKAGE_LIMIT:
            raise ConfigError(
                f"non-periodic window: {leak:.2g} of the power of {label} is off its lines in the "
                f"window {window.start_s:g}..{window.end_s:g} s; choose --window of a whole number of periods"
            )
        if found.size == 0:
            raise ConfigError(f"no forcing lines: {label} is constant in the window")
        set_bins.append(found)
    return window, set_bins


def _neighbour_bins(line: int, forcing: set[int], count: int, nyquist: int) -> list[int]:
    out: list[int] = []
    for step in (1, -1):
        j, found = line + step, 0
        while 1 <= j < nyquist and found < count:
            if j not in forcing:
                out.append(j)
                found += 1
            j += step
    return out


def _estimate(
    records: Sequence[Record],
    window: Window,
    bins: np.ndarray,
    sets: np.ndarray,
    neighbours: int,
    use_forcing: bool,
) -> DescribingFunction:
    part = window.slice
    E = np.array([np.fft.rfft(r.error[part]) for r in records])
    U = np.array([np.fft.rfft(r.output[part]) for r in records])
    if use_forcing:
        forcing = [[np.fft.rfft(f[part]) for f in r.forcing] for r in records]
        W = np.array(
            [[forcing[i][s][b] for b, s in zip(bins, sets, strict=True)] for i in range(len(records))]
        )
    else:
        W = E[:, bins]
    num = np.sum(U[:, bins] * np.conj(W), axis=0)
    den = np.sum(E[:, bins] * np.conj(W), axis=0)
    if np.any(den == 0):
        raise ConfigError("the error has no power at a forcing line: the describing function is undefined")
    H = num / den
    nyquist = (window.length + 1) // 2
    forcing_bins = set(bins.tolist())
    log_bins = np.log(bins)
    remnant = np.empty(bins.size)
    for k, b in enumerate(bins):
        near = np.array(_neighbour_bins(int(b), forcing_bins, neighbours, nyquist))
        if near.size == 0:
            remnant[k] = np.nan
            continue
        h = np.interp(np.log(near), log_bins, H.real) + 1j * np.interp(np.log(near), log_bins, H.imag)
        remnant[k] = float(np.mean(np.abs(U[:, near] - h * E[:, near]) ** 2))
    variance = remnant * np.sum(np.abs(W) ** 2, axis=0) / np.abs(den) ** 2
    output_power = np.mean(np.abs(U[:, bins]) ** 2, axis=0)
    coherence = np.clip(1 - remnant / output_power, 0.0, 1.0)
    return DescribingFunction(
        frequencies=2 * np.pi * bins / (window.length * window.dt),
        values=H,
        variance=variance,
        coherence=coherence,
        sets=tuple(SET_NAMES[s] for s in sets),
        window=window,
        n_records=len(records),
        remnant_power=remnant,
    )
