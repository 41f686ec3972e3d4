r"""Fit a pilot model to a describing function; check it in the time domain.

The fit minimises the complex frequency-domain error

.. math:: J(\theta) = \tfrac12 \sum_k w_k^2 \,|H(j\omega_k;\theta) - \hat H_k|^2,
   \qquad w_k = \big(\operatorname{var}\hat H_k + (\epsilon |\hat H_k|)^2\big)^{-1/2}

(:func:`scipy.optimize.least_squares` on the real and imaginary parts, ε = 10⁻³ a floor
for remnant-free data) from several starts inside the physical bounds (the best of 64 candidates drawn
log-uniformly over human-operator values)
(:data:`pilots.identification.model.FIT_BOUNDS`); at each start the gain ``Kp``, which
enters linearly, is first set to its least-squares value. The covariance of the estimate
is :math:`s^2 (J^T J)^{-1}` with J the Jacobian of the weighted residuals at the optimum
and :math:`s^2` the larger of the residual variance :math:`2J/(2K - p)` and 1/2 (the
variance of each residual component that the remnant estimate predicts).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from ..errors import ConfigError
from .model import DELAY_PARAM, START_RANGES, PilotModel
from .spectra import DescribingFunction, Record

WEIGHT_FLOOR = 1e-3
"""Relative floor ε of the line uncertainty in the fit weights."""
DEFAULT_STARTS = 4
"""Least-squares runs of a fit, from the best of the screened starts."""
SCREENED = 64
"""Candidate starts whose cost is evaluated to pick the starts of a fit."""


@dataclass(frozen=True)
class FitResult:
    """A fitted pilot model.

    Attributes
    ----------
    model : PilotModel
        The model fitted.
    params : dict of str to float or str
        Every parameter (free and fixed).
    stderr : dict of str to float
        Standard error of each free parameter.
    cost : float
        Weighted cost J at the optimum.
    n_starts : int
        Starts tried.
    """

    model: PilotModel
    params: dict[str, object]
    stderr: dict[str, float]
    cost: float
    n_starts: int

    def response(self, omega: np.ndarray) -> np.ndarray:
        """The fitted model's H(jω).

        Parameters
        ----------
        omega : ndarray
            Frequencies in rad/s.
        """
        return self.model.response(omega, self.params)


def fit(
    df: DescribingFunction, model: PilotModel, n_starts: int = DEFAULT_STARTS, seed: int = 0
) -> FitResult:
    """Fit ``model`` to the describing function ``df``.

    Parameters
    ----------
    df : DescribingFunction
        Estimates at the forcing lines.
    model : PilotModel
        The model; its free parameters are fitted.
    n_starts : int
        Least-squares runs, from the lowest-cost of :data:`SCREENED` candidates (the middle
        of the start ranges and log-uniform draws in them).
    seed : int
        Seed of the start draws.

    Raises
    ------
    ConfigError
        Fewer forcing lines than free parameters, or ``n_starts`` < 1.
    """
    from scipy.optimize import least_squares

    p = len(model.free)
    if df.frequencies.size < p:
        raise ConfigError(
            f"model {model.label} has {p} free parameters ({', '.join(model.free)}) but the record has only "
            f"{df.frequencies.size} forcing lines; fix some (--fix NAME=VALUE) or add lines"
        )
    if not isinstance(n_starts, int) or n_starts < 1:
        raise ConfigError(f"n_starts must be an integer >= 1, got {n_starts!r}")
    w = df.frequencies
    weights = 1.0 / np.sqrt(np.nan_to_num(df.variance, nan=0.0) + (WEIGHT_FLOOR * np.abs(df.values)) ** 2)
    target = df.values

    def residuals(x: np.ndarray) -> np.ndarray:
        r = weights * (model.response(w, model.values(x)) - target)
        return np.concatenate([r.real, r.imag])

    lo, hi = model.bounds()
    best = None
    for x0 in _starts(model, df, weights, n_starts, seed):
        result = least_squares(residuals, x0, bounds=(lo, hi), x_scale="jac", method="trf")
        if best is None or result.cost < best.cost:
            best = result
    assert best is not None
    stderr = _stderr(best.jac, best.cost, 2 * w.size)
    return FitResult(
        model=model,
        params=model.values(best.x),
        stderr=dict(zip(model.free, stderr, strict=True)),
        cost=float(best.cost),
        n_starts=n_starts,
    )


def _starts(
    model: PilotModel, df: DescribingFunction, weights: np.ndarray, n: int, seed: int
) -> list[np.ndarray]:
    """The ``n`` best of :data:`SCREENED` candidate starts (the first the middle of the ranges)."""
    rng = np.random.default_rng(seed)
    lo, hi = model.bounds()
    candidates = []
    for i in range(max(SCREENED, n)):
        values: dict[str, float] = {}
        for name in model.free:
            if name == "Kp":
                values[name] = 1.0
                continue
            a, b = np.log(START_RANGES[name])
            values[name] = float(np.exp((a + b) / 2 if i == 0 else rng.uniform(a, b)))
        if "Kp" in values:
            values["Kp"] = _linear_gain(model, df, weights, values)
        x = np.clip([values[n_] for n_ in model.free], lo, hi)
        r = weights * (model.response(df.frequencies, model.values(x)) - df.values)
        candidates.append((float(np.sum(np.abs(r) ** 2)), i, x))
    candidates.sort(key=lambda c: (c[0], c[1]))
    return [x for _, _, x in candidates[:n]]


def _linear_gain(
    model: PilotModel, df: DescribingFunction, weights: np.ndarray, values: Mapping[str, float]
) -> float:
    """Least-squares Kp for the other parameters: H = Kp·G, Kp real."""
    g = model.response(df.frequencies, dict(values) | {"Kp": 1.0}) * weights
    h = df.values * weights
    denom = float(np.sum(np.abs(g) ** 2))
    return float(np.sum((np.conj(g) * h).real) / denom) if denom > 0 else 1.0


def _stderr(jac: np.ndarray, cost: float, n_residuals: int) -> np.ndarray:
    p = jac.shape[1]
    dof = max(n_residuals - p, 1)
    s2 = max(2 * cost / dof, 0.5)
    cov = np.linalg.pinv(jac.T @ jac) * s2
    return np.sqrt(np.clip(np.diag(cov), 0.0, None))


def predict(
    model: PilotModel, params: Mapping[str, object], time: np.ndarray, error: np.ndarray
) -> np.ndarray:
    """The model's output driven by ``error`` (zero initial state), the delay applied exactly.

    The rational part is discretised with a first-order hold (exact for an input linear
    between samples); the delay shifts the result by τ with linear interpolation.

    Parameters
    ----------
    model : PilotModel
        The model.
    params : mapping
        Its parameters (``tau`` included).
    time : ndarray
        Uniform sample times, s.
    error : ndarray
        The measured error (the model's input).
    """
    from scipy.signal import cont2discrete, lfilter

    t = np.asarray(time, dtype=float)
    e = np.asarray(error, dtype=float)
    dt = float(np.median(np.diff(t)))
    num, den = model.polynomials(params)
    if den.size == 1:
        y = e * (num[-1] / den[0])
    else:
        numd, dend, _ = cont2discrete((num, den), dt, method="foh")
        y = lfilter(np.ravel(numd), dend, e)
    tau = float(params[DELAY_PARAM])  # type: ignore[arg-type]
    return np.interp(t - tau, t, y, left=0.0)


def vaf(measured: np.ndarray, predicted: np.ndarray) -> float:
    """Variance accounted for, (1 - var(u - û)/var(u))·100 %.

    Parameters
    ----------
    measured : ndarray
        u.
    predicted : ndarray
        û.
    """
    u = np.asarray(measured, dtype=float)
    var = float(np.var(u))
    if var == 0:
        return float("nan")
    return 100.0 * (1.0 - float(np.var(u - np.asarray(predicted, dtype=float))) / var)


def identify(
    records: Sequence[Record], df: DescribingFunction, model: PilotModel, n_starts: int = DEFAULT_STARTS
) -> tuple[FitResult, float]:
    """Fit ``model`` to ``df`` and its VAF over the window, averaged over the records.

    Parameters
    ----------
    records : sequence of Record
        The records ``df`` was estimated from.
    df : DescribingFunction
        Their describing function.
    model : PilotModel
        The model.
    n_starts : int
        Starts of the fit.
    """
    result = fit(df, model, n_starts)
    part = df.window.slice
    scores = [vaf(r.output[part], predict(model, result.params, r.time, r.error)[part]) for r in records]
    return result, float(np.mean(scores))
