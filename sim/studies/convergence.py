r"""How the closed-loop deviation falls with the Padé order, and why: ``pitl convergence``.

For a scenario, every delay τ, JSBSim rate and hold method, :func:`convergence_study` flies

* the exact-delay run and one Padé-n run per order (nonlinear JSBSim, unlogged, compiled
  executor) and takes max and RMS Δθ and Δδe from the exact run;
* the same on the linearised closed loop (:func:`sim.studies.linear.fly_linear`; pitch
  tasks only);
* the **open-loop delay error on the real signal**: the delay's input u of the exact run,
  passed through the discretised Padé-n block and through the exact ring buffer, no
  feedback.

The delay's input is not logged in an unlogged run (pilot states are stored only when a
run is logged), so it is rebuilt from what is: the pilot's input, the logged ``error``
column (θcmd − θ, the value the pilot stepped on), taken at the pilot's steps and passed
through the pilot's non-delayed part (:func:`pilots.models.equaliser_block`, the same
discretisation). For P-TD that is u = Kp·e; the tests check it against the ring buffer a
logged run stores (equal to rounding: the executor sums the matrix products in another order).

**Decomposition.** The open-loop error d_n = Padé-n block(u) − ring(u) splits into

* the *Padé part*: :math:`(P_n(j\omega) - e^{-j\omega\tau})` applied to the spectrum of u below
  the pilot's Nyquist frequency (the band-limited signal through the continuous Padé) --
  it vanishes once the band where Padé-n matches the delay covers the input spectrum;
* the *hold part*: the rest, d_n minus the Padé part. It is what the hold method makes
  of the samples between the sample instants: a ZOH staircase has a jump per sample (no
  convergence: a floor), the FOH triangle hold a kink per sample (falls as 1/n), Tustin
  warps the frequency axis (a floor).

**Prediction.** The closed loop sees d_n through :math:`H = Y_c/(1 + L)` (the linearised
aircraft and the exact-delay pilot): Δθ ≈ h * d_n, with h the impulse response of the
discrete closed loop (first order in d_n). :class:`Prediction` gives that for every
order from one exact run and one linearisation, without flying any Padé run;
:func:`predicted_min_order` and :func:`limiting_regime` are what a sweep calls.

**Regimes.** :func:`fit_regimes` fits log(dev) = a + b·n (fast, exponential) below a
hand-over order and log(dev) = c + s·log n (slow, algebraic) above it, choosing the split
with the least squared residual.
"""

from __future__ import annotations

import math
import os
import tempfile
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from pilots import DelaySpec, PadeApproximant
from pilots.delays import ExactDelay, PadeDelay
from pilots.errors import ConfigError
from pilots.models import equaliser_block
from pilots.order_bound import bisect_passing_order, smallest_passing_order
from sim.engine.metrics import HasSignals, deviation
from sim.engine.plan import ELEVATOR_CMD, READS
from sim.engine.run import INTERRUPTED, RunResult, run
from sim.engine.spec import RunSpec
from sim.studies.convergence_settings import DEFAULT_ORDERS, DEFAULT_TOLERANCES_DEG, check_methods
from sim.sweep.grid import check_run_count

BAND_TOLERANCE = 0.01
"""|e^{-jωτ} − P_n(jω)| below which ω is inside Padé-n's band (plots and reports)."""
BRACKET_FACTOR = 2.0
"""The prediction's stated uncertainty in deviation: the bracket is the orders where the
predicted max|Δθ| falls below tolerance·2 and tolerance/2."""
REGIMES = ("fast", "slow", "floor")
"""What limits an order: the Padé band (fast), the hold's kinks or jumps (slow), or
nothing up to order 500 reaches the tolerance (floor)."""
MAX_ORDER = 500


# -- deviations ------------------------------------------------------------------------------
def _deviation(run_a: HasSignals, baseline: HasSignals) -> dict[str, float | None]:
    """:func:`sim.engine.metrics.deviation` (max/RMS |Δθ|, max |Δδe|) and the RMS of Δδe."""
    out = deviation(run_a, baseline)
    n = min(run_a.signals["time"].size, baseline.signals["time"].size)
    de = run_a.signals["elevator_cmd"][:n] - baseline.signals["elevator_cmd"][:n]
    out["rms_delevator"] = float(np.sqrt(np.mean(de**2))) if n else None
    return out


def delay_input(spec: RunSpec, signals: Mapping[str, np.ndarray]) -> np.ndarray:
    """The pilot delay's input at the pilot's steps, rebuilt from a run's logged signals.

    The pilot steps on the logged ``error`` (θcmd − θ) every ``pilot_divisor`` JSBSim steps;
    its non-delayed part (the equaliser, discretised as the run discretises it) turns that
    into the delay's input.

    Parameters
    ----------
    spec : RunSpec
        The run (a built-in pilot kind).
    signals : mapping
        Its signals (``error`` at least).

    Returns
    -------
    numpy.ndarray
        One value per pilot step.
    """
    pilot = spec.pilot_spec()
    if pilot is None:
        raise ConfigError(
            f"the convergence study needs a built-in pilot kind, got {spec.config['pilot']['kind']!r}"
        )
    error = np.asarray(signals["error"], dtype=float)[:: int(spec.config["pilot_divisor"])]
    return equaliser_block(pilot, spec.pilot_dt).simulate(error)


# -- the open-loop delay error and its decomposition ------------------------------------------
@dataclass
class DelayReplay:
    """The exact run's delay input and what each delay block makes of it.

    Parameters
    ----------
    u : numpy.ndarray
        Delay input, one value per pilot step.
    tau : float
        Delay in s.
    dt : float
        Pilot sample time in s.
    """

    u: np.ndarray
    tau: float
    dt: float
    exact: np.ndarray = field(init=False, repr=False)
    omega: np.ndarray = field(init=False, repr=False)
    """rfft frequencies (rad/s) of the extended signal (up to the pilot's Nyquist frequency)."""
    spectrum: np.ndarray = field(init=False, repr=False)
    """rfft of the extended signal (see :meth:`_extended`)."""

    def __post_init__(self) -> None:
        self.u = np.asarray(self.u, dtype=float)
        self.exact = ExactDelay(self.tau, self.dt).simulate(self.u)
        ext = self._extended()
        self.omega = 2 * np.pi * np.fft.rfftfreq(ext.size, self.dt)
        self.spectrum = np.fft.rfft(ext)

    def _extended(self) -> np.ndarray:
        """u, then its last value tapered smoothly to 0 over as many samples (a cos² taper).

        Before t = 0 the delay saw zeros (the ring starts empty), so the start needs no care;
        the taper keeps the end from looking like a jump to the periodic transform.
        """
        n = self.u.size
        taper = 0.5 * (1.0 + np.cos(np.pi * np.arange(1, n + 1) / n))
        return np.concatenate([self.u, self.u[-1] * taper])

    def block_error(self, order: int, method: str) -> np.ndarray:
        """d_n = Padé-n block(u) − exact ring(u), per pilot step.

        Parameters
        ----------
        order : int
            Padé order n.
        method : {"foh", "zoh", "tustin"}
            The block's hold method.
        """
        return PadeDelay(self.tau, order, self.dt, method).simulate(self.u) - self.exact

    def pade_part(self, order: int) -> np.ndarray:
        """(P_n(jω) − e^{−jωτ}) applied to the band-limited u: the Padé error proper.

        Parameters
        ----------
        order : int
            Padé order n.
        """
        w = self.omega
        dp = PadeApproximant(self.tau, order).frequency_response(w) - np.exp(-1j * w * self.tau)
        return np.fft.irfft(self.spectrum * dp, 2 * self.u.size)[: self.u.size]

    def amplitude(self) -> np.ndarray:
        """One-sided amplitude spectrum of u on :attr:`omega` (a sine of amplitude A all along u shows as A)."""
        return 2.0 * np.abs(self.spectrum) / self.u.size


def _stats(x: np.ndarray) -> tuple[float, float]:
    return float(np.max(np.abs(x))), float(np.sqrt(np.mean(x**2)))


# -- the closed loop's response to a delay-output perturbation --------------------------------
def closed_loop_impulse(spec: RunSpec, model: Any, steps: int) -> np.ndarray:
    """θ (deg) per JSBSim step after a unit pulse added to the delay's output at pilot step 0.

    The linearised aircraft (:class:`sim.studies.linear.LinearAircraft`, the run's ZOH
    step) with the scenario's pilot and its exact delay, in the executors' order:
    read θ, pilot step (held ``pilot_divisor`` steps), write the elevator, step. Elevator
    clipping is left out (a perturbation).

    Parameters
    ----------
    spec : RunSpec
        The run (its delay is the exact one the Padé runs are compared with).
    model : sim.studies.linear.PitchModel
        From :func:`sim.studies.linear.linearise`.
    steps : int
        Length of the response.
    """
    from sim.studies.linear import LinearAircraft

    pilot_spec = spec.pilot_spec()
    assert pilot_spec is not None
    ac = LinearAircraft(model, spec.dt, {})
    read, write = ac.reader(READS["theta"]), ac.writer(ELEVATOR_CMD)
    pilot = pilot_spec.build(spec.pilot_dt)
    divisor, sign, theta0 = int(spec.config["pilot_divisor"]), model.elevator_sign, model.theta_trim_deg
    out = np.empty(steps)
    p = 0.0
    for k in range(steps):
        theta = read() - theta0
        out[k] = theta
        if k % divisor == 0:
            p = pilot.step(-theta) + (1.0 if k == 0 else 0.0)
        write(sign * p)
        ac.step()
    return out


def _through_loop(h: np.ndarray, d: np.ndarray, divisor: int) -> np.ndarray:
    """θ deviation (per JSBSim step) from a delay-output perturbation d (per pilot step)."""
    if divisor > 1:
        up = np.zeros(h.size)
        up[::divisor] = d[: up[::divisor].size]
        d = up
    n = h.size
    size = 1 << (2 * n - 1).bit_length()
    return np.fft.irfft(np.fft.rfft(h, size) * np.fft.rfft(d[:n], size), size)[:n]


@dataclass(frozen=True)
class PredictedDeviation:
    """Predicted max|Δθ| (deg) of Padé-n from the exact run: total, its Padé part and hold part.

    Attributes
    ----------
    order : int
        Padé order n.
    max_dtheta_deg, pade_dtheta_deg, hold_dtheta_deg : float
        max|h * d_n|, and the same for the Padé part and the hold part of d_n (deg).
    open_loop_max, open_loop_rms : float
        max and RMS of the open-loop delay error d_n (the delay's units).
    open_loop_pade_max, open_loop_hold_max : float
        max of its Padé part and of its hold part.
    """

    order: int
    max_dtheta_deg: float
    pade_dtheta_deg: float
    hold_dtheta_deg: float
    open_loop_max: float
    open_loop_rms: float
    open_loop_pade_max: float
    open_loop_hold_max: float

    @property
    def regime(self) -> str:
        """``fast`` when the Padé part dominates (the band), else ``slow`` (the hold)."""
        return "fast" if self.pade_dtheta_deg >= self.hold_dtheta_deg else "slow"


class Prediction:
    """The closed-loop deviation of every Padé order, predicted from one exact run.

    Parameters
    ----------
    spec : RunSpec
        The run with its exact delay (τ, rate, hold method of the Padé runs to predict).
    exact : RunResult or mapping
        The exact-delay run (or its signals).
    model : sim.studies.linear.PitchModel
        The linearised aircraft at the scenario's trim point.
    """

    def __init__(self, spec: RunSpec, exact: Any, model: Any) -> None:
        signals = getattr(exact, "signals", exact)
        self.spec = spec
        self.method = spec.delay.method
        self.divisor = int(spec.config["pilot_divisor"])
        self.replay = DelayReplay(delay_input(spec, signals), spec.delay.tau, spec.pilot_dt)
        self.impulse = closed_loop_impulse(spec, model, signals["time"].size)
        self._cache: dict[int, PredictedDeviation] = {}

    def deviation(self, order: int) -> PredictedDeviation:
        """Predicted deviation of Padé-``order`` (cached).

        Parameters
        ----------
        order : int
            Padé order n.
        """
        if order not in self._cache:
            ol = self.replay
            d = ol.block_error(order, self.method)
            pade = ol.pade_part(order)
            hold = d - pade
            h, div = self.impulse, self.divisor
            total_max, total_rms = _stats(d)
            self._cache[order] = PredictedDeviation(
                order,
                float(np.max(np.abs(_through_loop(h, d, div)))),
                float(np.max(np.abs(_through_loop(h, pade, div)))),
                float(np.max(np.abs(_through_loop(h, hold, div)))),
                total_max,
                total_rms,
                _stats(pade)[0],
                _stats(hold)[0],
            )
        return self._cache[order]

    def min_order(self, tolerance: float, factor: float = 1.0, max_order: int = MAX_ORDER) -> int | None:
        """Smallest order whose predicted max|Δθ| is below ``tolerance/factor`` (None: none ≤ max).

        The predicted deviation is searched on a doubling grid, then by bisection between the
        last failing and the first passing order (it falls with n, not strictly everywhere).

        Parameters
        ----------
        tolerance : float
            max|Δθ| in deg.
        factor : float
            Safety factor on the deviation (>1: stricter).
        max_order : int
            The largest order tried.
        """
        limit = tolerance / factor
        return smallest_passing_order(lambda n: self.deviation(n).max_dtheta_deg < limit, max_order)

    def bracket(self, tolerance: float) -> tuple[int | None, int | None]:
        """(lo, hi): the orders where the predicted deviation crosses tolerance·2 and tolerance/2.

        Parameters
        ----------
        tolerance : float
            max|Δθ| in deg.
        """
        return (
            self.min_order(tolerance, 1.0 / BRACKET_FACTOR),
            self.min_order(tolerance, BRACKET_FACTOR),
        )

    def limiting_regime(self, tolerance: float) -> str:
        """What the predicted minimum order for ``tolerance`` is limited by (:data:`REGIMES`).

        ``floor`` if no order ≤ 500 reaches it; else the dominant part at the last order that
        fails (``fast``: the Padé band; ``slow``: the hold).

        Parameters
        ----------
        tolerance : float
            max|Δθ| in deg.
        """
        n = self.min_order(tolerance)
        if n is None:
            return "floor"
        return self.deviation(max(n - 1, 1)).regime


def prediction_for(
    spec: RunSpec, output_dir: str | os.PathLike | None = None, model: Any = None
) -> tuple[Prediction, RunResult]:
    """Fly ``spec`` with its exact delay (unlogged), linearise, and build its :class:`Prediction`.

    Parameters
    ----------
    spec : RunSpec
        The run; its delay is replaced by the exact delay of the same τ and hold method.
    output_dir : path, optional
        Where JSBSim may write (a temporary folder if None).
    model : PitchModel, optional
        The linearised aircraft, if already known.
    """
    from sim.studies.linear import linearise

    d = spec.delay
    exact_spec = spec.with_delay(DelaySpec("exact", d.tau, None, d.method))
    exact = _flown(exact_spec, output_dir)
    if model is None:
        model = linearise(exact_spec, output_dir)
    return Prediction(exact_spec, exact, model), exact


def predicted_min_order(
    spec: RunSpec, tolerance: float, output_dir: str | os.PathLike | None = None
) -> int | None:
    """The Padé order predicted to keep max|Δθ| below ``tolerance`` deg (None: none up to 500).

    One exact-delay run and one linearisation; no Padé run is flown. The spec's delay gives
    τ and the hold method.

    Parameters
    ----------
    spec : RunSpec
        The run.
    tolerance : float
        max|Δθ| in deg (> 0).
    output_dir : path, optional
        Where JSBSim may write.
    """
    _check_tolerance(tolerance)
    return prediction_for(spec, output_dir)[0].min_order(tolerance)


def limiting_regime(spec: RunSpec, tolerance: float, output_dir: str | os.PathLike | None = None) -> str:
    """Which regime limits the order ``tolerance`` needs: ``fast``, ``slow`` or ``floor`` (:data:`REGIMES`).

    Parameters
    ----------
    spec : RunSpec
        The run.
    tolerance : float
        max|Δθ| in deg (> 0).
    output_dir : path, optional
        Where JSBSim may write.
    """
    _check_tolerance(tolerance)
    return prediction_for(spec, output_dir)[0].limiting_regime(tolerance)


def _check_tolerance(tolerance: float) -> float:
    if not (isinstance(tolerance, (int, float)) and math.isfinite(tolerance) and tolerance > 0):
        raise ConfigError(f"tolerance must be a finite number of deg > 0, got {tolerance!r}")
    return float(tolerance)


# -- regimes ---------------------------------------------------------------------------------
def _line(x: np.ndarray, y: np.ndarray) -> tuple[float, float, float]:
    """Least squares y = a + b x: (a, b, sum of squared residuals)."""
    A = np.column_stack([np.ones_like(x), x])
    coef, *_ = np.linalg.lstsq(A, y, rcond=None)
    res = float(np.sum((A @ coef - y) ** 2))
    return float(coef[0]), float(coef[1]), res


def fit_regimes(orders: Sequence[int], values: Sequence[float | None], min_points: int = 3) -> dict[str, Any]:
    r"""Fit the fast (exponential) and slow (algebraic) regimes of a deviation against order.

    Below the split: :math:`\log d = a + b\,n` (rate −b per order, factor :math:`e^{b}` per
    order); above: :math:`\log d = c + s \log n` (slope s). The split is the one with the
    least total squared residual, each regime holding at least ``min_points`` orders; the
    hand-over order is where the two fitted lines cross between the regimes' end points
    (the first slow order if they do not).

    Parameters
    ----------
    orders : sequence of int
        Padé orders, increasing.
    values : sequence of float or None
        Deviations (> 0; others are left out).
    min_points : int
        Fewest orders per regime.

    Returns
    -------
    dict
        ``fast`` {rate_per_order, factor_per_order, orders}, ``slow`` {slope, orders},
        ``handover_order``; a regime is None where too few points are left.
    """
    pts = [(int(n), float(v)) for n, v in zip(orders, values, strict=True) if v is not None and v > 0]
    pts = [(n, v) for n, v in pts if math.isfinite(v)]
    result: dict[str, Any] = {"fast": None, "slow": None, "handover_order": None}
    if len(pts) < min_points:
        return result
    n = np.array([p[0] for p in pts], dtype=float)
    y = np.log([p[1] for p in pts])
    best = None
    for split in range(min_points, len(pts) - min_points + 1):
        a, b, r1 = _line(n[:split], y[:split])
        c, s, r2 = _line(np.log(n[split:]), y[split:])
        if best is None or r1 + r2 < best[0]:
            best = (r1 + r2, split, a, b, c, s)
    if best is None:  # too few points for two regimes: one algebraic fit
        c, s, _ = _line(np.log(n), y)
        result["slow"] = {"slope": s, "intercept": c, "orders": [int(n[0]), int(n[-1])]}
        return result
    _, split, a, b, c, s = best
    result["fast"] = {
        "rate_per_order": -b,
        "factor_per_order": math.exp(b),
        "intercept": a,
        "orders": [int(n[0]), int(n[split - 1])],
    }
    result["slow"] = {"slope": s, "intercept": c, "orders": [int(n[split]), int(n[-1])]}
    grid = np.linspace(n[split - 1], n[split], 200)
    gap = (a + b * grid) - (c + s * np.log(grid))
    cross = np.nonzero(np.sign(gap[:-1]) != np.sign(gap[1:]))[0]
    result["handover_order"] = float(grid[cross[0]]) if cross.size else float(n[split])
    return result


# -- the study --------------------------------------------------------------------------------
def variant(spec: RunSpec, tau: float | None = None, rate_hz: float | None = None) -> RunSpec:
    """``spec`` at another pilot delay τ and JSBSim rate, validated again.

    Parameters
    ----------
    spec : RunSpec
    tau : float, optional
        The pilot's delay in s (default: the spec's).
    rate_hz : float, optional
        The JSBSim rate (default: the spec's).
    """
    config = spec.to_dict()
    if tau is not None:
        config["pilot"]["delay"]["tau"] = tau
    if rate_hz is not None:
        config["rate_hz"] = rate_hz
    return RunSpec.from_config(config, f"scenario {spec.name!r}")


def _flown(spec: RunSpec, output_dir: str | os.PathLike | None) -> RunResult:
    result = run(spec, output_dir)
    if result.status == INTERRUPTED[0]:
        raise KeyboardInterrupt(f"run {spec.delay.label} interrupted: {result.reason}")
    return result


def _measured_min_order(rows: Sequence[dict], key: str, tolerance: float) -> int | None:
    """Smallest completed order with max|Δθ| below ``tolerance`` (the sweep's ``min_order.csv`` rule)."""
    devs = [
        (r["order"], (r[key] or {}).get("max_abs_dtheta_deg")) for r in rows if r["status"] == "completed"
    ]
    ok = [n for n, dev in devs if dev is not None and dev < tolerance]
    return min(ok) if ok else None


def convergence_study(
    spec: RunSpec,
    orders: Sequence[int] = DEFAULT_ORDERS,
    taus: Sequence[float] | None = None,
    methods: Sequence[str] = ("foh",),
    rates: Sequence[float] | None = None,
    tolerances: Sequence[float] = DEFAULT_TOLERANCES_DEG,
    linear: bool = True,
    output_dir: str | os.PathLike | None = None,
    progress: Callable[[int, int, str], None] | None = None,
) -> dict[str, Any]:
    """Deviation against Padé order: nonlinear, linearised and open loop, regimes, prediction.

    Parameters
    ----------
    spec : RunSpec
        The scenario (a built-in pilot kind).
    orders : sequence of int
        Padé orders (1..500).
    taus : sequence of float, optional
        Pilot delays in s (default: the scenario's).
    methods : sequence of str
        Hold methods of the Padé block (``foh``, ``zoh``, ``tustin``).
    rates : sequence of float, optional
        JSBSim rates in Hz (default: the scenario's).
    tolerances : sequence of float
        max|Δθ| tolerances in deg for the minimum orders.
    linear : bool
        Also fly the linearised closed loop (pitch tasks only).
    output_dir : path, optional
        Where JSBSim may write (a temporary folder if None).
    progress : callable, optional
        ``progress(done, total, label)`` after each nonlinear run.

    Returns
    -------
    dict
        ``scenario``, ``cases`` (one per τ, rate and method: ``rows`` per order, ``regimes``,
        ``floor``, ``min_order`` per tolerance) -- JSON-able; and ``_cases`` with the
        :class:`Prediction` objects for the plots (dropped by :func:`to_json`).
    """
    if output_dir is None:
        with tempfile.TemporaryDirectory(prefix="pitl-conv-") as tmp:
            return convergence_study(spec, orders, taus, methods, rates, tolerances, linear, tmp, progress)
    methods = check_methods(methods)
    orders = sorted({int(n) for n in orders})
    for n in orders:
        DelaySpec("pade", spec.delay.tau, n)  # the order's range, one message
    for tol in tolerances:
        _check_tolerance(tol)
    if spec.pilot_spec() is None:
        raise ConfigError(
            f"the convergence study needs a built-in pilot kind, got {spec.config['pilot']['kind']!r}"
        )
    taus = [spec.delay.tau] if taus is None else list(taus)
    rates = [float(spec.config["rate_hz"])] if rates is None else [float(r) for r in rates]
    total = check_run_count(
        "convergence study",
        [len(taus), len(rates), len(methods), len(orders) + 1],
        "--taus × --rates × --methods × (--orders + baseline)",
    )
    for rate in rates:  # every variant is valid before anything flies
        for tau in taus:
            variant(spec, tau, rate)
    pitch = spec.config["task"]["type"] == "pitch"
    done = 0
    cases, objects = [], []
    from sim.studies.linear import fly_linear, linearise

    for rate in rates:
        at_rate = variant(spec, rate_hz=rate)
        model = linearise(at_rate, output_dir)
        for tau in taus:
            for method in methods:
                base = variant(at_rate, tau=tau).with_delay(DelaySpec("exact", tau, None, method))
                exact = _flown(base, output_dir)
                done += 1
                if progress:
                    progress(done, total, f"exact τ={tau:g} {rate:g} Hz")
                lin_exact = fly_linear(model, base) if linear and pitch else None
                pred = Prediction(base, exact, model)
                rows = []
                for n in orders:
                    pade_spec = base.with_delay(DelaySpec("pade", tau, n, method))
                    r = _flown(pade_spec, output_dir)
                    done += 1
                    if progress:
                        progress(done, total, f"pade:{n} {method} τ={tau:g} {rate:g} Hz")
                    p = pred.deviation(n)
                    row = {
                        "order": n,
                        "status": r.status,
                        "nonlinear": _deviation(r, exact),
                        "linear": None,
                        "open_loop": {
                            "max": p.open_loop_max,
                            "rms": p.open_loop_rms,
                            "pade_max": p.open_loop_pade_max,
                            "hold_max": p.open_loop_hold_max,
                        },
                        "predicted": {
                            "max_abs_dtheta_deg": p.max_dtheta_deg,
                            "pade_dtheta_deg": p.pade_dtheta_deg,
                            "hold_dtheta_deg": p.hold_dtheta_deg,
                            "regime": p.regime,
                        },
                    }
                    if lin_exact is not None:
                        row["linear"] = _deviation(fly_linear(model, pade_spec), lin_exact)
                    rows.append(row)
                case = _case(tau, rate, method, rows, pred, tolerances, lin_exact is not None)
                case["exact"] = {"status": exact.status, "reason": exact.reason}
                cases.append(case)
                objects.append(pred)
    return {
        "scenario": spec.name,
        "aircraft": spec.config["aircraft"],
        "duration_s": float(spec.config["duration_s"]),
        "linear_note": None if pitch else "no linearised closed loop for a glide-path task (two loops)",
        "band_tolerance": BAND_TOLERANCE,
        "bracket_factor": BRACKET_FACTOR,
        "cases": cases,
        "_predictions": objects,
    }


def _case(
    tau: float,
    rate: float,
    method: str,
    rows: list[dict],
    pred: Prediction,
    tolerances: Sequence[float],
    linear: bool,
) -> dict[str, Any]:
    orders = [r["order"] for r in rows]

    def values(key: str, stat: str) -> list[float | None]:
        return [None if r[key] is None else r[key][stat] for r in rows]

    regimes = {
        "nonlinear": fit_regimes(orders, values("nonlinear", "max_abs_dtheta_deg")),
        "linear": fit_regimes(orders, values("linear", "max_abs_dtheta_deg")) if linear else None,
        "open_loop": fit_regimes(orders, values("open_loop", "max")),
        "predicted": fit_regimes(orders, values("predicted", "max_abs_dtheta_deg")),
    }
    last = rows[-1]["predicted"]
    floor = {
        "order": rows[-1]["order"],
        "hold_dtheta_deg": last["hold_dtheta_deg"],
        "hold_open_loop_max": rows[-1]["open_loop"]["hold_max"],
        "hold_slope": fit_regimes(orders, [r["predicted"]["hold_dtheta_deg"] for r in rows])["slow"],
    }
    mins = {}
    for tol in tolerances:
        lo, hi = pred.bracket(tol)
        mins[f"{tol:g}"] = {
            "measured": _measured_min_order(rows, "nonlinear", tol),
            "measured_linear": _measured_min_order(rows, "linear", tol) if linear else None,
            "predicted": pred.min_order(tol),
            "bracket": [lo, hi],
            "limiting_regime": pred.limiting_regime(tol),
        }
    bands = {str(n): PadeApproximant(tau, n).accurate_band(BAND_TOLERANCE) for n in orders}
    return {
        "tau": tau,
        "rate_hz": rate,
        "method": method,
        "rows": rows,
        "regimes": regimes,
        "handover_by_parts": handover_by_parts(rows),
        "floor": floor,
        "min_order": mins,
        "band_tolerance": BAND_TOLERANCE,
        "band_rad_s": bands,
        "nyquist_rad_s": math.pi / pred.replay.dt,
        "image_order": _first_reaching(2 * math.pi / pred.replay.dt, orders, bands),
    }


def band_order(
    tau: float, omega: float, tolerance: float = BAND_TOLERANCE, lo: int = 0, hi: int = MAX_ORDER
) -> int | None:
    """Smallest Padé order whose band (|e^{−jωτ} − P_n(jω)| < ``tolerance``) reaches ``omega``.

    With ``omega`` = 2π/T (the first image of the sampled signal's low frequencies) this is
    about where the hold part stops being flat: from there on Padé-n also delays the images
    that the hold's kinks or jumps make. Bisection
    between ``lo`` (known not to reach it) and ``hi``; each new order costs its poles.

    Parameters
    ----------
    tau : float
        Delay in s.
    omega : float
        Frequency in rad/s.
    tolerance : float
        The band's error limit.
    lo, hi : int
        An order known to fall short (0: none) and the largest order tried.

    Returns
    -------
    int or None
        None if ``hi`` does not reach it.
    """
    reaches = lambda n: PadeApproximant(tau, n).accurate_band(tolerance) >= omega  # noqa: E731
    if not reaches(hi):
        return None
    return bisect_passing_order(reaches, lo, hi)


def handover_by_parts(rows: Sequence[Mapping[str, Any]]) -> int | None:
    """The first order from which the predicted hold part of Δθ exceeds the Padé part for good.

    Parameters
    ----------
    rows : sequence of mapping
        A case's rows (``order`` and ``predicted``), orders increasing.
    """
    first = None
    for r in rows:
        p = r["predicted"]
        if p["hold_dtheta_deg"] > p["pade_dtheta_deg"]:
            first = r["order"] if first is None else first
        else:
            first = None
    return first


def _first_reaching(omega: float, orders: Sequence[int], bands: Mapping[str, float]) -> int | None:
    """The first listed order whose band reaches ``omega`` (:func:`band_order` finds the exact
    one, at the cost of the poles of every order it tries)."""
    return next((n for n in orders if bands[str(n)] >= omega), None)


def to_json(result: Mapping[str, Any]) -> dict[str, Any]:
    """The study without its Python objects (JSON-able).

    Parameters
    ----------
    result : mapping
        From :func:`convergence_study`.
    """
    return {k: v for k, v in result.items() if not k.startswith("_")}


# -- plots -----------------------------------------------------------------------------------
def _figure(width: float, height: float, rows: int = 1):
    from sim.figures import new_figure

    fig = new_figure(figsize=(width, height), dpi=110)
    return fig, fig.subplots(rows, 1, squeeze=False)[:, 0]


def plot_deviation(result: Mapping[str, Any], path: Path) -> Path:
    """PNG: deviation against order (log-log), one line per τ/method/rate.

    Top: JSBSim's max|Δθ| with the fitted regimes (dashed: exponential, dotted: algebraic),
    the linearised loop and the prediction; middle: the prediction split into its Padé part
    and its hold part; bottom: the open-loop delay error and its two parts.

    Parameters
    ----------
    result : mapping
        From :func:`convergence_study`.
    path : pathlib.Path
        The PNG to write.
    """
    from sim.figures import place_axes, save_figure

    fig, (ax, mid, low) = _figure(9, 12, 3)
    for case in result["cases"]:
        label = f"τ={case['tau']:g} s, {case['method']}, {case['rate_hz']:g} Hz"
        rows = case["rows"]
        n = np.array([r["order"] for r in rows], dtype=float)

        def column(key: str, stat: str, rows: list = rows) -> list[float]:
            return [np.nan if r[key] is None or not r[key][stat] else r[key][stat] for r in rows]

        (line,) = ax.loglog(n, column("nonlinear", "max_abs_dtheta_deg"), "o-", lw=1.4, ms=3.5, label=label)
        c = line.get_color()
        ax.loglog(n, column("predicted", "max_abs_dtheta_deg"), "x", color=c, ms=5)
        ax.loglog(n, column("linear", "max_abs_dtheta_deg"), "+", color=c, ms=6)
        _plot_fit(ax, case["regimes"]["nonlinear"], c)
        mid.loglog(
            n, column("predicted", "pade_dtheta_deg"), "s--", color=c, ms=3, lw=1.0, label=f"{label}: Padé"
        )
        mid.loglog(n, column("predicted", "hold_dtheta_deg"), "^:", color=c, ms=3, lw=1.2, label="hold")
        low.loglog(n, column("open_loop", "max"), "o-", color=c, ms=3, label=f"{label}: block − ring")
        low.loglog(n, column("open_loop", "pade_max"), "s--", color=c, ms=3, lw=0.8, label="Padé part")
        low.loglog(n, column("open_loop", "hold_max"), "^:", color=c, ms=3, lw=0.8, label="hold part")
    for axis in (ax, mid):
        for tol in DEFAULT_TOLERANCES_DEG:
            axis.axhline(tol, color="grey", lw=0.6)
    ax.set_ylabel("max |Δθ| (deg)")
    ax.set_title(f"{result['scenario']}: JSBSim (o), linearised (+), predicted h*d_n (x); fits dashed/dotted")
    mid.set_ylabel("predicted max |Δθ| (deg)")
    mid.set_title("the prediction split: Padé part (band-limited input) and hold part")
    low.set_ylabel("max |delay error| (norm)")
    low.set_title("open loop on the exact run's delay input, no feedback")
    low.set_xlabel("Padé order n")
    for axis in (ax, mid, low):
        axis.legend(fontsize=7, ncol=2)
        axis.grid(alpha=0.3, which="both")
    place_axes(fig, left=0.85, right=0.2, top=0.35, bottom=0.55, hgap=0.55)
    save_figure(fig, path)
    return path


def _plot_fit(ax: Any, fit: Mapping[str, Any], colour: str) -> None:
    """The fitted regimes over their orders: exponential dashed, algebraic dotted."""
    if fit["fast"]:
        f = fit["fast"]
        x = np.linspace(f["orders"][0], fit["handover_order"] or f["orders"][1], 50)
        ax.loglog(x, np.exp(f["intercept"] - f["rate_per_order"] * x), "--", color=colour, lw=0.9)
    if fit["slow"]:
        s = fit["slow"]
        x = np.geomspace(fit["handover_order"] or s["orders"][0], s["orders"][1], 50)
        ax.loglog(x, np.exp(s["intercept"]) * x ** s["slope"], ":", color=colour, lw=1.4)


def plot_spectrum(
    result: Mapping[str, Any], path: Path, orders: Sequence[int] = (2, 4, 8, 16, 32, 64)
) -> Path:
    """PNG: the amplitude spectrum of the delay input (first case) with Padé-n's bands.

    Each band is where |e^{−jωτ} − P_n(jω)| < :data:`BAND_TOLERANCE`; the Nyquist frequency
    of the pilot's rate is marked.

    Parameters
    ----------
    result : mapping
        From :func:`convergence_study`.
    path : pathlib.Path
        The PNG to write.
    orders : sequence of int
        Orders whose bands are drawn.
    """
    from sim.figures import place_axes, save_figure

    pred: Prediction = result["_predictions"][0]
    case = result["cases"][0]
    ol = pred.replay
    fig, (ax,) = _figure(9, 4.8)
    w, amp = ol.omega[1:], ol.amplitude()[1:]
    ax.loglog(w, amp, lw=0.8, color="black", label="|U(ω)|, delay input of the exact run")
    top = float(np.max(amp))
    if pred.divisor == 1:  # the loop's response on the same grid: what of the input reaches θ
        through = amp * np.abs(np.fft.rfft(pred.impulse, 2 * ol.u.size))[1:]
        ax.loglog(
            w, through, lw=0.8, color="grey", label="|H(ω) U(ω)| (deg): what reaches θ through the loop"
        )
        top = max(top, float(np.max(through)))
    for i, n in enumerate(orders):
        band = PadeApproximant(ol.tau, n).accurate_band(BAND_TOLERANCE)
        ax.axvline(band, color=f"C{i}", lw=1.0, ls="--", label=f"Padé-{n} band edge {band:.0f} rad/s")
    ax.axvline(math.pi / ol.dt, color="red", lw=1.2, label=f"Nyquist {math.pi / ol.dt:.0f} rad/s")
    ax.set_ylim(top * 1e-8, top * 3)
    ax.set_xlabel("ω (rad/s)")
    ax.set_ylabel("amplitude (norm; grey: deg)")
    ax.set_title(
        f"{result['scenario']}: input spectrum and the bands where |e^(-jωτ) − P_n(jω)| < {BAND_TOLERANCE:g}"
        f" (τ={case['tau']:g} s)"
    )
    ax.legend(fontsize=7)
    ax.grid(alpha=0.3, which="both")
    place_axes(fig, left=0.85, right=0.2, top=0.35, bottom=0.55)
    save_figure(fig, path)
    return path


__all__ = [
    "BAND_TOLERANCE",
    "BRACKET_FACTOR",
    "DEFAULT_ORDERS",
    "DEFAULT_TOLERANCES_DEG",
    "REGIMES",
    "DelayReplay",
    "PredictedDeviation",
    "Prediction",
    "band_order",
    "check_methods",
    "closed_loop_impulse",
    "convergence_study",
    "delay_input",
    "fit_regimes",
    "handover_by_parts",
    "limiting_regime",
    "plot_deviation",
    "plot_spectrum",
    "predicted_min_order",
    "prediction_for",
    "to_json",
    "variant",
]
