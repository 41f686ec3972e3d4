"""sim.engine.custom_pilot: a user's pilot class that does not fit is bad input, one that breaks is its bug."""

from __future__ import annotations

import textwrap

import pytest

from pilots.errors import ConfigError
from sim.engine.custom_pilot import build_custom_pilot, failed_pilot_kind

PILOTS = textwrap.dedent("""
    class Gain:
        def __init__(self, dt, k):
            self.k = k
        def reset(self):
            pass
        def step(self, e):
            return self.k * e

    class Picky(Gain):
        '''Its own code raises a TypeError (a bug in it): not a parameter mismatch.'''
        def __init__(self, dt, k):
            super().__init__(dt, k)
            self.gain = "k" + k

    class Fainting(Gain):
        def __init__(self, dt, k):
            raise ZeroDivisionError("the pilot fainted before the run")

    class NoStep:
        def __init__(self, dt):
            pass
        def reset(self):
            pass

    NOT_A_CLASS = 3
""")


@pytest.fixture
def pilots_module(user_module):
    return user_module("user_pilots", PILOTS)


def test_a_class_whose_signature_fits_is_built(pilots_module):
    block = build_custom_pilot("user_pilots:Gain", {"k": 0.5}, 1 / 60)
    assert type(block).__name__ == "Gain" and block.step(2.0) == 1.0


@pytest.mark.parametrize(
    "kind, params, shown",
    [
        ("user_pilots:Gain", {}, r"rejected its parameters: missing a required argument: 'k'"),
        ("user_pilots:Gain", {"k": 1, "gain": 2}, r"rejected its parameters: got an unexpected keyword"),
        ("user_pilots:Gain", {"k": 1, "dt": 0.1}, r"must not hold 'dt'.*got dt=0\.1"),
        ("user_pilots:NOT_A_CLASS", {}, r"'NOT_A_CLASS' is not a class \(a int object\)"),
        ("user_pilots:NoStep", {}, r"has no step\(\) method"),
        ("user_pilots:Missing", {}, r"has no 'Missing'"),
        ("no_such_module_here:Gain", {}, r"cannot import module 'no_such_module_here'"),
    ],
)
def test_what_does_not_fit_is_a_config_error_naming_the_kind(pilots_module, kind, params, shown):
    with pytest.raises(ConfigError, match=shown) as caught:
        build_custom_pilot(kind, params, 1 / 60)
    assert repr(kind) in str(caught.value)


@pytest.mark.parametrize(
    "kind, params, raised, shown",
    [
        ("user_pilots:Picky", {"k": 1.0}, TypeError, r'can only concatenate str \(not "float"\) to str'),
        ("user_pilots:Fainting", {"k": 1.0}, ZeroDivisionError, "the pilot fainted before the run"),
    ],
)
def test_an_exception_inside_the_constructor_surfaces_as_itself(pilots_module, kind, params, raised, shown):
    with pytest.raises(raised, match=shown) as caught:
        build_custom_pilot(kind, params, 1 / 60)
    assert not isinstance(caught.value, ConfigError)  # the class's bug, not bad input
    assert any(repr(kind) in note and "not pitl's" in note for note in caught.value.__notes__)
    assert failed_pilot_kind(caught.value) == kind  # what a caller can tell the user
    assert failed_pilot_kind(raised(shown)) is None  # the same error, not raised there
    # the traceback reaches the user's line that raised
    assert caught.traceback[-1].path.name == "user_pilots.py"


@pytest.mark.jsbsim
def test_a_constructor_that_raises_is_exit_3_with_its_traceback_and_a_mismatch_exit_2(
    pitl_main, pilots_module, tmp_path
):
    out = pitl_main(
        "run",
        "pitch_step",
        "--pilot",
        "user_pilots:Picky",
        "--set",
        "pilot.params={k=1.0}",
        "--out",
        tmp_path,
    )
    assert out.returncode == 3, out.stderr
    assert out.stderr.startswith("Traceback (most recent call last):")
    assert 'self.gain = "k" + k' in out.stderr and "custom pilot 'user_pilots:Picky'" in out.stderr
    # the last line blames the class, not pitl
    last = out.stderr.strip().splitlines()[-1]
    assert (
        last == "pitl: custom pilot 'user_pilots:Picky' raised in its constructor (see the traceback above)"
    )
    out = pitl_main(
        "run",
        "pitch_step",
        "--pilot",
        "user_pilots:Picky",
        "--set",
        "pilot.params={gain=1.0}",
        "--out",
        tmp_path,
    )
    assert out.returncode == 2, out.stderr
    assert out.stderr.startswith("pitl: error: ") and len(out.stderr.strip().splitlines()) == 1
    assert "'user_pilots:Picky' rejected its parameters: missing a required argument: 'k'" in out.stderr


STATEFUL = textwrap.dedent("""
    class Integrating:
        '''u = k e, and the sum of the errors and the step count as its logged state.'''
        def __init__(self, dt, k):
            self.k = k
            self.reset()
        def reset(self):
            self.total, self.count = 0.0, 0
        def step(self, e):
            self.total += e
            self.count += 1
            return self.k * e
        @property
        def state(self):
            return [self.total, float(self.count)]
""")


@pytest.mark.jsbsim
def test_a_user_pilot_state_is_logged_when_it_has_one(user_module, pilots_module, tmp_path):
    import numpy as np

    from sim.engine.spec import RunSpec
    from sim.logs.recorder import run_logged

    user_module("stateful_pilots", STATEFUL)
    fly = {
        name: run_logged(
            RunSpec.from_scenario(
                "pitch_step", [f'pilot.kind="{kind}"', "pilot.params={k=0.04}"], duration=2
            ),
            tmp_path,
            name,
        )
        for name, kind in [("with", "stateful_pilots:Integrating"), ("without", "user_pilots:Gain")]
    }
    with_state, without = fly["with"].signals, fly["without"].signals
    assert [n for n in with_state if n.startswith("pilot_state_")] == ["pilot_state_0", "pilot_state_1"]
    assert not [n for n in without if n.startswith("pilot_state_")]
    # the state after each step: the running sum of the errors and the number of steps
    steps = with_state["time"].size
    np.testing.assert_array_equal(with_state["pilot_state_1"], np.arange(1, steps + 1))
    np.testing.assert_allclose(
        with_state["pilot_state_0"], np.cumsum(with_state["error"]), rtol=0, atol=1e-12
    )
