"""pitl's own error types, shared by every package.

Only these errors (and ``OSError`` on a path the user named) are the user's to
fix: the command line reports them as one line and exits with code 2. Any other
exception is a bug in pitl or in a library it drives and is reported with its
traceback (exit code 3).

Each type also subclasses the built-in exception of the same meaning, so code
that catches ``ValueError``, ``TypeError``, ``KeyError``, ``RuntimeError`` or
``OSError`` keeps working.

This module imports nothing of pitl's, so ``pilots`` stays free of the rest.
"""

from __future__ import annotations

__all__ = [
    "ConfigError",
    "ConfigTypeError",
    "LogError",
    "PitlError",
    "PitlWarning",
    "PropertyError",
    "RunError",
    "SweepError",
    "TrimError",
]


class PitlError(Exception):
    """Base of every error that pitl reports to the user as their input's fault."""


class ConfigError(PitlError, ValueError):
    """A value (from the command line, a TOML file or the API) outside what is allowed.

    The message names the key or flag, the allowed range or choices and the value.
    """


class ConfigTypeError(ConfigError, TypeError):
    """A value of the wrong kind (a string where a number is needed, ...)."""


class PropertyError(PitlError, KeyError):
    """A JSBSim property name that the loaded model does not have."""

    def __str__(self) -> str:  # KeyError would show the message in quotes
        return str(self.args[0]) if self.args else ""


class TrimError(PitlError, ValueError):
    """JSBSim could not trim the aircraft at the requested condition."""


class LogError(PitlError, ValueError):
    """A log file that is not a pitl log, or is damaged beyond what can be read."""


class SweepError(PitlError, ValueError):
    """A sweep folder or scheduler that cannot be used as asked (locked, foreign, ...)."""


class RunError(PitlError, RuntimeError):
    """A run that cannot be started as specified (for reasons found only at run time)."""


class PitlWarning(UserWarning):
    """Base of pitl's warnings: something the user should know that did not stop the command.

    The library warns (``warnings.warn``) and never prints; the command line shows each one as
    one line, ``pitl COMMAND: warning: ...``.
    """
