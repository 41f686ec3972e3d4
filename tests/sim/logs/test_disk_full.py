"""A log on a full disk: a real 64 KiB tmpfs, a real ENOSPC."""

from __future__ import annotations

import errno

import numpy as np
import pytest

from sim.engine.spec import RunSpec
from sim.logs.recorder import run_logged
from sim.logs.run_log import TruncatedLogWarning, load_run
from tests.conftest import mounted_tmpfs

pytestmark = pytest.mark.jsbsim


@pytest.fixture
def small_disk(tmp_path):
    yield from mounted_tmpfs(tmp_path / "disk", "64k")


SPEC = ("pitch_step", "pade:4", 60.0)  # ~17 KB of log per simulated second: 64 KiB fill in ~3 s


def test_disk_full_keeps_a_readable_partial_and_names_it(small_disk, tmp_path):
    name, delay, duration = SPEC
    spec = RunSpec.from_scenario(name, delay=delay, duration=duration)
    with pytest.raises(OSError) as caught:
        run_logged(spec, small_disk, output_dir=tmp_path / "jsbsim")
    partial = small_disk / "pitch_step_c172p_pade4.mcap.partial"
    error = caught.value
    assert error.errno == errno.ENOSPC and error.filename == str(partial)
    assert partial.exists() and not partial.with_suffix("").exists()
    with pytest.warns(TruncatedLogWarning):
        log = load_run(partial)
    assert log.status == "incomplete" and "has no end record" in log.reason  # cut at a block end
    n = log.signals["time"].size
    assert n > 120 and f"readable up to t = {log.t_end:.3f} s" in error.strerror
    # what was flushed before the failure is the run itself: the same rows as on a roomy disk
    full = run_logged(spec, tmp_path / "roomy", output_dir=tmp_path / "jsbsim")
    assert n < full.signals["time"].size
    for column, values in log.signals.items():
        np.testing.assert_array_equal(values, full.signals[column][:n], err_msg=column)


def test_disk_full_is_one_line_and_exit_2(small_disk, pitl):
    name, delay, duration = SPEC
    out = pitl("run", name, "--delay", delay, "--duration", str(duration), "--out", small_disk)
    assert out.returncode == 2, out.stderr
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1, out.stderr
    assert "pitch_step_c172p_pade4.mcap.partial" in lines[0] and "No space left on device" in lines[0]
    assert "readable up to t =" in lines[0]
