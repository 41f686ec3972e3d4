"""The discretised Padé blocks are computed once per (τ, n, dt, method) and shared safely."""

from __future__ import annotations

import numpy as np
import pytest

from pilots.blocks import discretise
from pilots.delays import PadeDelay, _discrete_pade_cached
from pilots.errors import ConfigError
from pilots.pade import PadeApproximant


@pytest.mark.parametrize(("order", "method"), [(1, "foh"), (7, "zoh"), (30, "tustin")])
def test_a_cached_block_is_the_discretisation_bit_for_bit(order, method):
    direct = discretise(*PadeApproximant(0.27, order).state_space(), dt=1 / 120, method=method)
    first, second = PadeDelay(0.27, order, 1 / 120, method), PadeDelay(0.27, order, 1 / 120, method)
    for block in (first, second):
        for got, want in zip(block.matrices, direct, strict=True):
            assert np.array_equal(got, want)


def test_blocks_built_from_one_cache_entry_step_apart():
    a, b = PadeDelay(0.3, 4, 0.01), PadeDelay(0.3, 4, 0.01)
    ya = [a.step(1.0) for _ in range(50)]
    assert np.all(b.state == 0.0)  # b has not moved
    yb = [b.step(1.0) for _ in range(50)]
    assert ya == yb


def test_the_cached_matrices_cannot_be_written():
    for m in _discrete_pade_cached(0.3, 3, 0.01, "foh"):
        with pytest.raises(ValueError, match="read-only"):
            m[...] = 0.0


def test_a_different_tau_rate_or_method_is_another_block():
    base = PadeDelay(0.3, 3, 0.01).augmented_matrix  # Ad is e^{A dt} for FOH and ZOH alike: compare all
    for other in (PadeDelay(0.31, 3, 0.01), PadeDelay(0.3, 3, 0.02), PadeDelay(0.3, 3, 0.01, "zoh")):
        assert not np.array_equal(other.augmented_matrix, base)


@pytest.mark.parametrize(
    ("dt", "method", "match"),
    [(0.0, "foh", "dt"), (float("nan"), "foh", "dt"), (0.01, "euler", "method"), (0.01, ["foh"], "method")],
)
def test_bad_rates_and_methods_are_refused_in_their_words(dt, method, match):
    with pytest.raises(ConfigError, match=match):
        PadeDelay(0.3, 3, dt, method)
