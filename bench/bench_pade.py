"""PadeDelay vs the python-control route (pade -> tf2ss -> c2d), side by side.

For each order: cold build time (poles + realisation + discretisation, caches
cleared), per-step cost, and the worst step-response error against pitl's ZOH block
(which equals the continuous response at the samples to 1e-10).
"""

from __future__ import annotations

import warnings
from functools import partial

import numpy as np

from bench.common import best_time, once, table
from pilots import PadeDelay, clear_caches

TAU = 0.5
DT = 1 / 120
ORDERS = (1, 2, 5, 10, 20, 50, 200)


def control_route(order: int):
    """python-control: pade -> tf2ss -> c2d(zoh); returns (Ad, Bd, Cd, Dd)."""
    import control

    num, den = control.pade(TAU, order)
    sysd = control.c2d(control.tf2ss(num, den), DT, method="zoh")
    return sysd.A, sysd.B, sysd.C, sysd.D


def dense_stepper(A, B, C, D):
    """The straightforward dense step: y = C x + D u; x = A x + B u."""
    x = np.zeros((A.shape[0], 1))
    state = {"x": x}

    def step(u: float) -> float:
        x = state["x"]
        y = float((C @ x)[0, 0] + D[0, 0] * u)
        state["x"] = A @ x + B * u
        return y

    return step


def cold_build(order: int, method: str = "foh") -> PadeDelay:
    clear_caches()
    return PadeDelay(TAU, order, DT, method)


def main() -> str:
    rows = []
    cold_build(3)  # warm up imports and BLAS
    control_route(3)
    for n in ORDERS:
        t_build, block = once(partial(cold_build, n))
        t_step = best_time(partial(block.step, 1.0), number=20000 if n < 100 else 5000)
        reference = PadeDelay(TAU, n, DT, "zoh").simulate(np.ones(240))
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            try:
                t_ctl_build, mats = once(partial(control_route, n))
                step = dense_stepper(*mats)
                t_ctl_step = best_time(partial(step, 1.0), number=20000 if n < 100 else 5000)
                step = dense_stepper(*mats)
                y = np.array([step(1.0) for _ in range(240)])
                err = np.max(np.abs(y - reference))
                ctl_err = "NaN" if not np.isfinite(err) else f"{err:.1e}"
                ctl = [f"{t_ctl_build * 1e3:.1f}", f"{t_ctl_step * 1e6:.2f}", ctl_err]
            except Exception as exc:  # python-control fails outright at high order
                ctl = ["failed", "-", type(exc).__name__]
        rows.append(
            [
                str(n),
                f"{t_build * 1e3:.1f}",
                f"{t_step * 1e6:.2f}",
                *ctl,
                f"{t_ctl_step / t_step:.1f}x" if ctl[1] != "-" else "-",
            ]
        )
    return "### Padé delay block (τ = 0.5 s, dt = 1/120 s)\n\n" + table(
        [
            "order",
            "pitl build ms",
            "pitl step µs",
            "control build ms",
            "control step µs",
            "control step-resp. error",
            "pitl step speed-up",
        ],
        rows,
    )


if __name__ == "__main__":
    print(main())
