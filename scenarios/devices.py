"""The names of a person's input device (``pilot.input.device``, ``pitl fly --input``).

``joystick[:N]``, ``gamepad[:N]``, ``keyboard`` or ``replay:FILE``: the grammar of the scenario
key, checked where a run's spec is built (:class:`sim.engine.spec.RunSpec`) and where a command
line is parsed, without importing the devices themselves (:mod:`sim.realtime.devices` opens
them).
"""

from __future__ import annotations

from pilots.errors import ConfigError

DEVICE_KINDS = ("joystick", "gamepad", "keyboard", "replay")
"""The device kinds of ``--input`` / ``pilot.input.device``."""


def parse_device(text: str) -> tuple[str, str]:
    """``"joystick:1"`` -> ``("joystick", "1")``; ``"replay:run.csv"`` -> ``("replay", "run.csv")``.

    Parameters
    ----------
    text : str
        An ``--input`` value.

    Raises
    ------
    ConfigError
        An unknown kind, a malformed index or a replay without a file.
    """
    kind, _, arg = str(text).partition(":")
    if kind not in DEVICE_KINDS:
        raise ConfigError(
            f"input device must be one of joystick[:N], gamepad[:N], keyboard, replay:FILE, got {text!r}"
        )
    if kind == "replay" and not arg:
        raise ConfigError(f"input device replay needs a file: replay:FILE (a CSV time,stick), got {text!r}")
    if kind in ("joystick", "gamepad") and arg and not arg.isdigit():
        raise ConfigError(f"input device {kind}:N needs an index N >= 0, got {text!r}")
    if kind == "keyboard" and arg:
        raise ConfigError(f"input device keyboard takes no argument, got {text!r}")
    return kind, arg


__all__ = ["DEVICE_KINDS", "parse_device"]
