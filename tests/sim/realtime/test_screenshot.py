"""A screenshot of Rerun's web viewer during a live flight (headless Chromium, WebGL via SwiftShader).

A ``rerun --serve-web`` server relays the stream; ``pitl fly --live connect:...`` flies a replay
of a model pilot's stick (so the picture shows real tracking) in real time; Playwright drives
the system Chromium (no browser download) to the viewer and takes screenshots until the plots
are drawn (pixels of the θ and command line colours are there), for up to :data:`LIMIT_S`; the
test fails with the counts it saw last. A fixed wait counted 482 of 500 pixels on a busy machine.
With ``PITL_SAVE_SCREENSHOT=1`` the picture is kept as ``docs/live.png``.

Needs the system's ``chromium`` (``apt-get install -y chromium``; skipped without it: it is not
a Python package) and playwright (the test extra: a missing one fails).
"""

from __future__ import annotations

import os
import shutil
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest
from playwright.sync_api import sync_playwright

from sim.engine.run import run
from sim.engine.spec import RunSpec
from sim.review.recording import PALETTE
from tests.conftest import PROCESS_WAIT_S

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
LIMIT_S = 180.0
"""Longest wait for the plots to be drawn (they were within ~35 s on an idle 2-core machine)."""
ENOUGH_PIXELS = 500
"""Pixels of each series' colour that mean its line is drawn."""


def colour_pixels(png: Path, rgb: tuple[int, int, int], tol: int = 30) -> int:
    from PIL import Image

    image = np.asarray(Image.open(png).convert("RGB")).astype(int)
    return int((np.abs(image - np.array(rgb)).max(axis=2) <= tol).sum())


def until_drawn(page, png: Path, flight: subprocess.Popen) -> dict[str, int]:
    """Screenshot ``page`` into ``png`` until both series' colours are there (or :data:`LIMIT_S`); the counts."""
    command, theta = PALETTE[0], PALETTE[1]  # the series' colours (sim.realtime.live: one per signal)
    deadline = time.monotonic() + LIMIT_S
    while True:
        if flight.poll() is not None:
            stderr = flight.stderr.read().decode(errors="replace") if flight.stderr else ""
            pytest.fail(f"the flight ended before the plots were drawn (exit {flight.returncode}):\n{stderr}")
        remaining_ms = max(1000.0, (deadline - time.monotonic()) * 1000)
        page.screenshot(path=str(png), timeout=remaining_ms)  # a busy machine renders one slowly
        drawn = {"theta": colour_pixels(png, theta), "command": colour_pixels(png, command)}
        if min(drawn.values()) > ENOUGH_PIXELS or time.monotonic() > deadline:
            return drawn
        page.wait_for_timeout(1000)  # the next frame; the browser keeps drawing meanwhile


@pytest.mark.jsbsim
@pytest.mark.slow
@pytest.mark.skipif(
    CHROMIUM is None, reason="no chromium browser on this machine (apt-get install -y chromium)"
)
def test_web_viewer_draws_a_live_flight(
    tmp_path: Path, repo_root: Path, pitl_script: Path, rerun_cli: Path, free_port, listening
) -> None:
    model = run(RunSpec.from_scenario("pitch_sum_of_sines", duration=LIMIT_S + 30))
    stick = tmp_path / "stick.csv"
    s = model.signals
    stick.write_text(
        "time,stick\n"
        + "".join(
            f"{t!r},{u!r}\n" for t, u in zip(s["time"].tolist(), s["pilot_output"].tolist(), strict=True)
        )
    )
    grpc, web = free_port(), free_port()
    server = subprocess.Popen(
        [
            rerun_cli,
            "--serve-web",
            "--bind",
            "127.0.0.1",
            "--web-viewer-port",
            str(web),
            "--port",
            str(grpc),
        ],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    flight = None
    try:
        listening(grpc, server)
        listening(web, server)
        flight = subprocess.Popen(
            [pitl_script, "fly", "pitch_sum_of_sines", "--input", f"replay:{stick}", "--deadzone", "0",
             "--duration", str(LIMIT_S + 30), "--live", f"connect:rerun+http://127.0.0.1:{grpc}/proxy",
             "--out", tmp_path],
            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
        )  # fmt: skip
        png = tmp_path / "live.png"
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
            drawn = until_drawn(page, png, flight)
            browser.close()
    finally:
        if flight is not None:
            flight.terminate()
            flight.communicate(timeout=PROCESS_WAIT_S)
        server.terminate()
        server.wait(timeout=PROCESS_WAIT_S)
    assert min(drawn.values()) > ENOUGH_PIXELS, f"after {LIMIT_S:g} s the plots had {drawn} pixels"
    if os.environ.get("PITL_SAVE_SCREENSHOT") == "1":
        shutil.copy(png, repo_root / "docs" / "live.png")
