"""The convergence study's defaults and setting checks, without its engine imports.

``pitl convergence --help`` and its argument parsing read these; importing
:mod:`sim.studies.convergence` itself loads JSBSim and the run engine.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from pilots.blocks import DISCRETISATION_METHODS
from pilots.errors import ConfigError

DEFAULT_ORDERS: tuple[int, ...] = tuple(sorted({round(float(x)) for x in np.geomspace(1, 500, 20)}))
"""Log-spaced 1..500 (19 distinct orders)."""
DEFAULT_TOLERANCES_DEG: tuple[float, ...] = (0.01, 0.001)
"""max|Δθ| tolerances (deg) the study predicts and measures the minimum order for."""


def check_methods(methods: Sequence[str]) -> list[str]:
    """The hold methods, each one of :data:`pilots.blocks.DISCRETISATION_METHODS` (ConfigError).

    Parameters
    ----------
    methods : sequence of str
        ``foh``, ``zoh``, ``tustin``; repeats are dropped.
    """
    out = []
    for m in methods:
        if m not in DISCRETISATION_METHODS:
            raise ConfigError(
                f"--methods: each must be one of {', '.join(DISCRETISATION_METHODS)}, got {m!r}"
            )
        if m not in out:
            out.append(m)
    if not out:
        raise ConfigError("--methods: give at least one of foh, zoh, tustin")
    return out
