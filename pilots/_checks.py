"""Argument checks shared by the pilot-block modules.

Every check raises ``TypeError`` for a value of the wrong kind and
``ValueError`` for a value out of range, and names the offending value.
"""

from __future__ import annotations

import math
import numbers

MAX_PADE_ORDER = 500


def check_order(order: object, name: str = "order") -> int:
    """Return ``order`` as an int in 1..MAX_PADE_ORDER or raise."""
    if isinstance(order, bool) or not isinstance(order, numbers.Integral):
        if isinstance(order, float) and order.is_integer() and not isinstance(order, bool):
            order = int(order)
        else:
            raise TypeError(f"{name} must be an integer in 1..{MAX_PADE_ORDER}, got {order!r}")
    order = int(order)
    if not 1 <= order <= MAX_PADE_ORDER:
        raise ValueError(f"{name} must be an integer in 1..{MAX_PADE_ORDER}, got {order}")
    return order


def check_positive(value: object, name: str) -> float:
    """Return ``value`` as a finite float > 0 or raise."""
    number = _as_float(value, name)
    if not (math.isfinite(number) and number > 0):
        raise ValueError(f"{name} must be a finite number > 0, got {value!r}")
    return number


def check_nonnegative(value: object, name: str) -> float:
    """Return ``value`` as a finite float >= 0 or raise."""
    number = _as_float(value, name)
    if not (math.isfinite(number) and number >= 0):
        raise ValueError(f"{name} must be a finite number >= 0, got {value!r}")
    return number


def check_finite(value: object, name: str) -> float:
    """Return ``value`` as a finite float or raise."""
    number = _as_float(value, name)
    if not math.isfinite(number):
        raise ValueError(f"{name} must be a finite number, got {value!r}")
    return number


def _as_float(value: object, name: str) -> float:
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise TypeError(f"{name} must be a real number, got {value!r}")
    return float(value)
