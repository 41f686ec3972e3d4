"""A strictly proper, stable rational plant G0(s) and converged suprema over frequency."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from ._checks import check_positive
from .errors import ConfigError

_RTOL = 1e-9
MAX_GRID = 2**18 + 1
_POLISH_POINTS = 17
"""Largest uniform grid :func:`supremum` refines to (points on [0, w_max])."""


@dataclass(frozen=True)
class StablePlant:
    r"""A strictly proper, stable rational :math:`G_0(s) = \mathrm{num}(s)/\mathrm{den}(s)`.

    Parameters
    ----------
    num, den : sequence of float
        Coefficients, highest power first (as python-control); leading zeros are dropped.

    Raises
    ------
    ValueError
        If a coefficient is not finite, the numerator is zero, G0 is not strictly
        proper, or a pole has a real part ≥ 0.

    Examples
    --------
    >>> g = StablePlant([10.0], [0.4, 1.0])
    >>> round(float(abs(g.response(0.0))), 12)
    10.0
    """

    num: tuple[float, ...]
    den: tuple[float, ...]
    gain: float = field(init=False, repr=False)
    poles: np.ndarray = field(init=False, repr=False, compare=False)
    zeros: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        num, den = _trimmed(self.num, "num"), _trimmed(self.den, "den")
        if num.size == 0:
            raise ConfigError("G0 numerator must not be all zeros")
        if num.size >= den.size:
            raise ConfigError(
                f"G0 must be strictly proper (deg num < deg den), got deg num = "
                f"{num.size - 1}, deg den = {den.size - 1}"
            )
        poles = np.roots(den).astype(complex)
        with np.errstate(over="ignore"):
            gain = float(num[0] / den[0])
        if not (math.isfinite(gain) and np.all(np.isfinite(poles))):
            raise ConfigError(
                f"G0 coefficients must stay within double precision: gain "
                f"num[0]/den[0] = {gain:g}, poles {poles.tolist()}"
            )
        unstable = poles[poles.real >= 0]
        if unstable.size:
            p = unstable[np.argmax(unstable.real)]
            raise ConfigError(
                f"G0 must be stable (all poles with Re < 0), got pole {p.real:.6g}{p.imag:+.6g}j"
            )
        object.__setattr__(self, "num", tuple(float(c) for c in num))
        object.__setattr__(self, "den", tuple(float(c) for c in den))
        object.__setattr__(self, "gain", float(num[0] / den[0]))
        object.__setattr__(self, "poles", poles)
        object.__setattr__(self, "zeros", np.roots(num).astype(complex))

    def response(self, omega: np.ndarray | float) -> np.ndarray:
        """:math:`G_0(j\\omega)` from the factored form (no overflow at large ω).

        Parameters
        ----------
        omega : float or array_like
            Frequency ω in rad/s (≥ 0).
        """
        jw = 1j * np.asarray(omega, dtype=float)[..., None]
        return self.gain * np.prod(jw - self.zeros, axis=-1) / np.prod(jw - self.poles, axis=-1)

    def log_magnitude(self, omega: np.ndarray | float) -> np.ndarray:
        """:math:`\\ln|G_0(j\\omega)|` (finite for every ω ≥ 0 unless a zero sits on it).

        Parameters
        ----------
        omega : float or array_like
            Frequency ω in rad/s (≥ 0).
        """
        jw = 1j * np.asarray(omega, dtype=float)[..., None]
        with np.errstate(divide="ignore"):
            return (
                math.log(abs(self.gain))
                + np.sum(np.log(np.abs(jw - self.zeros)), axis=-1)
                - np.sum(np.log(np.abs(jw - self.poles)), axis=-1)
            )


def _trimmed(coefficients: object, name: str) -> np.ndarray:
    try:
        arr = np.atleast_1d(np.asarray(coefficients, dtype=float))
    except (TypeError, ValueError):
        raise ConfigError(f"G0 {name} must be a list of numbers, got {coefficients!r}") from None
    if arr.ndim != 1 or not np.all(np.isfinite(arr)):
        raise ConfigError(f"G0 {name} must be a list of finite numbers, got {coefficients!r}")
    nonzero = np.flatnonzero(arr)
    return arr[nonzero[0] :] if nonzero.size else arr[:0]


def supremum(
    func: Callable[[np.ndarray], np.ndarray], w_max: float, size: int = 1025, candidates: int = 8
) -> tuple[float, float]:
    """Converged ``(max, argmax)`` of a smooth real ``func`` on ``[0, w_max]``.

    Parameters
    ----------
    func : callable
        Vectorised function of ω (rad/s).
    w_max : float
        Upper end of the band, > 0.
    size : int
        Initial number of uniform grid points; doubled until converged.
    candidates : int
        Number of largest local maxima polished (:func:`polished_max`).

    Returns
    -------
    value, omega : float
        The supremum and where it is attained.
    """
    w_max = check_positive(w_max, "w_max")
    previous = None
    while True:
        w = np.linspace(0.0, w_max, size)
        value, arg = polished_max(func, w, func(w), candidates)
        if previous is not None and abs(value - previous) <= _RTOL * abs(value) + 1e-300:
            return value, arg
        if size >= MAX_GRID:
            return value, arg
        previous, size = value, min(2 * size - 1, MAX_GRID)


def polished_max(
    func: Callable[[np.ndarray], np.ndarray], w: np.ndarray, y: np.ndarray, candidates: int
) -> tuple[float, float]:
    """``(max, argmax)`` of ``func`` from its samples, its largest local maxima polished.

    Each of the ``candidates`` largest local maxima of ``y`` is bracketed by its neighbouring
    samples; all brackets are then narrowed together: ``func`` is sampled at
    ``_POLISH_POINTS`` points across every bracket in one call, and each bracket shrinks to
    the neighbours of its best sample (a unimodal peak stays inside), until the brackets are
    ``1e-12 * w[-1]`` wide. About ten vectorised calls replace a scalar search per peak.

    Parameters
    ----------
    func : callable
        Vectorised function of ω (rad/s).
    w : ndarray
        Increasing sample points, at least one.
    y : ndarray
        ``func(w)``.
    candidates : int
        Number of largest local maxima of ``y`` polished between their neighbouring samples.

    Returns
    -------
    value, omega : float
        The largest value found and where it is attained.
    """
    padded = np.concatenate([[-np.inf], y, [-np.inf]])
    peaks = np.flatnonzero((padded[1:-1] >= padded[:-2]) & (padded[1:-1] >= padded[2:]))
    peaks = peaks[np.argsort(y[peaks])[::-1][:candidates]]
    best, arg = float(y[peaks[0]]), float(w[peaks[0]])
    lo = w[np.maximum(peaks - 1, 0)]
    hi = w[np.minimum(peaks + 1, w.size - 1)]
    fractions = np.linspace(0.0, 1.0, _POLISH_POINTS)
    rows = np.arange(peaks.size)
    tolerance = 1e-12 * abs(float(w[-1]))
    while np.max(hi - lo) > tolerance:
        x = lo[:, None] + (hi - lo)[:, None] * fractions
        v = np.asarray(func(x.ravel()), dtype=float).reshape(x.shape)
        j = np.argmax(v, axis=1)
        top = int(np.argmax(v[rows, j]))
        if v[top, j[top]] > best:
            best, arg = float(v[top, j[top]]), float(x[top, j[top]])
        lo = x[rows, np.maximum(j - 1, 0)]
        hi = x[rows, np.minimum(j + 1, _POLISH_POINTS - 1)]
    return best, arg
