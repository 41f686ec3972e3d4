"""A viewer address Rerun cannot use is bad input (one line, exit 2), not an internal error."""

import pytest

BAD = ["notaurl", "rerun+http://", "rerun://h:1", "http://127.0.0.1:9876/proxy"]


@pytest.mark.jsbsim  # the marker check counts every `pitl review` as flying
@pytest.mark.parametrize("url", BAD)
def test_review_url_is_checked(pitl_main, tmp_path, url):
    res = pitl_main("review", tmp_path, "--url", url)
    assert res.returncode == 2, res.stderr
    assert res.stderr.count("\n") == 1 and "--url" in res.stderr and repr(url) in res.stderr


@pytest.mark.jsbsim
@pytest.mark.parametrize("url", BAD[:2])
def test_live_connect_url_is_checked(pitl_main, tmp_path, url):
    res = pitl_main("run", "pitch_step", "--realtime", "--live", f"connect:{url}", "--out", tmp_path)
    assert res.returncode == 2, res.stderr
    assert (
        res.stderr.count("\n") == 1 and "argument --live: connect:URL needs a viewer address" in res.stderr
    ), res.stderr
    assert not list(tmp_path.glob("*.mcap"))  # refused before anything flew


def test_good_viewer_addresses_pass():
    from sim.review.recording import check_viewer_url

    for url in ("rerun+http://127.0.0.1:9876/proxy", "rerun://h:1/proxy", "rerun+https://[::1]:9876/proxy"):
        assert check_viewer_url(url, "--url") == url


@pytest.mark.jsbsim
def test_spawn_without_a_display_is_one_line_and_quick(pitl, pitch_step_logs, one_line_exit_2):
    """``--spawn`` where no window can open: Rerun's own spawn waited for the viewer for ever
    (deaf to SIGTERM) and needed ``rerun`` on PATH; pitl starts the viewer next to its
    interpreter and fails in one line when it exits."""
    import os
    import time

    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY", "WAYLAND_SOCKET")}
    env["PATH"] = "/usr/bin:/bin"  # no rerun on PATH: the one next to the interpreter is used
    start = time.monotonic()
    res = pitl("review", pitch_step_logs, "--spawn", env=env, timeout=60)
    assert time.monotonic() - start < 30
    line = one_line_exit_2(res, "--spawn: the Rerun viewer did not start", "no display?")
    assert "--save PATH" in line
