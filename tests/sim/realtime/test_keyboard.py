"""The keyboard device in a real terminal: ``pitl fly --input keyboard`` on a pseudo-terminal.

The test is the person: it types on the terminal's master side while the flight runs and
checks the logged raw stick and pilot output against the keys' closed form
(``KEY_STEP`` per press, then the dead zone's rescaling).
"""

from __future__ import annotations

import json
import os
import subprocess
from pathlib import Path

import numpy as np
import pytest
from replay_helpers import wait_for_log

from sim.logs.run_log import load_run
from sim.realtime.devices import KEY_STEP
from tests.conftest import PROCESS_WAIT_S


@pytest.mark.jsbsim
def test_keys_typed_on_a_terminal_move_the_stick(tmp_path: Path, pitl_script) -> None:
    master, slave = os.openpty()
    proc = subprocess.Popen(
        [pitl_script, "fly", "pitch_step", "--input", "keyboard", "--duration", "8", "--out", tmp_path, "--json"],
        stdin=slave, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    os.close(slave)
    try:
        log_path = tmp_path / "pitch_step_c172p_human.mcap"
        wait_for_log(log_path, lambda log: True, proc)  # flying, the stick centred
        os.write(master, b"sss")  # three presses: pulled back 0.3
        wait_for_log(log_path, lambda log: np.isclose(log.signals["pilot_state_0"][-1], 3 * KEY_STEP), proc)
        os.write(master, b"\x1b[A")  # one up arrow: 0.2
        out, err = proc.communicate(timeout=PROCESS_WAIT_S)
    finally:
        os.close(master)
    assert proc.returncode == 0, err
    log = load_run(json.loads(out)["log"])
    raw = log.signals["pilot_state_0"]
    levels = sorted(set(np.round(raw, 9).tolist()))
    assert levels == [0.0, pytest.approx(2 * KEY_STEP), pytest.approx(3 * KEY_STEP)]
    assert raw[0] == 0.0 and raw[-1] == pytest.approx(2 * KEY_STEP)
    np.testing.assert_allclose(log.signals["pilot_output"].max(), (3 * KEY_STEP - 0.05) / 0.95, rtol=1e-12)
