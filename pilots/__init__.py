"""pitl pilot blocks: Padé delays robust to order 500, exact delays and human-pilot models.

Pure numerics: no JSBSim, no I/O. python-control and scipy are used to *build* blocks,
never inside ``step()``.

``import pilots`` is light (no numpy): the names below are imported from their modules
when first used, so that ``pilots.errors`` and the checks cost nothing to the CLI's start.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING

from ._checks import MAX_DELAY_S, MAX_PADE_ORDER, MIN_DELAY_S, as_real_number, check_range, describe_huge

if TYPE_CHECKING:
    from .blocks import DISCRETISATION_METHODS, DiscreteBlock, LinearBlock, Series, discretise
    from .delays import DelaySpec, ExactDelay, PadeDelay, delay_samples
    from .models import CROSSOVER_ELEMENTS, KINDS, PilotBlock, PilotSpec
    from .pade import PadeApproximant, clear_caches, error_bound
    from .pade_coefficients import exact_coefficients, pade_polynomials
    from .pade_poles import scaled_poles

# name -> the submodule that defines it (imported on first use, by __getattr__)
_LAZY = {
    **dict.fromkeys(
        ["DISCRETISATION_METHODS", "DiscreteBlock", "LinearBlock", "Series", "discretise"], ".blocks"
    ),
    **dict.fromkeys(["DelaySpec", "ExactDelay", "PadeDelay", "delay_samples"], ".delays"),
    **dict.fromkeys(["CROSSOVER_ELEMENTS", "KINDS", "PilotBlock", "PilotSpec"], ".models"),
    **dict.fromkeys(["PadeApproximant", "clear_caches", "error_bound"], ".pade"),
    **dict.fromkeys(["exact_coefficients", "pade_polynomials"], ".pade_coefficients"),
    "scaled_poles": ".pade_poles",
}

__all__ = [
    "CROSSOVER_ELEMENTS",
    "DISCRETISATION_METHODS",
    "KINDS",
    "MAX_DELAY_S",
    "MAX_PADE_ORDER",
    "MIN_DELAY_S",
    "DelaySpec",
    "DiscreteBlock",
    "ExactDelay",
    "LinearBlock",
    "PadeApproximant",
    "PadeDelay",
    "PilotBlock",
    "PilotSpec",
    "Series",
    "as_real_number",
    "check_range",
    "clear_caches",
    "delay_samples",
    "describe_huge",
    "discretise",
    "error_bound",
    "exact_coefficients",
    "pade_polynomials",
    "scaled_poles",
]


def __getattr__(name: str) -> object:
    """Import a public name's submodule on first use (PEP 562)."""
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(module, __name__), name)
    globals()[name] = value  # the next use is a plain attribute
    return value


def __dir__() -> list[str]:
    """The module's names, the lazily imported ones included."""
    return sorted(set(globals()) | set(__all__))
