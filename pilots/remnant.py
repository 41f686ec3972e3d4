"""Pilot remnant: seeded white noise through a first-order filter ``1/(Tn s + 1)``.

A human operator's output holds, besides the part linear in the error, a remnant: noise
roughly as large as a tenth of the output's power, with most of its power below a few
rad/s. pitl models it as white noise shaped by ``1/(Tn s + 1)``, sampled at the pilot's
rate. The sampled output of that continuous filter is exactly the AR(1) recursion

.. math:: n_{i+1} = a\\, n_i + \\sigma \\sqrt{1 - a^2}\\, w_i, \\qquad a = e^{-\\Delta t / T_n},

with ``w_i`` independent standard normal numbers (the exact discretisation of the
Ornstein-Uhlenbeck process). Started from its stationary distribution
(``n_0 = σ w_0``), the sequence is stationary from the first sample: RMS ``σ``,
autocorrelation ``σ² a^|k|`` and spectrum ``σ² (1 - a²) / |1 - a e^{-jωΔt}|²``, which is
``∝ 1/(1 + (ω Tn)²)`` well below the Nyquist frequency.

The numbers come from numpy's PCG64 generator seeded with the scenario's ``seed``: the
same seed gives the same bits.
"""

from __future__ import annotations

import math
import numbers

import numpy as np

from pilots._checks import check_nonnegative, check_positive
from pilots.errors import ConfigError, ConfigTypeError


def remnant_pole(dt: float, Tn: float) -> float:
    """The AR(1) coefficient ``a = exp(-dt/Tn)`` of the sampled filter.

    Parameters
    ----------
    dt : float
        Sample time, s.
    Tn : float
        Time constant of ``1/(Tn s + 1)``, s.
    """
    return math.exp(-dt / Tn)


def _count(value: object, name: str) -> int:
    """``value`` as an int >= 0, or a ConfigTypeError / ConfigError naming ``name``."""
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise ConfigTypeError(f"{name} must be an integer, got {value!r}")
    count = int(value)
    if count < 0:
        raise ConfigError(f"{name} must be >= 0, got {value!r}")
    return count


def remnant_sequence(n: int, dt: float, Tn: float, rms: float, seed: int) -> np.ndarray:
    """``n`` samples (every ``dt`` s) of the stationary filtered remnant of RMS ``rms``.

    Parameters
    ----------
    n : int
        Number of samples (≥ 0).
    dt : float
        Sample time, s (> 0): the pilot's sample time.
    Tn : float
        Time constant of the shaping filter ``1/(Tn s + 1)``, s (> 0).
    rms : float
        Stationary RMS (≥ 0), in the pilot's output units.
    seed : int
        Seed of numpy's PCG64 generator (≥ 0).

    Returns
    -------
    numpy.ndarray
        float64, shape ``(n,)``; bit-identical for the same arguments.

    Raises
    ------
    pilots.errors.ConfigError
        A value outside its range (ConfigTypeError for a non-number).
    """
    count, seed_value = _count(n, "remnant n"), _count(seed, "remnant seed")
    dt, Tn = check_positive(dt, "remnant dt"), check_positive(Tn, "remnant Tn")
    rms = check_nonnegative(rms, "remnant rms")
    w = np.random.Generator(np.random.PCG64(seed_value)).standard_normal(count)
    if count == 0:
        return w
    a = remnant_pole(dt, Tn)
    gain = rms * math.sqrt(-math.expm1(-2.0 * dt / Tn))  # σ √(1 - a²)
    from scipy.signal import lfilter  # here: scipy.signal costs ~0.8 s to import, most runs have no remnant

    first = rms * w[0]
    rest = lfilter([gain], [1.0, -a], w[1:], zi=[a * first])[0]
    return np.concatenate([[first], rest])


__all__ = ["remnant_pole", "remnant_sequence"]
