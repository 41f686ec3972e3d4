"""Plant coefficients at the edge of floating point: a result or a ConfigError, never a bug.

Issue 23, "coefficients at the edge of floating point": ``pitl hq --num 1e308 --den 0.4 1``
and ``--num 10 --den 1e-300 1`` exited 3 (an overflow in the LOES fit, a negative repeat
count in the phase-crossing search). The workable range is decided in one place,
:func:`pilots.plant.workable_polynomials` (its module docstring states each limit and the
probe it comes from); here a fixed grid of hostile values and a seeded random grid go
through the library entry points of ``pitl hq`` (:func:`sim.studies.hq.hq_for_transfer_function`),
``pitl order`` (:func:`pilots.order.minimum_order`) and ``pitl analyze`` (the check, then
:func:`pilots.analysis.analyze`, as :mod:`sim.cli.analyze_cmd` does), and the two commands of
the issue through the CLI. The random plants come from ``hypothesis`` (the derandomised
``pitl`` profile of tests/conftest.py): raw coefficients over the whole double range with the
edge values mixed in, and plants built from roots across both ends of the root range.
"""

from __future__ import annotations

import contextlib
import math
import resource
import warnings
from collections.abc import Iterator

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pilots import DelaySpec, PilotSpec
from pilots.analysis import analyze
from pilots.errors import ConfigError
from pilots.margins import MAX_PHASE_CROSSINGS
from pilots.order import minimum_order
from pilots.plant import GAIN_RANGE, MAX_DEGREE, ROOT_RANGE_RAD_S, workable_polynomials
from sim.studies.hq import hq_for_transfer_function

SUBNORMAL = 5e-324
HOSTILE_NUM = [
    [10],
    [1e308],
    [1e300],
    [1e-300],
    [SUBNORMAL],
    [0],
    [0, 0, 10],
    [1, 2],
    [1e-300, 1],
    [1, 1e300],
]
HOSTILE_DEN = [
    [0.4, 1],
    [1e-300, 1],
    [1, 1e-300],
    [1e300, 1],
    [0, 0.4, 1],
    [1, 0],
    [1, 3, 9, 0],
    [SUBNORMAL, 1],
    [1e-200, 1, 1],
    [0, 0],
]


def _hq(num, den):
    return hq_for_transfer_function(num, den, orders=[1])


def _order(num, den):
    return minimum_order(num, den, 0.3, 0.01)


def _analyze(num, den):
    # Kp = 1: a huge loop gain crosses over far above 1/τ, where the delay gives billions of
    # phase crossings; pilots.margins.MAX_PHASE_CROSSINGS refuses it (a ConfigError)
    return analyze(PilotSpec("P-TD", {"Kp": 1.0}, DelaySpec("exact", 0.3)), (num, den), orders=[2])


ENTRIES = {"hq": _hq, "order": _order, "analyze": _analyze}


@contextlib.contextmanager
def _bounded_memory(extra: int = 2 << 30) -> Iterator[None]:
    """Address space limited to what the process has now plus ``extra`` bytes: a regression
    that allocates without bound raises MemoryError (and fails) instead of taking the machine."""
    soft, hard = resource.getrlimit(resource.RLIMIT_AS)
    with open("/proc/self/statm") as f:
        now = int(f.read().split()[0]) * resource.getpagesize()
    limit = now + extra if hard == resource.RLIM_INFINITY else min(now + extra, hard)
    resource.setrlimit(resource.RLIMIT_AS, (limit, hard))
    try:
        yield
    finally:
        resource.setrlimit(resource.RLIMIT_AS, (soft, hard))


def _result_or_config_error(entry, num, den) -> bool:
    """True for a result, False for a ConfigError; any other exception fails the test."""
    with warnings.catch_warnings(), _bounded_memory():
        warnings.simplefilter("ignore", RuntimeWarning)
        try:
            ENTRIES[entry](num, den)
        except ConfigError:
            return False
    return True


@pytest.mark.parametrize("entry", sorted(ENTRIES))
def test_hostile_grid_gives_a_result_or_a_config_error(entry):
    outcomes = [_result_or_config_error(entry, n, d) for n in HOSTILE_NUM for d in HOSTILE_DEN]
    # the grid is not all refusals: the benign corner still computes
    assert any(outcomes)
    assert not all(outcomes)


EDGE_VALUES = [
    0.0,
    SUBNORMAL,
    -SUBNORMAL,
    1e-310,
    2.2250738585072014e-308,
    1e-300,
    1e-100,
    1e100,
    1e300,
    1e308,
    -1e308,
]
raw_coefficients = st.lists(
    st.one_of(st.floats(allow_nan=False, allow_infinity=False), st.sampled_from(EDGE_VALUES)),
    min_size=1,
    max_size=MAX_DEGREE + 3,
)
exponents = st.floats(-9.0, 7.0)  # root magnitudes 1e-9..1e7 rad/s: across both ends of the range


@st.composite
def root_built(draw: st.DrawFn) -> tuple[list[float], list[float]]:
    """A plant from its roots (mostly stable, some near or past the range's ends) and a gain."""
    pole_exps = draw(st.lists(exponents, min_size=1, max_size=6))
    damping = draw(st.lists(st.floats(-0.2, 1.0), min_size=len(pole_exps), max_size=len(pole_exps)))
    zero_exps = draw(st.lists(exponents, max_size=len(pole_exps)))
    gain = 10.0 ** draw(st.floats(-130.0, 130.0))
    poles = -(10.0 ** np.array(pole_exps)) * np.array(damping)
    zeros = -(10.0 ** np.array(zero_exps))
    return (gain * np.atleast_1d(np.poly(zeros))).tolist(), np.atleast_1d(np.poly(poles)).tolist()


plants = st.one_of(st.tuples(raw_coefficients, raw_coefficients), root_built())


def _random_entry(entry: str, examples: int):
    @settings(max_examples=examples)
    @given(plant=plants)
    def check(plant: tuple[list[float], list[float]]) -> None:
        _result_or_config_error(entry, *plant)

    return check


# hq is the slow one (~0.3 s a plant that computes): fewer examples
test_random_order_coefficients = _random_entry("order", 200)
test_random_analyze_coefficients = _random_entry("analyze", 60)
test_random_hq_coefficients = _random_entry("hq", 40)


def test_limits_are_the_stated_ones():
    lo, hi = ROOT_RANGE_RAD_S
    # just inside every limit: computes
    workable_polynomials([1.0], np.poly([-lo, -hi]))
    workable_polynomials([GAIN_RANGE[1] * 0.99], [1.0, 1.0])
    workable_polynomials([1.0], np.poly(-np.linspace(1, 2, MAX_DEGREE)))
    # just outside: one line naming the flag, the value and the range
    cases = [
        (([1.0], np.poly([-lo / 2, -1.0])), ["--den", "pole", "[1e-06, 10000] rad/s"]),
        (([1.0, 2 * hi], [1.0, 1.0]), ["--num", "zero", "2e+04", "[1e-06, 10000] rad/s"]),
        (([GAIN_RANGE[1] * 2], [1.0, 1.0]), ["|K| = 2e+100", "[1e-100, 1e+100]"]),
        (([1.0], np.poly(-np.linspace(1, 2, MAX_DEGREE + 1))), ["--den has degree 21", "at most 20"]),
        (([1.0, 1.0, 1.0], [1.0, 1.0]), ["proper", "deg num = 2, deg den = 1"]),
        (([0.0, 0.0], [1.0, 1.0]), ["numerator is zero (--num [0, 0])"]),
        (([1.0, 1e-310], [1.0, 1.0]), ["--num", "subnormal coefficient 1e-310"]),
        (([1.0, math.inf], [1.0, 1.0]), ["--num", "finite numbers"]),
    ]
    for (num, den), shown in cases:
        with pytest.raises(ConfigError) as info:
            workable_polynomials(num, den)
        for part in shown:
            assert part in str(info.value)


def test_roots_inside_the_range_keep_their_accuracy():
    """The accuracy the range is chosen for: 20 roots over the whole range to ~1e-6 relative."""
    rng = np.random.default_rng(5)
    lo, hi = ROOT_RANGE_RAD_S
    for _ in range(20):
        roots = -np.sort(10.0 ** rng.uniform(math.log10(lo), math.log10(hi), MAX_DEGREE))
        p = workable_polynomials([1.0], np.poly(roots))
        got = -np.sort(np.abs(p.poles))
        assert np.max(np.abs(got - roots) / np.abs(roots)) < 1e-6


@pytest.mark.parametrize(
    "args, shown",
    [
        (["--num", "1e308", "--den", "0.4", "1"], ["--num [1e+308]", "gain num[0]/den[0] = inf"]),
        (["--num", "10", "--den", "1e-300", "1"], ["--den [1e-300, 1]", "pole", "[1e-06, 10000] rad/s"]),
    ],
)
@pytest.mark.parametrize(
    "command", ["hq", pytest.param("analyze", marks=pytest.mark.jsbsim), "order"]
)  # the convention marks every `pitl analyze` call (this one refuses before JSBSim starts)
def test_the_issue_commands_exit_2(one_line_exit_2, pitl_main, command, args, shown):
    extra = {
        "hq": ["--no-plots"],
        "analyze": ["--no-plots", "--param", "Kp=1"],
        "order": ["--tau", "0.5", "--delta", "0.01"],
    }
    out = pitl_main(command, *args, *extra[command])
    one_line_exit_2(out, *shown)
    assert "Traceback" not in out.stderr


# -- a convergence grid too big to fly: the sweep's limit and check (sim.sweep.grid.check_run_count)
@pytest.mark.jsbsim  # the convention marks every `pitl convergence` call; this one is refused before
@pytest.mark.parametrize(
    "taus, rates, methods, total",
    [
        ("0.1:10:0.001", "60,120,240,480,960", "foh,zoh,tustin", "9901 × 5 × 3 × 501 = 74406015 runs"),
        ("0.1:0.3:0.001", "60", "foh", "201 × 1 × 1 × 501 = 100701 runs"),  # just over the limit
    ],
)
def test_a_convergence_grid_too_big_is_refused_at_once(
    one_line_exit_2, pitl_main, taus, rates, methods, total
):
    import time

    start = time.monotonic()
    out = pitl_main(
        "convergence", "--no-plots", "pitch_step", "--orders", "1-500", "--taus", taus,
        "--rates", rates, "--methods", methods,
    )  # fmt: skip
    one_line_exit_2(out, "convergence study has", total, "more than the 100000 allowed")
    assert time.monotonic() - start < 10.0  # refused before any variant is built or flown


def test_the_sweep_and_the_convergence_study_share_one_limit(monkeypatch):
    """Lower the one limit: both the sweep's expansion and the convergence study obey it."""
    from sim.engine.spec import RunSpec
    from sim.studies.convergence import convergence_study
    from sim.sweep import grid

    monkeypatch.setattr(grid, "MAX_POINTS", 5)
    with pytest.raises(
        ConfigError, match=r"sweep has 2 × 3 = 6 runs \(grid × --taus × \(--orders \+ baseline\)\)"
    ):
        grid.build_points("pitch_step", [1, 2], [0.2, 0.3])
    spec = RunSpec.from_scenario("pitch_step")
    with pytest.raises(
        ConfigError, match=r"convergence study has 2 × 1 × 1 × 3 = 6 runs .* than the 5 allowed"
    ):
        convergence_study(spec, orders=[1, 2], taus=[0.2, 0.3])


@pytest.mark.parametrize("gain", [1e5, 1e12, 1e99])
def test_a_loop_gain_past_the_phase_crossing_bound_is_refused(gain):
    """1/s behind 0.3 s with loop gain K crosses over at ω = K: about Kτ/2π phase crossings below."""
    spec = PilotSpec("P-TD", {"Kp": 1.0}, DelaySpec("exact", 0.3))
    expected = gain * 0.3 / (2 * math.pi)
    with _bounded_memory():
        if expected <= MAX_PHASE_CROSSINGS:
            result = analyze(spec, ([gain], [1.0, 0.0]), orders=[1])
            assert result.exact.gain_crossings_rad_s == pytest.approx([gain], rel=1e-9)
        else:
            with pytest.raises(ConfigError, match=r"at most 100000 are computed: the loop gain"):
                analyze(spec, ([gain], [1.0, 0.0]), orders=[1])


@pytest.mark.jsbsim  # analyze counts as flying
def test_the_loop_gain_bound_through_the_cli(one_line_exit_2, pitl):
    res = pitl("analyze", "--num", "1e12", "--den", "1", "0", "--param", "Kp=1", "--no-plots")
    one_line_exit_2(res, "4.775e+10 times below", "τ = 0.3 s", "out of a workable range")
