"""Reading files a user (or a stranger) hands to pitl: bounded in size, depth and encoding.

Every text file pitl reads from outside (scenario and sweep TOML, JSON beside a log or inside
one, CSV input) goes through this module. Each way a file can be unfit becomes one pitl error
naming the file and what is wrong with it, never a raw ``UnicodeDecodeError``,
``RecursionError`` or ``MemoryError``:

* size: at most ``limit`` bytes are read (one more, to know the file is larger);
* encoding: UTF-8 text without NUL characters (a binary or UTF-16 file is refused);
* depth: JSON nested deeper than :data:`MAX_JSON_DEPTH` is refused before it is parsed (the
  standard parser recurses once per level);
* syntax: invalid TOML or JSON, with the parser's own one-line reason.
"""

from __future__ import annotations

import json
import math
import os
import re
import stat
import tomllib
from collections.abc import Callable
from pathlib import Path
from typing import Any

from pilots.errors import ConfigError, PitlError

from .schema import shown

MAX_TOML_BYTES = 1_000_000
"""Largest configuration file read (the shipped ones are about 1 kB)."""

MAX_JSON_BYTES = 10_000_000
"""Largest JSON document read (pitl's own are a few kB: a run spec, an identification)."""

MAX_JSON_DEPTH = 32
"""Deepest nesting of arrays and objects accepted in JSON (pitl's own JSON is at most 5 deep)."""

MAX_TEXT_BYTES = 200_000_000
"""Largest text (CSV) input read: 100 Hz for 10 h of 10 columns is about 40 MB."""

_STRING = re.compile(r'"(?:[^"\\]|\\.)*"', re.DOTALL)
_BRACKET = re.compile(r"[\[\]{}]")


def read_bytes(path: str | Path, limit: int, what: str) -> bytes:
    """The bytes of a file the user named, at most ``limit`` of them.

    Parameters
    ----------
    path : str or Path
        The file.
    limit : int
        Most bytes accepted; a larger file is refused without reading it all.
    what : str
        What the file should be, for the message (``"a TOML file"``, ``"a CSV file"``).

    Raises
    ------
    ConfigError
        The file is missing, unreadable, not a regular file, or larger than ``limit``.
    """
    try:
        # O_NONBLOCK: opening a FIFO must not wait for a writer; it is refused below
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK)
        with open(fd, "rb") as fh:
            raw = fh.read(limit + 1) if stat.S_ISREG(os.fstat(fd).st_mode) else None
    except FileNotFoundError:
        raise ConfigError(f"{path}: no such file") from None
    except IsADirectoryError:
        raise ConfigError(f"{path}: a folder, not {what}") from None
    except OSError as exc:
        raise ConfigError(f"{path}: cannot be read ({exc.strerror or type(exc).__name__})") from None
    except ValueError:  # e.g. a NUL character in the path
        raise ConfigError(f"{path!r}: not a usable file name") from None
    if raw is None:
        raise ConfigError(f"{path}: not a regular file (a FIFO, device or socket); not {what}")
    if len(raw) > limit:
        raise ConfigError(f"{path}: larger than {limit} bytes; not {what}")
    return raw


def decode_text(raw: bytes, source: str, what: str, error: type[PitlError] = ConfigError) -> str:
    """``raw`` as UTF-8 text; anything else (binary, UTF-16, NUL bytes) is ``error``.

    Parameters
    ----------
    raw : bytes
        The file's bytes.
    source : str
        Where they come from (a path), first in the message.
    what : str
        What they should be (``"a CSV file"``), in the message.
    error : type, optional
        The pitl error raised (:class:`ConfigError` for user files, ``LogError`` for a log's parts).

    Raises
    ------
    PitlError
        Of type ``error``: not UTF-8, or holding NUL characters (a binary file).
    """
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        encoding = "UTF-16 text" if raw[:2] in (b"\xff\xfe", b"\xfe\xff") else "not UTF-8 text"
        raise error(f"{source}: not {what} ({encoding} at byte {exc.start}; pitl reads UTF-8 text)") from None
    if "\x00" in text:
        raise error(f"{source}: not {what} (NUL byte at {text.index(chr(0))}: a binary file)")
    return text.removeprefix("\ufeff")


def read_text(path: str | Path, what: str, limit: int = MAX_TEXT_BYTES) -> str:
    """A UTF-8 text file the user named (:func:`read_bytes`, then :func:`decode_text`).

    Parameters
    ----------
    path : str or Path
        The file.
    what : str
        What it should be, for messages (``"a CSV file"``).
    limit : int, optional
        Most bytes accepted (:data:`MAX_TEXT_BYTES`).

    Raises
    ------
    ConfigError
        Missing, unreadable, too large, not UTF-8 or binary.
    """
    return decode_text(read_bytes(path, limit, what), str(path), what)


def load_toml(path: str | Path) -> dict:
    """Read a TOML file; every way it can fail becomes a :class:`ConfigError` naming the file.

    Parameters
    ----------
    path : str or Path
        The file (UTF-8 TOML, at most :data:`MAX_TOML_BYTES` bytes).

    Returns
    -------
    dict
        The parsed TOML document.

    Raises
    ------
    ConfigError
        The file is missing, unreadable, too large, not UTF-8 or not valid TOML.
    """
    text = read_text(path, "a TOML file", MAX_TOML_BYTES)
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{path}: invalid TOML: {exc}") from None
    except RecursionError:
        raise ConfigError(f"{path}: invalid TOML: tables or arrays nested too deeply") from None
    except ValueError as exc:  # e.g. an integer literal beyond Python's digit limit
        raise ConfigError(f"{path}: invalid TOML value ({exc})") from None


def json_depth(text: str) -> int:
    """Deepest nesting of ``[`` and ``{`` in a JSON text, brackets inside strings not counted.

    Parameters
    ----------
    text : str
        A JSON text (need not be valid: unbalanced brackets are counted as they come).
    """
    depth = deepest = 0
    for match in _BRACKET.finditer(_STRING.sub('""', text)):
        if match.group() in "[{":
            depth += 1
            deepest = max(deepest, depth)
        else:
            depth -= 1
    return deepest


def parse_json(
    text: str | bytes,
    source: str,
    error: type[PitlError] = ConfigError,
    max_depth: int = MAX_JSON_DEPTH,
) -> Any:
    """A JSON document, refused as ``error`` when it is not UTF-8, not JSON or too deep.

    Parameters
    ----------
    text : str or bytes
        The document (bytes are decoded as UTF-8).
    source : str
        Where it comes from (a path, an attachment's name), first in every message.
    error : type, optional
        The pitl error raised (:class:`ConfigError`; ``LogError`` for a log's attachment).
    max_depth : int, optional
        Deepest nesting accepted (:data:`MAX_JSON_DEPTH`).

    Raises
    ------
    PitlError
        Of type ``error``.
    """
    if isinstance(text, bytes):
        text = decode_text(text, source, "JSON", error)
    depth = json_depth(text)
    if depth > max_depth:
        raise error(f"{source}: JSON nested {depth} deep (at most {max_depth} accepted)")
    try:
        return json.loads(text)
    except ValueError as exc:  # json.JSONDecodeError; an integer beyond the digit limit
        raise error(f"{source}: not valid JSON ({exc})") from None
    except RecursionError:  # cannot happen below max_depth; kept as a last guard
        raise error(f"{source}: JSON nested too deeply") from None


def load_json(path: str | Path, limit: int = MAX_JSON_BYTES) -> Any:
    """A JSON file the user (or a folder they named) holds; bounded as :func:`parse_json`.

    Parameters
    ----------
    path : str or Path
        The file.
    limit : int, optional
        Most bytes accepted (:data:`MAX_JSON_BYTES`).

    Raises
    ------
    ConfigError
        Missing, unreadable, too large, not UTF-8, not JSON or nested too deeply.
    """
    return parse_json(read_text(path, "a JSON file", limit), str(path))


def is_finite_number(value: Any) -> bool:
    """Whether a parsed TOML or JSON value is a finite number (a boolean is not a number).

    Parameters
    ----------
    value : object
        The value.
    """
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def check_items(
    values: list[Any],
    ok: Callable[[Any], bool],
    what: str,
    source: str,
    key: str,
    length: int | None = None,
) -> list[Any]:
    """``values`` when every item passes ``ok`` (and there are ``length``); else a ConfigError.

    Parameters
    ----------
    values : list
        A list read from a user's file.
    ok : callable
        Whether one item is fit.
    what : str
        What an item must be, for the message (``"a number"``).
    source : str
        The file, first in the message.
    key : str
        The list's key path; the message names the item as ``'key[i]'``.
    length : int, optional
        How many items there must be.

    Raises
    ------
    ConfigError
        Another number of items, or the first item that is not fit (its value shown).
    """
    if length is not None and len(values) != length:
        raise ConfigError(f"{source}: '{key}' has {len(values)} items, expected {length}")
    for i, value in enumerate(values):
        if not ok(value):
            raise ConfigError(f"{source}: '{key}[{i}]' must be {what}, got {shown(value)}")
    return values
