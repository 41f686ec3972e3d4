"""The steady wind of a scenario's ``[wind]`` table, set in JSBSim after trim (trim is in still air).

``from_deg`` is the meteorological direction, the one the wind blows FROM (deg true): a wind
from 240 blows towards 060. JSBSim takes the wind as the velocity of the air in its local
north-east-down frame (``atmosphere/wind-north-fps``, ``atmosphere/wind-east-fps``), so the
components are ``-speed cos(from)`` north and ``-speed sin(from)`` east. Turbulence
(``[turbulence]``) is added on top by JSBSim.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any, Protocol

KT_TO_FPS = 1.6878098571011957
"""One knot in ft/s (1852 m / 3600 s / 0.3048 m)."""
WIND_NORTH = "atmosphere/wind-north-fps"
WIND_EAST = "atmosphere/wind-east-fps"


class PropertySetter(Protocol):
    """What :func:`set_wind` needs of the aircraft."""

    def set(self, name: str, value: float) -> None:
        """Set a JSBSim property."""


def wind_components_fps(speed_kts: float, from_deg: float) -> tuple[float, float]:
    """(north, east) velocity of the air in ft/s of a wind ``speed_kts`` blowing from ``from_deg``.

    Parameters
    ----------
    speed_kts : float
        Wind speed (kt).
    from_deg : float
        The direction it blows from (deg true, meteorological convention).
    """
    towards = math.radians(from_deg + 180.0)
    speed = speed_kts * KT_TO_FPS
    return speed * math.cos(towards), speed * math.sin(towards)


def set_wind(ac: PropertySetter, wind: Mapping[str, Any] | None) -> None:
    """Set the scenario's steady wind (nothing without a ``[wind]`` table or at zero speed).

    Parameters
    ----------
    ac : JSBSimAircraft
        The trimmed aircraft.
    wind : mapping or None
        The validated ``[wind]`` table (``speed_kts``, ``from_deg``).
    """
    if not wind or wind["speed_kts"] == 0.0:
        return
    north, east = wind_components_fps(wind["speed_kts"], wind["from_deg"])
    ac.set(WIND_NORTH, north)
    ac.set(WIND_EAST, east)
