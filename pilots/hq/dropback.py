r"""Gibson's attitude dropback of the short-period response to a rectangular rate command.

Source: J. C. Gibson, "Piloted handling qualities design criteria for high order flight
control systems", AGARD-CP-333, 1982, and "Development of a methodology for excellence in
handling qualities design for fly by wire aircraft", Delft University Press, 1999.

The pitch-rate response of the LOES (:mod:`pilots.hq.loes`) is

.. math:: \frac{q}{q_c}(s) = \frac{(T_{\theta_2} s + 1)\,\omega_{sp}^2}
          {s^2 + 2\zeta_{sp}\omega_{sp} s + \omega_{sp}^2}

(unit steady state; the delay τ_e only shifts the response in time and changes neither
number). A rectangular command q_c = q_ss on [0, T] is held until the transient has
decayed (T = 40 / the slowest decay rate) and then released. With θ = ∫q:

* ``qpk_qss`` = max q / q_ss during the hold (1 without overshoot);
* ``db_qss_s`` = (θ(T) − θ(∞)) / q_ss: the attitude lost after release (positive: the
  attitude drops back; negative: it keeps rising). θ(∞) = q_ss T exactly (unit DC gain).

Both are computed from the exact solution (matrix exponentials of the augmented system:
a grid of samples, then a bounded scalar search around the largest), not from a formula; for this system the dropback is
:math:`T_{\theta_2} - 2\zeta_{sp}/\omega_{sp}` (the ramp lag :math:`-H'(0)`), which the
tests check.
"""

from __future__ import annotations

from typing import Protocol, TypedDict

import numpy as np
from numpy.typing import NDArray

from . import levels

PEAK_SAMPLES = 600
PEAK_WINDOW = 12.0  # the peak is searched over [0, PEAK_WINDOW / slowest decay rate]


class DropbackResult(TypedDict):
    """What :func:`dropback` returns: ``db_qss_s`` (s), ``qpk_qss`` and the ``level``."""

    db_qss_s: float
    qpk_qss: float
    level: int


class _ScalarMinimum(Protocol):
    """The part of ``scipy.optimize.minimize_scalar``'s result read here."""

    x: float
    fun: float


def rate_response_matrices(
    t_theta2: float, zeta: float, w_sp: float
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """(A, B, C) of q/q_c augmented with θ = ∫q: state (x1, x2, θ), outputs rows (q, θ).

    Parameters
    ----------
    t_theta2 : float
        Numerator time constant T_θ2 in s.
    zeta : float
        Short-period damping ratio ζ_sp.
    w_sp : float
        Short-period frequency ω_sp in rad/s.
    """
    w2 = w_sp * w_sp
    A = np.array([[0.0, 1.0, 0.0], [-w2, -2 * zeta * w_sp, 0.0], [w2, w2 * t_theta2, 0.0]])
    B = np.array([0.0, 1.0, 0.0])
    C = np.array([[w2, w2 * t_theta2, 0.0], [0.0, 0.0, 1.0]])
    return A, B, C


def _hold(
    A: NDArray[np.float64], B: NDArray[np.float64], t: float
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """(Φ, Γ) of a constant input over time t: x(t) = Φ x(0) + Γ u."""
    from scipy.linalg import expm  # here: scipy costs ~0.3 s to import, the CLI's start needs none

    n = A.shape[0]
    M: NDArray[np.float64] = expm(np.block([[A, B[:, None]], [np.zeros((1, n + 1))]]) * t)
    return M[:n, :n], M[:n, n]


def dropback(t_theta2: float, zeta: float, w_sp: float) -> DropbackResult:
    """``db_qss_s``, ``qpk_qss`` and the Level of Gibson's box (:data:`levels.DROPBACK`).

    Parameters
    ----------
    t_theta2 : float
        Numerator time constant T_θ2 of the LOES in s.
    zeta : float
        Short-period damping ratio ζ_sp.
    w_sp : float
        Short-period frequency ω_sp in rad/s.
    """
    A, B, C = rate_response_matrices(t_theta2, zeta, w_sp)
    decay = float(np.min(-np.linalg.eigvals(A[:2, :2]).real))
    hold = 40.0 / decay
    t = np.linspace(0.0, min(hold, PEAK_WINDOW / decay), PEAK_SAMPLES)

    def q_at(time: float) -> float:
        return float(C[0] @ _hold(A, B, time)[1])

    phi, gam = _hold(A, B, float(t[1]))
    x = np.zeros(A.shape[0])
    q = np.zeros(t.size)
    for i in range(1, t.size):
        x = phi @ x + gam
        q[i] = C[0] @ x
    k = int(np.argmax(q))
    lo, hi = t[max(k - 1, 0)], t[min(k + 1, t.size - 1)]
    from scipy.optimize import minimize_scalar

    peak: _ScalarMinimum = minimize_scalar(
        lambda s: -q_at(s), bounds=(lo, hi), method="bounded", options={"xatol": 1e-10}
    )
    q_peak = max(float(q[k]), -float(peak.fun), 1.0)  # no overshoot: the peak is q_ss
    theta_release = float(C[1] @ _hold(A, B, hold)[1])
    db = theta_release - hold  # theta(inf) = q_ss * hold
    return {"db_qss_s": db, "qpk_qss": q_peak, "level": levels.dropback_level(db, q_peak)}
