"""sim.review.recording and `pitl review`: .rrd read back with rerun.chunk.RrdReader."""

from __future__ import annotations

import os

import pytest

from sim.engine.spec import RunSpec
from sim.logs.recorder import run_logged
from sim.logs.run_log import load_run
from sim.review.recording import APP_ID, TIMELINE, build_recording, parse_selectors, select

pytestmark = pytest.mark.jsbsim

os.environ.setdefault("RERUN_ANALYTICS", "0")


def _read(path):
    from rerun.chunk import RrdReader

    reader = RrdReader(str(path))
    recordings, blueprints = reader.recordings(), reader.blueprints()
    chunks = [c for r in recordings for c in reader.stream(store=r).to_chunks()]
    bp_chunks = [c for b in blueprints for c in reader.stream(store=b).to_chunks()]
    return recordings, blueprints, chunks, bp_chunks


def test_rrd_has_entities_timeline_and_blueprint(pitch_step_logs, tmp_path):
    logs = [load_run(p) for p in sorted(pitch_step_logs.glob("*.mcap"))]
    out = tmp_path / "review.rrd"
    build_recording(logs, out)
    recordings, blueprints, chunks, bp_chunks = _read(out)
    assert len(recordings) == 1 and recordings[0].application_id == APP_ID  # one recording id
    assert len(blueprints) == 1 and blueprints[0].application_id == APP_ID
    entities = {c.entity_path for c in chunks}
    for name in ("pitch_step_c172p_exact", "pitch_step_c172p_pade2", "pitch_step_c172p_pade4"):
        for sub in (
            "command/command",
            "command/tracked",
            "attitude/theta",
            "elevator/elevator_cmd",
            "elevator/elevator_pos",
            "air_data/airspeed",
            "pilot_state/pilot_state_0",
            "trajectory",
            "pose",
            "spec",
        ):
            assert f"/run/{name}/{sub}" in entities, (name, sub)
        assert not any(e.startswith(f"/run/{name}/glide") for e in entities)  # all-NaN: skipped
    timelines = {t for c in chunks for t in c.timeline_names}
    assert TIMELINE in timelines
    theta = [
        c for c in chunks if c.entity_path == "/run/pitch_step_c172p_exact/attitude/theta" and not c.is_static
    ]
    assert sum(c.num_rows for c in theta) == logs[0].signals["time"].size
    views = {c.entity_path.split("/")[2] for c in bp_chunks if c.entity_path.startswith("/view/")}
    # groups: command, elevator, attitude, lateral, air_data, height, engine, pilot_state;
    # key signals: theta, elevator_cmd, error, pilot_output, airspeed (no glide); 3D; 3 specs
    assert len(views) == 8 + 5 + 1 + 3
    assert any(c.entity_path.endswith("/TimeAxis") for c in bp_chunks)
    assert any(c.entity_path == "/time_panel" for c in bp_chunks)


def test_glide_path_has_runway_and_beam(tmp_path):
    spec = RunSpec.from_scenario("glide_path_c172p", duration=2.0)
    log = load_run(run_logged(spec, tmp_path).log_path)
    build_recording([log], tmp_path / "g.rrd")
    entities = {c.entity_path for c in _read(tmp_path / "g.rrd")[2]}
    assert {"/world/runway_0", "/world/beam_0"} <= entities
    assert f"/run/{log.name}/glide/gs_dev_ft" in entities


def test_select(pitch_step_logs):
    logs = [load_run(p) for p in sorted(pitch_step_logs.glob("*.mcap"))]
    assert [log.metadata["delay"] for log in select(logs, parse_selectors(["order=4"]))] == ["pade:4"]
    assert len(select(logs, parse_selectors(["delay=exact,pade:2"]))) == 2
    assert len(select(logs, parse_selectors(["aircraft=c172p", "tau=0.30"]))) == 3
    assert select(logs, parse_selectors(["aircraft=f16"])) == []
    with pytest.raises(ValueError, match="unknown key"):
        select(logs, parse_selectors(["colour=red"]))
    with pytest.raises(ValueError, match="key=value"):
        parse_selectors(["order"])


def test_cli_review(pitl, pitch_step_logs, tmp_path):
    out = tmp_path / "r.rrd"
    res = pitl("review", str(pitch_step_logs), "-o", str(out), "--select", "delay=exact,pade:4")
    assert res.returncode == 0, res.stderr
    assert "2 runs" in res.stdout and out.stat().st_size > 0
    _, _, chunks, _ = _read(out)
    names = {c.entity_path.split("/")[2] for c in chunks if c.entity_path.startswith("/run/")}
    assert names == {"pitch_step_c172p_exact", "pitch_step_c172p_pade4"}


@pytest.mark.parametrize(
    "setup, message",
    [
        (lambda d, foreign: d / "missing.mcap", "no such file"),
        (lambda d, foreign: (d / "x.mcap").write_text("not mcap") and d / "x.mcap", "not an MCAP file"),
        (lambda d, foreign: foreign(d / "f.mcap"), "another program"),
        (lambda d, foreign: ((d / "empty").mkdir(), d / "empty")[1], "no .mcap files"),
    ],
)
def test_cli_bad_input_is_one_line_exit_2(pitl, one_line_exit_2, foreign_mcap, tmp_path, setup, message):
    res = pitl("review", str(setup(tmp_path, foreign_mcap)), "-o", str(tmp_path / "o.rrd"))
    one_line_exit_2(res, message)
    assert not (tmp_path / "o.rrd").exists()


def test_cli_review_skips_unreadable_logs_with_a_warning(pitl, pitch_step_logs, tmp_path):
    import shutil

    folder = tmp_path / "mixed"
    folder.mkdir()
    good = sorted(pitch_step_logs.glob("*.mcap"))[:2]
    for p in good:
        shutil.copy(p, folder / p.name)
    (folder / "killed_at_start.mcap.partial").write_bytes(b"")  # writer killed before a flush
    (folder / "zero.mcap").write_bytes(b"")
    (folder / "garbage.mcap").write_bytes(bytes(range(256)) * 8)
    out = tmp_path / "r.rrd"
    res = pitl("review", str(folder), "-o", str(out))
    assert res.returncode == 0, res.stderr
    warnings_ = [line for line in res.stderr.splitlines() if "warning" in line]
    assert len(warnings_) == 3 and len(res.stderr.strip().splitlines()) == 3, res.stderr
    for name in ("killed_at_start.mcap.partial", "zero.mcap", "garbage.mcap"):
        assert sum(name in line for line in warnings_) == 1, (name, res.stderr)
    assert "2 runs" in res.stdout and "Traceback" not in res.stderr
    names = {c.entity_path.split("/")[2] for c in _read(out)[2] if c.entity_path.startswith("/run/")}
    assert names == {p.stem for p in good}


def test_damaged_attachment_is_a_log_error(pitch_step_logs, tmp_path):
    from pilots.errors import LogError

    data = bytearray(sorted(pitch_step_logs.glob("*.mcap"))[0].read_bytes())
    start = data.index(b'{"', data.index(b"spec.json"))  # the spec attachment's JSON
    data[start : start + 4] = b"\xff\xfe\xff\xfe"
    path = tmp_path / "damaged.mcap"
    path.write_bytes(bytes(data))
    with pytest.raises(LogError, match=r"damaged\.mcap: log damaged"):
        load_run(path)
