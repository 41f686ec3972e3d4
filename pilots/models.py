r"""Human-pilot models as declarative specs: equaliser (rational) × reaction delay.

Every model is :math:`Y_p(s) = E(s)\,e^{-s\tau}`; the equaliser E(s) is rational and
the delay is exact or Padé-n (:class:`pilots.delays.DelaySpec`). The discrete block
is the equaliser followed by the delay, as in the seed paper's Figures 3-5.

============  ==============================================================  ===================
kind          equaliser E(s)                                                  parameters
============  ==============================================================  ===================
P-TD          :math:`K_p` (3.1)                                               Kp
PD-TD         :math:`K_p (1 + T_p s)/(1 + T_f s)` (3.2) + filter pole          Kp, Tp, [Tf]
PD-1O-TD      :math:`K_p (1 + T_p s)/(1 + T_1 s)` (3.3)                        Kp, Tp, T1
P-1O-TD       :math:`K_p/(1 + T_1 s)` (7.2)                                   Kp, T1
PD-2O-TD      :math:`K_p\omega_n^2(1 + T_p s)/(s^2 + 2\zeta\omega_n s + \omega_n^2)` (3.12)  Kp, Tp, wn, zeta
crossover     chosen by the controlled element (McRuer): see below            Kp, element, [TI, Tf]
precision     :math:`K_p\frac{1+T_L s}{1+T_I s}\frac{1}{1+T_N s}\frac{\omega_n^2}{s^2+2\zeta\omega_n s+\omega_n^2}`  Kp, TL, TI, TN, wn, zeta
============  ==============================================================  ===================

Every parameter has one stated range, the same in every kind that uses it
(:data:`PARAM_RANGES`): gains ``Kp`` in [-1e4, 1e4], time constants ``Tp``, ``Tf``,
``T1``, ``TI``, ``TL``, ``TN`` in [1e-4, 1e3] s, ``wn`` in [1e-3, 1e4] rad/s and
``zeta`` in [1e-3, 10]. Human-operator values are gains of order 0.01-100, time
constants of 0.01-10 s, a neuromuscular ``wn`` of about 10-20 rad/s and ``zeta``
of about 0.1-1, so the ranges leave two or more decades on each side while keeping
every polynomial coefficient (up to ``Kp·wn²·T``) far inside double precision.

PD-TD is improper (a pure lead). It gets a high-frequency filter pole
:math:`1/(1 + T_f s)`, default ``Tf = 0.01`` s (100 rad/s, a decade above any
pilot crossover and well inside the 120 Hz Nyquist band), so it can be simulated.

Crossover model (McRuer: :math:`Y_pY_c \approx \omega_c e^{-s\tau}/s` near crossover),
with equaliser chosen by the controlled element :math:`Y_c`, as in the Aerospace
Blockset *Crossover Pilot Model*:

=================  ==========================  =====================================
element            :math:`Y_c`                 :math:`E(s)`
=================  ==========================  =====================================
``gain``           K                           :math:`K_p/s`
``rate``           K/s                         :math:`K_p`
``acceleration``   K/s²                        :math:`K_p s/(1 + T_f s)` (filtered lead)
``short_period``   second order                :math:`K_p/(1 + T_I s)`
=================  ==========================  =====================================
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import TYPE_CHECKING, cast

import numpy as np

from ._checks import check_range
from .blocks import LinearBlock, Series, discretise
from .delays import DelaySpec
from .errors import ConfigError, ConfigTypeError
from .pade import PadeApproximant
from .realisation import tf2ss

if TYPE_CHECKING:
    import control

DEFAULT_FILTER_TC = 0.01
CROSSOVER_ELEMENTS = ("gain", "rate", "acceleration", "short_period")

Polys = tuple[list[float], list[float]]


def _p_td(p: Mapping[str, float]) -> Polys:
    return [p["Kp"]], [1.0]


def _pd_td(p: Mapping[str, float]) -> Polys:
    return [p["Kp"] * p["Tp"], p["Kp"]], [p["Tf"], 1.0]


def _pd_1o_td(p: Mapping[str, float]) -> Polys:
    return [p["Kp"] * p["Tp"], p["Kp"]], [p["T1"], 1.0]


def _p_1o_td(p: Mapping[str, float]) -> Polys:
    return [p["Kp"]], [p["T1"], 1.0]


def _pd_2o_td(p: Mapping[str, float]) -> Polys:
    w2 = p["wn"] ** 2
    return [p["Kp"] * w2 * p["Tp"], p["Kp"] * w2], [1.0, 2 * p["zeta"] * p["wn"], w2]


def _crossover(p: Mapping[str, float]) -> Polys:
    element: object = p["element"]  # the one str parameter (validated)
    if element == "gain":
        return [p["Kp"]], [1.0, 0.0]
    if element == "rate":
        return [p["Kp"]], [1.0]
    if element == "acceleration":
        return [p["Kp"], 0.0], [p["Tf"], 1.0]
    return [p["Kp"]], [p["TI"], 1.0]


def _precision(p: Mapping[str, float]) -> Polys:
    w2 = p["wn"] ** 2
    num = np.polymul([p["TL"], 1.0], [p["Kp"] * w2])
    den = np.polymul(np.polymul([p["TI"], 1.0], [p["TN"], 1.0]), [1.0, 2 * p["zeta"] * p["wn"], w2])
    return list(num), list(den)


@dataclass(frozen=True)
class _Kind:
    equaliser: Callable[[Mapping[str, float]], Polys]
    required: tuple[str, ...]
    optional: Mapping[str, object] = field(default_factory=dict)


KINDS: Mapping[str, _Kind] = MappingProxyType(
    {
        "P-TD": _Kind(_p_td, ("Kp",)),
        "PD-TD": _Kind(_pd_td, ("Kp", "Tp"), {"Tf": DEFAULT_FILTER_TC}),
        "PD-1O-TD": _Kind(_pd_1o_td, ("Kp", "Tp", "T1")),
        "P-1O-TD": _Kind(_p_1o_td, ("Kp", "T1")),
        "PD-2O-TD": _Kind(_pd_2o_td, ("Kp", "Tp", "wn", "zeta")),
        "crossover": _Kind(_crossover, ("Kp", "element"), {"TI": 0.1, "Tf": DEFAULT_FILTER_TC}),
        "precision": _Kind(_precision, ("Kp", "TL", "TI", "TN", "wn", "zeta")),
    }
)
"""Built-in pilot kinds."""

_TIME_CONSTANT = (1e-4, 1e3, " s")
PARAM_RANGES: Mapping[str, tuple[float, float, str]] = MappingProxyType(
    {
        "Kp": (-1e4, 1e4, ""),
        "Tp": _TIME_CONSTANT,
        "Tf": _TIME_CONSTANT,
        "T1": _TIME_CONSTANT,
        "TI": _TIME_CONSTANT,
        "TL": _TIME_CONSTANT,
        "TN": _TIME_CONSTANT,
        "wn": (1e-3, 1e4, " rad/s"),
        "zeta": (1e-3, 10.0, ""),
    }
)
"""Allowed range (low, high, unit) of every numeric pilot parameter, by name."""


def _validated_params(kind: str, params: Mapping[str, object]) -> dict[str, object]:
    if not isinstance(kind, str) or kind not in KINDS:
        raise ConfigError(f"unknown pilot kind {kind!r}; known kinds: {', '.join(KINDS)}")
    if not isinstance(params, Mapping):
        raise ConfigTypeError(f"pilot {kind} parameters must be a mapping of name to value, got {params!r}")
    spec = KINDS[kind]
    allowed = set(spec.required) | set(spec.optional)
    unknown = sorted(map(str, set(params) - allowed))
    if unknown:
        raise ConfigError(
            f"pilot kind {kind!r} has no parameter {unknown[0]!r}; parameters: {', '.join(sorted(allowed))}"
        )
    missing = [name for name in spec.required if name not in params]
    if missing:
        raise ConfigError(f"pilot kind {kind!r} needs parameter {missing[0]!r}")
    out: dict[str, object] = dict(spec.optional)
    out.update(params)
    for name, value in out.items():
        if name == "element":
            if not isinstance(value, str) or value not in CROSSOVER_ELEMENTS:
                raise ConfigError(
                    f"crossover element must be one of {', '.join(CROSSOVER_ELEMENTS)}, got {value!r}"
                )
        else:
            lo, hi, unit = PARAM_RANGES[name]
            out[name] = check_range(value, f"{kind} parameter {name}", lo, hi, unit)
    return out


@dataclass(frozen=True)
class PilotSpec:
    """A pilot model: kind, parameters and reaction-delay spec.

    Parameters
    ----------
    kind : str
        One of :data:`KINDS`.
    params : mapping
        Model parameters (see the module table), each within :data:`PARAM_RANGES`.
    delay : DelaySpec
        The reaction delay (exact by default, τ = 0.3 s).

    Examples
    --------
    >>> spec = PilotSpec("PD-1O-TD", {"Kp": 10, "Tp": 1, "T1": 0.4}, DelaySpec("pade", 0.5, 1))
    >>> spec.transfer_function().dcgain()
    np.float64(10.0)
    """

    kind: str
    params: Mapping[str, object]
    delay: DelaySpec = field(default_factory=DelaySpec)

    def __post_init__(self) -> None:
        if not isinstance(self.delay, DelaySpec):
            raise ConfigTypeError(f"delay must be a DelaySpec, got {self.delay!r}")
        object.__setattr__(self, "params", MappingProxyType(_validated_params(self.kind, self.params)))

    def __reduce__(self) -> tuple[type[PilotSpec], tuple[str, dict[str, object], DelaySpec]]:
        """Pickled as its constructor's arguments (a read-only mapping does not pickle)."""
        return (PilotSpec, (self.kind, dict(self.params), self.delay))

    def with_delay(self, delay: DelaySpec) -> PilotSpec:
        """The same pilot with another delay.

        Parameters
        ----------
        delay : DelaySpec
            The new reaction delay.
        """
        return PilotSpec(self.kind, dict(self.params), delay)

    def with_params(self, **params: object) -> PilotSpec:
        """The same pilot with some parameters replaced.

        Parameters
        ----------
        **params : float or str
            Parameters to replace or add, by name (validated as in the constructor).
        """
        merged = dict(self.params)
        merged.update(params)
        return PilotSpec(self.kind, merged, self.delay)

    def equaliser_polynomials(self) -> Polys:
        """Numerator and denominator of E(s), highest power first."""
        numeric = cast(Mapping[str, float], self.params)  # crossover's element (a str) is read as object
        num, den = KINDS[self.kind].equaliser(numeric)
        return [float(c) for c in num], [float(c) for c in den]

    def equaliser(self) -> control.TransferFunction:
        """E(s) as a python-control ``TransferFunction`` (no delay)."""
        import control

        return control.tf(*self.equaliser_polynomials())

    def transfer_function(self, order: int | None = None) -> control.TransferFunction:
        """Rational model E(s)·P_n(s) as python-control ``TransferFunction``.

        ``order`` overrides the spec's Padé order; an exact delay needs one. With
        kind ``none`` the equaliser alone is returned.

        Parameters
        ----------
        order : int, optional
            Padé order n (default: the spec's own, which a ``pade`` delay has).
        """
        if self.delay.kind == "none":
            return self.equaliser()
        if order is None:
            if self.delay.kind != "pade":
                raise ConfigError(
                    "an exact delay has no rational transfer function; pass order=N "
                    "for its Padé-N model or use frequency_response()"
                )
            order = self.delay.pade_order
        return self.equaliser() * PadeApproximant(self.delay.tau, order).to_control("tf")

    def to_control(self) -> control.TransferFunction:
        """python-control model: the rational transfer function of :meth:`transfer_function`."""
        return self.transfer_function()

    def frequency_response(self, omega: np.ndarray | float) -> np.ndarray:
        r"""Y_p(jω) with the spec's delay: exact uses :math:`e^{-j\omega\tau}` exactly.

        Parameters
        ----------
        omega : float or array_like
            Frequency ω in rad/s (≥ 0).
        """
        w = np.asarray(omega, dtype=float)
        num, den = self.equaliser_polynomials()
        value = np.polyval(num, 1j * w) / np.polyval(den, 1j * w)
        if self.delay.kind == "exact":
            value = value * np.exp(-1j * w * self.delay.tau)
        elif self.delay.kind == "pade":
            value = value * PadeApproximant(self.delay.tau, self.delay.pade_order).frequency_response(w)
        return value

    def build(self, dt: float) -> PilotBlock:
        """The discrete pilot block at sample time ``dt``: equaliser then delay.

        Parameters
        ----------
        dt : float
            Sample time in s.
        """
        return PilotBlock(self, dt)


def equaliser_block(spec: PilotSpec, dt: float) -> LinearBlock:
    """E(s) discretised with the delay's method (controllable canonical form, low order).

    Parameters
    ----------
    spec : PilotSpec
        The pilot (its delay gives the discretisation method).
    dt : float
        Sample time in s.
    """
    num, den = spec.equaliser_polynomials()
    if len(den) == 1:
        return LinearBlock(np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), [[num[0] / den[0]]], dt)
    A, B, C, D = tf2ss(num, den)
    return LinearBlock(*discretise(A, B, C, D, dt, spec.delay.method), dt=dt)


class PilotBlock(Series):
    """Discrete pilot: equaliser block followed by the delay block.

    ``state`` is the equaliser state followed by the delay state; ``equaliser_order``
    tells where one ends.

    Parameters
    ----------
    spec : PilotSpec
        The pilot model.
    dt : float
        Sample time in s.
    """

    def __init__(self, spec: PilotSpec, dt: float) -> None:
        self.spec = spec
        eq = equaliser_block(spec, dt)
        delay = spec.delay.build(dt)
        self.equaliser_order = eq.order
        super().__init__([eq] if delay is None else [eq, delay])
