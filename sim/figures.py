"""Matplotlib figures for pitl's plots: made without pyplot, written whole or not at all.

Every PNG pitl writes goes through :func:`save_figure`, which writes it with
:func:`sim.atomic_file.atomic_write`: the image appears only when complete, so a full disk, a read-only
folder or an interrupt never leaves a truncated or empty image. A failure is an ``OSError``
whose ``filename`` is the image's path, which the command line reports in one line (exit 2).
"""

from __future__ import annotations

import logging
import os
from pathlib import Path
from typing import Any

from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from sim.atomic_file import atomic_write

logging.getLogger("matplotlib.font_manager").setLevel(logging.ERROR)  # the library never prints


def new_figure(**kwargs: Any) -> Figure:
    """A figure drawn by the Agg canvas (no GUI, no global pyplot state).

    Parameters
    ----------
    **kwargs
        Passed to :class:`matplotlib.figure.Figure` (``figsize``, ``layout``, ...).
    """
    fig = Figure(**kwargs)
    FigureCanvasAgg(fig)
    return fig


def save_figure(fig: Figure, path: str | os.PathLike[str], **kwargs: Any) -> Path:
    """Write ``fig`` to ``path`` atomically: a complete image or none (the old one, if any, stays).

    Parameters
    ----------
    fig : Figure
        The figure.
    path : path-like
        The image; its format comes from its suffix (``.png``, ``.svg``, ...).
    **kwargs
        Passed to :meth:`Figure.savefig` (``dpi``, ...).

    Returns
    -------
    Path
        ``path``.

    Raises
    ------
    OSError
        The image could not be written (disk full, folder missing or read-only); its
        ``filename`` is ``path`` and no partial file is left.
    """
    path = Path(path)
    kwargs.setdefault("format", path.suffix.lstrip(".") or None)
    with atomic_write(path, "wb") as fh:
        fig.savefig(fh, **kwargs)
    return path
