r"""Every gain and phase crossing of a rational loop times a delay, and its Nyquist count.

The loop is :math:`L(s) = k\,\prod_i (s - z_i) / \prod_i (s - p_i)\; e^{-s\tau}` (a Padé
delay is passed as its own zeros and poles with :math:`\tau = 0`). With :math:`u = \ln\omega`
and, for each zero or pole c, :math:`w_c = j\omega/(j\omega - c)`:

* :math:`\ln|L| = \ln|k| + \sum_z \ln|j\omega - z| - \sum_p \ln|j\omega - p|`, slope
  :math:`d\ln|L|/du = \sum_z \Re w_z - \sum_p \Re w_p`;
* the continuous phase :math:`\varphi = \varphi_k + \sum_z \arg(j\omega - z) - \sum_p
  \arg(j\omega - p) - \omega\tau` (:math:`\varphi_k = 0` for k > 0, −π for k < 0), slope
  :math:`\sum_z \Im w_z - \sum_p \Im w_p - \omega\tau`;
* :math:`dw_c/du = w_c(1 - w_c)` and :math:`|w_c(1 - w_c)| = \omega|c|/|j\omega - c|^2`, so on
  :math:`[\omega_1, \omega_2]` both second derivatives are bounded by
  :math:`M = \sum_c \omega_2|c| / \min|j\omega - c|^2` (plus :math:`\tau\omega_2` for the
  phase).

**Search.** Outside :math:`[\omega_{lo}, \omega_{hi}]`, :math:`\omega_{lo} = \min|c|/(1+4n)`
and :math:`\omega_{hi} = (1+4n)\max|c|` (n nonzero zeros and poles), every nonzero factor's
slope is within 1/4 of its asymptote, so :math:`\ln|L|` is monotone there with slope near
the low-frequency type m (zeros minus poles at the origin) and the high-frequency roll-off
−r (r poles minus zeros); the range is widened so that it holds the one crossing each end
may have, or, for m = 0 (r = 0), until the remaining variation is below half of
:math:`|\ln|L(0)||` (:math:`|\ln|L(\infty)||`); the phase likewise. Inside, a grid in u is
refined until in every interval either the nearer endpoint is farther from the target
(0 for :math:`\ln|L|`, −180° mod 360° for the phase) than :math:`\tfrac58 M\,\Delta u^2`
(then no target is crossed twice) or the larger endpoint slope exceeds :math:`M\,\Delta u`
(then the function is monotone). So the grid cannot miss a pair of crossings; each
crossing is then refined to rounding by Newton steps kept inside its bracket. Intervals narrower than
:math:`10^{-11}` in u (around zeros or poles on the imaginary axis) are not refined.

**Which phase crossings are reported.** With a delay there are infinitely many. All phase
crossings are reported up to :math:`\omega_a = \max(\omega_{hi}, \text{last gain
crossing}, 1/\tau)`; above it |L| < 1 falls monotonically (r ≥ 1), the phase falls
monotonically, and the crossings only enter through their gain margins 1/|L|, which grow:
the first :data:`AFTER_MAX` of them are reported, stopping once |L| is below
1/:data:`AFTER_DROP` of |L| at the first one (``phase_limit`` is the frequency up to
which the list is complete). Without a delay, when the phase tends to −180° mod 360° at
high frequency, crossings above :math:`\omega_{hi}` (where :math:`|L| \le |L(j\omega_{hi})|`)
are not searched.

**ω = 0 and ω = ∞.** When L(0) is finite and negative, ω = 0 is a phase crossing
(margin 1/|L(0)|), as in python-control and MATLAB; when L(∞) is finite, nonzero and
negative (biproper, no delay), so is ω = ∞.

**Nyquist count.** The closed loop :math:`L/(1+L)` has :math:`Z = P - W` poles in the
right half-plane, P the open-loop ones and W the counter-clockwise winding of the Nyquist
contour around −1. The curve meets the ray :math:`(-\infty, -1)` only at phase crossings
with :math:`|L| > 1`; each at ω > 0 adds :math:`2\,\mathrm{sign}(d\varphi/d\omega)` (its
mirror image at −ω crosses the same way), one at ω = 0 or ∞ adds the sign once, and the
indentation around a pole of multiplicity q at jb (b ≥ 0) sweeps clockwise through
:math:`q\pi` at infinite radius, adding −1 (−2 for b > 0) per pass through 180°.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from pilots.errors import ConfigError

AFTER_MAX = 64
AFTER_DROP = 10.0
MAX_PHASE_CROSSINGS = 100_000
"""Most phase crossings computed below the search's top frequency; a loop with more (a gain
crossing at ω with ωτ/2π above this: e.g. a gain of 1e12 on 1/s behind 0.3 s) is refused."""
_ORIGIN = 1e-12  # |c| below this times the largest |c| is a root at the origin
_AXIS = 1e-12  # |Re c| below this times |c| is a root on the imaginary axis
_MIN_DU = 1e-11  # intervals narrower than this (in ln w) are not refined
_GAP = 1e-9  # relative half-width of the gap kept around an imaginary-axis root
_ON_TARGET = 1e-9  # rad: a phase this close to -180 deg mod 360 deg is on it
_SLOPE_SLACK = 0.25
_MAX_NODES = 400_000  # safety stop of the refinement (a degenerate loop)
_TWO_PI = 2.0 * math.pi


def _snap(roots: ArrayLike, scale: float) -> np.ndarray:
    c = np.asarray(roots, dtype=complex).ravel().copy()
    c[np.abs(c) <= _ORIGIN * scale] = 0.0
    axis = np.abs(c.real) <= _AXIS * np.abs(c)
    c[axis] = 1j * c[axis].imag
    return c


def factor_angles(jw: complex | np.ndarray, roots: np.ndarray) -> np.ndarray:
    """:math:`\\arg(j\\omega - c)`, continuous in ω ≥ 0 for every c off the imaginary axis.

    For Re c < 0 the factor has a positive real part (angle in (−π/2, π/2)); for Re c > 0 a
    negative one, so its angle is taken as π + arg(c − jω), in (π/2, 3π/2), instead of
    jumping between ±π where ω = Im c.

    Parameters
    ----------
    jw : complex or ndarray
        Points jω on the imaginary axis (broadcast against ``roots``).
    roots : ndarray
        The roots c (zeros or poles).
    """
    a = np.angle(jw - roots)
    return np.where((roots.real > 0) & (a < 0), a + _TWO_PI, a)


def _distance_to_target(phase: ArrayLike, target: float = -math.pi) -> np.ndarray:
    """Angular distance of ``phase`` from ``target`` (default -pi) mod 2 pi."""
    d = np.mod(np.asarray(phase) - target, _TWO_PI)
    return np.minimum(d, _TWO_PI - d)


@dataclass(frozen=True)
class Crossings:
    """Crossings of one loop (frequencies in rad/s, sorted).

    Parameters
    ----------
    gain : ndarray
        Gain-crossing frequencies (|L| = 1).
    phase_margins_deg : ndarray
        Phase margin at each gain crossing, in degrees.
    phase : ndarray
        Frequencies where L is on the negative real axis (may hold 0 and inf).
    gain_margins : ndarray
        1/|L| at each phase crossing.
    phase_limit : float
        The phase-crossing list is complete up to this frequency.
    unstable_poles : int
        Closed-loop right-half-plane poles (Nyquist count).
    open_loop_unstable_poles : int
        Open-loop right-half-plane poles.
    degenerate : bool
        |L| = 1 at a phase crossing, or a neutral or improper delay loop.
    """

    gain: np.ndarray  # |L| = 1
    phase_margins_deg: np.ndarray
    phase: np.ndarray  # L on the negative real axis (may hold 0 and inf)
    gain_margins: np.ndarray  # 1/|L| there
    phase_limit: float  # the phase list is complete up to here
    unstable_poles: int  # Z of the closed loop (Nyquist)
    open_loop_unstable_poles: int
    degenerate: bool  # |L| = 1 at a phase crossing, or a neutral/improper delay loop


class RationalDelayLoop:
    """:math:`k\\,\\prod(s - z)/\\prod(s - p)\\,e^{-s\\tau}` evaluated factor by factor.

    Parameters
    ----------
    zeros, poles : array_like
        Complex zeros and poles (conjugate pairs complete).
    gain : float
        Nonzero real gain k.
    tau : float, optional
        Exact delay in s (0: none).
    """

    def __init__(self, zeros: ArrayLike, poles: ArrayLike, gain: float, tau: float = 0.0) -> None:
        both = np.concatenate([np.ravel(zeros), np.ravel(poles), [0.0]]).astype(complex)
        scale = max(float(np.max(np.abs(both))), 1e-300)
        self.zeros = _snap(zeros, scale)
        self.poles = _snap(poles, scale)
        self.gain = float(gain)
        self.tau = float(tau)
        self._roots = np.concatenate([self.zeros, self.poles])
        self._sign = np.concatenate([np.ones(self.zeros.size), -np.ones(self.poles.size)])
        self.type = int(np.sum(self.zeros == 0) - np.sum(self.poles == 0))
        self.rolloff = int(self.poles.size - self.zeros.size)
        self._rho = np.abs(self._roots[self._roots != 0])

    # -- evaluation -------------------------------------------------------------------
    def _w(self, omega: np.ndarray) -> np.ndarray:
        jw = 1j * np.asarray(omega, dtype=float)[..., None]
        with np.errstate(divide="ignore", invalid="ignore"):
            return jw / (jw - self._roots)

    def log_magnitude(self, omega: ArrayLike) -> np.ndarray:
        """:math:`\\ln|L(j\\omega)|`.

        Parameters
        ----------
        omega : float or array_like
            Frequency ω in rad/s (≥ 0).
        """
        jw = 1j * np.asarray(omega, dtype=float)[..., None]
        with np.errstate(divide="ignore"):
            return math.log(abs(self.gain)) + np.sum(self._sign * np.log(np.abs(jw - self._roots)), axis=-1)

    def phase(self, omega: ArrayLike) -> np.ndarray:
        """Continuous phase in rad (sum of factor angles, minus ωτ).

        Parameters
        ----------
        omega : float or array_like
            Frequency ω in rad/s (≥ 0).
        """
        w = np.asarray(omega, dtype=float)
        jw = 1j * w[..., None]
        base = 0.0 if self.gain > 0 else -math.pi
        return base + np.sum(self._sign * factor_angles(jw, self._roots), axis=-1) - w * self.tau

    def slopes(self, omega: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """:math:`d\\ln|L|/d\\ln\\omega` and :math:`d\\varphi/d\\ln\\omega`.

        Parameters
        ----------
        omega : float or array_like
            Frequency ω in rad/s (≥ 0).
        """
        w = np.asarray(omega, dtype=float)
        s = np.sum(self._sign * self._w(w), axis=-1)
        return s.real, s.imag - w * self.tau

    def _curvature(self, w1: np.ndarray, w2: np.ndarray, phase: bool) -> np.ndarray:
        a, b = self._roots.real, self._roots.imag
        gap = np.maximum(0.0, np.maximum(w1[:, None] - b, b - w2[:, None]))
        with np.errstate(divide="ignore", invalid="ignore"):
            term = w2[:, None] * np.abs(self._roots) / (a * a + gap * gap)
        term = np.where(self._roots == 0, 0.0, term)
        m = np.sum(term, axis=-1)
        return m + self.tau * w2 if phase else m

    def _axis_points(self) -> np.ndarray:
        """Distinct b > 0 of roots jb on the imaginary axis."""
        on = self._roots[(self._roots.real == 0) & (self._roots.imag > 0)]
        return np.unique(on.imag)

    # -- limits at 0 and infinity ----------------------------------------------------
    def phase_at_zero(self) -> float:
        """:math:`\\lim_{\\omega\\to0^+}\\varphi`."""
        base = 0.0 if self.gain > 0 else -math.pi
        c = self._roots
        nz = c != 0
        return float(
            base + np.sum(self._sign[nz] * factor_angles(0j, c[nz])) + math.pi / 2 * np.sum(self._sign[~nz])
        )

    def phase_at_infinity(self) -> float:
        """Limit of the rational part's phase (without the delay) as ω → ∞."""
        base = 0.0 if self.gain > 0 else -math.pi
        return base - self.rolloff * math.pi / 2

    def log_magnitude_at_zero(self) -> float:
        """:math:`\\ln|L(0)|` for type 0."""
        c = self._roots[self._roots != 0]
        s = self._sign[self._roots != 0]
        return float(math.log(abs(self.gain)) + np.sum(s * np.log(np.abs(c))))

    def _variation_low(self, omega: float) -> float:
        """Bound on the change of each nonzero factor's ln and angle on (0, ω]."""
        return float(np.sum(omega / (self._rho - omega))) if self._rho.size else 0.0

    def _variation_high(self, omega: float) -> float:
        return float(np.sum(self._rho / (omega - self._rho))) if self._rho.size else 0.0

    def bounds(self) -> tuple[float, float]:
        """(ω_lo, ω_hi) outside which the asymptotic rules of the module docstring hold."""
        n = self._rho.size
        if n == 0:
            lo = hi = 1.0 if self.tau == 0 else 1.0 / self.tau
        else:
            lo = float(np.min(self._rho)) / (1 + 4 * n)
            hi = float(np.max(self._rho)) * (1 + 4 * n)
        need = [_SLOPE_SLACK]
        if self.type == 0 and n and abs(self.log_magnitude_at_zero()) > _ON_TARGET:
            need.append(abs(self.log_magnitude_at_zero()) / 2)
        d0 = float(_distance_to_target(self.phase_at_zero()))
        if d0 > _ON_TARGET:
            need.append(d0 / 2)
        v = self._variation_low(lo) + self.tau * lo
        lo *= max(1e-12, min(1.0, min(need) / v)) if v > 0 else 1.0
        need = [_SLOPE_SLACK]
        if self.rolloff == 0 and n and abs(math.log(abs(self.gain))) > _ON_TARGET:
            need.append(abs(math.log(abs(self.gain))) / 2)
        if self.tau == 0:
            dinf = float(_distance_to_target(self.phase_at_infinity()))
            if dinf > _ON_TARGET:
                need.append(dinf / 2)
        v = self._variation_high(hi)
        hi /= max(1e-12, min(1.0, min(need) / v)) if v > 0 else 1.0
        return lo, hi

    # -- grids -----------------------------------------------------------------------
    def _grid(
        self, u_lo: float, u_hi: float, phase: bool, target: float = -math.pi
    ) -> tuple[np.ndarray, np.ndarray]:
        """Resolved nodes in u and a mask of the intervals to use (not an axis-root gap).

        For ``phase``, the grid resolves the crossings of ``target`` mod 2 pi.
        """
        count = max(8, math.ceil((u_hi - u_lo) * 20))
        nodes = [np.linspace(u_lo, u_hi, count)]
        rho = self._rho[(self._rho > math.exp(u_lo)) & (self._rho < math.exp(u_hi))]
        nodes.append(np.log(rho))
        axis = self._axis_points()
        axis = axis[(axis > math.exp(u_lo)) & (axis < math.exp(u_hi))]
        gaps = np.log(axis)
        nodes.append(gaps + math.log1p(-_GAP))
        nodes.append(gaps + math.log1p(_GAP))
        u = np.unique(np.concatenate(nodes))
        for _ in range(200):
            use = self._usable(u, gaps)
            w = np.exp(u)
            if phase:
                h = _distance_to_target(self.phase(w), target)
                dh = self.slopes(w)[1]
            else:
                h = np.abs(self.log_magnitude(w))
                dh = self.slopes(w)[0]
            du = np.diff(u)
            m = self._curvature(w[:-1], w[1:], phase)
            with np.errstate(invalid="ignore", over="ignore"):
                apart = np.minimum(h[:-1], h[1:]) > 0.625 * m * du * du
                monotone = np.maximum(np.abs(dh[:-1]), np.abs(dh[1:])) > m * du
            done = apart | monotone | (du < _MIN_DU) | ~use
            if done.all() or u.size > _MAX_NODES:
                return u, use
            u = np.sort(np.concatenate([u, 0.5 * (u[:-1] + u[1:])[~done]]))
        return u, self._usable(u, gaps)

    @staticmethod
    def _usable(u: np.ndarray, gaps: np.ndarray) -> np.ndarray:
        mid = 0.5 * (u[:-1] + u[1:])
        if gaps.size == 0:
            return np.ones(mid.size, dtype=bool)
        return np.min(np.abs(mid[:, None] - gaps[None, :]), axis=1) > 0.5 * _GAP

    # -- crossings ---------------------------------------------------------------------
    def gain_crossings(self) -> np.ndarray:
        """Every ω > 0 with |L(jω)| = 1 (within the limits of the module docstring)."""
        lo, hi = self.bounds()
        u_lo, u_hi = math.log(lo), math.log(hi)
        if self.type != 0:
            u_lo -= abs(float(self.log_magnitude(lo))) / (abs(self.type) - _SLOPE_SLACK) + 1.0
        if self.rolloff != 0:
            u_hi += abs(float(self.log_magnitude(hi))) / (abs(self.rolloff) - _SLOPE_SLACK) + 1.0
        u, use = self._grid(u_lo, u_hi, phase=False)
        f = self.log_magnitude(np.exp(u))
        exact = u[f == 0]
        i = np.nonzero(use & (f[:-1] * f[1:] < 0))[0]
        roots = _solve(self._magnitude_newton, u[i], u[i + 1], np.zeros(i.size))
        return np.unique(np.exp(np.concatenate([roots, exact])))

    def phase_crossings(self, after: float, target: float = -math.pi) -> tuple[np.ndarray, float]:
        """Phase crossings at ω > 0 and the frequency up to which the list is complete.

        ``after`` is the last gain crossing (0 if none): see the module docstring.
        ``target`` (rad) is the phase crossed, mod 2π: −π (the default) gives the crossings
        of the negative real axis; any other value (e.g. −3π/4 for the −135° of the
        bandwidth criterion) the crossings of that ray. The search range and the tail
        rule of the module docstring are the same for every target: the grid bound holds
        for the distance to any fixed angle. (:meth:`bounds` widens the range for the
        default target only, so a crossing of another target below ω_lo or, without a
        delay, above ω_hi can be missed; none exists where the factor angles are within
        their asymptotes' slack of the target's distance.)

        Parameters
        ----------
        after : float
            The last gain-crossing frequency in rad/s (0 if none).
        target : float
            The phase crossed, in rad (mod 2π); default −π.
        """
        lo, hi = self.bounds()
        top = max(hi, after, 1.0 / self.tau if self.tau > 0 else 0.0)
        u, use = self._grid(math.log(lo), math.log(top), phase=True, target=target)
        phi = self.phase(np.exp(u))
        k = np.floor((phi - target) / _TWO_PI)
        i = np.nonzero(use & (k[:-1] != k[1:]))[0]
        j0 = np.minimum(k[i], k[i + 1])
        steps = np.abs(k[i + 1] - k[i])  # float: a hostile loop's count overflows an integer
        total = float(steps.sum())
        if not total <= MAX_PHASE_CROSSINGS:
            raise ConfigError(
                f"the loop's phase crosses {math.degrees(target):g}° mod 360° {total:.4g} times below "
                f"ω = {top:.4g} rad/s (its gain crossing, with the delay τ = {self.tau:g} s); at most "
                f"{MAX_PHASE_CROSSINGS} are computed: the loop gain (or delay) is out of a workable range"
            )
        count = steps.astype(np.int64)
        a_idx = np.repeat(i, count)
        offset = np.arange(a_idx.size) - np.repeat(np.cumsum(count) - count, count)
        targets = target + _TWO_PI * (np.repeat(j0, count) + 1 + offset)
        roots = _solve(self._phase_newton, u[a_idx], u[a_idx + 1], targets)
        found = np.exp(roots)
        limit = top
        if self.tau > 0 and self.rolloff >= 1:
            tail, limit = self._delay_tail(top, target)
            found = np.concatenate([found, tail])
        return np.unique(found), limit

    def _delay_tail(self, top: float, target: float = -math.pi) -> tuple[np.ndarray, float]:
        """Crossings above ``top``, where the phase falls monotonically (see the docstring)."""
        psi = float(self.phase(top)) + top * self.tau  # rational part at top
        v = self._variation_high(top) if self._rho.size else 0.0
        j = math.floor((float(self.phase(top)) - target) / _TWO_PI)
        targets = target + _TWO_PI * (j - np.arange(AFTER_MAX))
        a = np.maximum(top, (psi - targets - v) / self.tau)
        b = np.maximum(top, (psi - targets + v) / self.tau) * (1 + 1e-12) + 1e-300
        u = _solve(self._phase_newton, np.log(a), np.log(b), targets)
        w = np.exp(u)
        mag = np.exp(self.log_magnitude(w))
        keep = mag >= mag[0] / AFTER_DROP
        if keep.all():
            return w, float(w[-1])
        last = int(np.argmin(keep))
        return w[:last], float(math.sqrt(w[last - 1] * w[last]))

    def _magnitude_newton(self, u: np.ndarray, target: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        w = np.exp(u)
        return self.log_magnitude(w) - target, self.slopes(w)[0]

    def _phase_newton(self, u: np.ndarray, target: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        w = np.exp(u)
        return self.phase(w) - target, self.slopes(w)[1]

    # -- Nyquist ---------------------------------------------------------------------
    def open_loop_unstable_poles(self) -> int:
        """Poles with Re > 0 (imaginary-axis poles are indented around)."""
        return int(np.sum(self.poles.real > 0))

    def winding(self, phase_w: np.ndarray) -> float:
        """Counter-clockwise winding of the Nyquist contour around −1 (module docstring).

        Parameters
        ----------
        phase_w : ndarray
            The phase-crossing frequencies (rad/s; may hold 0 and inf).
        """
        total = 0.0
        finite = phase_w[np.isfinite(phase_w) & (phase_w > 0)]
        if finite.size:
            big = self.log_magnitude(finite) > 0
            total += 2.0 * float(np.sum(np.sign(self.slopes(finite[big])[1])))
        on0 = float(_distance_to_target(self.phase_at_zero())) <= _ON_TARGET
        if self.type == 0 and on0 and self.log_magnitude_at_zero() > 0:
            c = self._roots[self._roots != 0]
            s = self._sign[self._roots != 0]
            total += float(np.sign(np.sum(-s * c.real / np.abs(c) ** 2) - self.tau))
        if (
            self.rolloff == 0
            and self.tau == 0
            and math.log(abs(self.gain)) > 0
            and float(_distance_to_target(self.phase_at_infinity())) <= _ON_TARGET
        ):
            total += float(np.sign(np.sum(-self._sign * self._roots.real)))
        total += self._indentations()
        return total

    def _indentations(self) -> float:
        total = 0.0
        q0 = -self.type
        if q0 > 0:
            start = -self.phase_at_zero()
            total -= _passes(start, q0)
        for b in self._axis_points():
            at = np.abs(self._roots - 1j * b) <= _AXIS * b
            q = int(-np.sum(self._sign[at]))
            if q <= 0:
                continue
            rest = RationalDelayLoop(
                self.zeros[np.abs(self.zeros - 1j * b) > _AXIS * b],
                self.poles[np.abs(self.poles - 1j * b) > _AXIS * b],
                self.gain,
                self.tau,
            )
            start = float(rest.phase(b)) + q * math.pi / 2  # the phase just below b
            total -= 2.0 * _passes(start, q)
        return total


def _passes(start: float, q: int) -> float:
    """Passes through -pi mod 2 pi of an angle falling from ``start`` by q pi (ends count 1/2)."""
    end = start - q * math.pi
    j_hi = math.floor((start + math.pi) / _TWO_PI)
    j_lo = math.ceil((end + math.pi) / _TWO_PI)
    count = 0.0
    for j in range(j_lo, j_hi + 1):
        t = -math.pi + _TWO_PI * j
        count += 0.5 if (abs(t - start) < _ON_TARGET or abs(t - end) < _ON_TARGET) else 1.0
    return count


def _solve(
    fn: Callable[[np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]],
    a: np.ndarray,
    b: np.ndarray,
    target: np.ndarray,
    steps: int = 200,
) -> np.ndarray:
    """Safeguarded Newton (bisection when a step leaves the bracket) on each [a, b].

    ``fn(x, target)`` returns the value and its derivative; each bracket holds a sign
    change. Stops when every bracket is below rounding or the Newton steps are.
    """
    a = np.asarray(a, dtype=float).copy()
    b = np.asarray(b, dtype=float).copy()
    if a.size == 0:
        return a
    fa, fb = fn(a, target)[0], fn(b, target)[0]
    with np.errstate(divide="ignore", invalid="ignore"):
        x = a - fa * (b - a) / (fb - fa)  # the secant through the bracket
    x = np.where(np.isfinite(x) & (x > a) & (x < b), x, 0.5 * (a + b))
    for _ in range(steps):
        f, df = fn(x, target)
        left = np.sign(f) == np.sign(fa)  # the root is in [x, b]
        a, fa, b = np.where(left, x, a), np.where(left, f, fa), np.where(left, b, x)
        with np.errstate(divide="ignore", invalid="ignore"):
            newton = x - f / df
        inside = np.isfinite(newton) & (newton >= a) & (newton <= b)
        step = np.where(inside, newton, 0.5 * (a + b))
        tiny = 4e-16 * np.maximum(1.0, np.abs(x))
        done = (np.abs(step - x) <= tiny) | (b - a <= tiny) | (f == 0)
        x = np.where(f == 0, x, step)
        if done.all():
            break
    return x


def crossings(loop: RationalDelayLoop) -> Crossings:
    """All crossings, their margins and the closed-loop RHP pole count of ``loop``.

    Parameters
    ----------
    loop : RationalDelayLoop
        The open loop.
    """
    gains = loop.gain_crossings()
    phases, limit = loop.phase_crossings(float(gains[-1]) if gains.size else 0.0)
    extra = []
    if loop.type == 0 and float(_distance_to_target(loop.phase_at_zero())) <= _ON_TARGET:
        extra.append(0.0)
    if (
        loop.rolloff == 0
        and loop.tau == 0
        and float(_distance_to_target(loop.phase_at_infinity())) <= _ON_TARGET
    ):
        extra.append(math.inf)
    phases = np.unique(np.concatenate([phases, extra]))
    pm = np.degrees(loop.phase(gains)) + 180.0
    pm = np.mod(pm + 180.0, 360.0) - 180.0
    pm = np.where(pm == -180.0, 180.0, pm)
    logmag = loop.log_magnitude(np.where(np.isfinite(phases), phases, 1.0))
    logmag = np.where(phases == 0, loop.log_magnitude_at_zero() if loop.type == 0 else 0.0, logmag)
    logmag = np.where(np.isinf(phases), math.log(abs(loop.gain)), logmag)
    gm = np.exp(-logmag)
    p = loop.open_loop_unstable_poles()
    z = p - loop.winding(phases)
    degenerate = bool(np.any(np.abs(logmag) < 1e-12)) or (
        loop.tau > 0 and (loop.rolloff < 0 or (loop.rolloff == 0 and math.log(abs(loop.gain)) >= 0))
    )
    return Crossings(gains, pm, phases, gm, limit, round(z), p, degenerate)
