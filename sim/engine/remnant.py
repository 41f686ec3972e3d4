"""The size of a run's pilot remnant (``[pilot.remnant]``): its RMS, as one number per run.

``[pilot.remnant]`` gives either ``rms`` (in the pilot's output units) or ``ratio``, the
remnant's power relative to the pilot's output power: ``rms = sqrt(ratio) * RMS(pilot_output)``
of the same spec flown without remnant (:func:`ratio_rms`). That reference flight is not this
module's, nor the plan's: :func:`sim.engine.run.resolve_remnant_rms` flies it, at the run's
entry point, before anything of the run is built, and records the number here
(:func:`record_remnant_rms`). The plan (:func:`sim.engine.plan.plan`) and the log's metadata
(``remnant_rms``) then read the same number with :func:`resolved_remnant_rms`, which flies
nothing. Runs are deterministic, so a spec's number is kept for the process (by the SHA-256 of
its canonical JSON).
"""

from __future__ import annotations

import hashlib
import math
from typing import Any

import numpy as np

from pilots.errors import ConfigError
from sim.engine.spec import RunSpec

_RESOLVED: dict[str, float] = {}
"""The RMS resolved from each ratio spec, by :func:`_key`."""


def _key(spec: RunSpec) -> str:
    return hashlib.sha256(spec.to_json().encode()).hexdigest()


def remnant_config(spec: RunSpec) -> dict[str, Any] | None:
    """The spec's ``pilot.remnant`` table, or None when the run has no remnant.

    Parameters
    ----------
    spec : RunSpec
        The run.
    """
    remnant = spec.config["pilot"].get("remnant")
    return None if remnant is None else dict(remnant)


def without_remnant(spec: RunSpec) -> RunSpec:
    """The same run without ``[pilot.remnant]``.

    Parameters
    ----------
    spec : RunSpec
        The run.
    """
    config = spec.to_dict()
    config["pilot"].pop("remnant", None)
    return RunSpec(config)


def needs_reference(spec: RunSpec) -> bool:
    """True when the remnant is a non-zero ``ratio`` not resolved yet in this process.

    Parameters
    ----------
    spec : RunSpec
        The run.
    """
    remnant = remnant_config(spec)
    return (
        remnant is not None
        and remnant.get("rms") is None
        and float(remnant["ratio"]) != 0.0
        and _key(spec) not in _RESOLVED
    )


def ratio_rms(ratio: float, pilot_output: np.ndarray) -> float:
    """``sqrt(ratio) * RMS(pilot_output)``: the remnant's RMS for a power ``ratio``.

    Parameters
    ----------
    ratio : float
        The remnant's power relative to the pilot's output power.
    pilot_output : numpy.ndarray
        The pilot output of the run flown without remnant (0 when empty).
    """
    output = np.asarray(pilot_output, dtype=float)
    rms = float(np.sqrt(np.mean(np.square(output)))) if output.size else 0.0
    return math.sqrt(float(ratio)) * rms


def record_remnant_rms(spec: RunSpec, pilot_output: np.ndarray) -> float:
    """Resolve the spec's ``ratio`` from its reference flight's pilot output; keep and return it.

    Parameters
    ----------
    spec : RunSpec
        The run (its remnant a ``ratio``).
    pilot_output : numpy.ndarray
        ``pilot_output`` of the same spec flown without remnant.
    """
    remnant = remnant_config(spec)
    assert remnant is not None and remnant.get("ratio") is not None
    rms = ratio_rms(float(remnant["ratio"]), pilot_output)
    _RESOLVED[_key(spec)] = rms
    return rms


def resolved_remnant_rms(spec: RunSpec) -> float | None:
    """The remnant's RMS (pilot output units), or None when the run has no remnant. Flies nothing.

    Parameters
    ----------
    spec : RunSpec
        The run.

    Raises
    ------
    ConfigError
        The remnant is a non-zero ``ratio`` that was not resolved in this process
        (:func:`sim.engine.run.resolve_remnant_rms`; :func:`sim.engine.run.run` calls it).
    """
    remnant = remnant_config(spec)
    if remnant is None:
        return None
    if remnant.get("rms") is not None:
        return float(remnant["rms"])
    if float(remnant["ratio"]) == 0.0:
        return 0.0
    rms = _RESOLVED.get(_key(spec))
    if rms is None:
        raise ConfigError(
            f"run {spec.run_id}: its pilot.remnant ratio is not resolved yet: "
            "sim.engine.run.resolve_remnant_rms(spec) flies its reference first (sim.engine.run.run does)"
        )
    return rms


__all__ = [
    "needs_reference",
    "ratio_rms",
    "record_remnant_rms",
    "remnant_config",
    "resolved_remnant_rms",
    "without_remnant",
]
