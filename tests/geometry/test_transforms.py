"""Rigid transforms and the tf2-like buffer (eq. 4.3, 4.7; Section 5.2)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from victimfusion.errors import GeometryError
from victimfusion.geometry.transforms import (
    OPTICAL_TO_BODY,
    Transform,
    TransformBuffer,
    body_to_optical,
    optical_to_body,
)

finite = st.floats(-100.0, 100.0, allow_nan=False)
quat = st.tuples(*[st.floats(-1.0, 1.0, allow_nan=False)] * 4).filter(
    lambda q: math.sqrt(sum(c * c for c in q)) > 0.1
)
transforms = st.builds(Transform, st.tuples(finite, finite, finite), quat)
points = st.lists(st.tuples(finite, finite, finite), min_size=1, max_size=5)


def yaw(deg: float, position=(0.0, 0.0, 0.0)) -> Transform:
    return Transform.from_rotation(Rotation.from_euler("z", deg, degrees=True), position)


def test_apply_rotates_then_translates():
    t = yaw(90.0, (1.0, 2.0, 3.0))
    np.testing.assert_allclose(t.apply([1.0, 0.0, 0.0]), [1.0, 3.0, 3.0], atol=1e-12)
    np.testing.assert_allclose(t.apply_vector([1.0, 0.0, 0.0]), [0.0, 1.0, 0.0], atol=1e-12)
    assert t.apply(np.zeros((4, 3))).shape == (4, 3)


def test_matrix_round_trip_and_compose_matches_matrix_product():
    a, b = yaw(30.0, (1.0, 0.0, 0.0)), yaw(-75.0, (0.0, 2.0, 1.0))
    np.testing.assert_allclose(a.compose(b).as_matrix(), a.as_matrix() @ b.as_matrix(), atol=1e-12)
    assert Transform.from_matrix(a.as_matrix()).is_close(a)


@settings(max_examples=60, deadline=None)
@given(transforms, points)
def test_transform_compose_inverse_is_identity(t, pts):
    pts = np.asarray(pts)
    assert t.compose(t.inverse()).is_close(Transform.identity(), atol=1e-9)
    np.testing.assert_allclose(t.inverse().apply(t.apply(pts)), pts, atol=1e-8)


def test_optical_to_body_axes():
    # optical z (forward) -> body x, optical x (right) -> body -y, optical y (down) -> body -z
    np.testing.assert_allclose(
        optical_to_body(np.eye(3)), [[0, -1, 0], [0, 0, -1], [1, 0, 0]], atol=1e-12
    )
    np.testing.assert_allclose(body_to_optical(optical_to_body([0.3, -0.2, 2.0])),
                               [0.3, -0.2, 2.0], atol=1e-12)
    # The quaternion ROS camera drivers publish for <camera>_link -> <camera>_optical_frame.
    assert OPTICAL_TO_BODY.is_close(Transform([0, 0, 0], [-0.5, 0.5, -0.5, 0.5]))


@pytest.mark.parametrize(
    ("position", "orientation", "needle"),
    [
        ((0.0, float("nan"), 0.0), (0, 0, 0, 1), "nan"),
        ((0.0, 0.0, 0.0), (0, 0, 0, 0), "non-zero length"),
        ((0.0, 0.0), (0, 0, 0, 1), "3 numbers"),
        ((0.0, 0.0, 0.0), (0, float("inf"), 0, 1), "orientation"),
    ],
)
def test_bad_pose_is_a_geometry_error_naming_the_value(position, orientation, needle):
    with pytest.raises(GeometryError, match=needle):
        Transform(position, orientation)


def make_buffer() -> TransformBuffer:
    buf = TransformBuffer()
    buf.set_static("base_link", "kinect", Transform([0.1, 0.0, 0.5]))
    buf.set_static("base_link", "thermal", yaw(90.0, (0.0, 0.2, 0.4)))
    buf.set_transform("map", "base_link", Transform([1.0, 0.0, 0.0]), stamp=10.0)
    buf.set_transform("map", "base_link", yaw(90.0, (3.0, 0.0, 0.0)), stamp=12.0)
    return buf


def test_buffer_chains_static_and_moving_links():
    buf = make_buffer()
    t = buf.lookup("map", "kinect", 10.0)
    np.testing.assert_allclose(t.apply([0.0, 0.0, 0.0]), [1.1, 0.0, 0.5], atol=1e-12)
    # Sibling frames: thermal -> kinect goes up to base_link and down again.
    k_from_t = buf.lookup("kinect", "thermal", 11.0)
    np.testing.assert_allclose(k_from_t.apply([1.0, 0.0, 0.0]), [-0.1, 1.2, -0.1], atol=1e-12)
    # The reverse lookup is the inverse.
    assert buf.lookup("thermal", "map", 11.0).is_close(buf.lookup("map", "thermal", 11.0).inverse())


def test_buffer_interpolates_lerp_and_slerp():
    buf = make_buffer()
    t = buf.lookup("map", "base_link", 11.0)
    np.testing.assert_allclose(t.position, [2.0, 0.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(t.rotation.as_euler("xyz", degrees=True), [0, 0, 45.0], atol=1e-9)
    # Latest common stamp (tf2 Time(0)).
    assert buf.lookup("map", "kinect").is_close(buf.lookup("map", "kinect", 12.0))


def test_buffer_errors_name_the_frame_or_stamp():
    buf = make_buffer()
    buf.set_static("odom_other", "lidar", Transform())
    with pytest.raises(GeometryError, match="'camera_x'"):
        buf.lookup("map", "camera_x", 11.0)
    with pytest.raises(GeometryError, match="not connected"):
        buf.lookup("map", "lidar", 11.0)
    with pytest.raises(GeometryError, match=r"stamp 13\.0 is out of range"):
        buf.lookup("map", "kinect", 13.0)
    with pytest.raises(GeometryError, match="already has parent"):
        buf.set_static("odom", "kinect", Transform())
    with pytest.raises(GeometryError, match="loop"):
        buf.set_static("kinect", "map", Transform())


def test_buffer_drops_old_stamps():
    buf = TransformBuffer(cache_seconds=1.0)
    for s in range(5):
        buf.set_transform("map", "base_link", Transform([float(s), 0, 0]), stamp=float(s))
    assert buf.can_transform("map", "base_link", 3.5)
    assert not buf.can_transform("map", "base_link", 1.0)


def test_buffer_keeps_the_stamp_before_its_window():
    # Review regression: with a 1 s window and stamps 0 ... 1.6, a lookup at 0.61 lies
    # inside the window and must interpolate between 0.4 and 0.8 (as tf2 does).
    buf = TransformBuffer(cache_seconds=1.0)
    for s in (0.0, 0.4, 0.8, 1.2, 1.6):
        buf.set_transform("map", "base_link", Transform([s, 0, 0]), stamp=s)
    assert buf.lookup("map", "base_link", 0.61).position[0] == pytest.approx(0.61)
    assert not buf.can_transform("map", "base_link", 0.2)
