"""pitl simulation engine: JSBSim adapter, run loop, logs, review, sweeps and the CLI.

``sim.__version__`` is the installed version of pitl (written once, in ``pyproject.toml``;
``"unknown"`` in a source tree that was never installed). It is read from the package
metadata when first used (PEP 562): ``importlib.metadata`` costs a noticeable part of the
CLI's start, and only ``pitl --version`` and the logs need it.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:
    __version__: str


def __getattr__(name: str) -> str:
    """``__version__``, read from the installed metadata once (PEP 562)."""
    if name != "__version__":
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    from importlib.metadata import PackageNotFoundError, version

    try:
        value = version("pitl")
    except PackageNotFoundError:  # a source tree that was never installed
        value = "unknown"
    globals()["__version__"] = value
    return value
