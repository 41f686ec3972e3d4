"""Input devices for a person's stick: ``replay:FILE``, ``joystick[:N]``, ``gamepad[:N]``, ``keyboard``.

Every device gives one raw stick value in [-1, 1] per pilot update through
``read(t)`` (``t`` the simulated time, s); positive is the stick pulled back (nose up),
which is SDL's sign of a stick's y axis. The mapping to the pilot output (invert, dead
zone, gain) is :class:`sim.realtime.pilot.StickMapping`'s.

* ``replay:FILE``: a CSV with a header ``time,stick`` (s, -1..1), linearly interpolated at
  the step times (held before the first and after the last row): deterministic, so two
  replays of one file are bit-identical. Tests and demos fly with it.
* ``joystick[:N]``: SDL2 joystick ``N`` (default 0) among all joysticks, axis ``axis``.
* ``gamepad[:N]``: the ``N``-th SDL2 game controller, axis ``axis`` of SDL's game-controller
  numbering (0 left x, 1 left y, 2 right x, 3 right y).
* ``keyboard``: the terminal's arrow keys (or ``w``/``s``) move the stick by
  :data:`KEY_STEP` (down/``s`` pulls back: nose up), space or ``0`` centres it.

SDL2 comes from PyPI (``pysdl2`` + ``pysdl2-dll``, a project dependency); it runs without a
display (``SDL_VIDEODRIVER=dummy`` is set when no video driver is named). A device that is
not there is a :class:`pilots.errors.ConfigError` naming the devices found; a device that
goes away during a run raises :class:`DeviceLost`, which ends the run as ``interrupted``.
"""

from __future__ import annotations

import csv
import io
import math
import os
import sys
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Protocol

import numpy as np

from pilots.errors import ConfigError
from scenarios.devices import DEVICE_KINDS as DEVICE_KINDS  # the names' grammar, re-exported here
from scenarios.devices import parse_device as parse_device
from scenarios.user_files import read_text
from sim.engine.run import RunStopped

KEY_STEP = 0.1
"""Stick travel per key press of the keyboard device."""
AXIS_FULL_SCALE = 32767.0
"""SDL's axis value at full deflection."""


class DeviceLost(RunStopped):
    """The input device went away (unplugged) during a run: the run ends ``interrupted``."""


class Device(Protocol):
    """A source of raw stick values in [-1, 1] (+ pulled back, nose up)."""

    name: str
    deterministic: bool
    """True when ``read`` depends on the simulated time only (a replay)."""

    def read(self, t: float) -> float:
        """The raw stick value at simulated time ``t`` (s).

        Parameters
        ----------
        t : float
            Simulated time of the pilot update, s.
        """

    def close(self) -> None:
        """Release the device."""


def open_device(text: str, axis: int = 1) -> Device:
    """Open the device named by ``text`` (see the module docstring).

    Parameters
    ----------
    text : str
        ``joystick[:N]``, ``gamepad[:N]``, ``keyboard`` or ``replay:FILE``.
    axis : int
        The stick axis of a joystick or gamepad.

    Raises
    ------
    ConfigError
        Unknown device, a file that cannot be read as ``time,stick``, or no such joystick
        or gamepad (the message lists the ones found).
    """
    kind, arg = parse_device(text)
    if kind == "replay":
        return ReplayDevice(arg)
    if kind == "keyboard":
        return KeyboardDevice()
    return SdlStick(kind, int(arg or 0), axis)


# -- replay ----------------------------------------------------------------------------------
def read_replay(path: str | os.PathLike) -> tuple[np.ndarray, np.ndarray]:
    """(times, stick values) of a replay CSV (header ``time,stick``).

    Parameters
    ----------
    path : path-like
        The CSV file.

    Raises
    ------
    ConfigError
        The file is missing or unreadable, lacks the columns, has no rows, a value that is
        not a finite number, times that do not increase, or a stick outside [-1, 1].
    """
    where = f"replay file {str(path)!r}"
    try:
        text = read_text(path, "a CSV file")
    except ConfigError as exc:
        raise ConfigError(f"replay file {exc}") from None
    try:
        rows = list(csv.DictReader(io.StringIO(text, newline="")))
    except csv.Error as exc:
        raise ConfigError(f"{where}: not a CSV file ({exc})") from None
    if not rows or not {"time", "stick"} <= set(rows[0]):
        raise ConfigError(f"{where}: needs a header time,stick and at least one row")
    try:
        t = np.array([float(r["time"]) for r in rows])
        stick = np.array([float(r["stick"]) for r in rows])
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"{where}: every time and stick must be a number ({exc})") from None
    if not (np.isfinite(t).all() and np.isfinite(stick).all()):
        raise ConfigError(f"{where}: every time and stick must be a finite number")
    if t.size > 1 and not (np.diff(t) > 0).all():
        raise ConfigError(f"{where}: times must increase from row to row")
    if (np.abs(stick) > 1.0).any():
        raise ConfigError(f"{where}: stick must be within [-1, 1], got {stick[np.abs(stick) > 1][0]!r}")
    return t, stick


class ReplayDevice:
    """A recorded stick (``time,stick`` CSV), linearly interpolated at the simulated time.

    Parameters
    ----------
    path : path-like
        The CSV file (:func:`read_replay` checks it).
    """

    deterministic = True

    def __init__(self, path: str | os.PathLike) -> None:
        self.path = Path(path)
        self.name = f"replay:{path}"
        self._t, self._stick = read_replay(path)

    def read(self, t: float) -> float:
        """The stick at simulated time ``t`` (held outside the file's time span).

        Parameters
        ----------
        t : float
            Simulated time, s.
        """
        return float(np.interp(t, self._t, self._stick))

    def close(self) -> None:
        """Nothing to release."""


# -- SDL2 joysticks and game controllers -----------------------------------------------------
def _sdl():
    """The ``sdl2`` module with its joystick and game-controller subsystems started."""
    os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
    os.environ.setdefault("SDL_JOYSTICK_ALLOW_BACKGROUND_EVENTS", "1")
    with warnings.catch_warnings():  # pysdl2-dll says which binaries it uses
        warnings.simplefilter("ignore")
        try:
            import sdl2
        except ImportError as exc:  # pragma: no cover - a dependency
            raise ConfigError(
                f"joystick and gamepad input need PySDL2 (pip install pysdl2 pysdl2-dll): {exc}"
            ) from None
    if sdl2.SDL_InitSubSystem(sdl2.SDL_INIT_JOYSTICK | sdl2.SDL_INIT_GAMECONTROLLER) != 0:
        raise ConfigError(f"SDL2 cannot start its joystick subsystem: {sdl2.SDL_GetError().decode()}")
    return sdl2


def list_sticks() -> list[str]:
    """The joysticks SDL2 sees, as ``index: name (gamepad)`` lines."""
    sdl2 = _sdl()
    sdl2.SDL_JoystickUpdate()
    out = []
    for i in range(sdl2.SDL_NumJoysticks()):
        name = (sdl2.SDL_JoystickNameForIndex(i) or b"?").decode(errors="replace")
        out.append(f"{i}: {name}" + (" (gamepad)" if sdl2.SDL_IsGameController(i) else ""))
    return out


class SdlStick:
    """One axis of an SDL2 joystick (``joystick:N``) or game controller (``gamepad:N``).

    Parameters
    ----------
    kind : {"joystick", "gamepad"}
        Count ``index`` among all joysticks, or among game controllers only.
    index : int
        Which one (0 first).
    axis : int
        The axis read (a joystick's own numbering, or SDL's game-controller axes).

    Raises
    ------
    ConfigError
        No device ``N`` of that kind, or an axis it does not have (the message lists the
        devices found).
    """

    deterministic = False

    def __init__(self, kind: str, index: int, axis: int) -> None:
        sdl2 = self._sdl = _sdl()
        sdl2.SDL_JoystickUpdate()
        found = list_sticks()
        indices = [
            i for i in range(sdl2.SDL_NumJoysticks()) if kind == "joystick" or sdl2.SDL_IsGameController(i)
        ]
        listing = "; ".join(found) if found else "none"
        if index >= len(indices):
            raise ConfigError(f"--input {kind}:{index}: no such {kind}; devices found: {listing}")
        sdl_index = indices[index]
        self.name = f"{kind}:{index} ({(sdl2.SDL_JoystickNameForIndex(sdl_index) or b'?').decode()})"
        self.axis = axis
        if kind == "gamepad":
            self._pad = sdl2.SDL_GameControllerOpen(sdl_index)
            joystick = sdl2.SDL_GameControllerGetJoystick(self._pad)
            axes = sdl2.SDL_CONTROLLER_AXIS_MAX
            get: Callable[[], int] = lambda: sdl2.SDL_GameControllerGetAxis(self._pad, axis)  # noqa: E731
        else:
            self._pad = None
            joystick = sdl2.SDL_JoystickOpen(sdl_index)
            axes = sdl2.SDL_JoystickNumAxes(joystick)
            get = lambda: sdl2.SDL_JoystickGetAxis(joystick, axis)  # noqa: E731
        if not joystick:
            raise ConfigError(f"--input {kind}:{index}: cannot open it ({sdl2.SDL_GetError().decode()})")
        self._joystick, self._get = joystick, get
        if axis >= axes:
            self.close()
            raise ConfigError(f"--axis must be 0..{axes - 1} for {self.name}, got {axis}")

    def read(self, t: float) -> float:
        """The axis now, in [-1, 1]; :class:`DeviceLost` if the device was unplugged.

        Parameters
        ----------
        t : float
            Simulated time (unused: a person's stick is read as it is now).
        """
        sdl2 = self._sdl
        sdl2.SDL_JoystickUpdate()
        if not sdl2.SDL_JoystickGetAttached(self._joystick):
            raise DeviceLost(f"{self.name} was unplugged")
        return max(-1.0, self._get() / AXIS_FULL_SCALE)

    def close(self) -> None:
        """Close the joystick or controller."""
        if self._pad is not None:
            self._sdl.SDL_GameControllerClose(self._pad)
        elif self._joystick:
            self._sdl.SDL_JoystickClose(self._joystick)
        self._joystick = self._pad = None


# -- the terminal keyboard -------------------------------------------------------------------
KEYS = {b"\x1b[A": -1, b"w": -1, b"\x1b[B": 1, b"s": 1}
"""Key -> stick direction: up arrow / ``w`` pushes (nose down), down arrow / ``s`` pulls."""


class KeyboardDevice:
    """The terminal's keys (see :data:`KEYS`), read without blocking; a terminal is needed.

    Parameters
    ----------
    stream : file, optional
        The terminal (default: standard input).

    Raises
    ------
    ConfigError
        Standard input is not a terminal.
    """

    deterministic = False
    name = "keyboard"

    def __init__(self, stream=None) -> None:
        import termios
        import tty

        self._in = stream if stream is not None else sys.stdin
        try:
            self._fd = self._in.fileno()
            self._saved = termios.tcgetattr(self._fd)
        except (OSError, ValueError, termios.error):
            raise ConfigError("--input keyboard needs a terminal on standard input") from None
        tty.setcbreak(self._fd)
        self.value = 0.0

    def read(self, t: float) -> float:
        """Apply the keys pressed since the last read; the stick value.

        Parameters
        ----------
        t : float
            Simulated time (unused).
        """
        import select

        while select.select([self._fd], [], [], 0)[0]:
            data = os.read(self._fd, 64)
            if not data:
                raise DeviceLost("the keyboard (standard input) was closed")
            self.value = apply_keys(self.value, data)
        return self.value

    def close(self) -> None:
        """Restore the terminal."""
        import termios

        if self._saved is not None:
            termios.tcsetattr(self._fd, termios.TCSADRAIN, self._saved)
            self._saved = None


def apply_keys(value: float, data: bytes) -> float:
    """The stick after the key bytes ``data`` (arrows, ``w``/``s``, space/``0`` centre), in [-1, 1].

    Parameters
    ----------
    value : float
        The stick before.
    data : bytes
        The bytes read from the terminal.
    """
    i = 0
    while i < len(data):
        for key, direction in KEYS.items():
            if data.startswith(key, i):
                value = max(-1.0, min(1.0, round(value + direction * KEY_STEP, 6)))
                i += len(key)
                break
        else:
            if data[i : i + 1] in (b" ", b"0"):
                value = 0.0
            i += 1
    return 0.0 if math.copysign(1.0, value) < 0 and value == 0 else value
