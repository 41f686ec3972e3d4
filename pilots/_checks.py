"""Argument checks shared by the pilot-block modules (and the scenario validator).

Every check raises :class:`~pilots.errors.ConfigTypeError` (a ``TypeError``) for a
value of the wrong kind and :class:`~pilots.errors.ConfigError` (a ``ValueError``)
for a value out of range, and names the value, the allowed range and the value given.

Stated ranges
-------------
Delay τ
    0 (kind ``none``) or in [:data:`MIN_DELAY_S`, :data:`MAX_DELAY_S`] = [1e-4, 10] s.
    Human reaction delays are 0.1-0.5 s; 10 s is far beyond any pilot. Below 1e-4 s
    the Padé poles (about n²/τ) leave the range where double precision is useful
    (a subnormal τ gives infinite poles).
Sample time dt
    In [:data:`MIN_STEP_S`, :data:`MAX_STEP_S`] = [1e-6, 10] s.
Exact-delay buffer
    τ/dt at most :data:`MAX_DELAY_SAMPLES` = 10⁶ samples (an exact delay of τ at
    sample time dt keeps τ/dt past inputs in memory).
Padé order
    An integer in 1..:data:`MAX_PADE_ORDER` = 1..500.
Order selection
    Tolerance δ in :data:`DELTA_RANGE` = [1e-12, 1e6], band W in :data:`W_MAX_RANGE`
    = [1e-6, 1e6] rad/s.
"""

from __future__ import annotations

import math
import numbers

from .errors import ConfigError, ConfigTypeError

MAX_PADE_ORDER = 500
MIN_DELAY_S = 1e-4
MAX_DELAY_S = 10.0
MIN_STEP_S = 1e-6
MAX_STEP_S = 10.0
MAX_DELAY_SAMPLES = 1_000_000
DELTA_RANGE = (1e-12, 1e6)
"""Order-selection tolerance δ: below 1e-12 the model error is rounding noise (double
precision on |G0|·|e^{-jωτ} - P_n|), so no order meets it and the search runs on."""
W_MAX_RANGE = (1e-6, 1e6)
"""Order-selection band [0, W] in rad/s (pilot-vehicle dynamics live below 100 rad/s)."""


def check_order(order: object, name: str = "order") -> int:
    """Return ``order`` as an int in 1..MAX_PADE_ORDER or raise."""
    if isinstance(order, bool) or not isinstance(order, numbers.Integral):
        if isinstance(order, float) and order.is_integer() and not isinstance(order, bool):
            order = int(order)
        else:
            raise ConfigTypeError(f"{name} must be an integer in 1..{MAX_PADE_ORDER}, got {order!r}")
    order = int(order)
    if not 1 <= order <= MAX_PADE_ORDER:
        raise ConfigError(f"{name} must be an integer in 1..{MAX_PADE_ORDER}, got {order}")
    return order


def check_positive(value: object, name: str) -> float:
    """Return ``value`` as a finite float > 0 or raise."""
    number = as_real_number(value, name)
    if not (math.isfinite(number) and number > 0):
        raise ConfigError(f"{name} must be a finite number > 0, got {value!r}")
    return number


def check_nonnegative(value: object, name: str) -> float:
    """Return ``value`` as a finite float >= 0 or raise."""
    number = as_real_number(value, name)
    if not (math.isfinite(number) and number >= 0):
        raise ConfigError(f"{name} must be a finite number >= 0, got {value!r}")
    return number


def check_finite(value: object, name: str) -> float:
    """Return ``value`` as a finite float or raise."""
    number = as_real_number(value, name)
    if not math.isfinite(number):
        raise ConfigError(f"{name} must be a finite number, got {value!r}")
    return number


def check_range(value: object, name: str, lo: float, hi: float, unit: str = "") -> float:
    """Return ``value`` as a float in [lo, hi] (both finite) or raise naming the range."""
    number = as_real_number(value, name)
    if not lo <= number <= hi:  # NaN fails too
        raise ConfigError(f"{name} must be a number in [{lo:g}, {hi:g}]{unit}, got {value!r}")
    return number


def check_delay(value: object, name: str = "tau") -> float:
    """Return a delay τ in [MIN_DELAY_S, MAX_DELAY_S] s or raise."""
    return check_range(value, name, MIN_DELAY_S, MAX_DELAY_S, " s")


def check_step(value: object, name: str = "dt") -> float:
    """Return a sample time in [MIN_STEP_S, MAX_STEP_S] s or raise."""
    return check_range(value, name, MIN_STEP_S, MAX_STEP_S, " s")


def check_delay_samples(tau: float, dt: float) -> None:
    """Raise unless an exact delay of ``tau`` at sample time ``dt`` needs <= MAX_DELAY_SAMPLES."""
    if tau / dt > MAX_DELAY_SAMPLES:
        raise ConfigError(
            f"an exact delay of tau = {tau:g} s at dt = {dt:g} s keeps "
            f"{tau / dt:.3g} samples; at most {MAX_DELAY_SAMPLES} are allowed "
            f"(raise dt or lower tau)"
        )


def as_real_number(value: object, name: str) -> float:
    """``value`` as a float: any real number but a bool (ranges are the caller's to check).

    Parameters
    ----------
    value : object
        The value given.
    name : str
        Its name in the error message.

    Raises
    ------
    ConfigTypeError
        Not a real number (a string, a bool, None, a complex number).
    ConfigError
        An integer or fraction beyond the float range.
    """
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ConfigTypeError(f"{name} must be a real number, got {value!r}")
    try:
        return float(value)
    except OverflowError:  # an integer (or a fraction) beyond the float range
        whole = int(value)  # type: ignore[call-overload]  # typeshed's numbers.Real lacks __int__
        raise ConfigError(f"{name} must be a finite number, got {describe_huge(whole)}") from None


def describe_huge(value: int) -> str:
    """A short text for an integer too large to show or convert (``an integer of about N digits``)."""
    return f"an integer of about {int(abs(value).bit_length() * math.log10(2)) + 1} digits"
