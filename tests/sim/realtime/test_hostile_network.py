"""Sockets, viewers and waits as a stranger or a busy machine hands them to pitl (issue 23).

Real parts only: the ``rerun`` binary, real sockets (a port where nothing listens, one that
accepts and then never answers), real signals, and the operating system's own list of
listening sockets (``/proc/net/tcp{,6}``, :mod:`os_sockets`).
"""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
from os_sockets import ipv6_loopback, listening_sockets, sockets_while_running, wait_for_sockets

from pilots.errors import ConfigError
from sim.review.viewer_address import parse_bind, parse_port, parse_viewer_url

pytestmark = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc/net/tcp")

GOOD_URLS = {
    "rerun+http://127.0.0.1:9876/proxy": ("rerun+http", "127.0.0.1", 9876),
    "rerun://h:1/proxy": ("rerun", "h", 1),
    "rerun+https://[::1]:65535/proxy": ("rerun+https", "::1", 65535),
    "rerun+http://viewer-1.example.org:443/proxy": ("rerun+http", "viewer-1.example.org", 443),
}
BAD_URLS = {
    "rerun+http://127.0.0.1:99999/proxy": "the port must be a number 1-65535",
    "rerun+http://127.0.0.1:0/proxy": "the port must be a number 1-65535",
    "rerun+http://127.0.0.1:+1/proxy": "the port must be a number 1-65535",
    "rerun+http://h:٣/proxy": "the port must be a number 1-65535",
    "rerun+http://[::1:9876/proxy": "closing ]",
    "rerun+http://[::g]:9876/proxy": "IPv6",
    "rerun+http://999.1.1.1:9876/proxy": "IPv4",
    "rerun+http://1.2.3:9876/proxy": "IPv4",
    "rerun+http://-h:1/proxy": "host name",
    "rerun+http://user@h:1/proxy": "host name",
    "rerun+http://h/proxy": "no port",
    "rerun+http://h:1/PROXY": "/proxy",
    "rerun+http://h:1/proxy?x=1": "/proxy",
    "RERUN+HTTP://h:1/proxy": "scheme",
    "http://127.0.0.1:9876/proxy": "scheme",
    "rerun+http://:1/proxy": "no host",
}


@pytest.mark.parametrize("url", GOOD_URLS)
def test_viewer_addresses_that_parse(url: str) -> None:
    address = parse_viewer_url(url, "--url")
    assert tuple(address) == GOOD_URLS[url] and address.url == url


@pytest.mark.parametrize("url", BAD_URLS)
def test_viewer_addresses_that_do_not(url: str) -> None:
    with pytest.raises(ConfigError, match="--url needs a viewer address") as refused:
        parse_viewer_url(url, "--url")
    assert BAD_URLS[url] in str(refused.value) and repr(url) in str(refused.value)


def test_ports_and_bind_addresses() -> None:
    assert parse_port("65534", "--live serve:PORT", high=65534) == 65534
    for bad in ("65535", "0", "-1", "1e3", "٣", "", " 80"):
        with pytest.raises(ConfigError, match="needs a port 1-65534"):
            parse_port(bad, "--live serve:PORT", high=65534)
    assert parse_bind("127.0.0.1") == "127.0.0.1" and parse_bind("0:0::1") == "::1"
    for bad in ("localhost", "[::1]", "127.0.0.1:80", "1.2.3", "fe80::1%eth0", ""):
        with pytest.raises(ConfigError, match="--bind needs an IP address"):
            parse_bind(bad)


@pytest.mark.jsbsim  # the marker check counts `run` and `review` as flying
@pytest.mark.parametrize(
    ("args", "shown"),
    [
        (["run", "pitch_step", "--live", "connect:rerun+http://127.0.0.1:99999/proxy"], "--live"),
        (["run", "pitch_step", "--live", "connect:rerun+http://[::1:9876/proxy"], "closing ]"),
        (["run", "pitch_step", "--live", "serve:99999"], "serve:PORT needs a port 1-65534"),
        (["run", "pitch_step", "--live", "serve:65535"], "serve:PORT needs a port 1-65534"),
        (["run", "pitch_step", "--live", "serve", "--bind", "localhost"], "--bind"),
        (["run", "pitch_step", "--bind", "127.0.0.1"], "--bind applies to --live spawn"),
        (["fly", "pitch_step", "--input", "keyboard", "--bind", "::1"], "--bind applies to --live spawn"),
        (["review", ".", "--url", "rerun+http://127.0.0.1:99999/proxy"], "--url"),
        (["review", ".", "--url", "rerun+http://[::1/proxy"], "closing ]"),
        (["review", ".", "--bind", "::1"], "--bind applies to --spawn and --serve"),
    ],
)
def test_bad_addresses_are_one_line_and_exit_2(pitl_main, one_line_exit_2, tmp_path, args, shown) -> None:
    res = pitl_main(*args, cwd=tmp_path)
    one_line_exit_2(res, shown)
    assert not list(tmp_path.rglob("*.mcap"))  # refused before anything flew


class SilentViewer:
    """A TCP server that answers the HTTP/2 preface with its SETTINGS (as a gRPC server does),
    then never reads or writes again: rerun's stream to it can never be delivered."""

    def __init__(self) -> None:
        self.sock = socket.socket()
        self.sock.bind(("127.0.0.1", 0))
        self.sock.listen(16)
        self.port = self.sock.getsockname()[1]
        self.url = f"rerun+http://127.0.0.1:{self.port}/proxy"
        self.held: list[socket.socket] = []
        threading.Thread(target=self._serve, daemon=True).start()

    def _serve(self) -> None:
        while True:
            try:
                conn, _ = self.sock.accept()
            except OSError:
                return
            self.held.append(conn)
            conn.settimeout(5)
            try:
                conn.recv(24)
                conn.sendall(bytes([0, 0, 0, 4, 0, 0, 0, 0, 0]))  # an empty SETTINGS frame
            except OSError:
                pass

    def close(self) -> None:
        self.sock.close()
        for conn in self.held:
            conn.close()


@pytest.fixture
def silent_viewer():
    viewer = SilentViewer()
    yield viewer
    viewer.close()


@pytest.mark.jsbsim
def test_a_stream_to_nowhere_is_refused_at_once(
    pitl, free_port, tmp_path, pitch_step_logs, one_line_exit_2
) -> None:
    url = f"rerun+http://127.0.0.1:{free_port()}/proxy"
    start = time.monotonic()
    res = pitl("run", "pitch_step", "--realtime", "--duration", "1", "--live", f"connect:{url}", "--out", tmp_path,
               timeout=60)  # fmt: skip
    assert time.monotonic() - start < 30
    one_line_exit_2(res, "no Rerun viewer listens at", "Connection refused")
    assert not list(tmp_path.glob("*.mcap"))
    never = socket.socket()
    never.bind(("127.0.0.1", 0))
    never.listen(1)  # accepts (the kernel's backlog) and never answers
    try:
        res = pitl(
            "review",
            pitch_step_logs,
            "--url",
            f"rerun+http://127.0.0.1:{never.getsockname()[1]}/proxy",
            timeout=60,
        )
    finally:
        never.close()
    one_line_exit_2(res, "does not answer as a Rerun viewer")


@pytest.mark.jsbsim
def test_a_viewer_that_stops_answering_does_not_hold_pitl(pitl_script, silent_viewer, tmp_path) -> None:
    """It passes the probe, then takes nothing: the run ends, the stream's close is bounded."""
    start = time.monotonic()
    res = subprocess.run(
        [pitl_script, "run", "pitch_step", "--realtime", "--duration", "1", "--live", f"connect:{silent_viewer.url}",
         "--out", tmp_path],
        capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    took = time.monotonic() - start
    assert res.returncode == 0, res.stderr
    assert took < 45, took  # start-up, 1 s of flight, at most CLOSE_TIMEOUT_S of closing (was: for ever)
    from sim.logs.run_log import load_run

    log = load_run(tmp_path / "pitch_step_c172p_exact.mcap")
    assert log.complete and log.status == "completed"


@pytest.mark.jsbsim
@pytest.mark.parametrize("signum", [signal.SIGTERM, signal.SIGINT])
def test_a_signal_mid_flight_to_a_silent_viewer_is_130_with_a_finished_log(
    pitl_script, silent_viewer, tmp_path, signum
) -> None:
    proc = subprocess.Popen(
        [pitl_script, "run", "pitch_step", "--realtime", "--duration", "60", "--live", f"connect:{silent_viewer.url}",
         "--out", tmp_path],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    partial = tmp_path / "pitch_step_c172p_exact.mcap.partial"
    deadline = time.monotonic() + 60
    while not partial.exists():  # flying
        assert proc.poll() is None and time.monotonic() < deadline, proc.stderr.read() if proc.stderr else ""
        time.sleep(0.05)
    proc.send_signal(signum)
    signalled = time.monotonic()
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert time.monotonic() - signalled < 20  # the close is bounded (CLOSE_TIMEOUT_S)
    from sim.logs.run_log import load_run

    log = load_run(tmp_path / "pitch_step_c172p_exact.mcap")
    assert log.complete and log.status == "interrupted" and log.t_end < 50


def _only_loopback(sockets: set[tuple[str, int]], host: str = "127.0.0.1") -> None:
    assert sockets and all(address == host for address, _ in sockets), sockets


@pytest.mark.jsbsim
@pytest.mark.parametrize("bind", [None, "::1"])
def test_live_serve_listens_on_loopback_unless_bound_elsewhere(
    pitl_script, free_port, tmp_path, bind
) -> None:
    if bind == "::1" and not ipv6_loopback():
        pytest.skip("no IPv6 loopback here")
    port = free_port()
    extra = [] if bind is None else ["--bind", bind]
    proc = subprocess.Popen(
        [pitl_script, "run", "pitch_step", "--realtime", "--duration", "120", "--no-log",
         "--live", f"serve:{port}", *extra, "--out", tmp_path],
        stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    try:
        held = wait_for_sockets(
            proc.pid, lambda s: {port, port + 1} <= {p for _, p in s}, lambda: proc.poll() is None
        )
        assert proc.stderr is not None
        said = proc.stderr.readline()  # "live view: open ... in a browser": it streams
    finally:
        proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=60)
    err = said + err
    _only_loopback(held, bind or "127.0.0.1")
    assert proc.returncode == 130, err
    host = "[::1]" if bind else "127.0.0.1"
    assert (
        f"http://{host}:{port + 1}/?url=rerun%2Bhttp%3A%2F%2F" in err
    )  # the printed address is the real one


@pytest.mark.jsbsim
def test_review_serve_listens_on_loopback_and_stops_with_pitl(pitl_script, pitch_step_logs, tmp_path) -> None:
    from sim.review.server import is_listening

    if is_listening("127.0.0.1", 9876) or is_listening("127.0.0.1", 9090):
        pytest.skip("Rerun's ports 9876/9090 are taken on this machine")
    proc = subprocess.Popen(
        [pitl_script, "review", pitch_step_logs, "--serve"], cwd=tmp_path,
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    lines = []
    try:
        held = wait_for_sockets(
            proc.pid, lambda s: {9876, 9090} <= {p for _, p in s}, lambda: proc.poll() is None
        )
        assert proc.stdout is not None
        while not (lines and lines[-1].startswith("serving")):  # the runs are sent: it serves them
            line = proc.stdout.readline()
            assert line, f"pitl ended before serving: {lines}"
            lines.append(line)
    finally:
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=60)
    out = "".join(lines) + out
    _only_loopback(held)
    assert proc.returncode == 0 and "serving 3 runs at http://127.0.0.1:9090/" in out, (out, err)
    deadline = time.monotonic() + 20
    while is_listening("127.0.0.1", 9876):  # the server went with pitl
        assert time.monotonic() < deadline, "the review's server outlived pitl"
        time.sleep(0.05)


def test_a_viewer_that_listens_and_then_dies_is_no_viewer(monkeypatch, free_port) -> None:
    """The spawn race: with no display the native viewer binds its port, then exits ~10-50 ms
    later. A poll that caught it listening took it for a running viewer, and the run ended with
    a gRPC traceback (exit 3). Polling every millisecond catches that window nearly every time."""
    from sim.review.server import spawn_viewer

    for name in ("DISPLAY", "WAYLAND_DISPLAY", "WAYLAND_SOCKET"):
        monkeypatch.delenv(name, raising=False)
    for _ in range(3):
        with pytest.raises(
            ConfigError, match=r"--live spawn: the Rerun viewer did not start \(exit \d+; no display"
        ):
            spawn_viewer(free_port(), poll=0.001)


@pytest.mark.jsbsim
def test_live_spawn_without_a_display_is_one_line_under_load(pitl, tmp_path, one_line_exit_2) -> None:
    from sim.review.server import is_listening

    if is_listening("127.0.0.1", 9876):
        pytest.skip("a viewer listens on 9876 already (spawn would use it)")
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY", "WAYLAND_SOCKET")}
    burners = [
        subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(2)
    ]  # both cores busy
    try:
        res = pitl("run", "pitch_step", "--realtime", "--duration", "1", "--live", "spawn", "--out", tmp_path,
                   env=env, timeout=120)  # fmt: skip
    finally:
        for b in burners:
            b.kill()
            b.wait()
    one_line_exit_2(res, "--live spawn: the Rerun viewer did not start", "no display?")


def test_dask_local_listens_on_loopback_only() -> None:
    from sim.sweep.pool import DaskPool

    before = listening_sockets(os.getpid())
    pool = DaskPool(local_workers=1)
    try:
        held = listening_sockets(os.getpid()) - before
    finally:
        pool.close()
    _only_loopback(held)
    assert 8787 not in {p for _, p in held}  # no dashboard


@pytest.mark.jsbsim
@pytest.mark.slow
def test_no_socket_unless_asked(pitl_script, pitch_step_logs, tmp_path) -> None:
    commands = [
        ["run", "pitch_step", "--duration", "30", "--out", tmp_path / "run"],
        ["review", pitch_step_logs, "-o", tmp_path / "review.rrd"],
        ["sweep", "pitch_step", "--orders", "1-2", "--taus", "0.3", "--duration", "2", "--workers", "2",
         "--no-predict", "--out", tmp_path / "sweep"],
    ]  # fmt: skip
    for command in commands:
        proc = subprocess.Popen(
            [pitl_script, *command], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True
        )
        seen = sockets_while_running(proc)
        err = proc.stderr.read() if proc.stderr else ""
        assert proc.wait() == 0, (command, err)
        assert seen == set(), (command[0], seen)
    assert Path(tmp_path / "review.rrd").stat().st_size > 0
