"""Real-time pacing: simulated time follows the wall clock, with no cumulative drift.

:class:`Pacer` wraps the aircraft (its ``reader``, ``writer`` and ``step``): step ``k`` (the
one that advances the simulation from ``(k-1)·dt`` to ``k·dt``) waits until the absolute
deadline ``t0 + k·dt`` of the clock (``t0`` the first step's call), then steps JSBSim. The
deadlines are absolute, so a late step is not carried into the next ones: the drift at any
moment is the lateness of that one step. The wait sleeps until :attr:`Pacer.spin_s` before
the deadline and spins the rest (``time.sleep`` alone overshoots by ~0.1 ms and more under load).

While it paces, the pacer asks the kernel for real-time scheduling (``SCHED_FIFO`` at
:data:`FIFO_PRIORITY`, when the process may: root, ``CAP_SYS_NICE`` or an ``rtprio`` limit),
so that other busy processes do not delay the wake-ups (on a loaded 2-core machine, p99
lateness went from ~11 ms to below 0.1 ms); :meth:`Pacer.finish` restores the previous
policy. The loop sleeps between steps, so it never holds a core for long.

Per step the pacer records its lateness (how long after its deadline it stepped, s);
a step later than :attr:`Pacer.overrun_s` (default one step) is an overrun.
:meth:`Pacer.stats` summarises them; :meth:`Pacer.lateness` gives them all.
"""

from __future__ import annotations

import os
import time
from array import array
from collections.abc import Callable
from typing import Any, Protocol

import numpy as np

FIFO_PRIORITY = 10
"""``SCHED_FIFO`` priority of a paced run (1-99; low: above every normal process, below the kernel's)."""


class SteppedAircraft(Protocol):
    """What the run engine uses of an aircraft (``sim.engine.jsbsim_aircraft.JSBSimAircraft``)."""

    def reader(self, name: str) -> Callable[[], float]:
        """Bound getter of property ``name``.

        Parameters
        ----------
        name : str
            A JSBSim property.
        """

    def writer(self, name: str) -> Callable[[float], object]:
        """Bound setter of property ``name``.

        Parameters
        ----------
        name : str
            A JSBSim property.
        """

    def step(self) -> bool:
        """Advance one step."""


class Pacer:
    """Hold each JSBSim step until its wall-clock deadline (see the module docstring).

    Parameters
    ----------
    dt : float
        The JSBSim step, s.
    spin_s : float
        Spin (rather than sleep) this long before each deadline, s.
    overrun_s : float, optional
        Lateness above which a step counts as an overrun (default: one step).
    clock : callable
        Monotonic clock in s (``time.perf_counter``).
    priority : bool
        Ask for ``SCHED_FIFO`` while pacing (see the module docstring).
    """

    def __init__(
        self,
        dt: float,
        spin_s: float = 3e-4,
        overrun_s: float | None = None,
        clock: Callable[[], float] = time.perf_counter,
        priority: bool = True,
    ) -> None:
        if not dt > 0:
            raise ValueError(f"dt must be > 0, got {dt!r}")  # pragma: no cover - a bug
        self.dt, self.spin_s = dt, spin_s
        self.overrun_s = dt if overrun_s is None else overrun_s
        self.clock = clock
        self.t0: float | None = None
        self.k = 0
        self._late = array("d", [0.0])  # step 0 (the initial state) is on time by definition
        self.overruns = 0
        self.priority = priority
        self.scheduling = "normal"
        self._saved: tuple[int, os.sched_param] | None = None

    def _raise_priority(self) -> None:
        """``SCHED_FIFO`` for this thread if the process may have it (else leave it as it is)."""
        if not self.priority or not hasattr(os, "sched_setscheduler"):
            return
        try:
            saved = (os.sched_getscheduler(0), os.sched_getparam(0))
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(FIFO_PRIORITY))
        except OSError:  # no permission: normal scheduling
            self.scheduling = "normal (no permission for SCHED_FIFO)"
            return
        self._saved = saved
        self.scheduling = f"SCHED_FIFO {FIFO_PRIORITY}"

    def finish(self) -> None:
        """Restore the scheduling policy that was in force before pacing started."""
        if self._saved is not None:
            policy, param = self._saved
            self._saved = None
            try:
                os.sched_setscheduler(0, policy, param)
            except OSError:  # pragma: no cover - lowering is always allowed
                pass

    def wrap(self, aircraft: SteppedAircraft) -> PacedAircraft:
        """``aircraft`` with a paced ``step``.

        Parameters
        ----------
        aircraft : SteppedAircraft
            The run's aircraft (``reader``, ``writer``, ``step``).
        """
        return PacedAircraft(aircraft, self)

    def wait(self) -> float:
        """Wait for the next step's deadline; its lateness (s)."""
        clock = self.clock
        now = clock()
        if self.t0 is None:
            self._raise_priority()
            now = self.t0 = clock()
        self.k += 1
        deadline = self.t0 + self.k * self.dt
        ahead = deadline - now - self.spin_s
        if ahead > 0:
            time.sleep(ahead)
        now = clock()
        while now < deadline:
            now = clock()
        late = now - deadline
        self._late.append(late)
        if late > self.overrun_s:
            self.overruns += 1
        return late

    @property
    def last_lateness(self) -> float:
        """Lateness of the last step, s."""
        return self._late[-1]

    def lateness(self) -> np.ndarray:
        """Lateness of every step so far (s); entry ``k`` is the step into state ``k`` (0 for ``k = 0``)."""
        return np.frombuffer(self._late, dtype=np.float64).copy()

    def elapsed(self) -> float:
        """Wall-clock time since ``t0`` (s)."""
        return 0.0 if self.t0 is None else self.clock() - self.t0

    def stats(self) -> dict[str, Any]:
        """Steps, lateness (mean, p50, p99, max, ms), overruns and the drift at the last step (s).

        The drift is the wall-clock time at the last step minus its simulated time: the
        last step's lateness, since every deadline is absolute.
        """
        late = np.frombuffer(self._late, dtype=np.float64)[1:] * 1e3
        if not late.size:
            return {"paced_steps": 0, "overruns": 0, "scheduling": self.scheduling}
        return {
            "paced_steps": int(late.size),
            "dt_s": self.dt,
            "lateness_mean_ms": float(late.mean()),
            "lateness_p50_ms": float(np.percentile(late, 50)),
            "lateness_p99_ms": float(np.percentile(late, 99)),
            "lateness_max_ms": float(late.max()),
            "overrun_threshold_ms": self.overrun_s * 1e3,
            "overruns": int(self.overruns),
            "drift_s": float(late[-1] * 1e-3),
            "scheduling": self.scheduling,
        }


class PacedAircraft:
    """An aircraft whose ``step()`` first waits for its deadline (:meth:`Pacer.wait`).

    Parameters
    ----------
    aircraft : SteppedAircraft
        The aircraft wrapped.
    pacer : Pacer
        Its pacer.
    """

    def __init__(self, aircraft: SteppedAircraft, pacer: Pacer) -> None:
        self.aircraft, self.pacer = aircraft, pacer

    def reader(self, name: str) -> Callable[[], float]:
        """The aircraft's getter of property ``name`` (unchanged).

        Parameters
        ----------
        name : str
            A JSBSim property.
        """
        return self.aircraft.reader(name)

    def writer(self, name: str) -> Callable[[float], object]:
        """The aircraft's setter of property ``name`` (unchanged).

        Parameters
        ----------
        name : str
            A JSBSim property.
        """
        return self.aircraft.writer(name)

    def step(self) -> bool:
        """Wait for the deadline, then advance one step."""
        self.pacer.wait()
        return self.aircraft.step()

    def __getattr__(self, name: str) -> Any:
        return getattr(self.aircraft, name)


__all__ = ["PacedAircraft", "Pacer", "SteppedAircraft"]
