"""The remnant's documented comparisons at their ties, and the AR(1) recursion sample by sample.

Truth: the recursion of the module docstring, n_{i+1} = a n_i + σ√(1 − a²) w_i with
a = e^{−Δt/Tn} and n_0 = σ w_0, written here in plain Python on numpy's PCG64 normals.
"""

from __future__ import annotations

import math
import re

import numpy as np
import pytest

from pilots.errors import ConfigError, ConfigTypeError
from pilots.remnant import remnant_pole, remnant_sequence


def _recursion(n, dt, tn, rms, seed):
    w = np.random.Generator(np.random.PCG64(seed)).standard_normal(n)
    a = math.exp(-dt / tn)
    out = [rms * w[0]] if n else []
    for i in range(1, n):
        out.append(a * out[-1] + rms * math.sqrt(1 - a * a) * w[i])
    return np.array(out)


@pytest.mark.parametrize(
    "n, dt, tn, rms, seed", [(1, 0.01, 0.5, 2.0, 0), (2, 0.01, 0.5, 2.0, 7), (300, 0.02, 0.3, 0.7, 11)]
)
def test_every_sample_is_the_recursion(n, dt, tn, rms, seed):
    np.testing.assert_allclose(
        remnant_sequence(n, dt, tn, rms, seed), _recursion(n, dt, tn, rms, seed), rtol=1e-12, atol=1e-15
    )


def test_remnant_pole_is_exp_minus_dt_over_tn():
    assert remnant_pole(0.02, 0.5) == pytest.approx(math.exp(-0.04), rel=1e-15)
    assert remnant_pole(1.0, 1.0) == pytest.approx(1 / math.e, rel=1e-15)


def test_the_ties_of_the_documented_ranges_are_accepted():
    # n >= 0, seed >= 0, rms >= 0: each at 0 is accepted
    assert remnant_sequence(0, 0.01, 0.5, 1.0, 0).shape == (0,)
    assert remnant_sequence(3, 0.01, 0.5, 0.0, 0).tolist() == [0.0, 0.0, 0.0]
    np.testing.assert_array_equal(remnant_sequence(1, 0.01, 0.5, 1.0, 0), _recursion(1, 0.01, 0.5, 1.0, 0))
    # dt > 0 and Tn > 0: the smallest positive double is accepted, 0 is not
    assert remnant_sequence(2, 5e-324, 0.5, 1.0, 0).shape == (2,)
    assert remnant_sequence(2, 0.01, 5e-324, 1.0, 0).shape == (2,)


@pytest.mark.parametrize(
    "args, error, message",
    [
        ((-1, 0.01, 0.5, 1.0, 0), ConfigError, "remnant n must be >= 0, got -1"),
        ((2.0, 0.01, 0.5, 1.0, 0), ConfigTypeError, "remnant n must be an integer, got 2.0"),
        ((True, 0.01, 0.5, 1.0, 0), ConfigTypeError, "remnant n must be an integer, got True"),
        ((3, 0.01, 0.5, 1.0, -1), ConfigError, "remnant seed must be >= 0, got -1"),
        ((3, 0.01, 0.5, 1.0, 1.5), ConfigTypeError, "remnant seed must be an integer, got 1.5"),
        ((3, 0.0, 0.5, 1.0, 0), ConfigError, "remnant dt must be a finite number > 0, got 0.0"),
        ((3, 0.01, 0.0, 1.0, 0), ConfigError, "remnant Tn must be a finite number > 0, got 0.0"),
        ((3, 0.01, 0.5, -5e-324, 0), ConfigError, "remnant rms must be a finite number >= 0, got -5e-324"),
    ],
)
def test_just_outside_each_range_is_refused_by_name(args, error, message):
    with pytest.raises(error, match="^" + re.escape(message) + "$"):
        remnant_sequence(*args)
