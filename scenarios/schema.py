"""A small validator for TOML configuration: unknown keys and wrong types are errors.

A schema is a dict mapping each key to a :class:`Field` (a value) or to another schema
dict (a table). :class:`MapOf` accepts any key names with one value schema (e.g. the
named trim points). Errors name the key path and the file.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from pilots import describe_huge
from pilots.errors import ConfigError

REQUIRED = object()


@dataclass(frozen=True)
class Field:
    """One value: allowed Python types, default (or REQUIRED) and optional choices.

    Attributes
    ----------
    types : tuple of type
        Python types the value may have; ``bool`` is accepted only if listed (not as an
        ``int``), and an ``int`` given for a ``float`` field is converted to ``float``.
    default : object
        Value filled in when the key is absent; :data:`REQUIRED` (the default): the key
        must be given; None: the key may be absent (left out of the result) or given as None.
    choices : tuple, optional
        The only values allowed (None: any value of ``types``).
    """

    types: tuple[type, ...]
    default: Any = REQUIRED
    choices: tuple[Any, ...] | None = None

    def describe(self) -> str:
        """What the value must be, for error messages: ``one of 'a', 'b'`` or ``a number``."""
        if self.choices:
            return "one of " + ", ".join(repr(c) for c in self.choices)
        names = {
            float: "a number",
            int: "an integer",
            str: "a string",
            bool: "true/false",
            dict: "a table",
            list: "a list",
        }
        return " or ".join(names.get(t, t.__name__) for t in self.types)


@dataclass(frozen=True)
class MapOf:
    """A table with free key names, each value following ``schema``.

    Attributes
    ----------
    schema : Field or MapOf or dict
        What every value of the table must be: a :class:`Field`, another :class:`MapOf`
        or a schema dict (a sub-table).
    default : object
        Value filled in when the table is absent; :data:`REQUIRED` (the default): it must
        be given.
    """

    schema: Any
    default: Any = REQUIRED


def number(default: Any = REQUIRED) -> Field:
    """A float field (integers accepted and converted to float).

    Parameters
    ----------
    default : float or None, optional
        Value when the key is absent; :data:`REQUIRED` (the default): the key must be
        given; None: optional, left out when absent.
    """
    return Field((float, int), default)


def string(default: Any = REQUIRED, choices: tuple[str, ...] | None = None) -> Field:
    """A string field.

    Parameters
    ----------
    default : str or None, optional
        Value when the key is absent; :data:`REQUIRED` (the default): the key must be
        given; None: optional, left out when absent.
    choices : tuple of str, optional
        The only strings allowed (None: any string).
    """
    return Field((str,), default, choices)


def validate(data: Mapping[str, Any], schema: Mapping[str, Any], source: str, prefix: str = "") -> dict:
    """Check ``data`` against ``schema``; return a copy with defaults filled in.

    Parameters
    ----------
    data : Mapping
        The table to check (e.g. a parsed TOML file).
    schema : Mapping
        Key -> :class:`Field`, :class:`MapOf` or a nested schema dict (a sub-table).
    source : str
        Where ``data`` comes from (a file name), first in every error message.
    prefix : str, optional
        Dotted key path of ``data`` within the whole file (e.g. ``"task."``), put before
        each key in error messages.

    Returns
    -------
    dict
        Every key of ``schema`` (absent sub-tables filled from their own defaults, absent
        optional values left out), integers of float fields converted to float.

    Raises
    ------
    ConfigError
        ``data`` is not a table, or has an unknown key, a missing required key, a value of
        the wrong type or not among the field's choices.
    """
    if not isinstance(data, Mapping):
        raise ConfigError(f"{source}: {prefix.rstrip('.') or 'top level'} must be a table")
    for key in data:
        if key not in schema:
            allowed = ", ".join(sorted(schema)) or "none"
            raise ConfigError(f"{source}: unknown key '{prefix}{key}' (allowed: {allowed})")
    out: dict[str, Any] = {}
    for key, sub in schema.items():
        path = f"{prefix}{key}"
        if key not in data:
            default = getattr(sub, "default", {}) if not isinstance(sub, Mapping) else {}
            if default is REQUIRED:
                raise ConfigError(f"{source}: missing key {path!r}")
            if isinstance(sub, Mapping):
                out[key] = validate({}, sub, source, path + ".")
            elif default is not None:
                out[key] = _copy(default)
            continue
        if data[key] is None and getattr(sub, "default", REQUIRED) is None:
            out[key] = None  # an optional value given as "not set" (JSON null in a RunSpec)
            continue
        out[key] = _check(data[key], sub, source, path)
    return out


def _check(value: Any, sub: Any, source: str, path: str) -> Any:
    if isinstance(sub, Mapping):
        return validate(value, sub, source, path + ".")
    if isinstance(sub, MapOf):
        if not isinstance(value, Mapping):
            raise ConfigError(f"{source}: {path!r} must be a table, got {shown(value)}")
        return {k: _check(v, sub.schema, source, f"{path}.{k}") for k, v in value.items()}
    ok = isinstance(value, sub.types) and not (isinstance(value, bool) and bool not in sub.types)
    if not ok:
        raise ConfigError(f"{source}: {path!r} must be {sub.describe()}, got {shown(value)}")
    if sub.choices is not None and value not in sub.choices:
        raise ConfigError(f"{source}: {path!r} must be {sub.describe()}, got {shown(value)}")
    if float in sub.types and isinstance(value, int) and not isinstance(value, bool):
        try:
            return float(value)
        except OverflowError:
            raise ConfigError(
                f"{source}: {path!r} must be a finite number, got {describe_huge(value)}"
            ) from None
    return _copy(value)


def shown(value: Any, limit: int = 60) -> str:
    """``repr(value)``, cut to ``limit`` characters (for one-line error messages).

    Parameters
    ----------
    value : object
        What to show; an integer too long for ``repr`` is described by its size.
    limit : int, optional
        Most characters returned (a cut text ends in ``...``).
    """
    try:
        text = repr(value)
    except ValueError:  # an int beyond Python's digit limit
        return describe_huge(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _copy(value: Any) -> Any:
    if isinstance(value, dict):
        return {k: _copy(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_copy(v) for v in value]
    return value
