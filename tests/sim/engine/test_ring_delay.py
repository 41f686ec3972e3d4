"""One exact delay: ``pilots.delays.RingDelay`` stepped by the library, the Python executor and
the compiled executor gives the same bits, and those bits are the documented recurrence.

The recurrence (``RingDelay``'s docstring): ``y_k = (1 - f) u_{k-m} + f u_{k-m-1}``, state the
past inputs newest first, the inputs before step 0 being ``x0`` (zeros by default). The
fractions 0.1, 0.3 and 0.77 make the two interpolation weights differ, so a swap of f and
1 - f anywhere fails.
"""

import numpy as np
import pytest

from pilots.delays import ExactDelay, RingDelay
from sim.engine import _fastloop
from sim.engine.loop import chain_executor
from sim.engine.plan import LinearStage

FRACTIONS = (0.0, 0.1, 0.3, 0.77)
SAMPLES = (0, 1, 5)


def closed_form(u, m, f, x0=()):
    """y_k = (1 - f) u_{k-m} + f u_{k-m-1} with u_{-i} = x0[i - 1] (zeros when x0 is empty)."""
    past = list(x0)[::-1] if len(x0) else [0.0] * (m + 2)
    history = np.concatenate([past, u])  # history[j + len(past)] = u_j
    p = len(past)
    return np.array([(1.0 - f) * history[p + k - m] + f * history[p + k - m - 1] for k in range(len(u))])


def reference(ring, u):
    """The library's reference step, driven by hand: outputs and the state after each step."""
    buffer, head, ys, states = ring.initial_buffer(), 0, [], []
    for v in u:
        y, head = ring.step(buffer, head, float(v))
        ys.append(y)
        states.append(RingDelay.state_of(buffer, head))
    return np.array(ys), np.array(states)


def python_executor(stages, u):
    step, state = chain_executor(tuple(stages))
    ys, states = [], []
    for v in u:
        ys.append(step(float(v)))
        states.append(state())
    return np.array(ys), np.array(states)


def inputs(n=60, seed=7):
    return np.random.default_rng(seed).normal(size=n)


@pytest.mark.parametrize("m", SAMPLES)
@pytest.mark.parametrize("f", FRACTIONS)
@pytest.mark.parametrize("x0", ["rest", "history"])
def test_library_python_and_compiled_rings_give_the_same_bits(m, f, x0):
    start = () if x0 == "rest" else tuple(np.random.default_rng(m).normal(size=m + 2))
    ring = RingDelay(m, f, start)
    u = inputs()
    y_ref, s_ref = reference(ring, u)
    y_py, s_py = python_executor([ring], u)
    y_c, s_c = _fastloop.chain_run([ring], u)
    np.testing.assert_array_equal(y_py, y_ref)
    np.testing.assert_array_equal(y_c, y_ref)
    np.testing.assert_array_equal(s_py, s_ref)
    np.testing.assert_array_equal(s_c, s_ref)
    # and the bits are the documented recurrence, initial state included
    np.testing.assert_allclose(y_ref, closed_form(u, m, f, start), rtol=0, atol=1e-15)
    if start:
        assert np.any(y_ref[: m + 2] != 0.0)  # the initial state shows in the first outputs
    # the state after step k is (u_k, u_{k-1}, ..., u_{k-m-1})
    k = len(u) - 1
    np.testing.assert_array_equal(s_ref[k], u[k - m - 1 :][::-1])


@pytest.mark.parametrize("f", [0.1, 0.3, 0.77])
def test_a_swap_of_the_weights_changes_the_output(f):
    # the tests above would see a swap: the swapped recurrence is far from the closed form
    u = inputs()
    y = reference(RingDelay(2, f), u)[0]
    swapped = closed_form(u, 2, 1.0 - f)
    assert np.max(np.abs(y - swapped)) > 0.1


@pytest.mark.parametrize("f", FRACTIONS)
def test_the_ring_behind_a_linear_stage_agrees_on_both_executors(f):
    # a chain as a pilot builds it (a gain-and-lag stage, then the ring): the compiled chain's
    # offsets into its shared state arrays; the logged state is the stage's, then the ring's
    a, b, c, d = 0.9, 0.1, 2.0, 0.5
    lag = LinearStage(np.array([[a, b], [c, d]]), np.array([0.25]))
    ring = RingDelay(3, f, (1.0, -2.0, 3.0, -4.0, 5.0))
    u = inputs(80, seed=3)
    y_py, s_py = python_executor([lag, ring], u)
    y_c, s_c = _fastloop.chain_run([lag, ring], u)
    np.testing.assert_array_equal(y_c, y_py)
    np.testing.assert_array_equal(s_c, s_py)
    x, v = 0.25, []  # the lag by hand: x_{k+1} = a x_k + b u_k, v_k = c x_k + d u_k
    for uk in u:
        x, vk = a * x + b * uk, c * x + d * uk
        v.append(vk)
    np.testing.assert_allclose(y_py, closed_form(np.array(v), 3, f, ring.x0), rtol=0, atol=1e-12)


@pytest.mark.parametrize("f", [0.1, 0.3, 0.77])
def test_exact_delay_is_the_ring_from_rest(f):
    dt = 0.01
    d = ExactDelay((4 + f) * dt, dt)
    assert d.samples == 4 and d.fraction == pytest.approx(f, abs=1e-12)
    assert d.ring == RingDelay(d.samples, d.fraction)
    u = inputs()
    y = d.simulate(u)
    np.testing.assert_array_equal(y, reference(d.ring, u)[0])
    np.testing.assert_allclose(y, closed_form(u, 4, d.fraction), rtol=0, atol=1e-15)
    np.testing.assert_array_equal(d.state, u[-6:][::-1])
    d.reset()
    np.testing.assert_array_equal(d.state, np.zeros(6))


@pytest.mark.parametrize(
    "samples, fraction, x0, match",
    [
        (-1, 0.0, (), "samples >= 0"),
        (2, 1.0, (), "0 <= fraction < 1"),
        (2, -0.1, (), "0 <= fraction < 1"),
        (2, 0.5, (1.0, 2.0), "of 4 values got an initial state of 2"),
    ],
)
def test_a_ring_description_is_checked(samples, fraction, x0, match):
    from pilots.errors import ConfigError

    with pytest.raises(ConfigError, match=match):
        RingDelay(samples, fraction, x0)


def test_a_ring_at_its_edges_is_accepted():
    # the edges of the check, just inside: no samples, fraction 0, and a fraction just below 1
    assert RingDelay(0, 0.0).size == 2
    ring = RingDelay(0, np.nextafter(1.0, 0.0))
    y, _ = ring.step(ring.initial_buffer(), 0, 1.0)
    assert 0.0 < y < 1e-15  # (1 - f) u_0 with f just below 1
