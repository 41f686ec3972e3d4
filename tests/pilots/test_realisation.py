"""pilots.realisation.tf2ss against scipy.signal.tf2ss: the same matrices, bit for bit.

Truth used: scipy's own ``tf2ss`` (controllable canonical form), which pitl used before it had
its own; the step and impulse responses of both realisations through ``scipy.signal``.
"""

from __future__ import annotations

import re
import warnings

import numpy as np
import pytest
import scipy.signal

from pilots.realisation import BadCoefficients, tf2ss

# (num, den): strictly proper, proper (feedthrough), leading zeros, integer and scaled inputs
SYSTEMS = [
    ([1.0], [1.0, 1.0]),
    ([10.0], [0.4, 1.0]),
    ([1.0, 3.0], [1.0, 2.0, 5.0]),
    ([2.0, 3.0, 1.0], [1.0, 2.0, 5.0]),  # proper: D = 2
    ([0.04 * 0.5, 0.04], [0.1, 1.0]),  # PD-1O: Kp (Tp s + 1) / (T1 s + 1)
    ([5.0, 0.0], [0.3, 1.0, 0.0]),
    ([1, 2], [3, 4, 5]),  # integers
    ([1.0, 1.0], [0.0, 2.0, 3.0, 4.0]),  # leading zeros in the denominator
    ([1e-3, 7.0, -2.0, 0.5], [3e-2, 1.0, 4.0, 9.0]),
    ([1.0, -0.3, 0.02, 1e-4, 2.0], [1.0, 0.9, 0.7, 0.1, 0.01]),
    (np.array([4.0]), np.array([2.0])),  # static gain
    ([[1.0, 2.0], [0.0, 3.0]], [1.0, 4.0]),  # two outputs
    (
        np.random.default_rng(24).normal(size=6),
        np.r_[1.0, np.random.default_rng(25).uniform(0.1, 2.0, size=6)],
    ),  # proper, order 6
]


@pytest.mark.parametrize("num, den", SYSTEMS)
def test_matrices_are_scipys_bit_for_bit(num, den):
    ours, theirs = tf2ss(num, den), scipy.signal.tf2ss(num, den)
    for a, b in zip(ours, theirs, strict=True):
        assert a.shape == b.shape and a.dtype == b.dtype
        assert a.tobytes() == b.tobytes()


@pytest.mark.parametrize("num, den", [s for s in SYSTEMS if np.ndim(s[0]) == 1 and len(s[1]) > 1])
def test_step_and_impulse_responses_are_scipys(num, den):
    t = np.linspace(0.0, 5.0, 201)
    for response in (scipy.signal.step, scipy.signal.impulse):
        _, ours = response(tf2ss(num, den), T=t)
        _, theirs = response(scipy.signal.tf2ss(num, den), T=t)
        assert ours.tobytes() == theirs.tobytes()


def test_tiny_leading_numerator_is_dropped_with_a_warning_as_scipy_does():
    num, den = [1e-16, 1.0, 2.0], [1.0, 3.0, 2.0]
    with pytest.warns(BadCoefficients, match="Badly conditioned filter coefficients"):
        ours = tf2ss(num, den)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", scipy.signal.BadCoefficients)
        theirs = scipy.signal.tf2ss(num, den)
    assert all(a.tobytes() == b.tobytes() for a, b in zip(ours, theirs, strict=True))


@pytest.mark.parametrize(
    "num, den, message",
    [
        ([1.0, 2.0, 3.0], [1.0, 1.0], "Improper transfer function"),
        ([1.0], [0.0, 0.0], "at least on nonzero"),
        ([1.0], [[1.0, 2.0]], "rank-1"),
    ],
)
def test_bad_input_raises_scipys_error(num, den, message):
    with pytest.raises(ValueError, match=message):
        tf2ss(num, den)
    with pytest.raises(ValueError, match=message):
        scipy.signal.tf2ss(num, den)


@pytest.mark.parametrize("lead, dropped", [(1e-14, True), (-1e-14, True), (np.nextafter(1e-14, 1.0), False)])
def test_the_leading_numerator_threshold_at_its_tie(lead, dropped):
    # "magnitude <= 1e-14 after normalising": 1e-14 itself is dropped (as scipy's allclose does)
    num, den = [2 * lead, 1.0, 2.0], [2.0, 3.0, 2.0]  # num[0]/den[0] == lead exactly
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        ours = tf2ss(num, den)
        theirs = scipy.signal.tf2ss(num, den)
    ours_warned = [w for w in caught if issubclass(w.category, BadCoefficients)]
    assert bool(ours_warned) is dropped
    assert all(a.tobytes() == b.tobytes() for a, b in zip(ours, theirs, strict=True))
    assert ours[3].tolist() == [[0.0 if dropped else lead]]  # dropped: no feedthrough


def test_an_empty_numerator_is_scipys_null_system():
    ours, theirs = tf2ss([], [1.0, 2.0]), scipy.signal.tf2ss([], [1.0, 2.0])
    for a, b in zip(ours, theirs, strict=True):
        assert a.shape == b.shape == (0,) and a.dtype == b.dtype


def test_the_improper_message_is_scipys_whole():
    message = "Improper transfer function. `num` is longer than `den`."
    for realise in (tf2ss, scipy.signal.tf2ss):
        with pytest.raises(ValueError, match="^" + re.escape(message) + "$"):
            realise([1.0, 2.0, 3.0], [1.0, 1.0])


def test_a_static_gain_with_two_outputs_is_scipys():
    num, den = [[4.0], [6.0]], [2.0]
    for a, b in zip(tf2ss(num, den), scipy.signal.tf2ss(num, den), strict=True):
        assert a.shape == b.shape and a.tobytes() == b.tobytes()


def test_the_rank_message_is_scipys_whole():
    message = "Denominator polynomial must be rank-1 array."
    for realise in (tf2ss, scipy.signal.tf2ss):
        with pytest.raises(ValueError, match="^" + re.escape(message) + "$"):
            realise([1.0], [[1.0, 2.0]])
