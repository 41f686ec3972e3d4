"""sim.studies.hq.pio_cross_check on approach (737), where the PIO period is long: the flown
PIO onset against the linear critical gain."""

import pytest

from sim.engine.spec import RunSpec

pytestmark = pytest.mark.jsbsim


def test_737_approach_pio_onset_at_the_linear_critical_gain():
    """A PIO period of ~3.6 s needs a run of many periods: over 20 s the detector (three
    cycles in the last half) saw none up to 1.25 x the critical gain; over 16 periods the
    nonlinear loop oscillates above the linear critical gain, at the linear period, and not
    below it."""
    from sim.studies.hq import CROSS_CHECK_PERIODS, pio_cross_check

    spec = RunSpec.from_scenario("pitch_step", ['trim="approach"'], aircraft="737")
    r = pio_cross_check(spec, factors=(0.9, 1.1))
    assert r["pio_period_linear_s"] == pytest.approx(3.59, rel=0.02)
    assert r["duration_s"] == pytest.approx(CROSS_CHECK_PERIODS * r["pio_period_linear_s"])
    below, above = r["runs"]
    assert not below["pio"] and above["pio"]
    assert r["onset_factor"] == 1.1
    assert above["period_s"] == pytest.approx(r["pio_period_linear_s"], rel=0.1)
