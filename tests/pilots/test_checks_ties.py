"""pilots._checks: every stated range at its edges (on the edge accepted, one double outside
refused) and every message from its first character.

The ranges are the module docstring's: τ in [1e-4, 10] s, dt in [1e-6, 10] s, at most 10⁶
samples of exact delay, orders 1..500, δ in [1e-12, 1e6], W in [1e-6, 1e6] rad/s.
"""

from __future__ import annotations

import math
import re
from fractions import Fraction

import pytest

from pilots._checks import (
    as_real_number,
    check_delay,
    check_delay_samples,
    check_finite,
    check_nonnegative,
    check_order,
    check_positive,
    check_range,
    check_step,
    describe_huge,
)
from pilots.errors import ConfigError, ConfigTypeError

below, above = (lambda x: math.nextafter(x, -math.inf)), (lambda x: math.nextafter(x, math.inf))


def _refused(call, message, error=ConfigError):
    with pytest.raises(error, match="^" + re.escape(message) + "$"):
        call()


@pytest.mark.parametrize(
    "check, lo, hi, text",
    [
        (check_delay, 1e-4, 10.0, "tau must be a number in [0.0001, 10] s, got "),
        (check_step, 1e-6, 10.0, "dt must be a number in [1e-06, 10] s, got "),
    ],
)
def test_delay_and_step_ranges_at_their_edges(check, lo, hi, text):
    assert check(lo) == lo and check(hi) == hi
    for bad in (below(lo), above(hi)):
        _refused(lambda bad=bad: check(bad), text + repr(bad))


def test_check_range_is_inclusive_and_names_its_unit():
    assert check_range(2, "w", 2.0, 3.0, " rad/s") == 2.0 and check_range(3.0, "w", 2.0, 3.0) == 3.0
    _refused(
        lambda: check_range(below(2.0), "w", 2.0, 3.0, " rad/s"),
        f"w must be a number in [2, 3] rad/s, got {below(2.0)!r}",
    )
    _refused(lambda: check_range(math.nan, "w", 2.0, 3.0), "w must be a number in [2, 3], got nan")


def test_order_range_at_its_edges():
    assert check_order(1) == 1 and check_order(500) == 500 and check_order(7.0) == 7
    _refused(lambda: check_order(0), "order must be an integer in 1..500, got 0")
    _refused(lambda: check_order(501, "n"), "n must be an integer in 1..500, got 501")
    _refused(lambda: check_order(2.5), "order must be an integer in 1..500, got 2.5", ConfigTypeError)
    _refused(lambda: check_order(True), "order must be an integer in 1..500, got True", ConfigTypeError)
    _refused(
        lambda: check_order(1.0 + 2**-52, "k"),
        f"k must be an integer in 1..500, got {1.0 + 2**-52!r}",
        ConfigTypeError,
    )


def test_positive_nonnegative_and_finite_at_their_edges():
    assert check_positive(5e-324, "x") == 5e-324
    _refused(lambda: check_positive(0.0, "x"), "x must be a finite number > 0, got 0.0")
    _refused(lambda: check_positive(math.inf, "x"), "x must be a finite number > 0, got inf")
    assert check_nonnegative(0.0, "y") == 0.0 and check_nonnegative(-0.0, "y") == 0.0
    _refused(lambda: check_nonnegative(-5e-324, "y"), "y must be a finite number >= 0, got -5e-324")
    _refused(lambda: check_nonnegative(math.inf, "y"), "y must be a finite number >= 0, got inf")
    assert check_finite(-1.7976931348623157e308, "z") == -1.7976931348623157e308
    _refused(lambda: check_finite(-math.inf, "z"), "z must be a finite number, got -inf")


def test_the_exact_delay_buffer_limit_at_its_tie():
    dt = 2.0**-20  # tau/dt is exact for these: 10**6 samples is the tie
    tau = 10**6 * dt
    assert tau / dt == 1e6
    check_delay_samples(tau, dt)  # exactly 10**6 samples: accepted
    _refused(
        lambda: check_delay_samples(above(tau), dt),
        "an exact delay of tau = 0.953674 s at dt = 9.53674e-07 s keeps 1e+06 samples; at most "
        "1000000 are allowed (raise dt or lower tau)",
    )


def test_real_numbers_and_what_is_not_one():
    assert as_real_number(Fraction(1, 4), "v") == 0.25 and as_real_number(3, "v") == 3.0
    for bad in ("1", None, 1j, True):
        _refused(
            lambda bad=bad: as_real_number(bad, "v"), f"v must be a real number, got {bad!r}", ConfigTypeError
        )
    _refused(
        lambda: as_real_number(10**400, "v"), "v must be a finite number, got an integer of about 401 digits"
    )
    _refused(
        lambda: as_real_number(Fraction(-(10**309), 3), "v"),
        "v must be a finite number, got an integer of about 309 digits",
    )
    assert describe_huge(10**400) == "an integer of about 401 digits"
    assert describe_huge(-(2**1024)) == "an integer of about 309 digits"  # 2**1024 has 309 digits


def test_a_property_error_shows_its_message_without_quotes():
    from pilots.errors import PitlError, PropertyError

    err = PropertyError("the model has no property 'a/b'")
    assert str(err) == "the model has no property 'a/b'"  # a KeyError would show repr()
    assert str(PropertyError()) == ""
    assert isinstance(err, KeyError) and isinstance(err, PitlError)


@pytest.mark.parametrize("check", [check_positive, check_nonnegative, check_finite])
def test_a_non_number_is_named_by_every_check(check):
    _refused(lambda: check("1.5", "w"), "w must be a real number, got '1.5'", ConfigTypeError)
