"""A person's stick reaches the engine as a stage the caller builds (``run(..., user_pilot=...)``).

The engine opens no device: a person's spec flown without its stick is refused before anything
flies, and any object with the pilot interface can be handed in for ``pilot.kind = "human"``.
``pitl run`` of a person's spec hands in the stick itself (unpaced, logged under the usual name).
Truth used: the replay file's rows interpolated by hand and the mapping's closed form
(:func:`replay_helpers.expected_output`), and a constant the test's own stage returns.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from replay_helpers import expected_output, human_spec, write_replay

from pilots.errors import ConfigError
from sim.engine.run import run
from sim.logs.run_log import load_run
from sim.realtime.pilot import stick_builder


def test_a_persons_run_without_its_stick_is_refused_before_anything_flies(tmp_path: Path) -> None:
    spec = human_spec(write_replay(tmp_path), duration=0.5)
    with pytest.raises(ConfigError) as caught:  # no FDM is made: the test has no jsbsim marker
        run(spec, tmp_path)
    line = str(caught.value)
    assert "\n" not in line and line.startswith("pilot.kind 'human'") and "user_pilot=" in line


def test_a_model_spec_needs_no_stick() -> None:
    spec = human_spec(Path("unused.csv"))
    assert stick_builder(spec) is not None
    from sim.engine.spec import RunSpec

    assert stick_builder(RunSpec.from_scenario("pitch_step")) is None


class Held:
    """A stage of the test's own: a constant output; counts its steps and whether it was closed."""

    def __init__(self, value: float) -> None:
        self.value, self.steps, self.closed = value, 0, False

    def reset(self) -> None:
        self.steps = 0

    def step(self, error: float) -> float:
        self.steps += 1
        return self.value

    def close(self) -> None:
        self.closed = True


@pytest.mark.jsbsim
def test_any_stage_handed_in_flies_the_persons_channel_and_is_closed(tmp_path: Path) -> None:
    spec = human_spec(write_replay(tmp_path), duration=0.5)
    built: list[Held] = []

    def build() -> Held:
        built.append(Held(0.0125))
        return built[-1]

    result = run(spec, tmp_path, user_pilot=build)
    assert result.ok and result.engine == "python" and len(built) == 1
    stage = built[0]
    n = result.signals["time"].size
    assert stage.closed and stage.steps == n  # one update per step (pilot_divisor 1), then closed
    np.testing.assert_array_equal(result.signals["pilot_output"], np.full(n, 0.0125))


@pytest.mark.jsbsim
def test_pitl_run_of_a_persons_spec_hands_in_the_stick(tmp_path: Path, pitl_main) -> None:
    csv = write_replay(tmp_path)
    res = pitl_main(
        "run",
        "pitch_sum_of_sines",
        "--set",
        'pilot.kind="human"',
        "--set",
        f'pilot.input.device="replay:{csv}"',
        "--duration",
        "1.5",
        "--out",
        str(tmp_path / "out"),
        "--json",
        cwd=tmp_path,
    )
    assert res.returncode == 0, res.stderr
    data = json.loads(res.stdout)
    assert Path(data["log"]).name == "pitch_sum_of_sines_c172p_none.mcap"  # log_name's, as before
    log = load_run(data["log"])
    t, output = log.signals["time"], log.signals["pilot_output"]
    expected = [expected_output(x) for x in t]
    np.testing.assert_allclose(output, expected, rtol=0, atol=1e-12)
    assert np.ptp(output) > 0.5  # the replay moved the stick
