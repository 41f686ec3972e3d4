r"""The aircraft response θ/δ times a transport delay, exact or Padé-n, as one object.

Every criterion of :mod:`pilots.hq` reads the frequency response of
:math:`G(s) = Y(s)\,D(s)`: Y a rational, stable, proper θ/δe (or θ/F_s) and D the
aircraft-side delay, exact :math:`e^{-s\tau}` or its Padé-n :math:`P_n(s)`. G is a
:class:`pilots.margins.RationalDelayLoop` (a Padé delay enters as its own zeros and
poles, as in :meth:`pilots.analysis.OpenLoop.rational_delay_loop`), so magnitude and
*continuous* phase are analytic sums and crossings come from :mod:`pilots.margins`.

Slow divergence. A real right-half-plane pole a with a time to double of at least
:data:`SLOW_DIVERGENCE_T2_S` (the speed/altitude mode some trimmed airframes have) is
replaced by −a (G times (s − a)/(s + a), which tends to 1 for ω ≫ a): |G| is unchanged and the phase changes by 2 atan(a/ω), under 14° at the
0.1 rad/s low end of the LOES band and under 1.3° above 1 rad/s for the slowest allowed
divergence (a = ln 2/55 s); ``reflected`` lists them. Any faster instability is bad input.

Sign. The criteria read the response to a nose-up command: the low-frequency phase is
0° (type 0, e.g. with the phugoid) or −90° (an attitude integrator). A plant given with
the opposite sign (the JSBSim θ/δe, where positive elevator is nose-down) is negated;
``flipped`` says so.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from pilots.analysis import Plant, as_plant
from pilots.errors import ConfigError
from pilots.margins import RationalDelayLoop
from pilots.pade import PadeApproximant
from pilots.plant import workable_polynomials

_STABLE_TOL = 1e-9  # Re p below this times |p| is on the axis (only p = 0 is allowed there)
SLOW_DIVERGENCE_T2_S = 55.0
"""A real pole in the right half-plane whose time to double is at least this (MIL-F-8785C
3.2.1.2: an unstable phugoid with T2 >= 55 s is still Level 3) is a slow divergence
(a speed/altitude mode of a trimmed airframe), not an unstable aircraft."""


def check_stable(plant: Plant, name: str = "plant") -> NDArray[np.float64]:
    """The slowly divergent real poles of ``plant`` (see :data:`SLOW_DIVERGENCE_T2_S`).

    Raises :class:`~pilots.errors.ConfigError` if any other pole is not in the open left
    half-plane or at the origin (an attitude integrator).

    Parameters
    ----------
    plant : Plant
        The rational θ/δ.
    name : str, optional
        What the error message calls it.
    """
    p = np.asarray(plant.poles, dtype=complex)
    scale = max(1.0, float(np.max(np.abs(p)))) if p.size else 1.0
    origin = np.abs(p) <= 1e-12 * scale
    right = ~origin & (p.real >= -_STABLE_TOL * np.abs(p))
    slow = right & (p.imag == 0) & (p.real > 0) & (p.real <= math.log(2) / SLOW_DIVERGENCE_T2_S)
    bad = p[right & ~slow]
    if bad.size:
        worst = bad[np.argmax(bad.real)]
        raise ConfigError(
            f"{name} must be stable (poles in the left half-plane or at 0, or a real divergence "
            f"with time to double >= {SLOW_DIVERGENCE_T2_S:g} s), got a pole at {worst.real:.6g}{worst.imag:+.6g}j"
        )
    return p[slow].real


def delay_factor(
    tau: float, order: int | None
) -> tuple[NDArray[np.complex128], NDArray[np.complex128], float, float]:
    """(zeros, poles, gain factor, exact delay) of the delay model: none, exact or Padé-n.

    Parameters
    ----------
    tau : float
        Delay in s (0: none).
    order : int or None
        Padé order; None: the exact delay.
    """
    if tau == 0.0:
        return np.zeros(0, complex), np.zeros(0, complex), 1.0, 0.0
    if order is None:
        return np.zeros(0, complex), np.zeros(0, complex), 1.0, float(tau)
    pade = PadeApproximant(tau, order)
    return pade.zeros, pade.poles, (-1.0) ** pade.order, 0.0


@dataclass(frozen=True)
class DelayedResponse:
    """:math:`G(s) = Y(s)\\,D(s)`: the (sign-normalised) plant times the delay model.

    Build with :func:`delayed_response`. ``order`` None is the exact delay.

    Attributes
    ----------
    plant : Plant
        θ/δ as given (slow divergences reflected, see the module docstring).
    tau : float
        Aircraft-side delay in s.
    order : int or None
        Padé order of the delay; None: exact.
    loop : RationalDelayLoop
        G as one rational-times-delay loop (sign-normalised, Padé zeros and poles included).
    flipped : bool
        Whether the plant was negated to the nose-up sign.
    branch : float
        Multiple of 2π subtracted from the loop's phase.
    reflected : tuple of float
        Slowly divergent real poles a > 0, used as −a.
    """

    plant: Plant
    tau: float
    order: int | None
    loop: RationalDelayLoop
    flipped: bool
    branch: float = 0.0  # subtracted from the loop's phase (a multiple of 2 pi)
    reflected: tuple[float, ...] = ()  # slowly divergent real poles a > 0, used as -a

    def log_magnitude(self, omega: ArrayLike) -> NDArray[np.float64]:
        """:math:`\\ln|G(j\\omega)|`.

        Parameters
        ----------
        omega : float or array_like
            Frequency ω in rad/s (≥ 0).
        """
        return self.loop.log_magnitude(omega)

    def magnitude_db(self, omega: ArrayLike) -> NDArray[np.float64]:
        """:math:`20\\log_{10}|G(j\\omega)|`.

        Parameters
        ----------
        omega : float or array_like
            Frequency ω in rad/s (≥ 0).
        """
        return self.loop.log_magnitude(omega) * (20.0 / math.log(10.0))

    def phase(self, omega: ArrayLike) -> NDArray[np.float64]:
        """Continuous phase of G in rad (from the low-frequency value 0 or −π/2).

        Parameters
        ----------
        omega : float or array_like
            Frequency ω in rad/s (≥ 0).
        """
        return self.loop.phase(omega) - self.branch

    def phase_deg(self, omega: ArrayLike) -> NDArray[np.float64]:
        """Continuous phase of G in degrees.

        Parameters
        ----------
        omega : float or array_like
            Frequency ω in rad/s (≥ 0).
        """
        return np.degrees(self.phase(omega))

    def frequency_response(self, omega: ArrayLike) -> NDArray[np.complex128]:
        """:math:`G(j\\omega)`.

        Parameters
        ----------
        omega : float or array_like
            Frequency ω in rad/s (≥ 0).
        """
        return np.exp(self.loop.log_magnitude(omega) + 1j * self.phase(omega))

    def with_gain(self, factor: float) -> RationalDelayLoop:
        """G scaled by ``factor`` > 0 (for crossings of |G| = 1/factor).

        Parameters
        ----------
        factor : float
            Positive gain factor.
        """
        lp = self.loop
        return RationalDelayLoop(lp.zeros, lp.poles, lp.gain * factor, lp.tau)

    def phase_crossing(self, target_rad: float, below: float = math.inf, last: bool = False) -> float | None:
        """The lowest (``last``: highest) ω < ``below`` where the continuous phase equals
        ``target_rad`` exactly (not mod 2π); None if there is none.

        :meth:`pilots.margins.RationalDelayLoop.phase_crossings` lists every crossing of
        the target mod 2π; of those, the ones on the branch of the continuous phase that
        equals the target are kept. The margins search covers the low end for any target
        at least π/2 away from the low-frequency phase (0 or −π/2 here, targets −3π/4 and
        −π), see its docstring.

        Parameters
        ----------
        target_rad : float
            Phase in rad.
        below : float, optional
            Only crossings below this frequency (rad/s) count.
        last : bool, optional
            The highest crossing instead of the lowest.
        """
        w, _ = self.loop.phase_crossings(0.0, target_rad + self.branch)
        w = w[(w > 0) & np.isfinite(w) & (w < below)]
        if w.size == 0:
            return None
        on = np.abs(self.phase(w) - target_rad) < 1e-6
        w = w[on]
        if w.size == 0:
            return None
        return float(w[-1] if last else w[0])


def delayed_response(plant: object, tau: float = 0.0, order: int | None = None) -> DelayedResponse:
    """Validate ``plant`` (stable, proper; see :func:`pilots.analysis.as_plant`) and add the delay.

    A ``(num, den)`` pair must be within the workable range of
    :func:`pilots.plant.workable_polynomials`.

    Parameters
    ----------
    plant : Plant, python-control system or (num, den)
        θ/δ (highest power first for ``(num, den)``).
    tau : float
        Aircraft-side transport delay in s (0: none; then ``order`` is ignored).
    order : int, optional
        Padé order standing in for the delay; None: exact.
    """
    if isinstance(plant, (tuple, list)) and len(plant) == 2:
        checked = workable_polynomials(*plant)
        plant = (checked.num, checked.den)
    p = as_plant(plant)
    slow = check_stable(p)
    if slow.size:
        # reflected into the left half-plane (module docstring)
        poles = np.asarray(p.poles, dtype=complex).copy()
        for a in slow:
            poles[np.argmin(np.abs(poles - a))] = -a
        p = Plant(p.zeros, poles, p.gain, p.matrices)
    if not (isinstance(tau, (int, float)) and math.isfinite(tau) and tau >= 0):
        raise ConfigError(f"delay must be a finite number >= 0 s, got {tau!r}")
    dz, dp, dg, exact = delay_factor(float(tau), order)
    base = RationalDelayLoop(p.zeros, p.poles, p.gain, 0.0)
    # a right-half-plane zero's factor angle starts at pi (it tends to pi/2 like a left one)
    rhp = math.pi * int(np.sum(base.zeros.real > 0))
    p0 = base.phase_at_zero() - base.type * math.pi / 2 - rhp  # 0 mod 2 pi for the nose-up sign
    flipped = abs(math.remainder(p0, 2 * math.pi)) > math.pi / 2
    gain = -p.gain if flipped else p.gain
    loop = RationalDelayLoop(np.concatenate([p.zeros, dz]), np.concatenate([p.poles, dp]), gain * dg, exact)
    # the factor angles of right-half-plane zeros (the plant's, Padé's) start at pi: shift
    # the branch so that the phase is the one of the left-half-plane equivalent above them
    offset = loop.phase_at_zero() - loop.type * math.pi / 2 - rhp
    branch = 2 * math.pi * round(offset / (2 * math.pi))
    return DelayedResponse(p, float(tau), order, loop, flipped, branch, tuple(float(a) for a in slow))
