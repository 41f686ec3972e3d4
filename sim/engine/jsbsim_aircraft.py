"""A quiet, sandboxed JSBSim aircraft with checked, cached property access.

* Silent: ``JSBSIM_DEBUG=0`` is set before the first ``FGFDMExec`` and a do-nothing
  logger is installed (per thread), so nothing reaches stdout/stderr.
* Sandboxed: JSBSim output files go to the run's output folder only
  (``set_output_path`` before ``load_model``) and input sockets are disabled.
* Checked: every property is looked up in the model's catalogue; a typo raises
  :class:`PropertyError` instead of silently creating a new property.
* Fast: property nodes are cached (``get_double_value``/``set_double_value``).
"""

from __future__ import annotations

import os
import threading
from dataclasses import dataclass
from pathlib import Path

os.environ.setdefault("JSBSIM_DEBUG", "0")

import jsbsim

from pilots.errors import ConfigError, PropertyError, TrimError

_local = threading.local()


class _QuietLogger(jsbsim.FGLogger):
    """Swallows every JSBSim log message."""

    def set_level(self, level):
        pass

    def file_location(self, filename, line):
        pass

    def message(self, message):
        pass

    def format(self, fmt):
        pass

    def flush(self):
        pass


def _silence() -> None:
    if not getattr(_local, "quiet", False):
        jsbsim.set_logger(_QuietLogger())
        _local.quiet = True


@dataclass(frozen=True)
class InitialCondition:
    """Where and how the aircraft starts (set in JSBSim's required order)."""

    latitude_deg: float
    longitude_deg: float
    terrain_elevation_ft: float
    altitude_ft: float
    speed_kts: float
    gamma_deg: float
    heading_deg: float
    flaps: float = 0.0
    gear: float = 1.0


def _writes_files(fdm: jsbsim.FGFDMExec) -> bool:
    """Whether the loaded model declares an output file (``get_output_filename`` is ``""`` past the last)."""
    return any(fdm.get_output_filename(i) for i in range(_MAX_OUTPUTS))


_MAX_OUTPUTS = 64
"""Output directives looked at per model (the shipped aircraft declare at most one)."""


def _open_files() -> dict[str, int]:
    """Path -> descriptor of every file this process has open (Linux: ``/proc/self/fd``; else empty)."""
    found = {}
    try:
        fds = os.listdir("/proc/self/fd")
    except OSError:
        return {}
    for fd in fds:
        try:
            found[os.readlink(f"/proc/self/fd/{fd}")] = int(fd)
        except OSError:  # the descriptor listdir itself used
            pass
    return found


class JSBSimAircraft:
    """One fresh JSBSim FDM for one run.

    Parameters
    ----------
    model : str
        JSBSim aircraft model name (e.g. ``"c172p"``).
    output_dir : path
        The only folder JSBSim may write to; created only if the model writes files (some
        aircraft declare CSV outputs), so a run of a model that writes nothing leaves no folder.
    dt : float
        Integration step in s.
    root_dir : path, optional
        JSBSim data root; defaults to the data shipped with the jsbsim package.
    """

    def __init__(
        self, model: str, output_dir: str | os.PathLike, dt: float, root_dir: str | os.PathLike | None = None
    ) -> None:
        _silence()
        self.model = model
        self.dt = dt
        self.output_dir = Path(output_dir).resolve()
        root = str(root_dir) if root_dir is not None else jsbsim.get_default_root_dir()
        fdm = jsbsim.FGFDMExec(root, None)
        fdm.set_debug_level(0)
        fdm.set_output_path(str(self.output_dir))
        if not fdm.load_model(model):
            raise ConfigError(f"JSBSim could not load aircraft model {model!r}")
        if _writes_files(fdm):
            self.output_dir.mkdir(parents=True, exist_ok=True)  # JSBSim opens its files in run_ic
        fdm.disable_input()
        fdm.set_dt(dt)
        self.fdm = fdm
        self._manager = fdm.get_property_manager()
        self._catalog = {}
        for entry in fdm.get_property_catalog():
            name, _, mode = entry.rpartition(" (")
            self._catalog[name] = mode.rstrip(")")
        self._nodes: dict[str, object] = {}

    # -- properties -------------------------------------------------------------------
    def has(self, name: str) -> bool:
        """Whether the model has property ``name``."""
        return name in self._catalog or self._manager.hasNode(name)

    def node(self, name: str, writable: bool = False):
        """Cached property node; raises :class:`PropertyError` for an unknown name."""
        key = (name, writable)
        node = self._nodes.get(key)
        if node is None:
            if not self.has(name):
                raise PropertyError(f"aircraft {self.model!r} has no property {name!r}")
            if writable and "W" not in self._catalog.get(name, "RW"):
                raise PropertyError(f"property {name!r} of aircraft {self.model!r} is read-only")
            node = self._manager.get_node(name, False)
            self._nodes[key] = node
        return node

    def get(self, name: str) -> float:
        """Read a property."""
        return self.node(name).get_double_value()

    def set(self, name: str, value: float) -> None:
        """Write a property that exists and is writable."""
        self.node(name, writable=True).set_double_value(float(value))

    def reader(self, name: str):
        """Bound zero-argument getter for ``name`` (fast path for the run loop)."""
        return self.node(name).get_double_value

    def writer(self, name: str):
        """Bound one-argument setter for ``name`` (fast path for the run loop)."""
        return self.node(name, writable=True).set_double_value

    # -- initial condition and trim -----------------------------------------------------
    def set_initial_condition(self, ic: InitialCondition) -> None:
        """Set the IC in the order JSBSim needs (position, altitude, then speed)."""
        fdm = self.fdm
        fdm["ic/terrain-elevation-ft"] = ic.terrain_elevation_ft
        fdm["ic/lat-geod-deg"] = ic.latitude_deg
        fdm["ic/long-gc-deg"] = ic.longitude_deg
        fdm["ic/h-sl-ft"] = ic.altitude_ft
        fdm["ic/vc-kts"] = ic.speed_kts
        fdm["ic/gamma-deg"] = ic.gamma_deg
        fdm["ic/psi-true-deg"] = ic.heading_deg
        self.set("fcs/flap-cmd-norm", ic.flaps)
        if self.has("gear/gear-cmd-norm"):
            self.set("gear/gear-cmd-norm", ic.gear)
        for i in range(fdm.get_propulsion().get_num_engines()):
            if self.has(f"fcs/mixture-cmd-norm[{i}]"):
                self.set(f"fcs/mixture-cmd-norm[{i}]", 1.0)
            self.set(f"fcs/throttle-cmd-norm[{i}]", 0.5)
        if not fdm.run_ic():
            raise TrimError(f"JSBSim rejected the initial condition of {self.model!r}: {ic}")
        fdm["propulsion/set-running"] = -1

    def trim(self, label: str) -> None:
        """Full trim (``do_simple_trim = 1``); raises :class:`TrimError` naming ``label``."""
        try:
            self.fdm["simulation/do_simple_trim"] = 1
        except jsbsim.BaseError as exc:
            raise TrimError(f"aircraft {self.model!r} cannot be trimmed at {label}: {exc}") from None

    # -- output files -----------------------------------------------------------------------
    @property
    def writes_files(self) -> bool:
        """Whether the model declares output files (JSBSim closes them when the FDM is freed)."""
        return _writes_files(self.fdm)

    def move_output(self, output_dir: str | os.PathLike) -> bool:
        """Let the files the model writes continue in ``output_dir`` instead of the current folder.

        For a copy of a set-up aircraft in a forked process (:mod:`sim.engine.setup`): JSBSim
        opened its files when the initial condition was run, in the folder the aircraft was
        built with. Each file's content so far is copied to ``output_dir`` under the same name,
        and JSBSim's open descriptor is pointed at the copy (``dup2``), so what it writes from
        now on (its buffered rows included) lands there, and the original is left as it was.
        A model that writes no file needs nothing.

        Parameters
        ----------
        output_dir : path
            The run's own folder (created if the model writes files).

        Returns
        -------
        bool
            False if the files cannot be found among this process's descriptors (no
            ``/proc/self/fd``): the aircraft is then not usable for a run in ``output_dir``.
        """
        new = Path(output_dir).resolve()
        names = [name for name in map(self.fdm.get_output_filename, range(_MAX_OUTPUTS)) if name]
        if new == self.output_dir or not names:
            self.output_dir = new
            return True
        open_files = _open_files()
        if any(name not in open_files for name in names):
            return False
        new.mkdir(parents=True, exist_ok=True)
        for name in names:
            fd = open_files[name]
            copy = os.open(new / Path(name).name, os.O_RDWR | os.O_CREAT | os.O_TRUNC, 0o644)
            try:
                with open(name, "rb") as original:
                    os.write(copy, original.read())
                os.lseek(copy, os.lseek(fd, 0, os.SEEK_CUR), os.SEEK_SET)
                os.dup2(copy, fd, inheritable=False)
            finally:
                os.close(copy)
        self.output_dir = new
        return True

    @property
    def engine_count(self) -> int:
        """Number of engines."""
        return self.fdm.get_propulsion().get_num_engines()

    def step(self) -> bool:
        """Advance one integration step; False if JSBSim stopped."""
        return self.fdm.run()
