"""Streams to a viewer that may not be there: a probe before, a bounded close after.

rerun-sdk 0.41's gRPC sink waits without bound in native code, deaf to SIGINT and SIGTERM
(the interpreter runs a signal handler only between bytecodes):

* ``connect_grpc`` to a port where nothing listens blocks ~5 s, and ``flush()`` (no timeout)
  then never returns;
* to a server that accepts connections and never answers, ``flush()`` returns but
  ``disconnect()`` and rerun's at-exit shutdown never do.

:func:`probe_viewer` refuses an address where nothing listens or nothing answers before
anything is sent; :func:`connect` waits for the connection interruptibly; :func:`close_stream` flushes in slices of :data:`FLUSH_SLICE_S` and disconnects in a daemon
thread, waiting at most its timeout and interruptibly, and takes rerun's at-exit shutdown off
while it waits, so that the process can always end.
"""

from __future__ import annotations

import atexit
import contextlib
import socket
import threading
import time
from typing import Any

from pilots.errors import ConfigError
from sim.review.viewer_address import ViewerAddress

PROBE_TIMEOUT_S = 3.0
"""Seconds :func:`probe_viewer` waits for a TCP connection."""
CONNECT_TIMEOUT_S = 60.0
"""Seconds :func:`connect` waits for rerun's connect to a viewer that answered the probe."""
CLOSE_TIMEOUT_S = 3.0
"""Seconds :func:`close_stream` waits for the stream to be delivered and closed."""
FLUSH_SLICE_S = 0.1
"""Longest single wait in native code (a signal is handled between two)."""


_PREFACE = b"PRI * HTTP/2.0\r\n\r\nSM\r\n\r\n" + bytes([0, 0, 0, 4, 0, 0, 0, 0, 0])
"""The HTTP/2 client preface and an empty SETTINGS frame: a gRPC server answers with its SETTINGS."""


def probe_viewer(address: ViewerAddress, flag: str, instead: str, timeout: float = PROBE_TIMEOUT_S) -> None:
    """Refuse ``address`` unless a gRPC server answers there within ``timeout`` s.

    Something must accept a TCP connection; for ``rerun+http`` it must also answer the HTTP/2
    preface with a SETTINGS frame, as a Rerun viewer does at once (a port that accepts and never
    answers would hold the stream's close for ever). A TLS address (``rerun``, ``rerun+https``)
    is checked by its TCP connection only.

    Parameters
    ----------
    address : ViewerAddress
        The viewer's address (:func:`sim.review.viewer_address.parse_viewer_url`).
    flag : str
        The option that gave it, named in the message.
    instead : str
        What to do instead, said in the message.
    timeout : float
        Seconds to wait for the connection, and again for the answer.

    Raises
    ------
    ConfigError
        Nothing listens there (refused, unreachable, unknown host), or no gRPC answer in time.
    """
    try:
        with socket.create_connection((address.host, address.port), timeout=timeout) as conn:
            if address.scheme != "rerun+http":
                return
            conn.sendall(_PREFACE)
            answer = b""
            while len(answer) < 9 and (chunk := conn.recv(9 - len(answer))):
                answer += chunk
    except TimeoutError:
        answer = b""
    except OSError as exc:
        why = exc.strerror or str(exc) or type(exc).__name__
        raise ConfigError(f"{flag}: no Rerun viewer listens at {address.url} ({why}): {instead}") from None
    if len(answer) < 9 or answer[3] != 4:  # the frame header of the server's SETTINGS
        raise ConfigError(
            f"{flag}: {address.url} accepts connections but does not answer as a Rerun viewer "
            f"(no gRPC answer within {timeout:g} s): {instead}"
        )


def connect(stream: Any, url: str, timeout: float = CONNECT_TIMEOUT_S) -> None:
    """``stream.connect_grpc(url)``, waited for interruptibly until it is done (at most ``timeout`` s).

    rerun's connect blocks in native code while it reaches the server; a signal meanwhile raises
    here. It is waited for to the end: a connect still under way when the stream is closed would
    attach its sink afterwards and hold the viewer's connection open (a busy machine took more
    than the 3 s once waited here, and a ``rerun --save`` sink then never ended).

    Parameters
    ----------
    stream : rerun.RecordingStream
    url : str
        A viewer's gRPC address (one that :func:`probe_viewer` found answering).
    timeout : float
        Seconds after which a connect that has not finished is refused.

    Raises
    ------
    ConfigError
        The connect did not finish within ``timeout`` s.
    """
    done = threading.Event()

    def run() -> None:
        try:
            stream.connect_grpc(url)
        finally:
            done.set()

    threading.Thread(target=run, name="pitl-rerun-connect", daemon=True).start()
    if not done.wait(timeout):
        raise ConfigError(f"{url}: the viewer answered but the connection was not made within {timeout:g} s")


def flush_within(stream: Any, seconds: float) -> bool:
    """Flush ``stream`` (a ``rerun.RecordingStream``), waiting at most ``seconds``; True if it finished.

    Parameters
    ----------
    stream : rerun.RecordingStream
    seconds : float
    """
    deadline = time.monotonic() + seconds
    while (left := deadline - time.monotonic()) > 0:
        try:
            stream.flush(timeout_sec=min(FLUSH_SLICE_S, left))
            return True
        except RuntimeError as exc:  # a timeout (try again), or a sink that broke
            if "timed out" not in str(exc).lower():
                return False
    return False


def close_stream(stream: Any, timeout: float = CLOSE_TIMEOUT_S) -> bool:
    """Flush and disconnect ``stream`` within ``timeout`` s; True if it was delivered and closed.

    A signal meanwhile raises as usual. A disconnect that has not returned by then is left to a
    daemon thread, with rerun's at-exit shutdown (which would wait for it too) taken off.

    Parameters
    ----------
    stream : rerun.RecordingStream
    timeout : float
    """
    import rerun as rr

    deadline = time.monotonic() + timeout
    delivered = flush_within(stream, timeout)
    done = threading.Event()

    def disconnect() -> None:
        with contextlib.suppress(RuntimeError):
            stream.disconnect()
        done.set()

    rr.unregister_shutdown()  # until the disconnect has returned: it would wait for it at exit
    threading.Thread(target=disconnect, name="pitl-rerun-disconnect", daemon=True).start()
    closed = done.wait(max(FLUSH_SLICE_S, deadline - time.monotonic()))
    if closed:
        atexit.register(rr.rerun_shutdown)
    return delivered and closed


__all__ = ["CLOSE_TIMEOUT_S", "CONNECT_TIMEOUT_S", "close_stream", "connect", "flush_within", "probe_viewer"]
