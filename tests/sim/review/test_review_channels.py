"""Per-channel review: a real ``roll_step`` log (a pitch and a roll channel) → one panel group per
channel in the .rrd's blueprint, read back with rerun.chunk.RrdReader.

What the channels are is read here from the scenario file itself (``[task.channels.NAME]``:
measured signal, effector) and the column names docs/architecture.md gives (``NAME_command``,
``NAME_error``, ``NAME_pilot_output``, ``NAME_<effector>_change``, ``NAME_state_<i>``); the
pairing of command and measured signal is checked against the plan's definition of the error,
command − measured, sample by sample.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import time
import tomllib
import uuid
from pathlib import Path

import numpy as np
import pytest

from sim.engine.spec import RunSpec
from sim.logs.recorder import run_logged
from sim.logs.run_log import load_run
from sim.review.recording import build_recording, logged_channels, run_names, signal_groups
from sim.review.sweep import full_rate_groups

pytestmark = pytest.mark.jsbsim

os.environ.setdefault("RERUN_ANALYTICS", "0")
SCENARIO = Path(__file__).parents[3] / "scenarios" / "roll_step.toml"


@pytest.fixture(scope="module")
def roll_log(tmp_path_factory):
    folder = tmp_path_factory.mktemp("roll_step")
    log = load_run(run_logged(RunSpec.from_scenario("roll_step", duration=3.0), folder).log_path)
    assert log.status == "completed", log.reason
    return log


@pytest.fixture(scope="module")
def scenario_channels():
    """``[task.channels]`` of the shipped file: {name: table}."""
    channels = tomllib.loads(SCENARIO.read_text())["task"]["channels"]
    assert list(channels) == ["roll"]
    return channels


def _read(path):
    """(temporal chunks by entity, blueprint tree) of an .rrd file."""
    from rerun.chunk import RrdReader

    reader = RrdReader(str(path))
    (recording,) = reader.recordings()
    chunks: dict[str, list] = {}
    for c in reader.stream(store=recording).to_chunks():
        if not c.is_static:
            chunks.setdefault(c.entity_path, []).append(c)
    components: dict[str, dict] = {}
    for b in reader.blueprints():
        for c in reader.stream(store=b).to_chunks():
            batch = c.to_record_batch()
            for name in batch.schema.names:
                if ":" in name:
                    components.setdefault(c.entity_path, {})[name] = batch.column(name).to_pylist()[-1]
    root = components["/viewport"]["ViewportBlueprint:root_container"][0]
    return chunks, _node(components, f"container/{uuid.UUID(bytes=bytes(root))}")


def _node(components, path):
    """A container {"name", "children"} or a view {"name", "query"} of the blueprint."""
    c = components.get(f"/{path}", {})
    if path.startswith("view/"):
        query = components.get(f"/{path}/ViewContents", {}).get("ViewContents:query") or []
        return {"name": (c.get("ViewBlueprint:display_name") or [None])[0], "query": list(query)}
    return {
        "name": (c.get("ContainerBlueprint:display_name") or [None])[0],
        "children": [_node(components, child) for child in c.get("ContainerBlueprint:contents") or []],
    }


def _containers(node, out=None):
    out = [] if out is None else out
    if "children" in node:
        out.append(node)
        for child in node["children"]:
            _containers(child, out)
    return out


def _values(chunks, entity):
    """The scalars of a temporal entity, in time order, and their times (s)."""
    times, values = [], []
    for c in chunks[entity]:
        batch = c.to_record_batch()
        times.append(np.asarray(batch.column("sim_time").cast("int64")) / 1e9)
        values.append(np.concatenate([np.asarray(v) for v in batch.column("Scalars:scalars").to_pylist()]))
    t, v = np.concatenate(times), np.concatenate(values)
    order = np.argsort(t, kind="stable")
    return t[order], v[order]


def _states(log, prefix):
    cols = [c for c in log.signals if re.fullmatch(rf"{prefix}_state_\d+", c)]
    assert cols, prefix
    return sorted(cols, key=lambda c: int(c.rsplit("_", 1)[1]))


def test_channels_are_recovered_from_the_log(roll_log, scenario_channels):
    ((name, table),) = scenario_channels.items()
    pitch, roll = logged_channels(roll_log)
    assert (pitch.name, roll.name) == ("pitch", name)
    assert (roll.command, roll.error, roll.pilot_output) == (
        f"{name}_command",
        f"{name}_error",
        f"{name}_pilot_output",
    )
    assert roll.measured == table["measured"] == "phi"
    assert roll.target == f"{name}_{table['effector']}_change"
    assert roll.states == tuple(_states(roll_log, name))
    assert (pitch.command, pitch.measured, pitch.target) == ("command", "tracked", "elevator_cmd")
    assert pitch.states == tuple(_states(roll_log, "pilot"))
    groups = signal_groups(roll_log)
    assert "other" not in groups  # nothing of the roll channel falls into "other" any more
    assert groups[f"channels/{name}"] == [roll.command, roll.error, roll.pilot_output, roll.target]
    assert groups[f"channels/{name}/state"] == list(roll.states)
    # a sweep's chosen runs: the channel's states count as states
    assert f"channels/{name}/state" not in full_rate_groups(roll_log, with_states=False)
    assert f"channels/{name}/state" in full_rate_groups(roll_log, with_states=True)


def test_one_panel_group_per_channel(roll_log, scenario_channels, tmp_path):
    ((ch, table),) = scenario_channels.items()
    out = tmp_path / "roll.rrd"
    build_recording([roll_log], out)
    chunks, root = _read(out)
    (run,) = run_names([roll_log])
    base = f"/run/{run}"
    tabs = {c["name"]: c for c in _containers(root) if c["name"] in ("pitch channel", f"{ch} channel")}
    assert set(tabs) == {"pitch channel", f"{ch} channel"}
    views = {v["name"]: v["query"] for v in tabs[f"{ch} channel"]["children"]}
    assert views == {
        f"{ch}: command and measured (deg)": [
            f"{base}/channels/{ch}/{ch}_command",
            f"{base}/lateral/{table['measured']}",
        ],
        f"{ch}: error (deg)": [f"{base}/channels/{ch}/{ch}_error"],
        f"{ch}: pilot output and {table['effector']} change (norm)": [
            f"{base}/channels/{ch}/{ch}_pilot_output",
            f"{base}/channels/{ch}/{ch}_{table['effector']}_change",
        ],
        f"{ch}: pilot and delay states": [f"{base}/channels/{ch}/state/{s}" for s in _states(roll_log, ch)],
    }
    views = {v["name"]: v["query"] for v in tabs["pitch channel"]["children"]}
    assert views == {
        "pitch: command and measured (deg)": [f"{base}/command/command", f"{base}/command/tracked"],
        "pitch: error (deg)": [f"{base}/command/error"],
        "pitch: pilot output and elevator command (norm)": [f"{base}/elevator/pilot_output", f"{base}/elevator/elevator_cmd"],
        "pitch: pilot and delay states": [f"{base}/pilot_state/{s}" for s in _states(roll_log, "pilot")],
    }  # fmt: skip
    # every entity a channel view shows is in the recording, whole, with the log's samples
    n = roll_log.signals["time"].size
    for tab in tabs.values():
        for view in tab["children"]:
            for entity in view["query"]:
                t, v = _values(chunks, entity)
                assert t.size == n and np.abs(t - roll_log.signals["time"]).max() < 1e-9, entity  # ns
                np.testing.assert_array_equal(v, roll_log.signals[entity.rsplit("/", 1)[1]], err_msg=entity)
    # the command and the measured signal of each channel are the pair its error is made of
    for tab in tabs.values():
        (paired,) = [v["query"] for v in tab["children"] if "command and measured" in v["name"]]
        (error,) = [v["query"] for v in tab["children"] if v["name"].split(": ")[1].startswith("error")]
        command, measured = (_values(chunks, e)[1] for e in paired)
        np.testing.assert_allclose(_values(chunks, error[0])[1], command - measured, rtol=0, atol=1e-9)
    # "all signals": the channel's signals, and its states in a view of their own
    (every,) = [c for c in _containers(root) if c["name"] == "all signals"]
    views = {v["name"]: v["query"] for v in every["children"]}
    assert views[f"{ch} channel"] == [f"+ {base}/channels/{ch}/**", f"- {base}/channels/{ch}/state/**"]
    assert views[f"{ch} channel states"] == [f"{base}/channels/{ch}/state/**"]


def test_mixed_review_overlays_every_runs_pitch_loop(roll_log, pitch_step_logs, tmp_path):
    """A pitch-only run beside the roll run: its pitch loop joins the pitch channel's group, not the roll's."""
    pitch_log = load_run(pitch_step_logs / "pitch_step_c172p_exact.mcap")
    assert logged_channels(pitch_log) == []  # no channel of its own: reviewed as before
    out = tmp_path / "mixed.rrd"
    logs = [pitch_log, roll_log]
    build_recording(logs, out)
    _, root = _read(out)
    first, second = run_names(logs)
    tabs = {c["name"]: c for c in _containers(root) if c["name"] and c["name"].endswith(" channel")}
    assert list(tabs) == ["pitch channel", "roll channel"]
    (command,) = [
        v["query"] for v in tabs["pitch channel"]["children"] if "command and measured" in v["name"]
    ]
    assert command == [f"/run/{r}/command/{s}" for r in (first, second) for s in ("command", "tracked")]
    for view in tabs["roll channel"]["children"]:
        assert all(e.startswith(f"/run/{second}/") for e in view["query"]), view


def test_pitch_only_and_glide_path_reviews_have_no_channel_group(pitch_step_logs, tmp_path):
    spec = RunSpec.from_scenario("glide_path_c172p", duration=1.0)
    logs = [load_run(p) for p in sorted(pitch_step_logs.glob("*.mcap"))]
    logs.append(load_run(run_logged(spec, tmp_path).log_path))
    assert [logged_channels(log) for log in logs] == [[]] * 4
    build_recording(logs, tmp_path / "r.rrd")
    _, root = _read(tmp_path / "r.rrd")
    names = [c["name"] for c in _containers(root)]
    assert not [n for n in names if n and "channel" in n]
    assert [n for n in names if n] == ["runs compared", "all signals"]


CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
DRAW_LIMIT_S = 180.0
"""Longest wait for the web viewer to draw the panel group (~20-60 s with software GL)."""
ENOUGH_PIXELS = 300
"""Pixels of a series' colour in its view that mean its line is drawn (a legend swatch has < 100)."""


@pytest.mark.slow
@pytest.mark.skipif(
    CHROMIUM is None, reason="no chromium browser on this machine (apt-get install -y chromium)"
)
def test_the_web_viewer_draws_the_roll_channels_group(roll_log, tmp_path, rerun_cli, free_port, listening):
    """The roll channel's panel group, as built for the review, drawn by Rerun's web viewer.

    Headless Chromium (WebGL through SwiftShader) is polled with screenshots until each view of
    the 2 x 2 grid shows its series' colours (sim.review.recording.shade: the run's colour,
    lighter for later signals of a group): command (top left), error (top right), pilot output
    (bottom left), the first delay state (bottom right).
    """
    import rerun as rr
    import rerun.blueprint as rrb
    from playwright.sync_api import sync_playwright

    from sim.review.recording import (
        APP_ID,
        PALETTE,
        TIMELINE,
        channel_panels,
        log_runs,
        recording_id,
        saved_to,
        shade,
    )
    from tests.conftest import PROCESS_WAIT_S
    from tests.sim.realtime.test_screenshot import colour_pixels

    logs = [roll_log]
    _, roll = channel_panels(logs, run_names(logs))  # pitch's group, then roll's
    blueprint = rrb.Blueprint(
        roll,
        rrb.TimePanel(timeline=TIMELINE, play_state="paused", state="collapsed"),
        rrb.SelectionPanel(state="collapsed"),
        rrb.BlueprintPanel(state="collapsed"),
    )
    rec = rr.RecordingStream(APP_ID, recording_id=recording_id(logs))
    out = tmp_path / "roll_channel.rrd"
    with saved_to(rec, out, blueprint):
        log_runs(rec, logs)
    colour = PALETTE[0]
    wanted = {  # view quadrant (row, column) -> {signal: colour}; four signals in channels/roll
        (0, 0): {"roll_command": tuple(shade(colour, 0, 4))},
        (0, 1): {"roll_error": tuple(shade(colour, 1, 4))},
        (1, 0): {
            "roll_pilot_output": tuple(shade(colour, 2, 4))
        },  # the aileron change lies on it (sign 1, no clip)
        (1, 1): {"roll_state_0": tuple(shade(colour, 0, len(_states(roll_log, "roll"))))},
    }
    grpc, web = free_port(), free_port()
    server = subprocess.Popen(
        [rerun_cli, str(out), "--web-viewer", "--bind", "127.0.0.1", "--web-viewer-port", str(web), "--port", str(grpc)],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )  # fmt: skip
    png = tmp_path / "roll_channel.png"
    try:
        listening(grpc, server)
        listening(web, server)
        with sync_playwright() as p:
            browser = p.chromium.launch(
                executable_path=CHROMIUM,
                args=[
                    "--no-sandbox",
                    "--use-gl=angle",
                    "--use-angle=swiftshader",
                    "--enable-unsafe-swiftshader",
                ],
            )
            page = browser.new_page(viewport={"width": 1600, "height": 900})
            page.goto(
                f"http://127.0.0.1:{web}/?url=rerun%2Bhttp%3A%2F%2F127.0.0.1%3A{grpc}%2Fproxy&renderer=webgl"
            )
            deadline = time.monotonic() + DRAW_LIMIT_S
            while True:
                page.screenshot(path=str(png), timeout=DRAW_LIMIT_S * 1000)  # a busy machine draws slowly
                drawn = _quadrant_pixels(png, wanted, colour_pixels)
                if min(drawn.values()) > ENOUGH_PIXELS or time.monotonic() > deadline:
                    break
                page.wait_for_timeout(1000)  # the next frame; the browser keeps drawing meanwhile
            browser.close()
    finally:
        server.terminate()
        server.wait(timeout=PROCESS_WAIT_S)
    assert min(drawn.values()) > ENOUGH_PIXELS, f"after {DRAW_LIMIT_S:g} s: {drawn} pixels"


def _quadrant_pixels(png, wanted, colour_pixels):
    """{signal: pixels of its colour in its view's quadrant of the screenshot}."""
    from PIL import Image

    image = Image.open(png).convert("RGB")
    w, h = image.size
    out = {}
    for (row, col), signals in wanted.items():
        part = png.with_name(f"q{row}{col}.png")
        image.crop((col * w // 2, row * h // 2, (col + 1) * w // 2, (row + 1) * h // 2)).save(part)
        for signal, rgb in signals.items():
            out[signal] = colour_pixels(part, rgb, tol=12)
    return out


def test_a_multi_loop_localizer_log_has_a_group_per_loop(tmp_path):
    """course → heading → bank → aileron (command channels log ``NAME_output``), pitch beside them."""
    table = tomllib.loads((SCENARIO.parent / "localizer.toml").read_text())["task"]["channels"]
    log = load_run(run_logged(RunSpec.from_scenario("localizer", duration=1.0), tmp_path).log_path)
    assert log.status == "completed", log.reason
    channels = logged_channels(log)
    assert [c.name for c in channels] == ["pitch", *table]
    for ch in channels[1:]:
        cfg = table[ch.name]
        assert ch.measured == cfg["measured"]
        assert ch.target == (
            f"{ch.name}_{cfg['effector']}_change" if "effector" in cfg else f"{ch.name}_output"
        )
        s = log.signals
        np.testing.assert_allclose(s[ch.error], s[ch.command] - s[ch.measured], rtol=0, atol=1e-9)
    assert "other" not in signal_groups(log)  # the beams have groups of their own
    build_recording([log], tmp_path / "loc.rrd")
    chunks, root = _read(tmp_path / "loc.rrd")
    tabs = [c for c in _containers(root) if c["name"] and c["name"].endswith(" channel")]
    assert [t["name"] for t in tabs] == [f"{c.name} channel" for c in channels]
    for tab in tabs:
        assert len(tab["children"]) == 4
        assert all(e in chunks for view in tab["children"] for e in view["query"]), tab["name"]


@pytest.mark.parametrize("spec", [{}, {"task": []}, {"task": {"channels": {"roll": {"measured": 3}}}}])
def test_the_channels_come_from_the_columns_whatever_the_spec_says(roll_log, spec):
    """Without a usable ``spec.json`` the channels are still found; only the measured signal is unknown."""
    import dataclasses

    pitch, roll = logged_channels(dataclasses.replace(roll_log, spec=spec))
    assert (pitch.name, roll.name, roll.measured, roll.target) == (
        "pitch",
        "roll",
        None,
        "roll_aileron_change",
    )
    assert pitch.measured == "tracked"  # the pitch channel's columns say it
