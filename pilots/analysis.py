r"""Linear pilot-vehicle analysis: margins, crossover, critical gain and PIO frequency.

The open loop is :math:`L(s) = Y_p(s)\,Y_c(s) = E(s)\,D(s)\,Y_c(s)` with the pilot's
equaliser E, its reaction delay D (exact :math:`e^{-s\tau}` or Padé-n :math:`P_n`) and
the controlled element :math:`Y_c` (the plant, with the sign that makes the loop a
*negative* feedback loop: input pitch error, output pitch attitude). The closed loop is
:math:`L/(1 + L)`.

Every rational factor is kept as zeros, poles and gain, so :math:`\log|L(j\omega)|` and the
*unwrapped* phase :math:`\angle L(j\omega)` are continuous, analytic sums (no grid
unwrapping): the exact delay adds :math:`-\omega\tau`, a Padé delay its factor angles.
:mod:`pilots.margins` finds every crossing (how, with which guarantees, and which phase
crossings of a delay loop are listed: see its docstring).

Definitions
-----------
Write the loop at pilot gain :math:`k K_p` as :math:`k L`, k > 0 a multiplier.

* **gain crossings** ``gain_crossings``: every ω > 0 with :math:`|L(j\omega)| = 1`, each with
  its phase margin :math:`PM = 180° + \angle L` wrapped into (−180°, 180°].
  ``crossover_rad_s``/``phase_margin_deg`` are the crossing with the smallest \|PM\| (the
  one closest to −1; e.g. not a low-frequency crossing caused by phugoid zeros).
* **phase crossings** ``phase_crossings``: every ω at which L is real and negative
  (:math:`\angle L = -180° \bmod 360°`), each with :math:`1/|L(j\omega)|`. ω = 0 counts
  when L(0) is finite and negative, ω = ∞ when L(∞) is (biproper, no delay).
* ``closed_loop_stable``: all closed-loop poles of :math:`L/(1+L)` in the open left
  half-plane, by the Nyquist criterion with the exact delay (``unstable_closed_loop_poles``
  = Z = P − W, see :mod:`pilots.margins`); for a Padé loop this equals the eigenvalue test
  of :func:`closed_loop_poles`. A loop with \|L\| = 1 at a phase crossing (on the boundary)
  or a neutral delay loop (\|L(j∞)\| ≥ 1 with a delay) is not called stable.
* Stability can change only where :math:`-1/k` meets the Nyquist curve, i.e. at
  :math:`k = 1/|L|` of a phase crossing, and each such crossing changes Z (by 2, by 1 at
  ω = 0 or ∞). So for a stable loop: ``gain_margin`` = the smallest :math:`1/|L| > 1`
  (the factor by which the gain can grow before the loop goes unstable),
  ``gain_margin_lower`` = the largest :math:`1/|L| < 1` (the factor, < 1, to which the
  gain can shrink; it exists for conditionally stable loops and for stabilised unstable
  plants). The loop is stable for every multiplier in (``gain_margin_lower``,
  ``gain_margin``). ``critical_gain`` = Kp × ``gain_margin`` and ``critical_gain_lower`` =
  Kp × ``gain_margin_lower``; ``pio_freq_rad_s`` is the phase-crossing frequency of
  ``gain_margin``, where the loop oscillates at the critical gain.
* When the closed loop is unstable (or degenerate), no margin is given (``None``):
  ``phase_margin_deg``, the gain margins, critical gains and PIO frequency would
  contradict the closed-loop poles; a warning says so (``warnings``; the CLI prints them
  to stderr). ``crossover_rad_s`` and the crossing lists are still given. Kp < 0 (the
  pilot pushing the wrong way: positive feedback) is warned about; with it L(0) < 0 and
  the ω = 0 crossing often sets the gain margin.

Conventions elsewhere
---------------------
* python-control ``stability_margins(L, returnall=True)`` returns the same lists: ``wc``
  and ``pm`` are ``gain_crossings`` (its PM is wrapped into [−180°, 180°)), ``w_180`` and
  ``gm`` are ``phase_crossings`` (it also counts ω = 0 when L(0) < 0, finds roots of the
  polynomial :math:`\Im\,L` so it handles rational loops only, not :math:`e^{-s\tau}`).
  Without ``returnall`` its ``gm`` is the crossing whose \|log GM\| is smallest (closest to
  0 dB, so it can be a *lower* margin < 1) and its ``pm`` the smallest \|PM\|; it does not
  check closed-loop stability.
* MATLAB ``allmargin`` lists ``GainMargin``/``GMFrequency``, ``PhaseMargin``/
  ``PMFrequency`` (the same two lists, delays included) and ``Stable`` (closed-loop
  stability, our ``closed_loop_stable``); ``margin`` "indicates the frequencies with gain
  margin closest to 0 dB and phase margin closest to 0°" (MathWorks ``margin`` page), like
  python-control. pitl's ``gain_margin``
  is instead the limit of gain *increase* and ``gain_margin_lower`` the limit of decrease,
  so for a loop with a single phase crossing with \|L\| < 1 all three agree.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from ._checks import check_order, check_positive
from .errors import ConfigError, ConfigTypeError
from .margins import RationalDelayLoop, crossings, factor_angles
from .models import PilotSpec
from .pade import PadeApproximant
from .plant import workable_polynomials
from .realisation import tf2ss

if TYPE_CHECKING:
    import control

DEFAULT_ORDERS = (1, 2, 4, 8)


# -- the plant -------------------------------------------------------------------------
@dataclass(frozen=True)
class Plant:
    """A validated SISO, proper, continuous-time plant as zeros, poles and gain.

    Build with :func:`as_plant`. ``matrices`` is a state-space realisation (for poles of
    the closed loop).

    Parameters
    ----------
    zeros, poles : ndarray
        Zeros and poles of Y_c (complex).
    gain : float
        Gain k of the factored form k·∏(s − z)/∏(s − p).
    matrices : tuple of ndarray
        A state-space realisation ``(A, B, C, D)``.
    """

    zeros: np.ndarray
    poles: np.ndarray
    gain: float
    matrices: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] = field(repr=False)

    def log_magnitude(self, omega: np.ndarray) -> np.ndarray:
        """:math:`\\ln|Y_c(j\\omega)|`.

        Parameters
        ----------
        omega : float or array_like
            Frequency ω in rad/s (≥ 0).
        """
        return _zpk_logmag(self.zeros, self.poles, self.gain, omega)

    def phase(self, omega: np.ndarray) -> np.ndarray:
        """Continuous phase of :math:`Y_c(j\\omega)` in rad (sum of factor angles).

        Parameters
        ----------
        omega : float or array_like
            Frequency ω in rad/s (≥ 0).
        """
        return _zpk_phase(self.zeros, self.poles, self.gain, omega)

    def frequency_response(self, omega: np.ndarray | float) -> np.ndarray:
        """:math:`Y_c(j\\omega)`.

        Parameters
        ----------
        omega : float or array_like
            Frequency ω in rad/s (≥ 0).
        """
        w = np.asarray(omega, dtype=float)
        return np.exp(self.log_magnitude(w) + 1j * self.phase(w))


def as_plant(plant: object) -> Plant:
    """Validate a plant: a python-control SISO system, a ``(num, den)`` pair or ``(A, B, C, D)``.

    ``(A, B, C, D)`` (SISO state-space matrices) avoids importing python-control.

    Parameters
    ----------
    plant : python-control system or (num, den)
        A continuous-time SISO ``LTI`` (transfer function or state space), or numerator
        and denominator coefficients, highest power first.

    Raises
    ------
    ValueError
        Empty or all-zero numerator/denominator, improper (numerator degree above the
        denominator's), non-finite coefficients, not SISO, or discrete-time.
    """
    if isinstance(plant, Plant):
        return plant
    if isinstance(plant, (tuple, list)) and len(plant) == 4:
        A, B, C, D = (np.atleast_2d(np.asarray(m, dtype=float)) for m in plant)
        if B.shape[1] != 1 or C.shape[0] != 1 or D.shape != (1, 1):
            raise ConfigError(f"plant (A, B, C, D) must be SISO, got B {B.shape}, C {C.shape}, D {D.shape}")
        return _plant_from_ss(A, B.reshape(-1, 1), C.reshape(1, -1), D)
    import control

    if isinstance(plant, control.StateSpace):
        _check_continuous_siso(plant)
        A, B, C, D = (np.atleast_2d(np.asarray(m, dtype=float)) for m in (plant.A, plant.B, plant.C, plant.D))
        return _plant_from_ss(A, B, C, D)
    if isinstance(plant, control.TransferFunction):
        _check_continuous_siso(plant)
        num, den = plant.num[0][0], plant.den[0][0]
    elif isinstance(plant, (tuple, list)) and len(plant) == 2:
        num, den = plant
    else:
        raise ConfigTypeError(f"plant must be a python-control system or a (num, den) pair, got {plant!r}")
    return _plant_from_tf(num, den)


def _check_continuous_siso(sys: control.LTI) -> None:
    if sys.ninputs != 1 or sys.noutputs != 1:
        raise ConfigError(f"plant must be SISO, got {sys.noutputs} outputs and {sys.ninputs} inputs")
    if sys.dt not in (0, None):
        raise ConfigError(f"plant must be continuous-time (dt = 0), got dt = {sys.dt}")


def _trimmed(coeffs: object, name: str) -> np.ndarray:
    c = np.atleast_1d(np.asarray(coeffs, dtype=float)).ravel()
    if c.size == 0:
        raise ConfigError(f"plant {name} is empty")
    if not np.all(np.isfinite(c)):
        raise ConfigError(f"plant {name} has non-finite coefficients: {c.tolist()}")
    nonzero = np.nonzero(c)[0]
    if nonzero.size == 0:
        raise ConfigError(f"plant {name} is zero")
    return c[nonzero[0] :]


def _plant_from_tf(num: object, den: object) -> Plant:
    checked = workable_polynomials(num, den)  # the one workable-range check (pilots.plant)
    n, d = np.asarray(checked.num, dtype=float), np.asarray(checked.den, dtype=float)
    A, B, C, D = (
        tf2ss(n, d)
        if d.size > 1
        else (np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), np.array([[n[0] / d[0]]]))
    )
    return Plant(np.roots(n), np.roots(d), float(n[0] / d[0]), (A, B, C, D))


def _plant_from_ss(A: np.ndarray, B: np.ndarray, C: np.ndarray, D: np.ndarray) -> Plant:
    n = A.shape[0]
    if A.size == 0 or n == 0:
        if D.size == 0 or D[0, 0] == 0:
            raise ConfigError("plant is empty (no states and zero feedthrough)")
        return Plant(np.zeros(0, complex), np.zeros(0, complex), float(D[0, 0]), (A, B, C, D))
    if not all(np.all(np.isfinite(m)) for m in (A, B, C, D)):
        raise ConfigError("plant state-space matrices have non-finite entries")
    poles = np.linalg.eigvals(A)
    # transmission zeros: finite generalised eigenvalues of the Rosenbrock pencil
    M = np.block([[A, B], [C, D]])
    N = np.zeros_like(M)
    N[:n, :n] = np.eye(n)
    from scipy.linalg import eigvals  # here: ~0.16 s to import, and `import pilots` should stay light

    alpha, beta = eigvals(M, N, homogeneous_eigvals=True)
    scale = np.max(np.abs(M))
    finite = np.abs(beta) > 1e-10 * np.maximum(np.abs(alpha), 1e-300) * max(1.0, 1.0 / scale)
    zeros = alpha[finite] / beta[finite]
    zeros = zeros[np.abs(zeros) < 1e8 * max(1.0, np.max(np.abs(poles)))]
    # gain: match the response at a frequency away from poles and zeros
    w0 = 1.234567 * max(1.0, float(np.median(np.abs(np.concatenate([poles, zeros, [1.0]])))))
    g = (C @ np.linalg.solve(1j * w0 * np.eye(n) - A, B) + D)[0, 0]
    if g == 0:
        raise ConfigError("plant is zero (no path from input to output)")
    shape = np.exp(
        _zpk_logmag(zeros, poles, 1.0, np.array([w0])) + 1j * _zpk_phase(zeros, poles, 1.0, np.array([w0]))
    )[0]
    gain = g / shape
    return Plant(zeros, poles, float(gain.real), (A, B, C, D))


def _zpk_logmag(zeros: np.ndarray, poles: np.ndarray, gain: float, omega: np.ndarray) -> np.ndarray:
    jw = 1j * np.asarray(omega, dtype=float)[..., None]
    with np.errstate(divide="ignore"):
        return (
            np.log(abs(gain))
            + np.sum(np.log(np.abs(jw - zeros)), axis=-1)
            - np.sum(np.log(np.abs(jw - poles)), axis=-1)
        )


def _zpk_phase(zeros: np.ndarray, poles: np.ndarray, gain: float, omega: np.ndarray) -> np.ndarray:
    # continuous in w >= 0 unless a zero or pole lies on the positive imaginary axis
    jw = 1j * np.asarray(omega, dtype=float)[..., None]
    base = 0.0 if gain > 0 else -math.pi
    return (
        base
        + np.sum(factor_angles(jw, np.asarray(zeros, dtype=complex)), axis=-1)
        - np.sum(factor_angles(jw, np.asarray(poles, dtype=complex)), axis=-1)
    )


# -- the open loop ---------------------------------------------------------------------
class OpenLoop:
    """:math:`L(j\\omega)` of a pilot and a plant, with the exact delay or Padé-n.

    Parameters
    ----------
    spec : PilotSpec
        The pilot (its ``delay`` gives τ; the delay's own kind is not used).
    plant : Plant or python-control system or (num, den)
        The controlled element Yc (negative-feedback sign).
    order : int, optional
        Padé order; ``None`` uses the exact delay :math:`e^{-j\\omega\\tau}`.
    """

    def __init__(self, spec: PilotSpec, plant: object, order: int | None = None) -> None:
        self.spec = spec
        self.plant = as_plant(plant)
        self.order = None if order is None else check_order(order)
        num, den = spec.equaliser_polynomials()
        n, d = _trimmed(num, "pilot numerator"), _trimmed(den, "pilot denominator")
        self._eq = (np.roots(n), np.roots(d), float(n[0] / d[0]))
        self.tau = 0.0 if spec.delay.kind == "none" else check_positive(spec.delay.tau, "tau")
        if self.order is not None and self.tau == 0.0:
            raise ConfigError("a Padé model needs a pilot delay, but the pilot's delay kind is 'none'")
        self._pade = PadeApproximant(self.tau, self.order) if self.order is not None else None

    @property
    def kp(self) -> float:
        """The pilot gain Kp."""
        kp = self.spec.params["Kp"]
        assert isinstance(kp, float)  # validated by PilotSpec
        return kp

    def log_magnitude(self, omega: np.ndarray | float) -> np.ndarray:
        """:math:`\\ln|L(j\\omega)|` (the delay is all-pass).

        Parameters
        ----------
        omega : float or array_like
            Frequency ω in rad/s (≥ 0).
        """
        w = np.asarray(omega, dtype=float)
        return _zpk_logmag(*self._eq, w) + self.plant.log_magnitude(w)

    def phase(self, omega: np.ndarray | float) -> np.ndarray:
        """Unwrapped, continuous phase of :math:`L(j\\omega)` in rad.

        Parameters
        ----------
        omega : float or array_like
            Frequency ω in rad/s (≥ 0).
        """
        w = np.asarray(omega, dtype=float)
        value = _zpk_phase(*self._eq, w) + self.plant.phase(w)
        if self._pade is not None:
            return value + self._pade.phase(w)
        return value - w * self.tau

    def frequency_response(self, omega: np.ndarray | float) -> np.ndarray:
        """:math:`L(j\\omega)`.

        Parameters
        ----------
        omega : float or array_like
            Frequency ω in rad/s (≥ 0).
        """
        w = np.asarray(omega, dtype=float)
        return np.exp(self.log_magnitude(w) + 1j * self.phase(w))

    def corner_frequencies(self) -> np.ndarray:
        """|poles| and |zeros| of the rational factors (nonzero ones), rad/s."""
        parts = [self._eq[0], self._eq[1], self.plant.zeros, self.plant.poles]
        c = np.abs(np.concatenate([np.asarray(p, dtype=complex) for p in parts] + [np.zeros(0)]))
        return c[c > 0]

    def rational_delay_loop(self) -> RationalDelayLoop:
        """L as zeros, poles and gain (the Padé delay's among them) and the exact delay τ."""
        zeros = [self._eq[0], self.plant.zeros]
        poles = [self._eq[1], self.plant.poles]
        gain = self._eq[2] * self.plant.gain
        if self._pade is not None:
            zeros.append(self._pade.zeros)
            poles.append(self._pade.poles)
            gain *= (-1.0) ** self._pade.order  # P_n(s) = (-1)^n prod(s + p) / prod(s - p)
        return RationalDelayLoop(
            np.concatenate(zeros), np.concatenate(poles), gain, self.tau if self._pade is None else 0.0
        )


@dataclass(frozen=True)
class Margins:
    """Stability margins of one open loop (``None``: does not exist); see the module docstring.

    ``gain_crossings`` holds ``(ω, phase margin in deg)`` for every :math:`|L| = 1`,
    ``phase_crossings`` ``(ω, 1/|L|)`` for every crossing of the negative real axis (ω may be
    0 or ∞), complete up to ``phase_limit_rad_s``.

    Parameters
    ----------
    crossover_rad_s : float or None
        Gain-crossover frequency of the headline phase margin.
    phase_margin_deg : float or None
        Phase margin in degrees.
    gain_margin : float or None
        Factor by which the gain can grow before the loop is neutrally stable.
    critical_gain : float or None
        Kp × ``gain_margin``.
    pio_freq_rad_s : float or None
        Phase-crossover frequency of ``gain_margin`` (the oscillation at the critical gain).
    gain_crossings_rad_s, phase_crossings_rad_s : tuple of float
        Every gain and phase crossing frequency.
    gain_crossings, phase_crossings : tuple of (float, float)
        ``(ω, phase margin in deg)`` and ``(ω, 1/|L|)`` at every crossing.
    gain_margin_lower, critical_gain_lower : float or None
        The limit of gain decrease (a factor < 1) and Kp times it.
    closed_loop_stable : bool
        All closed-loop poles in the open left half-plane.
    unstable_closed_loop_poles, open_loop_unstable_poles : int
        Right-half-plane pole counts of the closed and the open loop.
    phase_limit_rad_s : float or None
        The phase-crossing list is complete up to this frequency.
    warnings : tuple of str
        Why headline numbers may mislead (they contradict the closed-loop poles).
    """

    crossover_rad_s: float | None
    phase_margin_deg: float | None
    gain_margin: float | None
    critical_gain: float | None
    pio_freq_rad_s: float | None
    gain_crossings_rad_s: tuple[float, ...] = ()
    phase_crossings_rad_s: tuple[float, ...] = ()
    gain_crossings: tuple[tuple[float, float], ...] = ()
    phase_crossings: tuple[tuple[float, float], ...] = ()
    gain_margin_lower: float | None = None
    critical_gain_lower: float | None = None
    closed_loop_stable: bool = True
    unstable_closed_loop_poles: int = 0
    open_loop_unstable_poles: int = 0
    phase_limit_rad_s: float | None = None
    warnings: tuple[str, ...] = ()

    def to_dict(self) -> dict[str, object]:
        """Headline numbers, every crossing, stability and warnings (JSON-ready)."""
        return {
            "crossover_rad_s": self.crossover_rad_s,
            "phase_margin_deg": self.phase_margin_deg,
            "gain_margin": self.gain_margin,
            "critical_gain": self.critical_gain,
            "pio_freq_rad_s": self.pio_freq_rad_s,
            "gain_margin_lower": self.gain_margin_lower,
            "critical_gain_lower": self.critical_gain_lower,
            "closed_loop_stable": self.closed_loop_stable,
            "unstable_closed_loop_poles": self.unstable_closed_loop_poles,
            "open_loop_unstable_poles": self.open_loop_unstable_poles,
            "gain_crossings": [{"omega_rad_s": w, "phase_margin_deg": pm} for w, pm in self.gain_crossings],
            "phase_crossings": [{"omega_rad_s": w, "gain_margin": gm} for w, gm in self.phase_crossings],
            "phase_crossings_complete_to_rad_s": self.phase_limit_rad_s,
            "warnings": list(self.warnings),
        }


def margins(loop: OpenLoop) -> Margins:
    """Every crossing of ``loop``, its headline margins and its closed-loop stability.

    Parameters
    ----------
    loop : OpenLoop
        The open loop L = pilot × controlled element.
    """
    if loop.kp == 0:
        raise ConfigError("Kp = 0 opens the loop: margins need a nonzero pilot gain Kp, got 0")
    c = crossings(loop.rational_delay_loop())
    gains = tuple((float(w), float(p)) for w, p in zip(c.gain, c.phase_margins_deg, strict=True))
    phases = tuple((float(w), float(g)) for w, g in zip(c.phase, c.gain_margins, strict=True))
    stable = c.unstable_poles == 0 and not c.degenerate
    warnings = []
    if loop.kp < 0:
        warnings.append(f"Kp = {loop.kp:g} < 0: the pilot pushes the wrong way (positive feedback)")
    if c.degenerate:
        warnings.append(
            "the loop sits on the stability boundary or is a neutral/advanced delay "
            "system (|L(j∞)| >= 1 with a delay): no margins"
        )
    elif not stable:
        warnings.append(
            f"the closed loop is unstable at Kp = {loop.kp:g} "
            f"({c.unstable_poles} right-half-plane poles by the Nyquist criterion): no margins"
        )
    crossover = pm = gm = pio = crit = gm_lo = crit_lo = None
    if gains:
        i = int(np.argmin(np.abs(c.phase_margins_deg)))
        crossover = gains[i][0]
        pm = gains[i][1] if stable else None
    if stable:
        up = [(g, w) for w, g in phases if g > 1.0]
        down = [(g, w) for w, g in phases if g < 1.0]
        if up:
            gm, pio = min(up)
            crit = gm * loop.kp
        if down:
            gm_lo = max(down)[0]
            crit_lo = gm_lo * loop.kp
    return Margins(
        crossover,
        pm,
        gm,
        crit,
        pio,
        tuple(w for w, _ in gains),
        tuple(w for w, _ in phases),
        gains,
        phases,
        gm_lo,
        crit_lo,
        stable,
        c.unstable_poles,
        c.open_loop_unstable_poles,
        c.phase_limit,
        tuple(warnings),
    )


# -- closed loop (Padé-n) ---------------------------------------------------------------
Matrices = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]


def _series(first: Matrices, second: Matrices) -> Matrices:
    """y = second(first(u)) for SISO (A, B, C, D)."""
    A1, B1, C1, D1 = first
    A2, B2, C2, D2 = second
    n1, n2 = A1.shape[0], A2.shape[0]
    A = np.block([[A1, np.zeros((n1, n2))], [B2 @ C1, A2]])
    B = np.vstack([B1, B2 @ D1])
    C = np.hstack([D2 @ C1, C2])
    return A, B, C, D2 @ D1


def open_loop_state_space(spec: PilotSpec, plant: object, order: int) -> Matrices:
    """(A, B, C, D) of E(s)·P_n(s)·Yc(s): equaliser, balanced Padé cascade, plant.

    Parameters
    ----------
    spec : PilotSpec
        The pilot (its delay's τ is used; its delay kind is not).
    plant : python-control system or (num, den)
        The controlled element Y_c, see :func:`as_plant`.
    order : int
        Padé order n of the delay model.
    """
    p = as_plant(plant)
    num, den = spec.equaliser_polynomials()
    n, d = _trimmed(num, "pilot numerator"), _trimmed(den, "pilot denominator")
    if d.size > 1:
        A1, B1, C1, D1 = (np.atleast_2d(m) for m in tf2ss(n, d))
        eq = (A1, B1, C1, D1)
    else:
        eq = (np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), np.array([[n[0] / d[0]]]))
    delay = PadeApproximant(check_positive(spec.delay.tau, "tau"), check_order(order)).state_space()
    A, B, C, D = (np.atleast_2d(np.asarray(m, dtype=float)) for m in p.matrices)
    return _series(_series(eq, delay), (A, B.reshape(-1, 1), C.reshape(1, -1), D.reshape(1, 1)))


def closed_loop_poles(spec: PilotSpec, plant: object, order: int) -> np.ndarray:
    """Poles of L/(1 + L) with the Padé-n delay, sorted by decreasing real part.

    Parameters
    ----------
    spec : PilotSpec
        The pilot (its delay's τ is used; its delay kind is not).
    plant : python-control system or (num, den)
        The controlled element Y_c, see :func:`as_plant`.
    order : int
        Padé order n of the delay model.

    Raises
    ------
    ValueError
        If the loop is algebraically ill-posed (1 + D = 0).
    """
    A, B, C, D = open_loop_state_space(spec, plant, order)
    den = 1.0 + D[0, 0]
    if abs(den) < 1e-12:
        raise ConfigError("the closed loop is ill-posed: the open loop's feedthrough is -1")
    poles = np.linalg.eigvals(A - B @ C / den)
    return poles[np.lexsort((-poles.imag, -poles.real))]


# -- analysis of a set of orders --------------------------------------------------------
@dataclass(frozen=True)
class PadeLoop:
    """Margins and closed-loop poles with the Padé-n delay.

    Parameters
    ----------
    order : int
        Padé order n.
    margins : Margins
        Margins of the loop with the Padé-n delay.
    closed_loop_poles : ndarray
        Poles of L/(1 + L), sorted by decreasing real part.
    """

    order: int
    margins: Margins
    closed_loop_poles: np.ndarray = field(repr=False)

    @property
    def stable(self) -> bool:
        """All closed-loop poles in the open left half-plane."""
        return bool(np.all(self.closed_loop_poles.real < 0))

    def to_dict(self) -> dict[str, object]:
        """:meth:`Margins.to_dict` plus ``closed_loop_poles`` as ``[[re, im], ...]``."""
        out = self.margins.to_dict()
        out["closed_loop_poles"] = [[float(p.real), float(p.imag)] for p in self.closed_loop_poles]
        return out


@dataclass(frozen=True)
class LoopAnalysis:
    """Exact-delay margins and one :class:`PadeLoop` per Padé order.

    Parameters
    ----------
    spec : PilotSpec
        The pilot analysed.
    exact : Margins
        Margins with the exact delay.
    orders : mapping of int to PadeLoop
        One entry per Padé order.
    """

    spec: PilotSpec
    exact: Margins
    orders: Mapping[int, PadeLoop]

    def to_dict(self) -> dict[str, object]:
        """``{"exact": {...}, "orders": {"2": {... "closed_loop_poles": [[re, im], ...]}}}``."""
        return {
            "exact": self.exact.to_dict(),
            "orders": {str(n): loop.to_dict() for n, loop in self.orders.items()},
        }


def analyze(spec: PilotSpec, plant: object, orders: Iterable[int] = DEFAULT_ORDERS) -> LoopAnalysis:
    """Margins with the exact delay and, per Padé order, margins and closed-loop poles.

    Parameters
    ----------
    spec : PilotSpec
        The pilot (kind, parameters and delay τ).
    plant : python-control system or (num, den)
        The controlled element Y_c, see :func:`as_plant`.
    orders : iterable of int
        Padé orders to analyse besides the exact delay.

    Examples
    --------
    >>> from pilots import DelaySpec, PilotSpec
    >>> spec = PilotSpec("P-TD", {"Kp": 2.0}, DelaySpec("exact", 0.2))
    >>> a = analyze(spec, ([1.0], [1.0, 0.0]), orders=[4])
    >>> round(a.exact.phase_margin_deg, 6), round(a.exact.gain_margin, 6)
    (67.081688, 3.926991)
    """
    p = as_plant(plant)
    exact = margins(OpenLoop(spec, p))
    rows = {}
    for n in orders:
        n = check_order(n)
        rows[n] = PadeLoop(n, margins(OpenLoop(spec, p, n)), closed_loop_poles(spec, p, n))
    return LoopAnalysis(spec, exact, rows)


def gain_for_crossover(spec: PilotSpec, plant: object, omega_c: float) -> PilotSpec:
    """The pilot with Kp chosen so that :math:`|L(j\\omega_c)| = 1` (crossover at ωc).

    L is linear in Kp and the delay is all-pass, so Kp_new = Kp / |L(jωc)|.

    Parameters
    ----------
    spec : PilotSpec
        The pilot whose Kp is replaced.
    plant : python-control system or (num, den)
        The controlled element Y_c, see :func:`as_plant`.
    omega_c : float
        Wanted crossover frequency ωc in rad/s (> 0).
    """
    omega_c = check_positive(omega_c, "crossover frequency")
    loop = OpenLoop(spec, plant)
    kp = loop.kp / math.exp(float(loop.log_magnitude(omega_c)))
    if not math.isfinite(kp) or kp == 0:
        raise ConfigError(
            f"crossover frequency {omega_c:g} rad/s cannot be reached: |L| there is "
            f"{math.exp(float(loop.log_magnitude(omega_c))):g}, so no finite nonzero "
            "pilot gain gives |L| = 1"
        )
    return spec.with_params(Kp=kp)
