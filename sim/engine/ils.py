"""ILS sensitivities: how many degrees off a localizer course or a glide path make one dot.

The deviation angles themselves are computed per step by
:meth:`sim.engine.plan.BeamGeometry.measure` (and, operation for operation, by the compiled
executor); this module holds the constants and the once-per-run conversion from the runway's
layout to degrees per dot. Sources (docs/ils.md):

- localizer: the course sector is 700 ft wide (full fly-left to full fly-right) at the
  threshold, its full width held between 3 and 6 deg (FAA AIM 1-1-9; 14 CFR 171.253); its edge
  is at 0.155 DDM, and the difference in depth of modulation grows linearly with the angle
  inside it (ICAO Annex 10, Vol. I, 3.1.3.7);
- glide path: 0.0875 DDM at 0.12 theta below (and above) the path (ICAO Annex 10, Vol. I,
  3.1.5.6);
- a display with two dots a side: 1 dot = 0.0775 DDM on the localizer (half the sector's
  0.155), 0.0875 DDM on the glide path.

Signs: a positive deviation is the aircraft right of the localizer course (looking along the
runway heading, towards the runway) or above the glide path.
"""

from __future__ import annotations

import math

LOC_SECTOR_DDM = 0.155
"""DDM at the edge of the localizer's course sector."""
LOC_DOT_DDM = 0.0775
"""DDM of one dot on the localizer (two dots a side)."""
GS_DOT_DDM = 0.0875
"""DDM of one dot on the glide path."""
GS_DOT_FRACTION = 0.12
"""The glide path gives :data:`GS_DOT_DDM` at this fraction of its angle off the path."""
COURSE_WIDTH_FT = 700.0
"""Full localizer course width at the threshold."""
SECTOR_LIMITS_DEG = (3.0, 6.0)
"""The course sector's full width is held between these."""
ANTENNA_BEYOND_FT = 1000.0
"""Default distance of the localizer antenna beyond the runway's stop end."""
DECISION_HEIGHT_FT = 200.0
"""CAT I decision height above the threshold."""


def localizer_half_sector_deg(course_width_ft: float, threshold_to_antenna_ft: float) -> float:
    """Half the localizer's course sector (deg): the angle at which the DDM is 0.155.

    Parameters
    ----------
    course_width_ft : float
        Full course width at the threshold (700 ft).
    threshold_to_antenna_ft : float
        Distance from the threshold to the antenna (runway length + distance beyond its end).

    Returns
    -------
    float
        ``atan(width / 2 / distance)``, the full sector held within :data:`SECTOR_LIMITS_DEG`.
    """
    half = math.degrees(math.atan2(0.5 * course_width_ft, threshold_to_antenna_ft))
    lo, hi = SECTOR_LIMITS_DEG
    return min(max(half, 0.5 * lo), 0.5 * hi)


def localizer_deg_per_dot(course_width_ft: float, threshold_to_antenna_ft: float) -> float:
    """Degrees off the localizer course per dot (:data:`LOC_DOT_DDM` of the sector's DDM).

    Parameters
    ----------
    course_width_ft : float
        Full course width at the threshold.
    threshold_to_antenna_ft : float
        Distance from the threshold to the antenna.
    """
    return localizer_half_sector_deg(course_width_ft, threshold_to_antenna_ft) * (
        LOC_DOT_DDM / LOC_SECTOR_DDM
    )


def glide_slope_deg_per_dot(glide_slope_deg: float) -> float:
    """Degrees off the glide path per dot: 0.12 theta (0.36 deg on a 3-deg path).

    Parameters
    ----------
    glide_slope_deg : float
        The glide path's angle theta.
    """
    return GS_DOT_FRACTION * glide_slope_deg
