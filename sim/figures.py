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


def place_axes(
    fig: Figure,
    *,
    left: float = 0.9,
    right: float = 0.25,
    top: float = 0.45,
    bottom: float = 0.6,
    hgap: float = 0.5,
    wgap: float = 0.9,
) -> None:
    """Place a figure's grid of axes with fixed margins and gaps, given in inches.

    Fixed, because a tight or constrained layout draws the figure once more to measure its
    text: about as long as the draw itself, the largest part of a figure's cost. The defaults
    leave room for tick labels, an axis label on the left and below, and a title above.

    Parameters
    ----------
    fig : Figure
        A figure whose axes come from one grid (``fig.subplots``).
    left, right, top, bottom : float
        Margins in inches.
    hgap, wgap : float
        Gaps between rows and between columns of axes, in inches.
    """
    width, height = fig.get_size_inches()
    rows, cols = (fig.axes[0].get_subplotspec().get_gridspec().get_geometry()) if fig.axes else (1, 1)
    panel_h = (height - top - bottom - hgap * (rows - 1)) / rows
    panel_w = (width - left - right - wgap * (cols - 1)) / cols
    fig.subplots_adjust(
        left=left / width,
        right=1 - right / width,
        top=1 - top / height,
        bottom=bottom / height,
        hspace=hgap / panel_h,
        wspace=wgap / panel_w,
    )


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
