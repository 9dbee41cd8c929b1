"""Frame validation and the camera pose convention (REP-103/105, eq. 4.1-4.3)."""

from __future__ import annotations

import numpy as np
import pytest

from victimfusion.detectors import Frame
from victimfusion.errors import DetectorError
from victimfusion.geometry.transforms import Transform


def test_optical_axis_points_along_body_x(kinect):
    frame = Frame(stamp=0.0, camera=kinect, pose=Transform([1.0, 2.0, 0.5]),
                  depth=np.zeros((480, 640), np.uint16))
    # 2 m along the optical axis (z) is 2 m in front of the camera (body x).
    point = frame.optical_to_map.apply([0.0, 0.0, 2.0])
    np.testing.assert_allclose(point, [3.0, 2.0, 0.5], atol=1e-12)
    # Optical x (right) is body -y, optical y (down) is body -z.
    np.testing.assert_allclose(frame.optical_to_map.apply_vector([1, 0, 0]), [0, -1, 0], atol=1e-12)
    np.testing.assert_allclose(frame.optical_to_map.apply_vector([0, 1, 0]), [0, 0, -1], atol=1e-12)


def test_depth_in_metres_with_invalid_as_nan(kinect):
    depth = np.full((480, 640), 1500, np.uint16)
    depth[0, 0] = 0
    frame = Frame(stamp=0.0, camera=kinect, depth=depth)
    assert frame.depth_m[1, 1] == pytest.approx(1.5)  # eq. 4.1
    assert np.isnan(frame.depth_m[0, 0])


@pytest.mark.parametrize(
    ("kind", "image", "accepted"),
    [
        ("color", np.zeros((480, 640, 3), np.float32), "BGR uint8"),
        ("color", np.zeros((480, 640), np.uint8), "BGR uint8"),
        ("depth", np.zeros((480, 640), np.int32), "uint16 (16UC1"),
        ("depth", np.zeros((480, 640, 3), np.uint16), "uint16 (16UC1"),
        ("thermal", np.zeros((480, 640), np.uint8), "uint16 (value"),
    ],
)
def test_wrong_image_names_image_dtype_shape_and_what_is_accepted(kinect, kind, image, accepted):
    with pytest.raises(DetectorError) as err:
        Frame(stamp=0.0, camera=kinect, **{kind: image})
    msg = str(err.value)
    assert f"{kind} image" in msg
    assert str(image.dtype) in msg
    assert str(image.shape) in msg
    assert accepted in msg


def test_colour_and_depth_of_different_sizes(kinect):
    with pytest.raises(DetectorError, match="different sizes"):
        Frame(stamp=0.0, camera=kinect, color=np.zeros((480, 640, 3), np.uint8),
              depth=np.zeros((240, 320), np.uint16))


def test_image_size_must_match_the_calibration(kinect):
    with pytest.raises(DetectorError, match=r"320x240.*640x480"):
        Frame(stamp=0.0, camera=kinect, depth=np.zeros((240, 320), np.uint16))


def test_a_frame_needs_an_image(kinect):
    with pytest.raises(DetectorError, match="at least one image"):
        Frame(stamp=0.0, camera=kinect)


def test_sensor_view_has_pose_and_frustum(kinect):
    pose = Transform([1.0, 0.0, 0.5], [0.0, 0.0, 0.7071068, 0.7071068])
    frame = Frame(stamp=0.0, camera=kinect, pose=pose, depth=np.zeros((480, 640), np.uint16))
    view = frame.sensor_view(0.5, 4.0)
    assert view.position == (1.0, 0.0, 0.5)
    assert view.orientation == pytest.approx((0.0, 0.0, 0.7071068, 0.7071068))
    assert view.fov.h_fov_deg == pytest.approx(58.0)
    assert (view.fov.min_range, view.fov.max_range) == (0.5, 4.0)
