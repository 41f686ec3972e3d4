r"""Rational plants given as coefficients: the workable range, G0(s), converged suprema.

Workable coefficients
---------------------
:func:`workable_polynomials` decides, for every command that takes a plant as
coefficients (``pitl hq``, ``pitl analyze`` and ``pitl order`` with ``--num``/``--den``,
and their library entry points), whether the frequency-domain code can compute with
it. Each limit comes from probing that code with hostile values (the cases are in
``tests/test_hostile_numbers.py``):

* every coefficient finite and either 0 or a *normal* double (≥ 2.2e-308 in magnitude:
  a subnormal carries fewer than 53 significant bits, so the roots it sets are noise);
  leading zeros are dropped; neither polynomial all zeros;
* proper (deg num ≤ deg den; strictly for G0) and deg den ≤ :data:`MAX_DEGREE` = 20:
  roots taken from coefficients (companion eigenvalues) of degree 20 with poles spread
  over 0.1-100 rad/s keep a relative accuracy of about 1e-10, at 30 about 1e-5, at 40
  about 1e-2, at 60 none at all — higher-degree plants go in as state space;
* every non-zero pole and zero with a magnitude in :data:`ROOT_RANGE_RAD_S` =
  [1e-6, 1e4] rad/s (0 itself, an integrator or a differentiator, is fine). Above: the
  margin and criteria searches count every −180° crossing of the delay's phase up to the
  fastest root (a pole at 1e6 rad/s takes seconds, at 1e7 nearly a minute, a pole at
  1e300 overflows the count); 1e4 rad/s is also the fastest pilot dynamics allowed
  (:data:`pilots.models.PARAM_RANGES`). Below: with roots over more than ten decades the
  companion eigenvalues lose the small ones (relative error 1e-9 over 14 decades, 5e-3
  over 24, none over 54);
* the gain in time-constant form, K of :math:`K s^m \prod(1 + s/z_i)/\prod(1 + s/p_i)`
  (z_i, p_i the non-zero zeros and poles), with \|K\| in :data:`GAIN_RANGE` =
  [1e-100, 1e100]: the criteria compute \|G\|, \|G\|² and fitted gains as doubles (a
  \|K\| of 2.5e308 overflows the LOES fit's first residual).

Anything else raises :class:`~pilots.errors.ConfigError` naming ``--num``/``--den``,
the value and the range.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from ._checks import check_positive
from .errors import ConfigError

_RTOL = 1e-9
MAX_DEGREE = 20
"""Highest denominator degree of a plant given as coefficients (module docstring)."""
ROOT_RANGE_RAD_S = (1e-6, 1e4)
"""Magnitudes allowed for the non-zero poles and zeros of a plant given as coefficients."""
GAIN_RANGE = (1e-100, 1e100)
"""Magnitudes allowed for the time-constant-form gain K of a plant given as coefficients."""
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
    ConfigError
        If the coefficients are outside the workable range (:func:`workable_polynomials`;
        G0 must be strictly proper), or a pole has a real part ≥ 0.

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
        p = workable_polynomials(self.num, self.den, strictly_proper=True, label="G0")
        unstable = p.poles[p.poles.real >= 0]
        if unstable.size:
            worst = unstable[np.argmax(unstable.real)]
            raise ConfigError(
                f"G0 must be stable (all poles with Re < 0), got pole {worst.real:.6g}{worst.imag:+.6g}j"
            )
        object.__setattr__(self, "num", tuple(float(c) for c in p.num))
        object.__setattr__(self, "den", tuple(float(c) for c in p.den))
        object.__setattr__(self, "gain", p.gain)
        object.__setattr__(self, "poles", p.poles)
        object.__setattr__(self, "zeros", p.zeros)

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


@dataclass(frozen=True)
class Polynomials:
    """A plant's coefficients that passed :func:`workable_polynomials`.

    Attributes
    ----------
    num, den : ndarray
        Coefficients, highest power first, leading zeros dropped.
    zeros, poles : ndarray
        Roots of ``num`` and ``den`` (complex).
    gain : float
        ``num[0] / den[0]``, the gain of the factored form k·∏(s − z)/∏(s − p).
    """

    num: np.ndarray
    den: np.ndarray
    zeros: np.ndarray
    poles: np.ndarray
    gain: float


def workable_polynomials(
    num: object, den: object, strictly_proper: bool = False, label: str = "plant"
) -> Polynomials:
    """Check that the plant num/den is within the workable range (module docstring).

    Parameters
    ----------
    num, den : sequence of float
        Numerator and denominator coefficients, highest power first (``--num``, ``--den``).
    strictly_proper : bool, optional
        Require deg num < deg den (else deg num ≤ deg den).
    label : str, optional
        What the error messages call the plant.

    Returns
    -------
    Polynomials
        The trimmed coefficients, their roots and the factored-form gain.

    Raises
    ------
    ConfigError
        Naming ``--num`` or ``--den``, the value and the range that it is outside.

    Examples
    --------
    >>> workable_polynomials([10.0], [0.4, 1.0]).poles
    array([-2.5+0.j])
    """
    n, d = _coefficients(num, "--num", label), _coefficients(den, "--den", label)
    shown = f"(--num {_show(n)}, --den {_show(d)})"
    with np.errstate(over="ignore", under="ignore"):
        gain = float(n[0] / d[0])
    if not (math.isfinite(gain) and gain != 0.0):
        raise ConfigError(
            f"{label} coefficients are beyond double precision: the gain num[0]/den[0] = {gain:g} "
            f"{shown}; it must be a normal double, and in time-constant form within "
            f"[{GAIN_RANGE[0]:g}, {GAIN_RANGE[1]:g}]"
        )
    _check_subnormal(n, "--num", label)
    _check_subnormal(d, "--den", label)
    if d.size - 1 > MAX_DEGREE:
        raise ConfigError(
            f"{label} --den has degree {d.size - 1}; at most {MAX_DEGREE} is allowed as coefficients "
            f"(roots of higher degree are not accurate; give the plant in state space)"
        )
    if n.size > d.size or (strictly_proper and n.size == d.size):
        relation = "<" if strictly_proper else "<="
        raise ConfigError(
            f"{label} is improper: it must be {'strictly ' if strictly_proper else ''}proper (deg num "
            f"{relation} deg den), got deg num = {n.size - 1}, deg den = {d.size - 1} {shown}"
        )
    zeros, poles = _roots(n, "--num", "zero", label), _roots(d, "--den", "pole", label)
    log_k = (
        math.log(abs(n[0]))
        - math.log(abs(d[0]))
        + float(np.sum(np.log(np.abs(zeros[zeros != 0]))))
        - float(np.sum(np.log(np.abs(poles[poles != 0]))))
    )
    lo, hi = GAIN_RANGE
    if not math.log(lo) <= log_k <= math.log(hi):
        raise ConfigError(
            f"{label} gain in time-constant form (K s^m prod(1 + s/z)/prod(1 + s/p)) is "
            f"|K| = {_show_log(log_k)} {shown}; it must be within [{lo:g}, {hi:g}]"
        )
    return Polynomials(n, d, zeros.astype(complex), poles.astype(complex), gain)


def _coefficients(values: object, flag: str, label: str) -> np.ndarray:
    """``values`` as finite floats with the leading zeros dropped, or raise."""
    name = f"{label} {'numerator' if flag == '--num' else 'denominator'} {flag}"
    try:
        arr = np.atleast_1d(np.asarray(values, dtype=float))
    except (TypeError, ValueError, OverflowError):
        raise ConfigError(f"{name} must be a list of finite numbers, got {_short(values)}") from None
    if arr.ndim != 1 or arr.size == 0 or not np.all(np.isfinite(arr)):
        raise ConfigError(f"{name} must be a non-empty list of finite numbers, got {_short(values)}")
    nonzero = np.flatnonzero(arr)
    if nonzero.size == 0:
        word = "numerator" if flag == "--num" else "denominator"
        raise ConfigError(f"{label} {word} is zero ({flag} {_show(arr)}): it needs a non-zero coefficient")
    return arr[nonzero[0] :]


def _check_subnormal(c: np.ndarray, flag: str, label: str) -> None:
    tiny = float(np.finfo(float).tiny)
    small = c[(c != 0) & (np.abs(c) < tiny)]
    if small.size:
        raise ConfigError(
            f"{label} {flag} {_show(c)} has the subnormal coefficient {small[0]:g}; every non-zero "
            f"coefficient must have a magnitude >= {tiny:.4g} (a normal double)"
        )


def _roots(c: np.ndarray, flag: str, kind: str, label: str) -> np.ndarray:
    """The roots of ``c`` after a log-space check that they can be in :data:`ROOT_RANGE_RAD_S`.

    |c_k/c_0| ≤ C(n, k)·ρ^k for the largest root magnitude ρ, so ρ is at least
    max_k (|c_k/c_0|/C(n, k))^(1/k) (and the same for 1/ρ_min on the reversed polynomial):
    a bound past the range is refused before the companion matrix could overflow.
    """
    lo, hi = ROOT_RANGE_RAD_S
    core = c[: np.flatnonzero(c)[-1] + 1]  # trailing zeros are roots at 0
    for coeffs, largest in ((core, True), (core[::-1], False)):
        bound = _largest_root_at_least(coeffs)
        value = bound if largest else -bound
        if (largest and bound > math.log(hi)) or (not largest and -bound < math.log(lo)):
            raise ConfigError(
                f"{label} {flag} {_show(c)} has a {kind} of magnitude {'>=' if largest else '<='} "
                f"{_show_log(value)} rad/s; non-zero poles and zeros must have magnitudes in "
                f"[{lo:g}, {hi:g}] rad/s"
            )
    roots = np.roots(c).astype(complex)
    size = np.abs(roots)
    bad = roots[(size != 0) & ((size < lo) | (size > hi))]
    if bad.size:
        r = bad[0]
        raise ConfigError(
            f"{label} {flag} {_show(c)} has a {kind} at {r.real:.6g}{r.imag:+.6g}j (magnitude "
            f"{abs(r):.3g} rad/s); non-zero poles and zeros must have magnitudes in [{lo:g}, {hi:g}] rad/s"
        )
    return roots


def _largest_root_at_least(c: np.ndarray) -> float:
    """ln of a lower bound on the largest root magnitude of ``c`` (c[0] != 0); -inf for none."""
    n = c.size - 1
    if n == 0:
        return -math.inf
    with np.errstate(divide="ignore"):
        logs = np.log(np.abs(c))
    k = np.arange(1, n + 1)
    log_binomial = np.array([math.lgamma(n + 1) - math.lgamma(j + 1) - math.lgamma(n - j + 1) for j in k])
    return float(np.max((logs[1:] - logs[0] - log_binomial) / k))


def _show(c: np.ndarray) -> str:
    """Coefficients as a short list (at most 8 shown)."""
    text = ", ".join(f"{float(v):g}" for v in c[:8])
    return f"[{text}{', ...' if c.size > 8 else ''}]"


def _show_log(log_value: float) -> str:
    """exp(log_value) as text, also beyond the double range."""
    if abs(log_value) < 700:
        return f"{math.exp(log_value):.3g}"
    exponent = log_value / math.log(10)
    return f"1e{exponent:+.0f}"


def _short(value: object) -> str:
    text = repr(value)
    return text if len(text) <= 80 else text[:77] + "..."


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
    func: Callable[[np.ndarray], np.ndarray],
    w: np.ndarray,
    y: np.ndarray,
    candidates: int,
    rtol: float = 1e-12,
) -> tuple[float, float]:
    """``(max, argmax)`` of ``func`` from its samples, its largest local maxima polished.

    Each of the ``candidates`` largest local maxima of ``y`` is bracketed by its neighbouring
    samples; all brackets are then narrowed together: ``func`` is sampled at
    ``_POLISH_POINTS`` points across every bracket in one call, and each bracket shrinks to
    the neighbours of its best sample (a unimodal peak stays inside), until the brackets are
    ``rtol * w[-1]`` wide. About ten vectorised calls replace a scalar search per peak.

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
    rtol : float, optional
        Final bracket width relative to ``w[-1]``.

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
    tolerance = rtol * abs(float(w[-1]))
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
