r"""Discrete-time SISO blocks: the protocol, a linear state-space block and series chains.

A block samples at ``dt`` seconds. ``step(u)`` takes the input sample :math:`u_k` and
returns :math:`y_k`; ``reset()`` returns it to its initial (zero) state. A block keeps
no state beyond what ``reset()`` restores, so two blocks built from the same
arguments produce bit-identical outputs.

``LinearBlock`` implements

.. math:: x_{k+1} = A_d x_k + B_d u_k, \qquad y_k = C_d x_k + D_d u_k

with a single matrix-vector product per step on the augmented matrix
:math:`\begin{bmatrix}A_d & B_d\\ C_d & D_d\end{bmatrix}`.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Protocol, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike

from ._checks import check_step
from .errors import ConfigError, ConfigTypeError

DISCRETISATION_METHODS = ("foh", "zoh", "tustin")


@runtime_checkable
class DiscreteBlock(Protocol):
    """What the run loop needs from a pilot or delay block."""

    dt: float

    def reset(self) -> None:
        """Return to the initial state."""

    def step(self, u: float) -> float:
        """Advance one sample: take input ``u_k``, return output ``y_k``.

        Parameters
        ----------
        u : float
            Input sample u_k.
        """

    @property
    def state(self) -> np.ndarray:
        """Internal state (a copy), for logging."""


def discretise(
    A: np.ndarray, B: np.ndarray, C: np.ndarray, D: np.ndarray, dt: float, method: str = "foh"
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    r"""Exact discretisation of a continuous SISO system with one matrix exponential.

    Parameters
    ----------
    A, B, C, D : array_like
        Continuous system, shapes (n, n), (n, 1), (1, n), (1, 1).
    dt : float
        Sample time in s.
    method : {"foh", "zoh", "tustin"}
        ``foh``: triangle (first-order) hold, the input is linear between samples;
        ``zoh``: zero-order hold, exact for piecewise-constant input;
        ``tustin``: bilinear transform (warps frequency; kept for comparison).

    Returns
    -------
    Ad, Bd, Cd, Dd : numpy.ndarray
        Discrete system with the same shapes.

    Notes
    -----
    FOH uses :math:`M = \exp\left(\begin{bmatrix}A & B & 0\\0 & 0 & 1/T\\0&0&0\end{bmatrix}T\right)`,
    :math:`\Phi = M_{11}, \Gamma_1 = M_{12}, \Gamma_2 = M_{13}` and the state
    :math:`\xi = x - \Gamma_2 u`, giving :math:`A_d = \Phi`,
    :math:`B_d = \Gamma_1 + (\Phi - I)\Gamma_2`, :math:`C_d = C`,
    :math:`D_d = D + C\Gamma_2` (Franklin, Powell & Workman, sect. 6.3.2).
    """
    dt = check_step(dt, "dt")
    if method not in DISCRETISATION_METHODS:
        raise ConfigError(f"method must be one of {', '.join(DISCRETISATION_METHODS)}, got {method!r}")
    A = np.atleast_2d(_matrix(A, "A"))
    n = A.shape[0]
    B = _matrix(B, "B", (n, 1))
    C = _matrix(C, "C", (1, n))
    D = _matrix(D, "D", (1, 1))
    if n == 0:
        return A.copy(), B.copy(), C.copy(), D.copy()
    import scipy.linalg  # here: ~0.16 s to import, and `import pilots` should stay light

    if method == "zoh":
        M = np.zeros((n + 1, n + 1))
        M[:n, :n] = A * dt
        M[:n, n:] = B * dt
        E = scipy.linalg.expm(M)
        return E[:n, :n], E[:n, n:], C.copy(), D.copy()
    if method == "foh":
        M = np.zeros((n + 2, n + 2))
        M[:n, :n] = A * dt
        M[:n, n : n + 1] = B * dt
        M[n, n + 1] = 1.0
        E = scipy.linalg.expm(M)
        phi, gamma1, gamma2 = E[:n, :n], E[:n, n : n + 1], E[:n, n + 1 : n + 2]
        Bd = gamma1 + phi @ gamma2 - gamma2
        return phi, Bd, C.copy(), D + C @ gamma2
    # tustin
    eye = np.eye(n)
    lhs = eye - 0.5 * dt * A
    Ad = np.linalg.solve(lhs, eye + 0.5 * dt * A)
    Bd = np.linalg.solve(lhs, B) * dt
    Cd = C @ np.linalg.solve(lhs, eye)
    Dd = D + 0.5 * C @ Bd
    return Ad, Bd, Cd, Dd


def _matrix(value: object, name: str, shape: tuple[int, int] | None = None) -> np.ndarray:
    """``value`` as a finite float array (of ``shape`` if given), or a ConfigError naming it."""
    try:
        array = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ConfigTypeError(f"matrix {name} must hold real numbers, got {value!r}") from None
    if shape is not None:
        if array.size != shape[0] * shape[1]:
            raise ConfigError(f"matrix {name} must have shape {shape}, got {array.shape}")
        array = array.reshape(shape)
    bad = array[~np.isfinite(array)]
    if bad.size:
        raise ConfigError(f"matrix {name} must hold finite numbers, got {float(bad[0])!r} among its entries")
    return array


def simulate(block: DiscreteBlock, u: Sequence[float] | np.ndarray) -> np.ndarray:
    """Step ``block`` through a whole input sequence from its current state; return the outputs.

    Parameters
    ----------
    block : DiscreteBlock
        The block to step (its state carries over).
    u : sequence of float or ndarray
        Input samples u_0, u_1, ...
    """
    step = block.step
    return np.array([step(float(v)) for v in np.asarray(u, dtype=float)])


class LinearBlock:
    """Discrete SISO state-space block ``x+ = Ad x + Bd u, y = Cd x + Dd u``.

    Parameters
    ----------
    Ad, Bd, Cd, Dd : array_like
        Discrete system, shapes (n, n), (n, 1), (1, n), (1, 1); n may be 0 (a gain).
    dt : float
        Sample time in s.
    """

    def __init__(self, Ad: ArrayLike, Bd: ArrayLike, Cd: ArrayLike, Dd: ArrayLike, dt: float) -> None:
        self.dt = check_step(dt, "dt")
        Ad = np.atleast_2d(_matrix(Ad, "Ad"))
        n = Ad.shape[0] if Ad.size else 0
        Ad = _matrix(Ad, "Ad", (n, n))
        Bd = _matrix(Bd, "Bd", (n, 1))
        Cd = _matrix(Cd, "Cd", (1, n))
        Dd = _matrix(Dd, "Dd", (1, 1))
        self._n = n
        self._matrix = np.ascontiguousarray(np.block([[Ad, Bd], [Cd, Dd]]))
        self._matrix.setflags(write=False)
        self._gain = float(Dd[0, 0])
        self._cell = [np.zeros(n + 1)]  # [x_k; u] ; a list so stepper() closures share it

    @property
    def order(self) -> int:
        """Number of states."""
        return self._n

    @property
    def matrices(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """``(Ad, Bd, Cd, Dd)`` (copies)."""
        n, M = self._n, self._matrix
        return M[:n, :n].copy(), M[:n, n:].copy(), M[n:, :n].copy(), M[n:, n:].copy()

    @property
    def state(self) -> np.ndarray:
        """Current state vector x_k (a copy)."""
        return self._cell[0][: self._n].copy()

    @property
    def augmented_matrix(self) -> np.ndarray:
        """The read-only matrix ``[[Ad, Bd], [Cd, Dd]]`` applied to ``[x_k; u_k]`` each step."""
        return self._matrix

    @property
    def augmented_state(self) -> np.ndarray:
        """The internal array ``[x_{k+1}; y_k]`` produced by the last step (no copy).

        ``step()`` replaces this array instead of updating it, so its first ``order``
        entries stay a valid snapshot of the state; only its last entry is reused (it
        takes the next input). For cheap per-step logging; do not modify it.
        """
        return self._cell[0]

    def state_values(self) -> list[float]:
        """Current state as a list (cheap; for per-step logging)."""
        return self._cell[0][: self._n].tolist()

    def reset(self) -> None:
        """Zero the state."""
        self._cell[0] = np.zeros(self._n + 1)

    def step(self, u: float) -> float:
        """Take ``u_k``, return ``y_k`` and advance the state to ``x_{k+1}``.

        Parameters
        ----------
        u : float
            Input sample u_k.
        """
        if self._n == 0:
            return self._gain * u
        cell = self._cell
        cur = cell[0]
        cur[-1] = u
        # [x_{k+1}; y_k] = M [x_k; u_k]; the last entry is overwritten by u_{k+1} next step
        cell[0] = nxt = self._matrix.dot(cur)
        return nxt.item(-1)

    def stepper(self) -> Callable[[float], float]:
        """A closure equivalent to :meth:`step` with no attribute lookups (for hot loops)."""
        if self._n == 0:
            gain = self._gain
            return lambda u: gain * u
        cell, dot = self._cell, self._matrix.dot

        def step(u: float) -> float:
            cur = cell[0]
            cur[-1] = u
            cell[0] = nxt = dot(cur)
            return nxt.item(-1)

        return step

    simulate = simulate


def series_matrices(
    first: LinearBlock, second: LinearBlock
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Matrices of ``second`` driven by ``first`` (exact: discrete series connection).

    Parameters
    ----------
    first, second : LinearBlock
        The upstream and the downstream block (same dt).
    """
    A1, B1, C1, D1 = first.matrices
    A2, B2, C2, D2 = second.matrices
    n1, n2 = A1.shape[0], A2.shape[0]
    A = np.zeros((n1 + n2, n1 + n2))
    A[:n1, :n1] = A1
    A[n1:, :n1] = B2 @ C1
    A[n1:, n1:] = A2
    B = np.vstack([B1, B2 @ D1])
    C = np.hstack([D2 @ C1, C2])
    return A, B, C, D2 @ D1


class Series:
    """Blocks in series: the output of each feeds the next (``blocks[0]`` first).

    Consecutive ``LinearBlock``s are merged into one matrix, so a pilot made of an
    equaliser and a Padé delay costs one matrix-vector product per step.

    Parameters
    ----------
    blocks : sequence of DiscreteBlock
        At least one block; all share one sample time ``dt``.
    """

    def __init__(self, blocks: Sequence[DiscreteBlock]) -> None:
        if not blocks:
            raise ConfigError("Series needs at least one block, got none")
        dts = {b.dt for b in blocks}
        if len(dts) != 1:
            raise ConfigError(f"blocks in series must share one dt, got {sorted(dts)}")
        merged: list[DiscreteBlock] = []
        for block in blocks:
            if merged and isinstance(block, LinearBlock) and isinstance(merged[-1], LinearBlock):
                merged[-1] = LinearBlock(*series_matrices(merged[-1], block), dt=block.dt)
            else:
                merged.append(block)
        self.blocks = tuple(merged)
        self.dt = blocks[0].dt

    @property
    def state(self) -> np.ndarray:
        """Concatenated states of the blocks (a copy)."""
        return np.concatenate([b.state for b in self.blocks]) if self.blocks else np.zeros(0)

    simulate = simulate

    def state_values(self) -> list[float]:
        """Concatenated states as a list (cheap; for per-step logging)."""
        out: list[float] = []
        for block in self.blocks:
            values = getattr(block, "state_values", None)
            out += values() if values else np.asarray(block.state, dtype=float).tolist()
        return out

    def reset(self) -> None:
        """Reset every block."""
        for block in self.blocks:
            block.reset()

    def stepper(self) -> Callable[[float], float]:
        """The cheapest callable equivalent to :meth:`step` (one block: its own step)."""
        if len(self.blocks) == 1:
            block = self.blocks[0]
            return block.stepper() if hasattr(block, "stepper") else block.step
        return self.step

    def step(self, u: float) -> float:
        """Step every block in order.

        Parameters
        ----------
        u : float
            Input sample u_k.
        """
        for block in self.blocks:
            u = block.step(u)
        return u
