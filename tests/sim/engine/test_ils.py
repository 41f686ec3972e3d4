"""ILS geometry against outside truth: the beam stage's localizer and glide-path angles against
ellipsoidal geometry written out here (WGS-84 from its published constants, the beams as the
vertical planes through the antenna and the aim point), the dots against the published
sensitivities (ICAO Annex 10, 14 CFR 171, AIM 1-1-9: 1 dot = 175 ft off the centreline at the
threshold of a 700-ft course, 0.12 theta on the glide path, the sector held within 3-6 deg), and
the two executors' beam arithmetic bit for bit."""

import math

import numpy as np
import pytest

from scenarios.geodesy import LocalFrame
from sim.engine import ils
from sim.engine.plan import beam_geometry
from sim.engine.tasks import aim_point_frame

# WGS-84 as published (NIMA TR8350.2): a = 6378137 m, 1/f = 298.257223563; 1 ft = 0.3048 m exactly
A_FT = 6378137.0 / 0.3048
F = 1.0 / 298.257223563
RUNWAY = {
    "lat_deg": 37.61134,
    "lon_deg": -122.35716,
    "elevation_ft": 13.0,
    "heading_deg": 297.9,
    "length_ft": 11870.0,
    "width_ft": 200.0,
}
LOCALIZER = {"antenna_beyond_ft": 1000.0, "course_width_ft": 700.0}
AIM_FT = 1000.0


def ecef(lat_deg, lon_deg, h_ft):
    """Geodetic -> ECEF (ft), the textbook closed form (prime-vertical radius N)."""
    e2 = F * (2.0 - F)
    lat, lon = np.radians(lat_deg), np.radians(lon_deg)
    n = A_FT / np.sqrt(1.0 - e2 * np.sin(lat) ** 2)
    return np.array(
        [
            (n + h_ft) * np.cos(lat) * np.cos(lon),
            (n + h_ft) * np.cos(lat) * np.sin(lon),
            (n * (1 - e2) + h_ft) * np.sin(lat),
        ]
    )


def east_north_up(lat_deg, lon_deg):
    """Unit east, north and up (the ellipsoid's normal) at a geodetic position, in ECEF."""
    lat, lon = np.radians(lat_deg), np.radians(lon_deg)
    up = np.array([np.cos(lat) * np.cos(lon), np.cos(lat) * np.sin(lon), np.sin(lat)])
    east = np.array([-np.sin(lon), np.cos(lon), 0.0])
    return east, np.cross(up, east), up


def geodetic(xyz):
    """ECEF -> geodetic latitude, longitude (deg), Bowring's closed form (sub-mm near the ground)."""
    e2 = F * (2.0 - F)
    b = A_FT * (1.0 - F)
    ep2 = (A_FT**2 - b**2) / b**2
    x, y, z = xyz
    p = math.hypot(x, y)
    th = math.atan2(z * A_FT, p * b)
    lat = math.atan2(z + ep2 * b * math.sin(th) ** 3, p - e2 * A_FT * math.cos(th) ** 3)
    return math.degrees(lat), math.degrees(math.atan2(y, x))


def truth(lat, lon, h):
    """(localizer deg right of the course, glide-path deg above the path) from the aim point and
    antenna built here: the aim point AIM_FT along the runway's heading from the threshold, the
    course the runway's heading at the aim point (true heading: its own east and north), the
    antenna length + 1000 ft from the threshold along it; the beams the vertical planes there."""
    east, north, _ = east_north_up(RUNWAY["lat_deg"], RUNWAY["lon_deg"])
    hdg = math.radians(RUNWAY["heading_deg"])
    threshold = ecef(RUNWAY["lat_deg"], RUNWAY["lon_deg"], RUNWAY["elevation_ft"])
    aim = threshold + AIM_FT * (math.sin(hdg) * east + math.cos(hdg) * north)
    east, north, up = east_north_up(*geodetic(aim))
    course = math.sin(hdg) * east + math.cos(hdg) * north
    antenna = aim + (RUNWAY["length_ft"] + LOCALIZER["antenna_beyond_ft"] - AIM_FT) * course
    right = np.cross(course, up)
    v = ecef(lat, lon, h) - antenna
    loc = math.degrees(math.atan2(v @ right, -(v @ course)))
    w = ecef(lat, lon, h) - aim
    gs = math.degrees(math.atan2(w @ up, -(w @ course))) - 3.0
    return loc, gs


@pytest.fixture(scope="module")
def beam():
    return beam_geometry(aim_point_frame(RUNWAY, AIM_FT), RUNWAY, 3.0, AIM_FT, LOCALIZER)


def approach_points(n=200, seed=3):
    """Random positions 0.5-15 nmi before the aim point, within 3 deg of the course, 0-4000 ft up."""
    rng = np.random.default_rng(seed)
    frame = LocalFrame(RUNWAY["lat_deg"], RUNWAY["lon_deg"], RUNWAY["elevation_ft"], RUNWAY["heading_deg"])
    from scenarios.geodesy import ecef_to_geodetic

    for _ in range(n):
        d = rng.uniform(0.5, 15.0) * 6076.1
        cross = math.tan(math.radians(rng.uniform(-3, 3))) * (d + 12870.0)
        yield (*ecef_to_geodetic(frame.to_ecef([-d, cross, 0.0]))[:2], rng.uniform(0.0, 4000.0))


def test_the_localizer_and_glide_path_angles_are_the_geometry_written_out(beam):
    worst_loc = worst_gs = 0.0
    for lat, lon, h in approach_points():
        _, gs_deg, loc_deg, loc_dots, gs_dots = beam.measure(lat, lon, h)
        loc, gs = truth(lat, lon, h)
        worst_loc = max(worst_loc, abs(loc_deg - loc))
        worst_gs = max(worst_gs, abs(gs_deg - gs))
        assert loc_dots == loc_deg / beam.loc_deg_per_dot and gs_dots == gs_deg / beam.gs_deg_per_dot
    assert worst_loc < 1e-9 and worst_gs < 1e-9, (worst_loc, worst_gs)


def test_the_signs_are_right_of_the_course_and_above_the_path(beam):
    frame = aim_point_frame(RUNWAY, AIM_FT)
    from scenarios.geodesy import ecef_to_geodetic

    def at(along, cross, up):
        lat, lon, h = ecef_to_geodetic(frame.to_ecef([along, cross, up]))
        return beam.measure(lat, lon, h)

    d = 3 * 6076.1
    on = at(-d, 0.0, d * math.tan(math.radians(3.0)))
    assert abs(on[2]) < 1e-9 and abs(on[1]) < 1e-9 and abs(on[0]) < 1e-6
    right_high = at(-d, 500.0, d * math.tan(math.radians(3.0)) + 100.0)
    assert right_high[2] > 0 and right_high[3] > 0 and right_high[0] > 0 and right_high[4] > 0
    left_low = at(-d, -500.0, d * math.tan(math.radians(3.0)) - 100.0)
    assert left_low[2] < 0 and left_low[3] < 0 and left_low[0] < 0 and left_low[4] < 0


def test_one_localizer_dot_is_175_ft_at_the_threshold(beam):
    # AIM 1-1-9: 700 ft from full fly-left to full fly-right at the threshold; 2 dots a side
    frame = aim_point_frame(RUNWAY, AIM_FT)
    from scenarios.geodesy import ecef_to_geodetic

    for cross, dots in ((175.0, 1.0), (350.0, 2.0), (-175.0, -1.0)):
        lat, lon, h = ecef_to_geodetic(frame.to_ecef([-AIM_FT, cross, 50.0]))
        # linear in the angle, not in feet: atan(175/D) against atan(350/D)/2 differ by 1e-4
        assert beam.measure(lat, lon, h)[3] == pytest.approx(dots, rel=2e-4)
    # 0.155 DDM at the sector's edge, 0.0775 DDM a dot
    assert ils.LOC_DOT_DDM / ils.LOC_SECTOR_DDM == 0.5
    assert beam.loc_deg_per_dot == pytest.approx(0.5 * math.degrees(math.atan(350.0 / 12870.0)), rel=1e-12)


def test_the_course_sector_is_held_between_3_and_6_deg():
    # a short runway would give 10 deg: 6 (1.5 deg a dot); a long one 2.4 deg: 3 (0.75 deg a dot)
    assert ils.localizer_deg_per_dot(700.0, 4000.0) == pytest.approx(1.5)
    assert ils.localizer_deg_per_dot(700.0, 16500.0) == pytest.approx(0.75)
    inside = ils.localizer_deg_per_dot(700.0, 10000.0)  # 4.0 deg: as is
    assert inside == pytest.approx(0.5 * math.degrees(math.atan(0.035)), rel=1e-12)
    assert ils.localizer_half_sector_deg(700.0, 10000.0) == pytest.approx(math.degrees(math.atan(0.035)))


def test_one_glide_path_dot_is_0_12_theta(beam):
    # ICAO Annex 10: 0.0875 DDM at 0.12 theta; 0.36 deg on a 3-deg path
    assert beam.gs_deg_per_dot == pytest.approx(0.36, rel=1e-12)
    assert ils.glide_slope_deg_per_dot(2.5) == pytest.approx(0.30, rel=1e-12)
    frame = aim_point_frame(RUNWAY, AIM_FT)
    from scenarios.geodesy import ecef_to_geodetic

    d = 4 * 6076.1
    lat, lon, h = ecef_to_geodetic(frame.to_ecef([-d, 0.0, d * math.tan(math.radians(3.36))]))
    assert beam.measure(lat, lon, h)[4] == pytest.approx(1.0, rel=1e-9)


def test_no_localizer_no_localizer_values():
    geometry = beam_geometry(aim_point_frame(RUNWAY, AIM_FT), RUNWAY, 3.0, AIM_FT, None)
    assert not geometry.has_localizer
    out = geometry.measure(37.5, -122.2, 2000.0)
    assert math.isnan(out[2]) and math.isnan(out[3]) and math.isfinite(out[4])
    assert geometry.deviation(37.5, -122.2, 2000.0) == out[:2]


def test_the_ils_metrics_read_the_decision_height_row_and_the_track():
    from scenarios.geodesy import ecef_to_geodetic
    from sim.engine.metrics import ils_metrics

    # a straight track north-east (045 at the DH row: the frame's origin), descending through
    # 1000 ft and the DH
    frame = LocalFrame(37.6, -122.4, 0.0, 45.0)
    n = 101
    along = (np.arange(n) - 91) * 10.0  # row 91 is at 199 ft
    lat, lon = np.transpose([ecef_to_geodetic(frame.to_ecef([a, 0.0, 0.0]))[:2] for a in along])
    agl = np.linspace(1200.0, 100.0, n)  # 11 ft a row: the DH row is the first at or below 200
    loc = np.linspace(2.0, -0.5, n)
    gs = np.sin(np.arange(n))
    signals = {"agl": agl, "loc_dots": loc, "gs_dots": gs, "lat": lat, "lon": lon, "phi": np.arange(n) * 0.1}
    signals["psi"] = np.full(n, 45.0 + 7.0)  # nose 7 deg right of the track
    m = ils_metrics(signals, 200.0)
    i = int(np.argmax(agl <= 200.0))
    assert agl[i] <= 200.0 < agl[i - 1] and i == 91
    assert (m["localizer_dots_at_dh"], m["glideslope_dots_at_dh"], m["bank_deg_at_dh"]) == (
        loc[i],
        gs[i],
        0.1 * i,
    )
    assert m["crab_deg_at_dh"] == pytest.approx(7.0, abs=1e-7)
    below = agl <= 1000.0
    assert m["localizer_dots_max_abs_below_1000ft"] == np.max(np.abs(loc[below]))
    assert m["glideslope_dots_max_abs_below_1000ft"] == np.max(np.abs(gs[below]))
    assert m["localizer_dots_final"] == loc[-1]
    signals["psi"] = np.full(n, 45.0 - 5.0 + 360.0)  # 400 deg is 40: 5 deg left, wrapped
    assert ils_metrics(signals, 200.0)["crab_deg_at_dh"] == pytest.approx(-5.0, abs=1e-7)
    none = ils_metrics({**signals, "agl": agl + 2000.0}, 200.0)
    assert none["localizer_dots_at_dh"] is None and none["crab_deg_at_dh"] is None
    assert none["localizer_dots_max_abs_below_1000ft"] is None
    assert ils_metrics(signals, None)["bank_deg_at_dh"] is None
