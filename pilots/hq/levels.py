r"""Level boundaries of the handling-qualities criteria: every number, with its source.

This module is the one place where the boundaries live; the criteria in :mod:`pilots.hq`
look them up here and contain no boundary of their own. Levels are 1, 2 and 3 as in
MIL-F-8785C / MIL-STD-1797A (1: satisfactory, 2: acceptable, 3: controllable);
:data:`BEYOND_LEVEL_3` (4) marks a value outside the Level 3 boundary where a source
gives one.

**Verification status.** The sources are standards and reports that were not at hand
in print. Each table says what was checked against what:

* *checked*: the same numbers appear in two independent third-party implementations
  (E. A. Morelli's SIDPAC ``milstd.m``, NASA LaRC, 1998: ζ_sp 0.35-1.30 / 0.25-2.00 /
  0.15, ω_sp ≥ 1.0 / 0.6, τ_e 0.10 / 0.20 / 0.25 s; C. Regan's ``ShortPeriodCrit.m``
  (2006), which cites MIL-STD-1797A Appendix A 4.2.1.2 and encodes the CAP boundaries of
  Category A);
* *unverified*: numbers seen only in third-party scripts or recalled from the cited
  literature, not verified against a printed chart; they are marked as such below and
  must be checked against the printed figure before a sign-off.
"""

from __future__ import annotations

import math
from typing import Final, TypedDict

from pilots.errors import ConfigError


class SmithGeddesTable(TypedDict):
    """The numbers of the Smith-Geddes criterion (:data:`SMITH_GEDDES`).

    Keys: ``w_c`` (a, b) of ω_c = a + b S rad/s; ``slope_band_rad_s`` (low, high) of the
    slope S; ``levels_deg`` ((level, minimum phase at ω_c deg), ...); ``pio_below_deg``
    (PIO-prone below this phase).
    """

    w_c: tuple[float, float]
    slope_band_rad_s: tuple[float, float]
    levels_deg: tuple[tuple[int, float], ...]
    pio_below_deg: float


class NealSmithTable(TypedDict):
    """The numbers of the Neal-Smith criterion (:data:`NEAL_SMITH`).

    Keys: ``bandwidth_rad_s`` (category -> closed-loop bandwidth); ``droop_db`` (the
    lowest allowed |θ/θc| up to it); ``pilot_delay_s``; ``levels`` ((level, maximum
    resonance dB, minimum and maximum compensation deg), ...).
    """

    bandwidth_rad_s: dict[str, float]
    droop_db: float
    pilot_delay_s: float
    levels: tuple[tuple[int, float, float, float], ...]


class DropbackBox(TypedDict):
    """Gibson's satisfactory box (:data:`DROPBACK`): ``db_qss_s`` (low, high) s and ``qpk_qss_max``."""

    db_qss_s: tuple[float, float]
    qpk_qss_max: float


CATEGORIES: Final = ("A", "B", "C")
"""Flight-phase categories (MIL-F-8785C 1.3): A non-terminal precision, B non-terminal
gradual, C terminal (take-off, approach, landing)."""

BEYOND_LEVEL_3 = 4

GAIN_MARGIN_FACTOR = 2.0
"""The "6 dB" of the gain-defined bandwidth (Hoh; MIL-STD-1797A 4.2.1.2): read as a
factor 2 (6.02 dB), so that for :math:`K e^{-\\tau s}/s` both bandwidths are exactly
π/(4τ). With :math:`10^{6/20}` instead, ω_BW,gain is 0.24 % higher."""

BANDWIDTH_PHASE_DEG = -135.0
"""Phase of the phase-defined bandwidth (45° phase margin; Hoh, MIL-STD-1797A)."""

# -- bandwidth and phase delay (Hoh; MIL-STD-1797A 4.2.1.2, Appendix A figure of the
# pitch attitude bandwidth requirement). UNVERIFIED: the rectangular boundaries
# (omega_BW at least, tau_p at most) are numbers seen in third-party scripts, not
# verified against a printed chart; the printed chart's Level 1 boundary is not
# rectangular (tau_p rising with omega_BW beyond about 6.5 rad/s in Regan's
# BandwidthCrit.m, which itself is marked "TODO: check these values"). Category B: no
# boundary stored.
BANDWIDTH: Final[dict[str, tuple[tuple[int, float, float], ...]]] = {
    "A": ((1, 6.5, 0.12), (2, 4.5, 0.20)),
    "C": ((1, 2.5, 0.12), (2, 1.5, 0.20)),
}
"""category -> ((level, minimum ω_BW rad/s, maximum τ_p s), ...); anything else Level 3."""

# -- short-period damping (MIL-F-8785C 3.2.2.1.2, table IV; MIL-STD-1797A 4.2.1.2),
# checked (Morelli's milstd.m for A/C). Category B from MIL-F-8785C table IV as recalled:
# UNVERIFIED.
ZETA_SP: Final[dict[str, tuple[tuple[int, float, float], ...]]] = {
    "A": ((1, 0.35, 1.30), (2, 0.25, 2.00), (3, 0.15, math.inf)),
    "B": ((1, 0.30, 2.00), (2, 0.20, 2.00), (3, 0.15, math.inf)),
    "C": ((1, 0.35, 1.30), (2, 0.25, 2.00), (3, 0.15, math.inf)),
}
"""category -> ((level, minimum ζ_sp, maximum ζ_sp), ...); outside all: Level 4."""

# -- equivalent time delay (MIL-F-8785C 3.5.3 "allowable delay"; MIL-STD-1797A 4.2.1.2),
# checked (Morelli's milstd.m). The same for every category.
TAU_E: Final[tuple[tuple[int, float], ...]] = ((1, 0.10), (2, 0.20), (3, 0.25))
"""((level, maximum τ_e s), ...); above the last: Level 4."""

# -- control anticipation parameter CAP = omega_sp^2 / n_alpha (MIL-F-8785C 3.2.2.1.1,
# figures 1-3). Category A checked (Regan's ShortPeriodCrit.m: Level 1 0.28-3.6 with
# omega_sp >= 1.0, Level 2 0.16-10 with omega_sp >= 0.6; Morelli's omega_sp minimums).
# Categories B and C as recalled from MIL-F-8785C figures 2-3: UNVERIFIED; no omega_sp
# minimum stored for them.
CAP: Final[dict[str, tuple[tuple[int, float, float, float], ...]]] = {
    "A": ((1, 0.28, 3.6, 1.0), (2, 0.16, 10.0, 0.6)),
    "B": ((1, 0.085, 3.6, 0.0), (2, 0.038, 10.0, 0.0)),
    "C": ((1, 0.16, 3.6, 0.0), (2, 0.05, 10.0, 0.0)),
}
"""category -> ((level, minimum CAP, maximum CAP (1/s²)/(g/rad), minimum ω_sp rad/s), ...);
anything else Level 3."""

# -- Gibson's dropback (Gibson, "Piloted handling qualities design criteria for high
# order flight control systems", AGARD-CP-333, 1982; Gibson 1995). UNVERIFIED: the box
# is numbers seen in third-party scripts, not verified against Gibson's chart. That chart
# has regions (satisfactory, "sluggish", "abrupt bobble/PIO"), not Levels: inside the
# box is reported as Level 1, outside as Level 2 ("not satisfactory"), never Level 3.
DROPBACK: Final[DropbackBox] = {"db_qss_s": (0.0, 0.25), "qpk_qss_max": 3.0}

# -- Smith-Geddes (Smith & Geddes, AFFDL-TR-78-154, 1979): criterion frequency
# omega_c = 6 + 0.24 S rad/s, S the average slope of |theta/delta| in dB/octave over
# 1-6 rad/s (the formula as seen in third-party scripts, not verified against the printed
# report). The phase boundaries at omega_c are as recalled from the literature (Mitchell,
# Hoh et al., "Proposed incorporation of mission-oriented flying qualities into
# MIL-STD-1797A", 1994): UNVERIFIED.
SMITH_GEDDES: Final[SmithGeddesTable] = {
    "w_c": (6.0, 0.24),  # omega_c = a + b * S
    "slope_band_rad_s": (1.0, 6.0),
    "levels_deg": ((1, -123.0), (2, -165.0)),  # (level, minimum phase at omega_c)
    "pio_below_deg": -165.0,
}

# -- Neal-Smith (Neal & Smith, AFFDL-TR-70-74, 1970; MIL-STD-1797A 4.2.1.2 Appendix A):
# the pilot delay 0.3 s and droop -3 dB are numbers seen in third-party scripts; they,
# the closed-loop bandwidths per category (A 3.5, B 2.5, C 2.5 rad/s, as recalled) and
# the chart boundaries are UNVERIFIED against the printed report: the printed chart's
# regions are curved; here they are rectangles (Level 1: resonance <= 3 dB with
# compensation in [-10, 25] deg; Level 2: <= 9 dB with [-20, 60] deg), placeholders to
# be replaced by the digitised chart.
NEAL_SMITH: Final[NealSmithTable] = {
    "bandwidth_rad_s": {"A": 3.5, "B": 2.5, "C": 2.5},
    "droop_db": -3.0,
    "pilot_delay_s": 0.3,
    "levels": ((1, 3.0, -10.0, 25.0), (2, 9.0, -20.0, 60.0)),  # (level, max resonance dB, comp range)
}


BOUNDARY_SLACK = 1e-9
"""Relative slack at a boundary: a value within it counts as on the better side, so that
rounding in a fit (τ_e = 0.1 + 1e-16 s for a 0.1 s delay) does not change a Level."""


def _le(x: float, bound: float) -> bool:
    return x <= bound + BOUNDARY_SLACK * max(1.0, abs(bound))


def _ge(x: float, bound: float) -> bool:
    return x >= bound - BOUNDARY_SLACK * max(1.0, abs(bound))


def check_category(category: object) -> str:
    """``category`` as one of :data:`CATEGORIES`, else :class:`~pilots.errors.ConfigError`.

    Parameters
    ----------
    category : object
        The category as given (``"a"``, ``" C "``, ...); its ``str`` is upper-cased and stripped.
    """
    text = str(category).strip().upper()
    if text not in CATEGORIES:
        raise ConfigError(f"category must be one of A, B, C, got {category!r}")
    return text


def bandwidth_level(w_bw: float | None, tau_p: float | None, category: str) -> int | None:
    """Level of (ω_BW, τ_p) for ``category`` (None: no boundary stored, or ω_BW missing).

    Parameters
    ----------
    w_bw : float or None
        Bandwidth ω_BW in rad/s.
    tau_p : float or None
        Phase delay τ_p in s (None counts as 0).
    category : str
        Flight-phase category, one of :data:`CATEGORIES` (case and spaces ignored).
    """
    table = BANDWIDTH.get(check_category(category))
    if table is None or w_bw is None:
        return None
    tp = 0.0 if tau_p is None else tau_p
    for level, w_min, tp_max in table:
        if _ge(w_bw, w_min) and _le(tp, tp_max):
            return level
    return 3


def zeta_level(zeta: float, category: str) -> int:
    """Level of the short-period damping ratio.

    Parameters
    ----------
    zeta : float
        Short-period damping ratio ζ_sp.
    category : str
        Flight-phase category, one of :data:`CATEGORIES` (case and spaces ignored).
    """
    for level, lo, hi in ZETA_SP[check_category(category)]:
        if _ge(zeta, lo) and _le(zeta, hi):
            return level
    return BEYOND_LEVEL_3


def tau_e_level(tau_e: float) -> int:
    """Level of the equivalent time delay.

    Parameters
    ----------
    tau_e : float
        Equivalent time delay τ_e in s.
    """
    for level, hi in TAU_E:
        if _le(tau_e, hi):
            return level
    return BEYOND_LEVEL_3


def cap_level(cap: float, w_sp: float, category: str) -> int:
    """Level of CAP (with the ω_sp minimum of the category).

    Parameters
    ----------
    cap : float
        Control anticipation parameter in (1/s²)/(g/rad).
    w_sp : float
        Short-period frequency ω_sp in rad/s.
    category : str
        Flight-phase category, one of :data:`CATEGORIES` (case and spaces ignored).
    """
    for level, lo, hi, w_min in CAP[check_category(category)]:
        if _ge(cap, lo) and _le(cap, hi) and _ge(w_sp, w_min):
            return level
    return 3


def dropback_level(db_qss: float, qpk_qss: float) -> int:
    """1 inside Gibson's satisfactory box, 2 outside (see :data:`DROPBACK`).

    Parameters
    ----------
    db_qss : float
        Attitude dropback over the steady pitch rate, in s.
    qpk_qss : float
        Peak over steady pitch rate.
    """
    lo, hi = DROPBACK["db_qss_s"]
    return 1 if _ge(db_qss, lo) and _le(db_qss, hi) and _le(qpk_qss, DROPBACK["qpk_qss_max"]) else 2


def smith_geddes_level(phase_deg: float) -> tuple[int, bool]:
    """(Level, PIO-prone) of the phase at the criterion frequency.

    Parameters
    ----------
    phase_deg : float
        Continuous phase of θ/δ at ω_c, in degrees.
    """
    for level, lowest in SMITH_GEDDES["levels_deg"]:
        if _ge(phase_deg, lowest):
            return level, phase_deg < SMITH_GEDDES["pio_below_deg"]
    return 3, phase_deg < SMITH_GEDDES["pio_below_deg"]


def neal_smith_level(compensation_deg: float, resonance_db: float) -> int:
    """Level on the Neal-Smith chart (rectangles, see :data:`NEAL_SMITH`).

    Parameters
    ----------
    compensation_deg : float
        Pilot lead (positive) or lag compensation at the bandwidth, in degrees.
    resonance_db : float
        Closed-loop resonance max |θ/θc| in dB.
    """
    for level, res_max, lo, hi in NEAL_SMITH["levels"]:
        if _le(resonance_db, res_max) and _ge(compensation_deg, lo) and _le(compensation_deg, hi):
            return level
    return 3
