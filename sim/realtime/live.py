"""The live view: a recorder that tees a run's rows to a Rerun viewer while the log is written.

``--live`` modes (:func:`open_stream`):

* ``spawn``: start the native Rerun viewer (or use the one already listening on 9876) and
  stream to it; closing a viewer started so ends the run ``interrupted``;
* ``connect[:URL]``: stream to a running viewer or gRPC server (default
  ``rerun+http://127.0.0.1:9876/proxy``); refused when nothing listens there;
* ``serve[:PORT]``: start a gRPC server and the web viewer (open the printed address in a
  browser) on Rerun's ports 9876 and 9090, or PORT and PORT + 1; it ends with the run;
* ``none``: no view.

The viewer and the server are started by :mod:`sim.review.server` and listen on ``bind``
(127.0.0.1 unless told otherwise); :func:`close_live` delivers what is left within a bounded
time (:mod:`sim.review.connection`), so a viewer that went away never holds pitl.

:class:`LiveRecorder` hands every block of rows to the log first (the log is never
decimated), then sends the view's signals (θ, command, error, stick, elevator) on the
``sim_time`` timeline under the entity paths of ``pitl review`` (``/run/<name>/<group>/<signal>``,
:func:`sim.review.recording.group_of`), and the aircraft's pose in the 3D view through
``sim.review.recording``'s pose code. The flying blueprint (:func:`flying_blueprint`) shows the
last :data:`WINDOW_S` seconds, following the newest data.

Streaming never slows a paced run below real time: the view's share of each block is timed,
and when it takes more than :data:`VIEW_BUDGET` of the block's simulated span, or the pacer
reports a late step while the view took a good part of that budget, the view keeps every 2nd,
4th, ... row (up to :data:`MAX_STRIDE`); when there is room again it goes back to full rate.
"""

from __future__ import annotations

import subprocess
import time
from types import SimpleNamespace
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np

from pilots.errors import ConfigError
from sim.engine.run import RunStopped
from sim.logs.encoding import local_frame, local_positions
from sim.review.connection import CLOSE_TIMEOUT_S, close_stream, connect, probe_viewer
from sim.review.recording import PALETTE, TIMELINE, group_of, log_spatial
from sim.review.server import ViewerServer, serve_web, spawn_viewer, stop
from sim.review.viewer_address import DEFAULT_BIND, client_host, grpc_url, parse_port, parse_viewer_url

if TYPE_CHECKING:
    from sim.engine.run import RunRecorder
    from sim.engine.spec import RunSpec
    from sim.realtime.pacing import Pacer

LIVE_MODES = ("spawn", "connect", "serve", "none")
APP_ID = "pitl_live"
DEFAULT_URL = "rerun+http://127.0.0.1:9876/proxy"
SERVE_PORT, WEB_PORT = 9876, 9090
"""``--live serve``: Rerun's default gRPC and web-viewer ports (``serve:PORT``: PORT and PORT + 1)."""
WINDOW_S = 10.0
"""Seconds of history in the flying view."""
VIEW_SIGNALS = ("command", "theta", "error", "pilot_output", "elevator_cmd", "gs_dev_ft")
"""The signals streamed to the live view (those the run has)."""
LIVE_FLUSH_S = 0.05
"""Block length (simulated s) of a live run's rows to the recorder (the view batches them:
:data:`VIEW_EVERY_S`)."""
VIEW_BUDGET = 0.25
"""Largest share of a block's simulated span the view may take before it is decimated."""
MAX_STRIDE = 32
VIEW_EVERY_S = 0.1
"""The view's signals are sent in batches of this much simulated time (fewer, larger messages:
a browser viewer keeps up with them)."""
SPATIAL_EVERY_S = 0.5
"""The pose and trajectory are sent in batches of this much simulated time."""
TRAJECTORY_EVERY_S = 0.5
"""Spacing of the trajectory points of the live 3D view."""


def parse_live(text: str) -> tuple[str, str | None]:
    """``"connect:URL"`` -> ``("connect", URL)``; ``"serve:9877"`` -> ``("serve", "9877")``.

    Parameters
    ----------
    text : str
        A ``--live`` value: ``spawn``, ``connect[:URL]``, ``serve[:PORT]`` or ``none``.

    Raises
    ------
    ConfigError
        An unknown mode, a URL that is not a viewer address
        (:func:`sim.review.viewer_address.parse_viewer_url`), a port that is not 1-65534 (PORT
        and PORT + 1 are used), or an argument given to a mode that takes none.
    """
    mode, sep, arg = str(text).partition(":")
    if mode not in LIVE_MODES:
        raise ConfigError(f"--live must be one of spawn, connect[:URL], serve[:PORT], none, got {text!r}")
    if sep and mode in ("spawn", "none"):
        raise ConfigError(f"--live {mode} takes no argument, got {text!r}")
    if mode == "serve" and sep:
        parse_port(arg, "--live serve:PORT", high=65534)
    if mode == "connect" and sep:
        parse_viewer_url(arg, "--live connect:URL")
    return mode, (arg or None)


class LiveStream(NamedTuple):
    """What :func:`open_stream` opened (:func:`close_live` closes it).

    Attributes
    ----------
    stream : rerun.RecordingStream or None
        The stream (None for ``--live none``).
    url : str or None
        Where the data goes (the gRPC address).
    viewer : subprocess.Popen or None
        The viewer process ``--live spawn`` started (None if it used a running one).
    server : ViewerServer or None
        The gRPC + web-viewer server ``--live serve`` started.
    """

    stream: Any
    url: str | None
    viewer: subprocess.Popen | None
    server: ViewerServer | None = None


CONNECT_INSTEAD = "start a viewer first (rerun), or use --live spawn or --live serve"


def open_stream(text: str, recording_id: str | None = None, bind: str = DEFAULT_BIND) -> LiveStream:
    """A Rerun RecordingStream for ``--live`` mode ``text``, its URL and the process pitl started.

    Parameters
    ----------
    text : str
        A ``--live`` value (:func:`parse_live`).
    recording_id : str, optional
        The recording id (a fresh one if None).
    bind : str
        Where ``spawn``'s viewer and ``serve``'s server listen (this machine only by default).

    Returns
    -------
    LiveStream
        All None for ``none``.

    Raises
    ------
    ConfigError
        ``spawn``: the viewer could not start (no display?); ``connect``: nothing listens at
        the URL; ``serve``: a port is in use or the server could not start.
    """
    mode, arg = parse_live(text)
    if mode == "none":
        return LiveStream(None, None, None)
    import rerun as rr

    viewer = server = None
    if mode == "spawn":
        viewer = spawn_viewer(SERVE_PORT, bind)
        url = grpc_url(client_host(bind), SERVE_PORT)
    elif mode == "connect":
        address = parse_viewer_url(arg or DEFAULT_URL, "--live connect:URL")
        probe_viewer(address, f"--live {text}", CONNECT_INSTEAD)
        url = address.url
    else:
        port = int(arg) if arg else SERVE_PORT
        server = serve_web(port, port + 1 if arg else WEB_PORT, bind, flag=f"--live {text}")
        url = server.grpc_url
    try:
        rec = rr.RecordingStream(APP_ID, recording_id=recording_id)
        connect(rec, url)
    except BaseException:  # a signal meanwhile: the server goes (a spawned viewer's window stays)
        if server is not None:
            stop(server.process)
        raise
    return LiveStream(rec, url, viewer, server)


def close_live(live: LiveStream, timeout: float = CLOSE_TIMEOUT_S) -> bool:
    """Deliver and close a live stream within ``timeout`` s, then stop the server pitl started.

    A viewer that went away, or one that accepts the connection and never answers, costs at
    most ``timeout`` s (:func:`sim.review.connection.close_stream`); a signal meanwhile raises.

    Parameters
    ----------
    live : LiveStream
        What :func:`open_stream` opened.
    timeout : float
        Seconds to wait at most.

    Returns
    -------
    bool
        Whether everything was delivered (True for ``none``).
    """
    if live.stream is None:
        return True
    try:
        return close_stream(live.stream, timeout)
    finally:
        if live.server is not None:
            stop(live.server.process)


def flying_blueprint(name: str, glide: bool = False):
    """θ against its command, the error, the stick, a 10-s window following the data, and 3D.

    Parameters
    ----------
    name : str
        The run's entity name.
    glide : bool
        Add the glide-slope deviation (an approach).
    """
    import rerun.blueprint as rrb

    window = rrb.TimeRange(
        start=rrb.TimeRangeBoundary.cursor_relative(seconds=-WINDOW_S),
        end=rrb.TimeRangeBoundary.cursor_relative(),
    )
    legend = rrb.PlotLegend(corner=rrb.Corner2D.LeftTop, visible=True)

    def plot(title: str, *signals: str):
        return rrb.TimeSeriesView(
            origin="/run",
            name=title,
            contents=[f"/run/{name}/{group_of(s)}/{s}" for s in signals],
            time_ranges=rrb.VisibleTimeRange(TIMELINE, start=window.start, end=window.end),
            axis_x=rrb.TimeAxis(view_range=window),
            plot_legend=legend,
        )

    first = plot("glide-slope deviation (ft)", "gs_dev_ft") if glide else None
    plots = [
        plot("pitch attitude θ and command (deg)", "theta", "command"),
        plot("tracking error (deg)", "error"),
        plot("stick: pilot output and elevator (norm)", "pilot_output", "elevator_cmd"),
    ]
    if first is not None:
        plots.insert(0, first)
    spatial = rrb.Spatial3DView(
        origin="/", name="3D (local frame, m)", contents=["/world/**", f"/run/{name}/**"]
    )
    return rrb.Blueprint(
        rrb.Horizontal(rrb.Vertical(*plots), spatial, column_shares=[3, 2]),
        rrb.TimePanel(timeline=TIMELINE, play_state="following"),
        rrb.SelectionPanel(state="collapsed"),
        rrb.BlueprintPanel(state="collapsed"),
        collapse_panels=False,
    )


class ViewerClosed(RunStopped):
    """The spawned viewer was closed during a run: the run ends ``interrupted``."""


class LiveRecorder:
    """Tee a run's rows to a Rerun stream after handing them to ``inner`` (module docstring).

    Parameters
    ----------
    inner : RunRecorder or None
        The log's recorder (e.g. :class:`sim.realtime.recorder.PacedMcapRecorder`).
    stream : rerun.RecordingStream
        Where the view goes (:func:`open_stream`).
    name : str
        The run's entity name (``/run/<name>/...``).
    pacer : Pacer, optional
        A paced run's pacer: a late step makes the view decimate.
    clock : callable
        Wall clock (s) that times the view's work.
    viewer : subprocess.Popen, optional
        The viewer process to watch: when it has exited (the person closed it), the next
        block raises :class:`ViewerClosed`, which ends the run ``interrupted`` (once; the
        log then gets every row as usual).
    """

    def __init__(
        self,
        inner: RunRecorder | None,
        stream,
        name: str,
        pacer: Pacer | None = None,
        clock=time.perf_counter,
        viewer: subprocess.Popen | None = None,
    ) -> None:
        self.inner, self.stream, self.name, self.pacer, self.clock = inner, stream, name, pacer, clock
        self.viewer = viewer
        self.stride = 1
        self.rows_seen = 0
        self.rows_sent = 0
        self.max_stride = 1
        self._next = 0  # index (in the run) of the next row the view takes
        self._trajectory: list[np.ndarray] = []
        self._scalars: list[np.ndarray] = []  # rows picked for the view, not sent yet
        self._poses: list[np.ndarray] = []
        self._covered = self._spent = 0.0  # simulated span and view time since the last send

    # -- RunRecorder ------------------------------------------------------------------------
    def begin(self, spec: RunSpec, columns: list[tuple[str, str]], engine: str) -> None:
        """Begin the log; send the blueprint and the series' styles to the viewer.

        Parameters
        ----------
        spec : RunSpec
            The run.
        columns : list of (str, str)
            The logged columns' (name, unit).
        engine : str
            The executor that flies the run.
        """
        import rerun as rr

        if self.inner is not None:
            self.inner.begin(spec, columns, engine)
        self.spec, self.dt, self._spec_dict = spec, spec.dt, spec.to_dict()
        self._frame = local_frame(spec.config)[0]
        names = [n for n, _ in columns]
        self._columns = {s: names.index(s) for s in VIEW_SIGNALS if s in names}
        self._pose_columns = {
            s: names.index(s) for s in ("time", "lat", "lon", "altitude", "theta", "phi", "psi")
        }
        glide = spec.config["task"]["type"] == "glide_path"
        if not glide:
            self._columns.pop("gs_dev_ft", None)
        rec = self.stream
        rec.send_blueprint(flying_blueprint(self.name, glide))
        rec.log("/", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
        for j, signal in enumerate(self._columns):
            rec.log(
                self._path(signal),
                rr.SeriesLines(colors=[PALETTE[j % len(PALETTE)]], names=[signal], widths=[2.0]),
                static=True,
            )
        self._spatial_world: dict[str, int] = {}

    def write(self, rows: np.ndarray) -> None:
        """Hand the block to the log, then send (a decimation of) it to the view.

        Parameters
        ----------
        rows : numpy.ndarray
            A (rows, columns) block.
        """
        if self.viewer is not None and self.viewer.poll() is not None:
            self.viewer = None  # raised once: the rows go to the log when the run finishes
            raise ViewerClosed("the Rerun viewer was closed")
        if self.inner is not None:
            self.inner.write(rows)
        n = rows.shape[0]
        start = self.rows_seen
        self.rows_seen += n
        t0 = self.clock()
        picked = np.arange(self._next - start, n, self.stride) if self._next - start < n else np.arange(0)
        if picked.size:
            self._next = start + int(picked[-1]) + self.stride
            self._scalars.append(rows[picked])
            self._poses.append(rows[picked])
            self.rows_sent += picked.size
        self._covered += n * self.dt
        self._spent += self.clock() - t0
        if self._covered >= VIEW_EVERY_S - self.dt / 2:
            self._flush(force=False)

    def _flush(self, force: bool) -> None:
        """Send the rows kept for the view (the pose every :data:`SPATIAL_EVERY_S`); adapt the stride."""
        t0 = self.clock()
        if self._scalars:
            self._send_scalars(np.concatenate(self._scalars))
            self._scalars = []
        if self._poses and (force or self._poses_span() >= SPATIAL_EVERY_S - self.dt / 2):
            self._send_spatial(np.concatenate(self._poses))
            self._poses = []
        self._adapt(self._spent + self.clock() - t0, self._covered)
        self._spent = self._covered = 0.0

    def _poses_span(self) -> float:
        return float(self._poses[-1][-1, 0] - self._poses[0][0, 0]) + self.dt

    def end(self, status: str, reason: str, t_end: float, metrics: dict[str, Any]) -> None:
        """End the log (its metrics with the view's figures) and tell the viewer how the run ended.

        Parameters
        ----------
        status, reason : str
            The run's outcome.
        t_end : float
            Simulated time of the last row, s.
        metrics : dict
            The run's metrics (``live_view`` is added).
        """
        import rerun as rr

        if self._scalars or self._poses:
            self._flush(force=True)
        metrics["live_view"] = self.stats()
        if self.inner is not None:
            self.inner.end(status, reason, t_end, metrics)
        if self.viewer is not None and self.viewer.poll() is not None:
            return  # the spawned viewer was closed: nobody to tell (the log is finished)
        self.stream.log(
            f"/run/{self.name}/status",
            rr.TextDocument(f"{status}: {reason} (t = {t_end:.2f} s)"),
            static=True,
        )  # delivered by close_live, bounded: a viewer that went away cannot hold the run

    # -- the view ---------------------------------------------------------------------------
    def stats(self) -> dict[str, Any]:
        """Rows logged, rows sent to the view, the largest decimation stride used."""
        return {"rows": self.rows_seen, "rows_sent": self.rows_sent, "max_stride": self.max_stride}

    def _path(self, signal: str) -> str:
        return f"/run/{self.name}/{group_of(signal)}/{signal}"

    def _send_scalars(self, block: np.ndarray) -> None:
        import rerun as rr

        index = [rr.TimeColumn(TIMELINE, duration=block[:, 0])]
        for signal, col in self._columns.items():
            rr.send_columns(
                self._path(signal),
                indexes=index,
                columns=rr.Scalars.columns(scalars=block[:, col]),
                recording=self.stream,
            )

    def _send_spatial(self, block: np.ndarray) -> None:
        pose = SimpleNamespace(
            signals={s: block[:, c] for s, c in self._pose_columns.items()}, spec=self._spec_dict
        )
        log_spatial(self.stream, pose, self.name, PALETTE[0], self._spatial_world)  # pose (and the runway)
        self._log_trajectory(block)

    def _log_trajectory(self, block: np.ndarray) -> None:
        """The flown path so far, one point per :data:`TRAJECTORY_EVERY_S` (overwrites the block's)."""
        import rerun as rr

        c, frame = self._pose_columns, self._frame
        every = max(1, round(TRAJECTORY_EVERY_S / self.dt))
        keep = np.round(block[:, c["time"]] / self.dt).astype(np.int64) % every == 0
        if keep.any():
            b = block[keep]
            self._trajectory.append(
                local_positions(frame, b[:, c["lat"]], b[:, c["lon"]], b[:, c["altitude"]])
            )
        last = block[-1:]
        points = np.vstack(
            [
                *self._trajectory,
                local_positions(frame, last[:, c["lat"]], last[:, c["lon"]], last[:, c["altitude"]]),
            ]
        )
        self.stream.log(
            f"/run/{self.name}/trajectory",
            rr.LineStrips3D([points], colors=[PALETTE[0]], radii=[0.5]),
            static=True,
        )

    def _adapt(self, spent: float, span: float) -> None:
        """Decimate more when the view took too long or the pacer is late; less when there is room."""
        late = self.pacer is not None and self.pacer.last_lateness > self.pacer.overrun_s
        if spent > VIEW_BUDGET * span or (late and spent > 0.4 * VIEW_BUDGET * span):
            self.stride = min(MAX_STRIDE, self.stride * 2)
        elif spent < 0.4 * VIEW_BUDGET * span and self.stride > 1:
            self.stride = max(1, self.stride // 2)
        self.max_stride = max(self.max_stride, self.stride)


def describe(text: str, live: LiveStream) -> str:
    """One line saying where the live view is (for ``serve``: the web viewer's address).

    Parameters
    ----------
    text : str
        The ``--live`` value.
    live : LiveStream
        What :func:`open_stream` opened for it.
    """
    if live.server is not None:
        return f"live view: open {live.server.web_url} in a browser"
    return f"live view: {parse_live(text)[0]} ({live.url})"


__all__ = [
    "LIVE_FLUSH_S",
    "LIVE_MODES",
    "LiveRecorder",
    "LiveStream",
    "ViewerClosed",
    "close_live",
    "describe",
    "flying_blueprint",
    "open_stream",
    "parse_live",
]
