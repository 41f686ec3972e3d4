"""pitl pilot blocks: Padé delays robust to order 500, exact delays and human-pilot models.

Pure numerics: no JSBSim, no I/O. python-control and scipy are used to *build* blocks,
never inside ``step()``.
"""

from ._checks import MAX_DELAY_S, MAX_PADE_ORDER, MIN_DELAY_S, as_real_number, check_range, describe_huge
from .blocks import DISCRETISATION_METHODS, DiscreteBlock, LinearBlock, Series, discretise
from .delays import DelaySpec, ExactDelay, PadeDelay, delay_samples
from .models import CROSSOVER_ELEMENTS, KINDS, PilotBlock, PilotSpec
from .pade import PadeApproximant, clear_caches, error_bound
from .pade_coefficients import exact_coefficients, pade_polynomials
from .pade_poles import scaled_poles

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
