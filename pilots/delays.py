r"""Discrete delay blocks: the exact delay (one ring-buffer description) and the Padé-n delay.

The exact delay is described once, by :class:`RingDelay` (whole samples m, fraction f,
initial state). Its one reference step, :meth:`RingDelay.step`, is what
:class:`ExactDelay` runs and what the Python executor runs (``sim.engine.loop``); the
compiled executor (``sim.engine._fastloop``) implements the same recurrence in C, and a
test drives one delay through all three and compares the bits.

With :math:`\tau/T = m + f` (integer m, fraction 0 <= f < 1) it outputs

.. math:: y_k = (1 - f)\,u_{k-m} + f\,u_{k-m-1},

exact when f = 0 (then :math:`y_k = u_{k-m}`). For f > 0 its frequency response is
:math:`e^{-j\omega mT}\left[(1-f) + f e^{-j\omega T}\right]` instead of
:math:`e^{-j\omega(m+f)T}`; the error is :math:`\approx \tfrac12 f(1-f)(\omega T)^2`
(at most :math:`(\omega T)^2/8`, e.g. 8.7e-4 at 1 Hz and 120 Hz sampling). On a ramp
the interpolation is exact: the output is the ramp delayed by :math:`(m+f)T`.

``PadeDelay(tau, order, dt, method)`` is the balanced all-pass cascade of
:class:`pilots.pade.PadeApproximant` discretised as *one* matrix (one ``expm``).
"""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ._checks import MAX_PADE_ORDER, check_delay, check_delay_samples, check_order, check_step
from .blocks import DISCRETISATION_METHODS, LinearBlock, discretise, simulate
from .errors import ConfigError
from .pade import PadeApproximant

if TYPE_CHECKING:
    import control

_INTEGER_TOLERANCE = 1e-9


def delay_samples(tau: float, dt: float) -> tuple[int, float]:
    """Split ``tau/dt`` into whole samples m and a fraction f in [0, 1).

    A ratio within 1e-9 (relative) of an integer counts as that integer, so that
    0.3 s at 1/120 s is exactly 36 samples despite float rounding.

    Parameters
    ----------
    tau : float
        Delay in s.
    dt : float
        Sample time in s.
    """
    ratio = tau / dt
    nearest = round(ratio)
    if abs(ratio - nearest) <= _INTEGER_TOLERANCE * max(1.0, ratio):
        return int(nearest), 0.0
    whole = math.floor(ratio)
    return whole, ratio - whole


@dataclass(frozen=True)
class RingDelay:
    r"""The exact delay of m + f samples as a discrete system: the one description.

    A discrete system with input :math:`u_k`, output :math:`y_k` and state
    :math:`x_k \in \mathbb{R}^{m+2}`, the past inputs newest first,

    .. math:: x_k = (u_{k-1},\ u_{k-2},\ \dots,\ u_{k-m-2}).

    Output (with :math:`w_k = (u_k, x_k) = (u_k, u_{k-1}, \dots)`, so that m = 0 feeds
    through):

    .. math:: y_k = (1 - f)\,w_k[m] + f\,w_k[m+1] = (1 - f)\,u_{k-m} + f\,u_{k-m-1},

    computed as ``y = w[m]``, then, only if f ≠ 0, ``y = (1.0 - f) * y + f * w[m + 1]``
    (this order of operations, in every implementation).

    Update (a shift; the oldest entry :math:`u_{k-m-2}` is never read):

    .. math:: x_{k+1} = (u_k,\ x_k[0],\ \dots,\ x_k[m]).

    Initial state: :math:`x_0 =` ``x0`` (the inputs before the first step, newest
    first), zeros when ``x0`` is empty.

    Storage: a ring ``b`` of m + 2 floats and a head h with
    :math:`x_k[i] = b[(h - 1 - i) \bmod (m+2)]`; a step writes :math:`u_k` at ``b[h]``,
    reads ``b[(h - m) mod (m+2)]`` and ``b[(h - m - 1) mod (m+2)]`` and moves h on by one.
    :meth:`step` is the reference; ``sim.engine._fastloop`` does the same in C.

    Parameters
    ----------
    samples : int
        Whole samples m, >= 0.
    fraction : float
        Fraction f, in [0, 1).
    x0 : sequence of float
        Initial state, newest first: empty (zeros) or m + 2 values.

    Examples
    --------
    >>> ring = RingDelay(1, 0.25)
    >>> buffer, head = ring.initial_buffer(), 0
    >>> out = []
    >>> for u in (4.0, 8.0, 12.0):
    ...     y, head = ring.step(buffer, head, u)
    ...     out.append(y)
    >>> out
    [0.0, 3.0, 7.0]
    """

    samples: int
    fraction: float
    x0: Sequence[float] = ()

    def __post_init__(self) -> None:
        if self.samples < 0 or not 0.0 <= self.fraction < 1.0:
            raise ConfigError(
                f"a ring delay needs samples >= 0 and 0 <= fraction < 1, got {self.samples}, {self.fraction}"
            )
        if len(self.x0) not in (0, self.size):
            raise ConfigError(f"a ring delay of {self.size} values got an initial state of {len(self.x0)}")
        object.__setattr__(self, "x0", tuple(float(v) for v in self.x0))

    @property
    def size(self) -> int:
        """Ring length, m + 2."""
        return self.samples + 2

    @property
    def state_size(self) -> int:
        """Number of state values (logged as pilot states), m + 2."""
        return self.size

    def initial_buffer(self) -> list[float]:
        """The ring at head 0 holding the initial state :math:`x_0`."""
        return list(self.x0[::-1]) if self.x0 else [0.0] * self.size

    def step(self, buffer: list[float], head: int, u: float) -> tuple[float, int]:
        """One step of the recurrence on ``buffer`` (changed in place): ``(y_k, next head)``.

        Parameters
        ----------
        buffer : list of float
            The ring, m + 2 values.
        head : int
            Where :math:`u_k` goes, in [0, m + 2).
        u : float
            Input sample :math:`u_k`.
        """
        size = self.samples + 2
        buffer[head] = u
        y = buffer[(head - self.samples) % size]
        f = self.fraction
        if f:
            y = (1.0 - f) * y + f * buffer[(head - self.samples - 1) % size]
        return y, (head + 1) % size

    @staticmethod
    def state_of(buffer: list[float], head: int) -> list[float]:
        """The state :math:`x_k` (newest first) of a ring at ``head``: ``b[h-1], b[h-2], ...``.

        Parameters
        ----------
        buffer : list of float
            The ring.
        head : int
            Its head.
        """
        return buffer[head - 1 :: -1] + buffer[: head - 1 : -1]  # head 0: b[-1::-1] is all of it


class ExactDelay:
    """Delay of ``tau`` seconds: :class:`RingDelay` of ``tau/dt`` samples, from rest.

    Parameters
    ----------
    tau : float
        Delay in s, in [1e-4, 10] (:func:`pilots._checks.check_delay`).
    dt : float
        Sample time in s, in [1e-6, 10]; ``tau/dt`` at most 10⁶ samples (the buffer).

    Examples
    --------
    >>> d = ExactDelay(0.02, 0.01)
    >>> [d.step(u) for u in (1.0, 2.0, 3.0, 4.0)]
    [0.0, 0.0, 1.0, 2.0]
    """

    def __init__(self, tau: float, dt: float) -> None:
        self.tau = check_delay(tau, "tau")
        self.dt = check_step(dt, "dt")
        check_delay_samples(self.tau, self.dt)
        self.samples, self.fraction = delay_samples(self.tau, self.dt)
        self.ring = RingDelay(self.samples, self.fraction)
        self._buffer = self.ring.initial_buffer()
        self._head = 0

    @property
    def state(self) -> np.ndarray:
        """Buffered input samples, newest first (a copy)."""
        return np.array(self.state_values())

    simulate = simulate

    def state_values(self) -> list[float]:
        """Buffered samples, newest first, as a list (:meth:`RingDelay.state_of`)."""
        return RingDelay.state_of(self._buffer, self._head)

    def reset(self) -> None:
        """Return to the initial state (zeros)."""
        self._buffer = self.ring.initial_buffer()
        self._head = 0

    def step(self, u: float) -> float:
        """Store ``u_k`` and return the delayed sample (:meth:`RingDelay.step`).

        Parameters
        ----------
        u : float
            Input sample u_k.
        """
        y, self._head = self.ring.step(self._buffer, self._head, u)
        return y


class PadeDelay(LinearBlock):
    """Padé-n approximation of the delay, discretised exactly as one n×n system.

    Parameters
    ----------
    tau : float
        Delay in s, in [1e-4, 10].
    order : int
        Padé order, 1..500.
    dt : float
        Sample time in s, > 0.
    method : {"foh", "zoh", "tustin"}
        Discretisation (see :func:`pilots.blocks.discretise`). ``foh`` (default) has
        the smallest error for smooth inputs; ``zoh`` reproduces the continuous
        step response exactly at the samples.

    Notes
    -----
    The continuous realisation is balanced (Gramians = I), so ``Ad`` is a
    contraction in the 2-norm for every order: the block is stable for every n.
    """

    def __init__(self, tau: float, order: int, dt: float, method: str = "foh") -> None:
        self.approximant = PadeApproximant(tau, order)
        self.tau = self.approximant.tau
        self.method = method
        super().__init__(*_discrete_pade(self.approximant, dt, method), dt=dt)


DISCRETE_PADE_CACHE = 64
"""How many discretised Padé blocks (τ, n, dt, method) a process keeps: a study or a sweep builds
the same block many times, and a high order costs a large matrix exponential (~0.3 s at n = 100)."""


@functools.lru_cache(maxsize=DISCRETE_PADE_CACHE)
def _discrete_pade_cached(
    tau: float, order: int, dt: float, method: str
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    matrices = discretise(*PadeApproximant(tau, order).state_space(), dt=dt, method=method)
    for m in matrices:
        m.setflags(write=False)  # shared by every block built from them (LinearBlock copies them)
    return matrices


def _discrete_pade(
    approximant: PadeApproximant, dt: float, method: str
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``discretise(approximant.state_space(), dt, method)``, computed once per (τ, n, dt, method)."""
    dt = check_step(dt, "dt")
    if method not in DISCRETISATION_METHODS:  # discretise refuses it, in its words
        return discretise(*approximant.state_space(), dt=dt, method=method)
    return _discrete_pade_cached(approximant.tau, approximant.order, dt, method)


@dataclass(frozen=True)
class DelaySpec:
    """Declarative description of a delay: ``exact``, ``pade`` (with order) or ``none``.

    Parameters
    ----------
    kind : {"exact", "pade", "none"}
    tau : float
        Delay in s, in [1e-4, 10] (ignored if kind is ``none``).
    order : int, optional
        Padé order (required for ``pade``).
    method : {"foh", "zoh", "tustin"}
        Discretisation of the Padé delay.
    """

    kind: str = "exact"
    tau: float = 0.3
    order: int | None = None
    method: str = "foh"

    def __post_init__(self) -> None:
        if self.kind not in ("exact", "pade", "none"):
            raise ConfigError(f"delay kind must be 'exact', 'pade' or 'none', got {self.kind!r}")
        if self.method not in DISCRETISATION_METHODS:
            raise ConfigError(
                f"delay method must be one of {', '.join(DISCRETISATION_METHODS)}, got {self.method!r}"
            )
        if self.kind == "none":
            object.__setattr__(self, "order", None)
            return
        object.__setattr__(self, "tau", check_delay(self.tau, "tau"))
        if self.kind == "pade":
            if self.order is None:
                raise ConfigError("a 'pade' delay needs an order (1..500)")
            object.__setattr__(self, "order", check_order(self.order))
        elif self.order is not None:
            raise ConfigError(f"an '{self.kind}' delay takes no order, got {self.order!r}")

    @classmethod
    def parse(cls, text: str, tau: float, method: str = "foh") -> DelaySpec:
        """Parse ``"exact"``, ``"none"`` or ``"pade:N"``.

        Parameters
        ----------
        text : str
            ``"exact"``, ``"none"`` or ``"pade:N"`` with N in 1..500.
        tau : float
            Delay in s.
        method : {"foh", "zoh", "tustin"}
            Discretisation of a Padé delay.

        Examples
        --------
        >>> DelaySpec.parse("pade:4", 0.3)
        DelaySpec(kind='pade', tau=0.3, order=4, method='foh')
        """
        text = text.strip()
        if text in ("exact", "none"):
            return cls(text, tau, None, method)
        if text.startswith("pade:"):
            check_delay(tau, "tau")
            raw = text[5:]
            try:
                order: int | None = int(raw)
            except ValueError:
                order = None
            if order is None or not 1 <= order <= MAX_PADE_ORDER:
                raise ConfigError(
                    f"delay {text!r}: the Padé order must be an integer in 1..{MAX_PADE_ORDER}, got {raw!r}"
                )
            return cls("pade", tau, order, method)
        raise ConfigError(
            f"delay must be 'exact', 'none' or 'pade:N' (N in 1..{MAX_PADE_ORDER}), got {text!r}"
        )

    @property
    def pade_order(self) -> int:
        """The Padé order of a ``pade`` delay (a ConfigError for the other kinds)."""
        if self.order is None:
            raise ConfigError(f"an '{self.kind}' delay has no Padé order")
        return self.order

    @property
    def label(self) -> str:
        """Short label: ``exact``, ``none`` or ``pade:N``."""
        return f"pade:{self.order}" if self.kind == "pade" else self.kind

    def build(self, dt: float) -> ExactDelay | PadeDelay | None:
        """The discrete delay block at sample time ``dt`` (``None`` for kind ``none``).

        Parameters
        ----------
        dt : float
            Sample time in s.
        """
        if self.kind == "exact":
            return ExactDelay(self.tau, dt)
        if self.kind == "pade":
            return PadeDelay(self.tau, self.pade_order, dt, self.method)
        return None

    def to_control(self) -> control.StateSpace | None:
        """python-control model of the delay: Padé-n state space, or ``None`` if exact/none."""
        if self.kind == "pade":
            return PadeApproximant(self.tau, self.pade_order).to_control()
        return None
