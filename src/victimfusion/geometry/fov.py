"""Fields of view: which points a sensor could see (thesis 4.3, visibility test).

A frustum (cameras) is a pyramid along the sensor's x axis (REP-103 body
frame: x forward, y left, z up) with full opening angles ``h_fov_deg`` and
``v_fov_deg`` and near/far planes ``min_range``/``max_range`` measured along
x (for angles of 180 degrees or more, ranges are distances from the sensor).
A sphere (microphones, CO2 sensors) is a ball of ``radius`` around the
sensor. Occlusion by walls is a separate test layered on top of this one.
"""

from __future__ import annotations

import functools

import numpy as np
from scipy.spatial.transform import Rotation

from ..messages import FrustumFov, SensorView, SphereFov


@functools.lru_cache(maxsize=256)
def _to_sensor(orientation: tuple[float, ...]) -> np.ndarray:
    """The rotation matrix from ``map`` into the sensor's frame (kept: a robot's
    sensors send many batches from the same orientation, and building it with
    scipy costs more than the test itself)."""
    matrix = Rotation.from_quat(orientation).inv().as_matrix()
    matrix.setflags(write=False)
    return matrix


def points_in_view(sensor: SensorView, points: np.ndarray) -> np.ndarray:
    """Which of ``points`` (n×3, in ``map``) lie inside the sensor's field of view.

    Returns:
        A boolean array of length n; all False when the view has no ``fov``.
    """
    points = np.asarray(points, dtype=float).reshape(-1, 3)
    fov = sensor.fov
    if fov is None or len(points) == 0:
        return np.zeros(len(points), dtype=bool)
    offset = points - np.asarray(sensor.position, dtype=float)
    if isinstance(fov, SphereFov):
        return np.einsum("ij,ij->i", offset, offset) <= fov.radius * fov.radius
    assert isinstance(fov, FrustumFov)
    local = offset @ _to_sensor(tuple(sensor.orientation)).T
    x, y, z = local[:, 0], local[:, 1], local[:, 2]
    half_h = np.radians(fov.h_fov_deg / 2.0)
    half_v = np.radians(fov.v_fov_deg / 2.0)
    if fov.h_fov_deg < 180.0:
        # A pyramid: near and far planes along x, the angles as slopes.
        inside = (x > 0.0) & (x >= fov.min_range) & (x <= fov.max_range)
        inside &= np.abs(y) <= x * np.tan(half_h)
        inside &= np.abs(z) <= x * np.tan(min(half_v, np.radians(89.999)))
        return inside
    # Wider than a half-space (e.g. a 360 degree sensor): ranges are distances.
    rng = np.sqrt(x * x + y * y + z * z)
    inside = (rng >= fov.min_range) & (rng <= fov.max_range)
    inside &= np.abs(np.arctan2(y, x)) <= half_h
    inside &= np.abs(np.arctan2(z, np.hypot(x, y))) <= half_v
    return inside
