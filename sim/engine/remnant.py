"""The size of a run's pilot remnant (``[pilot.remnant]``): its RMS, resolved once.

``[pilot.remnant]`` gives either ``rms`` (in the pilot's output units) or ``ratio``, the
remnant's power relative to the pilot's output power. A ratio is resolved by flying the
same spec without remnant first (unlogged) and taking the RMS of its ``pilot_output``
over the whole run: ``rms = sqrt(ratio) * RMS(pilot_output)``. Runs are deterministic,
so the result is cached per spec (canonical JSON): :func:`sim.engine.run.run` resolves it
before the run starts, and the plan (:func:`sim.engine.plan.plan`) and the log's metadata
(``remnant_rms``) read the same number.
"""

from __future__ import annotations

import json
import math
from functools import lru_cache
from typing import Any

import numpy as np

from sim.engine.spec import RunSpec


def remnant_config(spec: RunSpec) -> dict[str, Any] | None:
    """The spec's ``pilot.remnant`` table, or None when the run has no remnant."""
    remnant = spec.config["pilot"].get("remnant")
    return None if remnant is None else dict(remnant)


def without_remnant(spec: RunSpec) -> RunSpec:
    """The same run without ``[pilot.remnant]``."""
    config = spec.to_dict()
    config["pilot"].pop("remnant", None)
    return RunSpec(config)


def resolved_remnant_rms(spec: RunSpec) -> float | None:
    """The remnant's RMS (pilot output units), or None when the run has no remnant.

    A ``ratio`` flies the spec without remnant once per process (cached); a signal
    (Ctrl-C) during that flight is raised as KeyboardInterrupt before the run's log exists.

    Parameters
    ----------
    spec : RunSpec
        The run.
    """
    remnant = remnant_config(spec)
    if remnant is None:
        return None
    if remnant.get("rms") is not None:
        return float(remnant["rms"])
    if float(remnant["ratio"]) == 0.0:
        return 0.0
    return _from_ratio(spec.to_json())


@lru_cache(maxsize=32)
def _from_ratio(spec_json: str) -> float:
    from sim.engine.run import run  # run imports the plan, which reads this module

    spec = RunSpec(json.loads(spec_json))
    result = run(without_remnant(spec))
    if result.status == "interrupted":
        raise KeyboardInterrupt("interrupted while resolving the remnant ratio")
    output = np.asarray(result.signals["pilot_output"], dtype=float)
    rms = float(np.sqrt(np.mean(np.square(output)))) if output.size else 0.0
    return math.sqrt(float(spec.config["pilot"]["remnant"]["ratio"])) * rms


__all__ = ["remnant_config", "resolved_remnant_rms", "without_remnant"]
