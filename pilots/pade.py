r"""The continuous Padé approximant of the delay :math:`e^{-s\tau}` of order n.

``PadeApproximant(tau, order)`` gives poles, zeros, frequency response, the paper's
error bound (2.9) and a continuous state-space realisation built as a **balanced
all-pass cascade**: each real pole :math:`-a` gives the section
:math:`(a - z)/(a + z)` with :math:`(A, B, C, D) = (-a, \sqrt{2a}, \sqrt{2a}, -1)`,
each pair :math:`-\sigma \pm j\omega` (radius r) gives
:math:`(z^2 - 2\sigma z + r^2)/(z^2 + 2\sigma z + r^2)` with

.. math:: A = \begin{bmatrix}-2\sigma & -r\\ r & 0\end{bmatrix},\;
          B = \begin{bmatrix}2\sqrt\sigma\\0\end{bmatrix},\;
          C = \begin{bmatrix}-2\sqrt\sigma & 0\end{bmatrix},\; D = 1.

Every section has controllability and observability Gramians equal to the identity,
and so does their series connection. Hence :math:`A + A^T = -BB^T \preceq 0`: the
realisation is dissipative, :math:`\|e^{At}\|_2 \le 1`, and every exact
discretisation of it is a contraction — stable for every order.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ._checks import check_delay, check_order, check_positive
from .errors import ConfigError
from .pade_poles import clear_pole_cache, scaled_poles

if TYPE_CHECKING:
    import control

_CHUNK = 2_000_000  # frequency points x poles evaluated at once


def pade_phase(omega: np.ndarray | float, tau: float, order: int) -> np.ndarray:
    r"""Unwrapped phase :math:`\varphi_n(\omega)` of :math:`P_n(j\omega)` in rad.

    With scaled poles :math:`z_k = -\sigma_k + j\beta_k` and :math:`x = \omega\tau`,
    :math:`\varphi_n = -\sum_k [\arctan((x + \beta_k)/\sigma_k) + \arctan((x - \beta_k)/\sigma_k)]`;
    evaluated in chunks, so any grid size fits in memory.

    Parameters
    ----------
    omega : float or array_like
        Frequency ω in rad/s (≥ 0).
    tau : float
        Delay τ in s.
    order : int
        Padé order n.
    """
    tau = check_delay(tau, "tau")
    z = scaled_poles(check_order(order))
    upper = z[z.imag >= 0]
    weight = np.where(upper.imag > 0, 2.0, 1.0)
    sigma, beta = -upper.real, upper.imag
    x = np.asarray(omega, dtype=float) * tau
    flat = x.ravel()
    out = np.empty(flat.shape)
    step = max(1, _CHUNK // upper.size)
    for i in range(0, flat.size, step):
        xs = flat[i : i + step, None]
        out[i : i + step] = -np.sum(
            weight * (np.arctan((xs + beta) / sigma) + np.arctan((xs - beta) / sigma)), axis=-1
        )
    return out.reshape(x.shape)


def error_bound(omega: np.ndarray | float, tau: float, order: int) -> np.ndarray:
    r"""Upper bound (2.9) on :math:`|e^{-j\omega\tau} - P_n(j\omega)|`.

    .. math:: 2\left(\frac{e\,\omega\tau}{4n}\right)^{2n+1} \text{ for }
              \omega \le \frac{4n}{e\tau}, \quad 2 \text{ otherwise.}

    Evaluated in log space, so it neither overflows nor underflows to a wrong value.

    Parameters
    ----------
    omega : float or array_like
        Frequency ω in rad/s (≥ 0).
    tau : float
        Delay τ in s.
    order : int
        Padé order n.
    """
    tau = check_delay(tau, "tau")
    n = check_order(order)
    w = np.abs(np.asarray(omega, dtype=float))
    ratio = np.e * w * tau / (4 * n)
    with np.errstate(divide="ignore"):
        log_bound = np.log(2.0) + (2 * n + 1) * np.log(ratio)
    return np.where(ratio <= 1.0, np.exp(np.minimum(log_bound, np.log(2.0))), 2.0)


def clear_caches() -> None:
    """Forget the cached poles and scaled cascade realisations of every order.

    The next build of each order then starts cold, as in a fresh process (for timing it;
    results do not depend on the caches).
    """
    clear_pole_cache()
    _scaled_cascade.cache_clear()


@functools.cache
def _scaled_cascade(order: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """Balanced all-pass cascade realisation in the scaled variable z = s*tau."""
    sections = []
    poles = scaled_poles(order)
    for p in poles:
        if p.imag > 0:
            sigma, radius = -p.real, abs(p)
            root = np.sqrt(sigma)
            sections.append(
                (
                    np.array([[-2 * sigma, -radius], [radius, 0.0]]),
                    np.array([2 * root, 0.0]),
                    np.array([-2 * root, 0.0]),
                    1.0,
                )
            )
        elif p.imag == 0:
            a = -p.real
            root = np.sqrt(2 * a)
            sections.append((np.array([[-a]]), np.array([root]), np.array([root]), -1.0))
    n = order
    A = np.zeros((n, n))
    B = np.zeros(n)
    C = np.zeros(n)
    D = 1.0
    # series connection: x' = A x + B u, y = C x + D u, section by section
    i = 0
    for As, Bs, Cs, Ds in sections:
        m = As.shape[0]
        blk = slice(i, i + m)
        A[blk, blk] = As
        # the section's input is the previous output y = C[:i] x + D u
        A[blk, :i] = np.outer(Bs, C[:i])
        B[blk] = Bs * D
        C[:i] = Ds * C[:i]
        C[blk] = Cs
        D = Ds * D
        i += m
    for arr in (A, B, C):
        arr.setflags(write=False)
    return A, B, C, D


@dataclass(frozen=True)
class PadeApproximant:
    r"""Diagonal [n/n] Padé approximant :math:`P_n(s)` of :math:`e^{-s\tau}`.

    Parameters
    ----------
    tau : float
        Delay in seconds, in [1e-4, 10] (:func:`pilots._checks.check_delay`).
    order : int
        Order n, 1 <= n <= 500.

    Examples
    --------
    >>> p = PadeApproximant(0.5, 1)
    >>> p.poles
    array([-4.+0.j])
    >>> round(float(abs(p.frequency_response(3.0))), 12)
    1.0
    """

    tau: float
    order: int

    def __post_init__(self) -> None:
        object.__setattr__(self, "tau", check_delay(self.tau, "tau"))
        object.__setattr__(self, "order", check_order(self.order))

    @property
    def poles(self) -> np.ndarray:
        """Poles in s (rad/s): the scaled poles divided by tau."""
        return scaled_poles(self.order) / self.tau

    @property
    def zeros(self) -> np.ndarray:
        """Zeros in s: the mirror images ``-poles`` (all-pass)."""
        return -self.poles

    def frequency_response(self, omega: np.ndarray | float) -> np.ndarray:
        """:math:`P_n(j\\omega)` as a product of all-pass factors (stable to n = 500).

        Parameters
        ----------
        omega : float or array_like
            Frequency ω in rad/s (≥ 0).
        """
        jw = 1j * np.asarray(omega, dtype=float)[..., None] * self.tau
        z = scaled_poles(self.order)
        return np.prod((-jw - z) / (jw - z), axis=-1)

    def phase(self, omega: np.ndarray | float) -> np.ndarray:
        """Unwrapped phase of :math:`P_n(j\\omega)` in rad; see :func:`pade_phase`.

        Parameters
        ----------
        omega : float or array_like
            Frequency ω in rad/s (≥ 0).
        """
        return pade_phase(omega, self.tau, self.order)

    def error(self, omega: np.ndarray | float) -> np.ndarray:
        r""":math:`|e^{-j\omega\tau} - P_n(j\omega)|`, accurate down to ~eps·(n + ωτ).

        Both terms have modulus 1, so the error is :math:`2|\sin(\Delta\phi/2)|` with
        :math:`\Delta\phi` the phase error, computed without cancellation.

        Parameters
        ----------
        omega : float or array_like
            Frequency ω in rad/s (≥ 0).
        """
        w = np.asarray(omega, dtype=float)
        dphi = self.phase(w) + w * self.tau
        return 2.0 * np.abs(np.sin(0.5 * dphi))

    def error_bound(self, omega: np.ndarray | float) -> np.ndarray:
        """The paper's bound (2.9) at ``omega``; see :func:`error_bound`.

        Parameters
        ----------
        omega : float or array_like
            Frequency ω in rad/s (≥ 0).
        """
        return error_bound(omega, self.tau, self.order)

    def accurate_band(self, tolerance: float = 1e-9) -> float:
        """Largest ω such that the error stays below ``tolerance`` on [0, ω] (rad/s).

        The phase error Δφ(ω) = φ_n(ω) + ωτ never decreases (the group delay of P_n never
        exceeds τ), so the error 2|sin(Δφ/2)| rises until Δφ = π and the band ends before
        that: an ω counts as inside only where the error is below ``tolerance`` *and*
        Δφ < π (past π the error falls again, and a doubled or bisected ω could land in a
        dip beyond the band).

        Parameters
        ----------
        tolerance : float
            Largest accepted error |exp(−jωτ) − P_n(jω)| (> 0; below 2, its largest value).
        """
        tolerance = check_positive(tolerance, "tolerance")

        def inside(w: float) -> bool:
            return bool(self.error(w) < tolerance and self.phase(w) + w * self.tau < np.pi)

        lo, hi = 0.0, 1.0 / self.tau
        while inside(hi):
            lo, hi = hi, 2 * hi
        for _ in range(200):
            mid = 0.5 * (lo + hi)
            if inside(mid):
                lo = mid
            else:
                hi = mid
            if hi - lo <= 1e-12 * hi:
                break
        return lo

    def state_space(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Balanced all-pass cascade ``(A, B, C, D)``; B is n×1, C is 1×n, D is 1×1."""
        Az, Bz, Cz, Dz = _scaled_cascade(self.order)
        root = np.sqrt(self.tau)
        return (Az / self.tau, (Bz / root)[:, None], (Cz / root)[None, :], np.array([[Dz]]))

    def to_control(self, form: str = "ss") -> control.StateSpace | control.TransferFunction:
        """python-control object: ``"ss"`` (balanced cascade, default) or ``"tf"``.

        The transfer function is built from the accurate poles and zeros; its
        coefficients share float64's limits (fine below n ~ 100).

        Parameters
        ----------
        form : {"ss", "tf"}
            State space or transfer function.
        """
        import control

        if form == "ss":
            return control.ss(*self.state_space())
        if form == "tf":
            num = np.real(np.poly(self.zeros))
            den = np.real(np.poly(self.poles))
            return control.tf(num * (-1) ** self.order, den)
        raise ConfigError(f"form must be 'ss' or 'tf', got {form!r}")
