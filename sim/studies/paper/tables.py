"""Table 1 of the seed paper, the order-selection table and CSV writing.

The paper's plant (7.13) is :math:`G(s) = 10/(1 + 0.4s)\\,e^{-0.5s}`. Its Table 1 holds
*signed* maxima of :math:`\\Delta P = P_{TD} - P_{APPR}` and :math:`\\Delta Q` on MATLAB's
default grid ``linspace(0, 10)`` (100 points); we add the absolute maxima and the MME
on converged fine grids.
"""

from __future__ import annotations

import csv
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from pilots.order import (
    CRITERIA,
    PAPER_GRID_POINTS,
    abs_maxima,
    minimum_order,
    model_matching_error,
    signed_maxima,
)
from pilots.plant import StablePlant
from sim.atomic_file import atomic_write

NUM = (10.0,)
DEN = (0.4, 1.0)
TAU = 0.5
W_MAX = 10.0
ORDERS = tuple(range(1, 7))
DELTAS = (0.02, 0.002, 1e-3, 1e-4)

PAPER_TABLE1: dict[int, tuple[str, str]] = {
    1: ("4.7642", "3.3276"),
    2: ("1.5617", "0.4369"),
    3: ("0.2317", "0.0297"),
    4: ("0.0204", "0.0012"),
    5: ("0.0012", "3.1697e-5"),
    6: ("4.5377e-5", "5.8809e-7"),
}
"""Table 1 as printed (``3.1697 10^-5`` written ``3.1697e-5``): ``n -> (ΔP, ΔQ)``."""


def paper_plant() -> StablePlant:
    """The paper's G0(s) = 10/(1 + 0.4 s)."""
    return StablePlant(NUM, DEN)


def paper_grid() -> np.ndarray:
    """MATLAB's ``linspace(0, 10)``: 100 points, rad/s."""
    return np.linspace(0.0, W_MAX, PAPER_GRID_POINTS)


def at_printed_precision(value: float, printed: str) -> str:
    """``value`` formatted with as many decimals (or significant digits) as ``printed``.

    Parameters
    ----------
    value : float
        Our number.
    printed : str
        The paper's number as printed (``"0.0204"``, ``"3.1697e-5"``).
    """
    if "e" in printed:
        digits = len(printed.split("e")[0].split(".")[1])
        return f"{value:.{digits}e}".replace("e-0", "e-").replace("e+0", "e+")
    return f"{value:.{len(printed.split('.')[1])}f}"


def relative_difference(value: float, printed: str) -> float:
    """``|value - printed| / |printed|``.

    Parameters
    ----------
    value : float
        Our number.
    printed : str
        The paper's number as printed.
    """
    reference = float(printed)
    return abs(value - reference) / abs(reference)


@dataclass(frozen=True)
class Table1Row:
    """One order of Table 1: paper-grid signed maxima, fine-grid abs maxima and MME.

    Attributes
    ----------
    n : int
        Padé order.
    dP, dQ : float
        Signed maxima of ΔP and ΔQ on the paper's 100-point grid (the printed Table 1).
    dP_abs, dQ_abs : float
        Maxima of |ΔP| and |ΔQ| on a converged fine grid over [0, 10] rad/s.
    mme : float
        Model-matching error max |G − Ĝ| over [0, 10] rad/s.
    dP_fine, dQ_fine : float
        Signed maxima of ΔP and ΔQ on the converged fine grid.
    """

    n: int
    dP: float
    dQ: float
    dP_abs: float
    dQ_abs: float
    mme: float
    dP_fine: float
    dQ_fine: float


def table1() -> list[Table1Row]:
    """Rows n = 1..6 of Table 1 (plus our fine-grid columns)."""
    plant, grid = paper_plant(), paper_grid()
    rows = []
    for n in ORDERS:
        dP, dQ = signed_maxima(plant, TAU, n, omega=grid)
        dP_fine, dQ_fine = signed_maxima(plant, TAU, n, W_MAX)
        dP_abs, dQ_abs = abs_maxima(plant, TAU, n, W_MAX)
        rows.append(
            Table1Row(n, dP, dQ, dP_abs, dQ_abs, model_matching_error(plant, TAU, n, W_MAX), dP_fine, dQ_fine)
        )
    return rows


@dataclass(frozen=True)
class OrdersRow:
    """Minimum order per criterion for one δ (``None``: not reached).

    Attributes
    ----------
    delta : float
        The tolerance δ.
    signed_paper_grid : int or None
        The paper's criterion (signed maxima) on its 100-point grid.
    signed, abs, mme, bound : int or None
        Signed maxima, absolute maxima, model-matching error and the analytic bound, each
        on a converged grid (:data:`pilots.order.CRITERIA`).
    omega_x : float
        The crossover frequency ω_x of the bound criterion, rad/s.
    """

    delta: float
    signed_paper_grid: int | None
    signed: int | None
    abs: int | None
    mme: int | None
    bound: int | None
    omega_x: float


def orders_table(deltas: Sequence[float] = DELTAS) -> list[OrdersRow]:
    """Minimum Padé order of the paper's plant per criterion and tolerance.

    Parameters
    ----------
    deltas : sequence of float
        The tolerances δ, one row each.
    """
    rows = []
    for delta in deltas:
        found = {c: minimum_order(NUM, DEN, TAU, delta, c, W_MAX) for c in CRITERIA}
        paper = minimum_order(NUM, DEN, TAU, delta, "signed", W_MAX, grid="paper")
        rows.append(
            OrdersRow(
                delta,
                paper.order,
                found["signed"].order,
                found["abs"].order,
                found["mme"].order,
                found["bound"].order,
                float(found["bound"].omega_x),
            )
        )
    return rows


def write_csv(path: Path, header: Sequence[str], rows: Iterable[Sequence[object]]) -> Path:
    """Write a CSV (floats with full precision, ``None`` as empty).

    Parameters
    ----------
    path : Path
        File written.
    header : sequence of str
        Column names.
    rows : iterable of sequence
        One sequence of values per row.
    """
    with atomic_write(path, newline="") as fh:
        writer = csv.writer(fh)
        writer.writerow(header)
        for row in rows:
            writer.writerow(["" if v is None else repr(v) if isinstance(v, float) else v for v in row])
    return path


def write_table1(path: Path, rows: Sequence[Table1Row]) -> Path:
    """``table1.csv``: ``n, dP, dQ, dP_abs, dQ_abs, mme``.

    Parameters
    ----------
    path : Path
        File written.
    rows : sequence of Table1Row
        From :func:`table1`.
    """
    return write_csv(
        path,
        ["n", "dP", "dQ", "dP_abs", "dQ_abs", "mme"],
        [[r.n, r.dP, r.dQ, r.dP_abs, r.dQ_abs, r.mme] for r in rows],
    )


def write_orders(path: Path, rows: Sequence[OrdersRow]) -> Path:
    """``orders.csv``: ``delta, signed_paper_grid, signed, abs, mme, bound, omega_x``.

    Parameters
    ----------
    path : Path
        File written.
    rows : sequence of OrdersRow
        From :func:`orders_table`.
    """
    return write_csv(
        path,
        ["delta", "signed_paper_grid", "signed", "abs", "mme", "bound", "omega_x"],
        [[r.delta, r.signed_paper_grid, r.signed, r.abs, r.mme, r.bound, r.omega_x] for r in rows],
    )
