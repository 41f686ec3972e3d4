"""Every Level boundary of ``pilots.hq.levels``, read from its table, just inside and just outside.

The tests iterate over the tables (no boundary number is typed here, so they follow the
tables): at each edge of each row the value on the edge and just inside it (within the
documented ``BOUNDARY_SLACK``) is at that row's Level or better, and a value just outside
(1.5 times the slack, and 1e-6 relative) is worse. The expected Level everywhere is the table's
own rule, written out in :func:`first_row`: the first row whose box holds the point.
``test_the_checked_numbers_are_the_cited_ones`` pins the numbers that two independent
third-party implementations agree on (the module's docstring names them).
"""

from __future__ import annotations

import math

import pytest

from pilots.hq import levels as lv

SLACK = lv.BOUNDARY_SLACK
STEP = 1e-6  # just outside: far beyond the slack, far below any gap between two boundaries


def slack(b):
    return SLACK * max(1.0, abs(b))


def within(x, lo, hi):
    """lo <= x <= hi, each edge widened by the documented slack (an infinite edge is open)."""
    return (lo == -math.inf or x >= lo - slack(lo)) and (hi == math.inf or x <= hi + slack(hi))


def first_row(point, rows, worst):
    """The Level of the first row whose box (one (lo, hi) per coordinate) holds the point."""
    for level, box in rows:
        if all(within(x, lo, hi) for x, (lo, hi) in zip(point, box, strict=True)):
            return level
    return worst


def interior(box):
    """A point well inside a box (a coordinate's midpoint, or a finite edge's side)."""
    out = []
    for lo, hi in box:
        if math.isinf(lo) and math.isinf(hi):
            out.append(0.0)
        elif math.isinf(hi):
            out.append(lo + 1.0)
        elif math.isinf(lo):
            out.append(hi - 1.0)
        else:
            out.append(0.5 * (lo + hi))
    return out


def edge_cases(rows, worst):
    """(point, row level, expected Level, side) at every finite edge of every row."""
    cases = []
    for level, box in rows:
        for c, (lo, hi) in enumerate(box):
            for edge, outward in ((lo, -1.0), (hi, 1.0)):
                if math.isinf(edge):
                    continue
                for side, x in (
                    ("on", edge),
                    ("inside", edge - outward * STEP * max(1.0, abs(edge))),
                    ("within slack", edge + outward * 0.5 * slack(edge)),
                    ("slack's end", edge + outward * slack(edge)),  # the tie of the widened edge
                    ("past the slack", edge + outward * 1.5 * slack(edge)),  # outside, just
                    ("outside", edge + outward * STEP * max(1.0, abs(edge))),
                ):
                    point = interior(box)
                    point[c] = x
                    cases.append((tuple(point), level, first_row(point, rows, worst), side))
    return cases


def check(function, rows, worst):
    cases = edge_cases(rows, worst)
    assert cases
    for point, level, expected, side in cases:
        got = function(*point)
        assert got == expected, (point, side, got, expected)
        if side in ("outside", "past the slack"):
            assert got > level, (point, got, level)
        else:
            assert got <= level, (point, side, got, level)


INF = math.inf


@pytest.mark.parametrize("category", sorted(lv.BANDWIDTH))
def test_bandwidth_boundaries(category):
    # (ω_BW at least w_min, τ_p at most tp_max): τ_p has no lower edge
    rows = [(level, ((w_min, INF), (-INF, tp_max))) for level, w_min, tp_max in lv.BANDWIDTH[category]]
    check(lambda w, tp: lv.bandwidth_level(w, tp, category), rows, 3)


def test_bandwidth_without_a_table_or_a_bandwidth_is_none():
    no_table = [c for c in lv.CATEGORIES if c not in lv.BANDWIDTH]
    assert no_table == ["B"]
    assert lv.bandwidth_level(10.0, 0.0, "B") is None
    assert lv.bandwidth_level(None, 0.0, "A") is None
    # τ_p None counts as 0
    w_min = lv.BANDWIDTH["A"][0][1]
    assert lv.bandwidth_level(w_min, None, "A") == lv.bandwidth_level(w_min, 0.0, "A") == 1


@pytest.mark.parametrize("category", lv.CATEGORIES)
def test_zeta_boundaries(category):
    rows = [(level, ((lo, hi),)) for level, lo, hi in lv.ZETA_SP[category]]
    check(lambda z: lv.zeta_level(z, category), rows, lv.BEYOND_LEVEL_3)


def test_tau_e_boundaries():
    rows = [(level, ((-INF, hi),)) for level, hi in lv.TAU_E]
    check(lv.tau_e_level, rows, lv.BEYOND_LEVEL_3)


@pytest.mark.parametrize("category", lv.CATEGORIES)
def test_cap_boundaries(category):
    rows = [(level, ((lo, hi), (w_min, INF))) for level, lo, hi, w_min in lv.CAP[category]]
    check(lambda cap, w: lv.cap_level(cap, w, category), rows, 3)


def test_dropback_boundaries():
    lo, hi = lv.DROPBACK["db_qss_s"]
    rows = [(1, ((lo, hi), (-INF, lv.DROPBACK["qpk_qss_max"])))]
    check(lv.dropback_level, rows, 2)


def test_smith_geddes_boundaries():
    rows = [(level, ((lowest, INF),)) for level, lowest in lv.SMITH_GEDDES["levels_deg"]]
    check(lambda phase: lv.smith_geddes_level(phase)[0], rows, 3)


def test_smith_geddes_pio_is_strictly_below_its_phase():
    # "PIO-prone below this phase": at the tie it is not PIO-prone, just below it is (no slack)
    edge = lv.SMITH_GEDDES["pio_below_deg"]
    assert lv.smith_geddes_level(edge)[1] is False
    assert lv.smith_geddes_level(math.nextafter(edge, -INF))[1] is True
    assert lv.smith_geddes_level(edge + 1.0)[1] is False
    # the flag is reported with every Level, the worst included
    worst = min(lowest for _, lowest in lv.SMITH_GEDDES["levels_deg"])
    assert lv.smith_geddes_level(worst - 10.0) == (3, worst - 10.0 < edge)


def test_neal_smith_boundaries():
    rows = [(level, ((lo, hi), (-INF, res_max))) for level, res_max, lo, hi in lv.NEAL_SMITH["levels"]]
    check(lv.neal_smith_level, rows, 3)


def test_the_tables_are_ordered_best_first_and_nested():
    # the first matching row decides: each row must be a better Level than the next
    tables = [
        *lv.BANDWIDTH.values(),
        *lv.ZETA_SP.values(),
        *lv.CAP.values(),
        lv.TAU_E,
        lv.SMITH_GEDDES["levels_deg"],
        lv.NEAL_SMITH["levels"],
    ]
    for table in tables:
        assert [row[0] for row in table] == list(range(1, len(table) + 1)), table


def test_the_checked_numbers_are_the_cited_ones():
    # the numbers levels.py marks "checked": the same in E. A. Morelli's SIDPAC milstd.m (NASA
    # LaRC, 1998: ζ_sp 0.35-1.30 / 0.25-2.00 / 0.15, ω_sp >= 1.0 / 0.6, τ_e 0.10 / 0.20 / 0.25 s)
    # and C. Regan's ShortPeriodCrit.m (2006: CAP Category A, Level 1 0.28-3.6, Level 2 0.16-10)
    for category in ("A", "C"):
        assert lv.ZETA_SP[category] == ((1, 0.35, 1.30), (2, 0.25, 2.00), (3, 0.15, math.inf))
    assert lv.TAU_E == ((1, 0.10), (2, 0.20), (3, 0.25))
    assert lv.CAP["A"] == ((1, 0.28, 3.6, 1.0), (2, 0.16, 10.0, 0.6))
