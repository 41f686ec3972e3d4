"""User pilot classes named as ``package.module:ClassName`` in a scenario.

The class is called as ``ClassName(dt=<pilot sample time>, **params)`` and must provide
``reset()`` and ``step(error) -> output`` (the :class:`pilots.DiscreteBlock`
interface); a ``state`` property is optional (logged when present).

Parameters the constructor's signature does not accept are a :class:`ConfigError`; an
exception raised inside the constructor is a bug of the class: it propagates unchanged
(with a note naming the pilot), like one raised by its ``step`` during a run.
"""

from __future__ import annotations

import ast
import importlib
import inspect
from collections.abc import Mapping
from typing import Any

from pilots.errors import ConfigError
from sim.engine.plan import UserPilot

CONSTRUCTOR_NOTE = "raised by the constructor of custom pilot {kind!r} (a bug of that class, not pitl's)"
"""The note added to an exception raised inside a user pilot's constructor."""


def build_custom_pilot(kind: str, params: Mapping[str, Any], dt: float) -> UserPilot:
    """Import ``package.module:ClassName`` and instantiate it.

    Parameters
    ----------
    kind : str
        ``package.module:ClassName``.
    params : mapping
        Keyword arguments of the constructor (besides ``dt``).
    dt : float
        The pilot's sample time, s (the constructor's ``dt``).

    Returns
    -------
    UserPilot
        The pilot object (its ``reset`` and ``step`` checked to be there).

    Raises
    ------
    ConfigError
        The kind is malformed, cannot be imported, is not in its module or not a class,
        its constructor's signature does not take these parameters, or the object lacks
        ``reset``/``step``; the message names the kind.
    Exception
        Whatever the constructor itself raises (a bug of the class, not bad input),
        unchanged, with a note naming the pilot.
    """
    module_name, _, class_name = kind.partition(":")
    if not module_name or not class_name:
        raise ConfigError(f"custom pilot {kind!r} must look like 'package.module:ClassName'")
    try:
        module = importlib.import_module(module_name)
    except ImportError as exc:
        raise ConfigError(f"custom pilot {kind!r}: cannot import module {module_name!r} ({exc})") from None
    cls = getattr(module, class_name, None)
    if cls is None:
        raise ConfigError(f"custom pilot {kind!r}: module {module_name!r} has no {class_name!r}")
    if not callable(cls):
        raise ConfigError(
            f"custom pilot {kind!r}: {class_name!r} is not a class (a {type(cls).__name__} object)"
        )
    if "dt" in params:
        raise ConfigError(
            f"custom pilot {kind!r}: pilot.params must not hold 'dt' (the pilot sample time is passed"
            f" as dt), got dt={params['dt']!r}"
        )
    arguments = {"dt": dt, **params}
    _check_signature(kind, cls, arguments)
    try:
        block: UserPilot = cls(**arguments)
    except Exception as exc:  # the class's own bug: surfaced as itself, not as bad input
        exc.add_note(CONSTRUCTOR_NOTE.format(kind=kind))
        raise
    for method in ("reset", "step"):
        if not callable(getattr(block, method, None)):
            raise ConfigError(f"custom pilot {kind!r} has no {method}() method")
    return block


def _check_signature(kind: str, cls: Any, arguments: Mapping[str, Any]) -> None:
    """A ConfigError if the constructor's signature does not take ``arguments``."""
    try:
        signature = inspect.signature(cls)
    except ValueError:  # no signature to read (a C type): its call judges the arguments
        return
    try:
        signature.bind(**arguments)
    except TypeError as exc:
        raise ConfigError(f"custom pilot {kind!r} rejected its parameters: {exc}") from None


def failed_pilot_kind(exc: BaseException) -> str | None:
    """The kind of the custom pilot whose constructor raised ``exc``, or None (not raised there).

    Parameters
    ----------
    exc : BaseException
        An exception that came out of :func:`build_custom_pilot` (or a run that built the pilot).
    """
    head, tail = CONSTRUCTOR_NOTE.split("{kind!r}")
    for note in getattr(exc, "__notes__", ()):
        if isinstance(note, str) and note.startswith(head) and note.endswith(tail):
            return str(ast.literal_eval(note[len(head) : len(note) - len(tail)]))
    return None
