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
