"""sim.logs.run_log: loading finished and truncated logs, rejecting what is not a pitl log."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from mcap.reader import make_reader

from sim.engine.spec import RunSpec
from sim.logs.recorder import run_logged
from sim.logs.run_log import TruncatedLogWarning, find_logs, load_run


@pytest.fixture(scope="module")
def logged(tmp_path_factory):
    spec = RunSpec.from_scenario("pitch_step", delay="exact", duration=3.0)
    return run_logged(spec, tmp_path_factory.mktemp("logs"))


@pytest.mark.jsbsim
def test_load_run_gives_signals_spec_metadata(logged):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        log = load_run(logged.log_path)
    assert log.name == "pitch_step_c172p_exact"
    assert log.status == "completed" and log.reason.startswith("reached the end")
    assert RunSpec.from_config(log.spec).run_id == logged.spec.run_id
    assert log.metadata["run_id"] == logged.spec.run_id
    assert log.metadata["delay"] == "exact" and log.metadata["delay_order"] == ""
    assert log.units["q"] == "deg/s" and log.units["pilot_state_0"] == ""
    assert log.t_end == pytest.approx(3.0)
    assert log.pose_count == 31  # 10 Hz over 3 s, t = 0 included
    assert log.metrics["rms_error_deg"] == logged.metrics["rms_error_deg"]


@pytest.mark.parametrize("keep", [0.97, 0.6, 0.15])
@pytest.mark.jsbsim
def test_truncated_file_recovers_complete_chunks(logged, tmp_path, keep):
    data = logged.log_path.read_bytes()
    cut = tmp_path / "cut.mcap.partial"
    cut.write_bytes(data[: int(len(data) * keep)])
    with pytest.warns(TruncatedLogWarning, match="recovered"):
        log = load_run(cut)
    assert not log.complete and log.status == "incomplete"
    n = log.signals["time"].size
    # the rows of exactly the chunks that end before the cut, as mcap's own summary places them
    with open(logged.log_path, "rb") as f:
        chunks = make_reader(f).get_summary().chunk_indexes
    whole = [c for c in chunks if c.chunk_start_offset + c.chunk_length <= len(data) * keep]
    last_ns = max((c.message_end_time for c in whole), default=-1)
    assert n == np.count_nonzero(np.round(logged.signals["time"] * 1e9) <= last_ns)
    assert n % 120 == 0 or n == logged.signals["time"].size  # whole 1-s chunks
    for name, values in logged.signals.items():
        assert log.signals[name].tobytes() == values[:n].tobytes()
    assert log.name == "cut" and log.spec == logged.spec.to_dict()


@pytest.mark.parametrize(
    "make, message",
    [
        (lambda p: None, "no such file"),
        (lambda p: p.write_bytes(b""), "empty file"),
        (lambda p: p.write_text("hello, not an mcap\n"), "not an MCAP file"),
        ("foreign", "another program"),
        (lambda p: p.write_bytes(b"\x89MCAP0\r\n"), "cut before its header"),
    ],
)
def test_bad_files_raise_value_error(tmp_path, foreign_mcap, make, message):
    path = tmp_path / "bad.mcap"
    (foreign_mcap if make == "foreign" else make)(path)
    with pytest.raises(ValueError, match=message):
        load_run(path)


@pytest.mark.jsbsim
def test_find_logs(tmp_path, logged):
    (tmp_path / "a").mkdir()
    (tmp_path / "a" / "x.mcap").write_bytes(logged.log_path.read_bytes())
    (tmp_path / "a" / "x.mcap.partial").write_bytes(b"stale")  # finished one wins
    (tmp_path / "a" / "sub").mkdir()
    (tmp_path / "a" / "sub" / "y.mcap.partial").write_bytes(b"killed")
    found = find_logs([tmp_path / "a", tmp_path / "a" / "x.mcap"])
    # the folder's logs in path order (a/sub/y.mcap.partial < a/x.mcap), then the named file, once
    assert found == [tmp_path / "a" / "sub" / "y.mcap.partial", tmp_path / "a" / "x.mcap"]
    (tmp_path / "empty").mkdir()
    with pytest.raises(ValueError, match=r"no \.mcap files"):
        find_logs([tmp_path / "empty"])
    with pytest.raises(ValueError, match="no such file"):
        find_logs([tmp_path / "missing"])


@pytest.mark.jsbsim
def test_bit_identical_after_reload_twice(logged):
    a, b = load_run(logged.log_path), load_run(logged.log_path)
    assert list(a.signals) == list(b.signals) == list(logged.signals)
    for name, flown in logged.signals.items():  # both reads give what was flown, bit for bit
        assert a.signals[name].tobytes() == b.signals[name].tobytes() == flown.tobytes(), name
