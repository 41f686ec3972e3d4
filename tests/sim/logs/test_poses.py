"""The pose formulas (sim.logs.encoding) against independent references.

Positions: scenarios.geodesy's geodetic -> ECEF -> local frame, point by point.
Attitudes: scipy's rotation of the intrinsic yaw-pitch-roll sequence (body x forward,
y left, z up in a local frame with x along the heading, y left, z up).
"""

import numpy as np
from scipy.spatial.transform import Rotation

from scenarios.geodesy import LocalFrame, geodetic_to_ecef
from sim.logs.encoding import FT, attitude_quaternions, local_positions


def test_local_positions_match_the_geodesy_module():
    frame = LocalFrame(37.6, -122.37, 13.0, 297.0)
    rng = np.random.default_rng(3)
    lat, lon, alt = 37.6 + 0.05 * rng.random(25), -122.37 + 0.05 * rng.random(25), 3000 * rng.random(25)
    expected = []
    for la, lo, h in zip(lat, lon, alt, strict=True):
        along, right, up = frame.to_local(geodetic_to_ecef(la, lo, h))
        expected.append([along * FT, -right * FT, up * FT])
    np.testing.assert_allclose(local_positions(frame, lat, lon, alt), expected, rtol=0, atol=1e-6)


def test_attitude_quaternions_match_scipy():
    rng = np.random.default_rng(4)
    theta, phi, psi = rng.uniform(-80, 80, 40), rng.uniform(-170, 170, 40), rng.uniform(0, 360, 40)
    heading = 297.0
    got = attitude_quaternions(theta, phi, psi, heading)
    yaw = -((psi - heading + 180.0) % 360.0 - 180.0)
    expected = Rotation.from_euler("ZYX", np.column_stack([yaw, -theta, phi]), degrees=True).as_quat()
    expected *= np.sign(expected[:, 3:4]) * np.sign(got[:, 3:4])  # q and -q are the same rotation
    np.testing.assert_allclose(got, expected, rtol=0, atol=1e-12)
    assert attitude_quaternions(theta[:0], phi[:0], psi[:0], heading).shape == (0, 4)
