"""The one way pitl starts a listening Rerun process: the native viewer or a gRPC + web-viewer server.

Both are rerun-sdk's own ``rerun`` binary (:func:`viewer_executable`), started with ``--bind``
(by default :data:`sim.review.viewer_address.DEFAULT_BIND`, this machine only) and waited for
by :func:`start_rerun`: every port must accept connections and the process must then stay
alive for :data:`SETTLE_S`. The native viewer binds its gRPC port *before* it opens its window,
and where no window can open (no display) it exits some 10-50 ms later, more on a loaded
machine; a process that listened once is therefore not taken for a running viewer.

* :func:`spawn_viewer`: the native viewer (``--live spawn``, ``review --spawn``), in a session
  of its own so that Ctrl-C in the terminal stops pitl and not the viewer; it outlives pitl.
* :func:`serve_web`: ``rerun --serve-web`` (``--live serve``, ``review --serve``): pitl streams
  to it and stops it when it is done (:func:`stop`); on Linux it also ends when pitl dies.
"""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import NamedTuple
from urllib.parse import quote

from pilots.errors import ConfigError
from sim.parent_watch import signal_on_parent_death
from sim.review.viewer_address import DEFAULT_BIND, client_host, grpc_url, url_host

SETTLE_S = 1.0
"""Seconds a started Rerun process must stay alive after it listens (see the module docstring)."""
START_TIMEOUT_S = 20.0
"""Seconds a started Rerun process has to listen on every port."""
POLL_S = 0.05
"""Interval of the checks while waiting."""


def viewer_executable() -> Path:
    """The Rerun binary that rerun-sdk ships (``rerun_cli/rerun``).

    Not the ``rerun`` console script: that is a Python wrapper which runs the binary as a
    child, so stopping the wrapper would leave the viewer running. ``RERUN_CLI_PATH``
    overrides it, as for the wrapper.
    """
    override = os.environ.get("RERUN_CLI_PATH")
    if override:
        return Path(override)
    import rerun_cli

    return Path(rerun_cli.__file__).with_name("rerun.exe" if sys.platform == "win32" else "rerun")


def is_listening(host: str, port: int, timeout: float = 0.2) -> bool:
    """Whether something accepts TCP connections at ``host``:``port``.

    Parameters
    ----------
    host : str
        An IP address or host name.
    port : int
    timeout : float
        Seconds to wait for the connection.
    """
    try:
        socket.create_connection((host, port), timeout=timeout).close()
    except OSError:
        return False
    return True


def _end_with_parent() -> Callable[[], None] | None:
    """A ``preexec_fn`` that has Linux stop the child (SIGTERM) when pitl dies; None elsewhere."""
    return signal_on_parent_death(signal.SIGTERM)


def start_rerun(
    arguments: Sequence[str],
    host: str,
    ports: Sequence[int],
    *,
    flag: str,
    failure: str,
    end_with_pitl: bool,
    timeout: float = START_TIMEOUT_S,
    settle: float = SETTLE_S,
    poll: float = POLL_S,
) -> subprocess.Popen:
    """Start the Rerun binary with ``arguments``; return it once it listens and stays up.

    Parameters
    ----------
    arguments : sequence of str
        The binary's arguments (``--bind`` among them).
    host : str
        Where this machine reaches its ports.
    ports : sequence of int
        Every port it must listen on.
    flag : str
        The option that asked for it, named in the error.
    failure : str
        What to say when it does not start (the likely cause and what to use instead), with
        ``{how}`` where its exit code goes.
    end_with_pitl : bool
        Stop it when pitl dies (a server); otherwise it is left running (a viewer window).
    timeout : float
        Seconds to wait for every port.
    settle : float
        Seconds it must then stay alive.
    poll : float
        Interval of the checks, s.

    Raises
    ------
    ConfigError
        It exited, or did not listen within ``timeout`` s (it is stopped).
    """
    process = subprocess.Popen(
        [str(viewer_executable()), *map(str, arguments)],
        stdin=subprocess.DEVNULL,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,  # Ctrl-C in the terminal reaches pitl, which ends it in order
        preexec_fn=_end_with_parent() if end_with_pitl else None,  # prctl only: safe after fork
    )
    try:
        _wait_until_up(process, host, ports, timeout, settle, poll)
    except _NotStarted as exc:
        stop(process)
        how = "did not listen in time" if exc.code is None else f"exit {exc.code}"
        raise ConfigError(f"{flag}: {failure.format(how=how)}") from None
    except BaseException:
        stop(process)
        raise
    return process


def _wait_until_up(
    process: subprocess.Popen, host: str, ports: Sequence[int], timeout: float, settle: float, poll: float
) -> None:
    deadline = time.monotonic() + timeout
    waiting = list(ports)
    up_since = None
    while up_since is None or time.monotonic() - up_since < settle:
        if process.poll() is not None or time.monotonic() > deadline:
            raise _NotStarted(process.poll())
        waiting = [p for p in waiting if not is_listening(host, p)]
        if not waiting and up_since is None:
            up_since = time.monotonic()
        time.sleep(poll)
    if process.poll() is not None:
        raise _NotStarted(process.poll())


class _NotStarted(Exception):
    def __init__(self, code: int | None) -> None:
        self.code = code


def spawn_viewer(
    port: int,
    bind: str = DEFAULT_BIND,
    *,
    flag: str = "--live spawn",
    instead: str = "use --live serve and a browser, or --live connect:URL",
    poll: float = POLL_S,
) -> subprocess.Popen | None:
    """Start the native Rerun viewer listening on ``bind``:``port`` (None if one listens there already).

    Parameters
    ----------
    port : int
        The viewer's gRPC port.
    bind : str
        The address it listens on.
    flag : str
        The option that asked for the viewer, named in the error.
    instead : str
        What to use instead, said in the error.
    poll : float
        Interval of the checks while waiting, s.

    Raises
    ------
    ConfigError
        The viewer exited, or did not listen in time (no display?).
    """
    host = client_host(bind)
    if is_listening(host, port):
        return None
    arguments = ["--bind", bind, "--port", port, "--hide-welcome-screen"]
    failure = "the Rerun viewer did not start ({how}; no display?): " + instead
    return start_rerun(arguments, host, [port], flag=flag, failure=failure, end_with_pitl=False, poll=poll)


class ViewerServer(NamedTuple):
    """A running ``rerun --serve-web`` (:func:`serve_web`).

    Attributes
    ----------
    process : subprocess.Popen
        The server.
    grpc_url : str
        Where pitl (or a native viewer) sends to it.
    web_url : str
        The web viewer's address, connected to ``grpc_url``.
    """

    process: subprocess.Popen
    grpc_url: str
    web_url: str


def serve_web(grpc_port: int, web_port: int, bind: str = DEFAULT_BIND, *, flag: str) -> ViewerServer:
    """Start a Rerun gRPC server and web viewer on ``bind``, ports ``grpc_port`` and ``web_port``.

    The server keeps what it receives (up to Rerun's server memory limit, 1 GiB) for viewers
    that connect later; :func:`stop` ends it.

    Parameters
    ----------
    grpc_port, web_port : int
        Its ports.
    bind : str
        The address it listens on.
    flag : str
        The option that asked for it, named in the error.

    Raises
    ------
    ConfigError
        A port is in use, or the server did not start (an address that is not this machine's).
    """
    host = client_host(bind)
    for port in (grpc_port, web_port):
        if is_listening(host, port):
            raise ConfigError(f"{flag}: port {port} is in use on {host}: choose another")
    arguments = ["--serve-web", "--bind", bind, "--port", grpc_port, "--web-viewer-port", web_port]
    failure = f"the Rerun server did not start on {bind} ({{how}}; is it an address of this machine?)"
    process = start_rerun(
        arguments, host, [grpc_port, web_port], flag=flag, failure=failure, end_with_pitl=True, settle=0.0
    )
    grpc = grpc_url(host, grpc_port)
    web = f"http://{url_host(host)}:{web_port}/?url={quote(grpc, safe='')}"
    return ViewerServer(process, grpc, web)


def stop(process: subprocess.Popen, timeout: float = 10.0) -> None:
    """End a Rerun process pitl started: SIGTERM, then SIGKILL after ``timeout`` s.

    Parameters
    ----------
    process : subprocess.Popen
    timeout : float
    """
    if process.poll() is None:
        process.terminate()
    try:
        process.wait(timeout=timeout)
    except subprocess.TimeoutExpired:
        process.kill()
        process.wait()


__all__ = [
    "SETTLE_S",
    "ViewerServer",
    "is_listening",
    "serve_web",
    "spawn_viewer",
    "start_rerun",
    "stop",
    "viewer_executable",
]
