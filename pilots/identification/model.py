r"""Parametric pilot models to fit: any pitl pilot kind × exact delay [× neuromuscular mode].

.. math:: H(j\omega) = E(j\omega)\,e^{-j\omega\tau}\,\Big[\frac{\omega_{nm}^2}{(j\omega)^2 + 2\zeta_{nm}\omega_{nm} j\omega + \omega_{nm}^2}\Big]

E is the kind's equaliser (:mod:`pilots.models`, the same description the simulated
pilots use), τ the parameter ``tau`` (the exact delay :math:`e^{-j\omega\tau}`), and the
bracket is there with ``KIND+nms`` (parameters ``wnm``, ``zetanm``). A kind's required
parameters, ``tau`` and the neuromuscular ones are fitted; parameters with a default
(PD-TD's ``Tf``, crossover's ``TI``) stay at it unless named free. Crossover's
``element`` is a choice, never fitted: fix it.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from types import MappingProxyType

import numpy as np

from .._checks import check_range
from ..delays import DelaySpec
from ..errors import ConfigError
from ..models import KINDS, PARAM_RANGES, PilotSpec

NMS_SUFFIX = "+nms"
DELAY_PARAM = "tau"
NMS_PARAMS = ("wnm", "zetanm")
_T = (1e-3, 20.0)
FIT_BOUNDS: Mapping[str, tuple[float, float]] = MappingProxyType(
    {
        "Kp": PARAM_RANGES["Kp"][:2],
        "Tp": _T,
        "Tf": _T,
        "T1": _T,
        "TI": _T,
        "TL": _T,
        "TN": _T,
        "wn": (0.1, 100.0),
        "zeta": (0.01, 5.0),
        DELAY_PARAM: (0.0, 2.0),
        "wnm": (1.0, 100.0),
        "zetanm": (0.01, 2.0),
    }
)
"""Physical bounds of each parameter in a fit (inside :data:`pilots.models.PARAM_RANGES`):
time constants 1 ms .. 20 s, delay 0 .. 2 s, neuromuscular ω 1 .. 100 rad/s."""
START_RANGES: Mapping[str, tuple[float, float]] = MappingProxyType(
    {
        "Tp": (0.05, 3.0),
        "Tf": (0.005, 0.5),
        "T1": (0.02, 3.0),
        "TI": (0.05, 5.0),
        "TL": (0.05, 3.0),
        "TN": (0.02, 1.0),
        "wn": (1.0, 30.0),
        "zeta": (0.1, 1.5),
        DELAY_PARAM: (0.05, 0.6),
        "wnm": (5.0, 30.0),
        "zetanm": (0.1, 1.0),
    }
)
"""Where the starts of a fit are drawn (log-uniformly), human-operator values; ``Kp`` is
solved for linearly at each start."""


@dataclass(frozen=True)
class PilotModel:
    """A pilot model to fit: kind, neuromuscular mode or not, free and fixed parameters.

    Parameters
    ----------
    kind : str
        A pitl pilot kind (:data:`pilots.models.KINDS`).
    nms : bool
        Whether the neuromuscular second order multiplies the model.
    free : tuple of str
        Parameters named free in addition to the defaults (the kind's required ones,
        ``tau``, and ``wnm``, ``zetanm`` with ``nms``).
    fixed : mapping
        Values of parameters held fixed (a parameter given here is not fitted; crossover
        needs ``element``).
    """

    kind: str
    nms: bool = False
    free: tuple[str, ...] = ()
    fixed: Mapping[str, object] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if not isinstance(self.kind, str) or self.kind not in KINDS:
            raise ConfigError(
                f"--model must be a pilot kind, optionally with {NMS_SUFFIX} "
                f"({', '.join(KINDS)}), got {self.kind!r}"
            )
        spec = KINDS[self.kind]
        names = [*spec.required, *spec.optional, DELAY_PARAM, *(NMS_PARAMS if self.nms else ())]
        names = [n for n in names if n != "element"]
        fixed = dict(self.fixed)
        extra = [str(n) for n in (*self.free, *fixed) if n not in names and n != "element"]
        if extra or ("element" in fixed and self.kind != "crossover"):
            bad = extra[0] if extra else "element"
            raise ConfigError(f"model {self.label} has no parameter {bad!r}; parameters: {', '.join(names)}")
        for name in (DELAY_PARAM, *NMS_PARAMS):  # not the equaliser's: PilotSpec does not check them
            if name in fixed:
                lo, hi = FIT_BOUNDS[name]
                fixed[name] = check_range(fixed[name], f"model {self.label} parameter {name}", lo, hi)
        wanted = set(self.free)
        free = tuple(
            n
            for n in names
            if n not in fixed and (n in wanted or n in spec.required or n == DELAY_PARAM or n in NMS_PARAMS)
        )
        for name in names:
            if name not in free and name not in fixed:
                fixed[name] = spec.optional[name]
        if self.kind == "crossover" and "element" not in fixed:
            raise ConfigError(
                "model crossover needs its element fixed: --fix element=gain|rate|acceleration|short_period"
            )
        object.__setattr__(self, "free", free)
        object.__setattr__(self, "fixed", MappingProxyType(fixed))
        self.spec(dict.fromkeys(free, 1.0) | {DELAY_PARAM: 0.1})  # the fixed values are valid

    @classmethod
    def parse(
        cls, text: str, free: Iterable[str] = (), fixed: Mapping[str, object] | None = None
    ) -> PilotModel:
        """Build from ``KIND`` or ``KIND+nms``.

        Parameters
        ----------
        text : str
            The model name, e.g. ``PD-1O-TD+nms``.
        free : iterable of str
            Extra free parameters.
        fixed : mapping, optional
            Fixed parameter values.
        """
        if not isinstance(text, str):
            raise ConfigError(f"--model must be a pilot kind name, got {text!r}")
        nms = text.endswith(NMS_SUFFIX)
        return cls(text.removesuffix(NMS_SUFFIX) if nms else text, nms, tuple(free), dict(fixed or {}))

    @property
    def label(self) -> str:
        """``KIND`` or ``KIND+nms``."""
        return self.kind + (NMS_SUFFIX if self.nms else "")

    @property
    def names(self) -> tuple[str, ...]:
        """Every numeric parameter: free first, then fixed."""
        return (*self.free, *(n for n in self.fixed if n != "element"))

    def values(self, free_values: Iterable[float]) -> dict[str, object]:
        """All parameters (free from ``free_values``, in :attr:`free` order, then the fixed ones).

        Parameters
        ----------
        free_values : iterable of float
            Values of the free parameters.
        """
        return dict(zip(self.free, map(float, free_values), strict=True)) | dict(self.fixed)

    def spec(self, values: Mapping[str, object]) -> PilotSpec:
        """The pilot's equaliser as a :class:`PilotSpec` without delay (validated).

        Parameters
        ----------
        values : mapping
            Parameter values (those of the kind; others are ignored).
        """
        merged = dict(self.fixed) | dict(values)
        own = KINDS[self.kind]
        params = {n: merged[n] for n in (*own.required, *own.optional) if n in merged}
        return PilotSpec(self.kind, params, DelaySpec("none"))

    def polynomials(self, values: Mapping[str, object]) -> tuple[np.ndarray, np.ndarray]:
        """Numerator and denominator of the rational part (equaliser × neuromuscular), no delay.

        Parameters
        ----------
        values : mapping
            Parameter values.
        """
        merged = dict(self.fixed) | dict(values)
        # the kind's own equaliser description, unvalidated: the fit stays inside FIT_BOUNDS
        num, den = (np.asarray(p, dtype=float) for p in KINDS[self.kind].equaliser(merged))  # type: ignore[arg-type]
        if self.nms:
            w, z = float(merged["wnm"]), float(merged["zetanm"])  # type: ignore[arg-type]
            num, den = num * w * w, np.convolve(den, [1.0, 2 * z * w, w * w])
        return num, den

    def response(self, omega: np.ndarray, values: Mapping[str, object]) -> np.ndarray:
        """H(jω) of the model with the exact delay e^{-jωτ}.

        Parameters
        ----------
        omega : ndarray
            Frequencies in rad/s.
        values : mapping
            Parameter values (``tau`` included).
        """
        w = np.asarray(omega, dtype=float)
        num, den = self.polynomials(values)
        tau = float((dict(self.fixed) | dict(values))[DELAY_PARAM])  # type: ignore[arg-type]
        s = 1j * w
        return _horner(num, s) / _horner(den, s) * np.exp(-s * tau)

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Lower and upper bounds of the free parameters (:data:`FIT_BOUNDS`)."""
        lo = np.array([FIT_BOUNDS[n][0] for n in self.free])
        hi = np.array([FIT_BOUNDS[n][1] for n in self.free])
        return lo, hi


def _horner(coefficients: np.ndarray, s: np.ndarray) -> np.ndarray:
    """Polynomial (highest power first) at ``s`` (np.polyval without its array checks)."""
    value = np.full(s.shape, coefficients[0], dtype=complex)
    for c in coefficients[1:]:
        value = value * s + c
    return value
