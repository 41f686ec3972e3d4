"""Every documented comparison of the selections, tested at its tie.

- ``pilots.order.minimum_order``: "the smallest n with error ≤ δ": δ equal to an order's own
  error selects that order; the next float below it does not.
- ``pilots.order``: "delta must be >= floor": δ at the rounding floor is accepted.
- ``sim.sweep.plots.min_order_table``: "smallest completed order with max|Δθ| < tolerance":
  a deviation equal to the tolerance is not within it.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from pilots.errors import ConfigError
from pilots.order import ROUNDING_FLOOR, minimum_order
from pilots.plant import StablePlant, supremum
from sim.sweep.plots import min_order_table
from sim.sweep.summary import BASE_COLUMNS, TAIL_COLUMNS

PLANT = ([10.0], [0.4, 1.0])  # the seed paper's G0 = 10/(0.4 s + 1)
TAU = 0.5


@pytest.mark.parametrize("criterion", ["signed", "abs", "mme"])
def test_minimum_order_selects_an_order_whose_error_equals_delta(criterion):
    first = minimum_order(*PLANT, TAU, 0.002, criterion=criterion, grid="paper")
    n = first.order
    assert n is not None and n >= 3
    errors = dict(zip(first.orders, first.errors, strict=True))
    target = errors[n - 1]  # an order that fails δ = 0.002 ...
    assert target > 0.002
    at_tie = minimum_order(*PLANT, TAU, target, criterion=criterion, grid="paper")
    assert at_tie.order == n - 1  # ... is selected when δ is its own error (error ≤ δ)
    below = minimum_order(*PLANT, TAU, math.nextafter(target, 0.0), criterion=criterion, grid="paper")
    assert below.order == n


def test_delta_at_the_rounding_floor_is_accepted_and_below_it_refused():
    # floor = ROUNDING_FLOOR × max|G0| on [0, W]: a gain of 1e3 puts it (1e-10) inside δ's range
    num, den = [1e3], [0.4, 1.0]
    w_max = 10.0
    peak = supremum(lambda w: np.abs(StablePlant(tuple(num), tuple(den)).response(w)), w_max)[0]
    assert peak == pytest.approx(1e3, rel=1e-12)  # a lag's largest |G0| is its DC gain
    floor = ROUNDING_FLOOR * peak
    with pytest.raises(ConfigError, match="delta must be >="):
        minimum_order(num, den, TAU, math.nextafter(floor, 0.0), w_max=w_max, max_order=1)
    result = minimum_order(num, den, TAU, floor, w_max=w_max, max_order=1)  # the tie: accepted
    assert result.order is None  # (order 1 does not meet it; the point is that it is not refused)


def summary_row(order, dev, status="completed", tau=0.3):
    row = dict.fromkeys(BASE_COLUMNS + TAIL_COLUMNS, "")
    row.update(
        run_id=f"pade{order}",
        delay=f"pade:{order}",
        order=str(order),
        tau=str(tau),
        status=status,
        max_abs_dtheta_deg=repr(dev),
    )
    return row


def test_min_order_table_needs_a_deviation_strictly_below_the_tolerance():
    rows = [summary_row(1, 0.5), summary_row(2, 0.1), summary_row(3, 0.02), summary_row(4, 0.001)]
    table = min_order_table(rows, [0.1, np.nextafter(0.1, 1.0), 0.02, 0.001, 1.0, 1e-4])
    got = {row["tolerance_deg"]: row["min_order"] for row in table}
    assert got[0.1] == 3  # 0.1 is not < 0.1: order 2 is at the tie, outside
    assert got[np.nextafter(0.1, 1.0)] == 2  # just above the deviation: within
    assert got[0.02] == 4
    assert got[0.001] == ""  # no order strictly below
    assert got[1.0] == 1
    assert got[1e-4] == ""


def test_min_order_table_skips_runs_that_did_not_complete():
    rows = [summary_row(1, 0.5), summary_row(2, 0.01, status="diverged"), summary_row(3, 0.02)]
    (row,) = min_order_table(rows, [0.05])
    assert row["min_order"] == 3
