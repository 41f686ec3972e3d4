"""Where a remnant ratio is resolved: at the run's entry point, once, never by the plan.

:func:`sim.engine.run.resolve_remnant_rms` flies the spec without remnant and records
``sqrt(ratio) * RMS(pilot_output)``; :func:`sim.engine.remnant.resolved_remnant_rms` (the plan's
and the log metadata's reader) flies nothing and refuses a ratio nobody resolved. Truth used:
the RMS computed here by hand from an ordinary run without remnant.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from pilots.errors import ConfigError
from sim.engine.remnant import ratio_rms, resolved_remnant_rms, without_remnant
from sim.engine.run import resolve_remnant_rms, run
from sim.engine.spec import RunSpec


def spec_with(remnant: str, seed: int, duration: float = 2.0) -> RunSpec:
    return RunSpec.from_scenario(
        "pitch_sum_of_sines", [f"pilot.remnant={remnant}", f"seed={seed}"], delay="pade:2", duration=duration
    )


def test_the_ratio_formula_by_hand() -> None:
    assert ratio_rms(0.25, np.array([3.0, -4.0])) == pytest.approx(0.5 * math.sqrt(12.5), rel=1e-15)
    assert ratio_rms(4.0, np.array([])) == 0.0
    assert ratio_rms(0.0, np.array([1.0, 2.0])) == 0.0


def test_sizes_that_need_no_flight_are_read_as_given() -> None:
    assert resolved_remnant_rms(RunSpec.from_scenario("pitch_step")) is None
    assert resolved_remnant_rms(spec_with("{rms=0.03, Tn=0.1}", 1)) == 0.03
    assert resolved_remnant_rms(spec_with("{ratio=0.0}", 1)) == 0.0
    assert resolve_remnant_rms(spec_with("{rms=0.03, Tn=0.1}", 1)) == 0.03  # nothing flies (no marker)


def test_an_unresolved_ratio_is_refused_by_the_reader_in_one_line() -> None:
    spec = spec_with("{ratio=0.3, Tn=0.1}", 987654)  # a seed no other test resolves
    with pytest.raises(ConfigError) as caught:
        resolved_remnant_rms(spec)
    line = str(caught.value)
    assert "\n" not in line and line.startswith(f"run {spec.run_id}:") and "resolve_remnant_rms" in line


@pytest.mark.jsbsim
def test_the_entry_point_resolves_it_from_a_run_without_remnant(tmp_path) -> None:
    spec = spec_with("{ratio=0.2, Tn=0.1}", 424242)
    rms = resolve_remnant_rms(spec)
    plain = run(without_remnant(spec), tmp_path)
    by_hand = math.sqrt(0.2) * math.sqrt(float(np.mean(plain.signals["pilot_output"] ** 2)))
    assert rms == pytest.approx(by_hand, rel=1e-13) and rms > 0.001
    assert resolved_remnant_rms(spec) == rms  # the reader now has the one number
    assert resolve_remnant_rms(spec) == rms  # the entry point gives the same number again
    flown = run(spec, tmp_path)
    assert np.std(flown.signals["remnant"]) == pytest.approx(rms, rel=0.5)
