"""The logged per-step ``saturated`` flag, row by row, against its definition from logged signals.

Definition (``sim.engine.run``, ``sim.engine.loop.rows_to_signals``): a row is saturated when the
commanded elevator, trim + sign · pilot output, is beyond ±1, i.e. when the clip acts: then the
logged ``elevator_cmd`` is at the limit on that side; otherwise it is trim + sign · pilot output.
"""

import numpy as np
import pytest

from sim.engine.spec import RunSpec

pytestmark = pytest.mark.jsbsim


@pytest.mark.parametrize("amplitude", [40.0, -40.0])
def test_saturated_is_the_clip_acting_row_by_row(both_executors, tmp_path, amplitude):
    spec = RunSpec.from_scenario(
        "pitch_step", [f"task.command.amplitude_deg={amplitude}"], delay="exact", duration=4
    )
    compiled, python = both_executors(spec, tmp_path)
    for result in (compiled, python):
        s = result.signals
        sign = float(spec.aircraft.elevator_sign)
        wanted = sign * s["pilot_output"]
        cmd = s["elevator_cmd"]
        free = np.abs(cmd) < 1.0 - 1e-9
        trim = cmd[free] - wanted[free]
        assert np.ptp(trim) < 1e-12 and free[0]  # one trim, the first row unclipped
        total = wanted + trim[0]
        assert np.min(np.abs(np.abs(total) - 1.0)) > 1e-9  # no row at the tie: the flag is decided
        expected = np.abs(total) > 1.0
        np.testing.assert_array_equal(s["saturated"].astype(bool), expected)
        assert 0 < expected.sum() < expected.size  # both kinds of row are there
        # where saturated the command sits at the limit on the side of the wanted command
        np.testing.assert_allclose(cmd[expected], np.sign(total[expected]), rtol=0, atol=1e-12)
        np.testing.assert_allclose(cmd[~expected], total[~expected], rtol=0, atol=1e-12)
        assert result.metrics["saturation_fraction"] == pytest.approx(expected.mean(), abs=1e-15)
