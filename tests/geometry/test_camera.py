"""Pinhole camera and depth helpers (eq. 4.1, 4.2, 4.6)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from victimfusion.errors import GeometryError
from victimfusion.geometry.camera import PinholeCamera, depth_to_metres, robust_depth

KINECT_YAML = """\
image_width: 640
image_height: 480
camera_name: kinect_rgb
camera_matrix:
  rows: 3
  cols: 3
  data: [525.0, 0.0, 319.5, 0.0, 526.0, 239.5, 0.0, 0.0, 1.0]
distortion_model: plumb_bob
distortion_coefficients:
  rows: 1
  cols: 5
  data: [0.1, -0.2, 0.0, 0.0, 0.0]
"""


@pytest.fixture
def kinect(tmp_path) -> PinholeCamera:
    path = tmp_path / "kinect.yaml"
    path.write_text(KINECT_YAML)
    return PinholeCamera.from_yaml(path)


def test_from_yaml_reads_camera_info_fields(kinect):
    assert (kinect.fx, kinect.fy, kinect.cx, kinect.cy) == (525.0, 526.0, 319.5, 239.5)
    assert (kinect.width, kinect.height, kinect.name) == (640, 480, "kinect_rgb")


def test_from_yaml_missing_key_names_file_and_key(tmp_path):
    path = tmp_path / "broken.yaml"
    path.write_text(KINECT_YAML.replace("image_height: 480\n", ""))
    with pytest.raises(GeometryError, match=r"broken\.yaml.*'image_height'"):
        PinholeCamera.from_yaml(path)
    with pytest.raises(GeometryError, match="nope.yaml"):
        PinholeCamera.from_yaml(tmp_path / "nope.yaml")


def test_from_fov_square_pixels_and_frustum_angles():
    cam = PinholeCamera.from_fov(160, 120, h_fov_deg=58.0)
    assert cam.fx == cam.fy == pytest.approx(80.0 / math.tan(math.radians(29.0)))
    fov = cam.frustum(0.5, 6.0)
    assert fov.h_fov_deg == pytest.approx(58.0)
    assert fov.v_fov_deg == pytest.approx(math.degrees(2 * math.atan(60.0 / cam.fy)))
    assert (fov.min_range, fov.max_range) == (0.5, 6.0)


def test_pixel_to_ray_is_eq_4_6(kinect):
    ray = kinect.pixel_to_ray(319.5 + 52.5, 239.5 - 105.2)
    np.testing.assert_allclose(ray, [0.1, -0.2, 1.0])
    rays = kinect.pixel_to_ray(np.array([0.0, 639.0]), np.array([0.0, 479.0]), normalize=True)
    assert rays.shape == (2, 3)
    np.testing.assert_allclose(np.linalg.norm(rays, axis=1), 1.0)


@pytest.mark.parametrize(
    "image",
    [np.full((480, 640), 2000, dtype=np.uint16), np.full((480, 640), 2.0, dtype=np.float32)],
    ids=["16UC1", "32FC1"],
)
def test_depth_projection_of_a_known_pixel(kinect, image):
    # eq. 4.1: 2000 mm = 2 m; eq. 4.2 at pixel (424.5, 134.3): 2 * (0.2, -0.2, 1).
    depth = depth_to_metres(image)
    u, v = 319.5 + 105.0, 239.5 - 105.2
    point = kinect.pixel_to_point(u, v, depth[int(round(v)), int(round(u))])
    np.testing.assert_allclose(point, [0.4, -0.4, 2.0], rtol=1e-6)
    pu, pv, inside = kinect.project(point[None])
    np.testing.assert_allclose([pu[0], pv[0]], [u, v])
    assert inside[0]


def test_project_marks_points_behind_or_outside():
    cam = PinholeCamera(100.0, 100.0, 49.5, 49.5, 100, 100)
    u, v, inside = cam.project(np.array([[0, 0, 1.0], [0, 0, -1.0], [10.0, 0, 1.0]]))
    assert inside.tolist() == [True, False, False]
    assert math.isnan(u[1]) and math.isnan(v[1])


def test_depth_to_metres_invalid_readings_are_nan():
    raw = np.array([[0, 500, 1500, 7000]], dtype=np.uint16)
    depth = depth_to_metres(raw, min_range=0.7, max_range=6.0)
    assert np.isnan(depth[0, [0, 1, 3]]).all() and depth[0, 2] == pytest.approx(1.5)
    f = depth_to_metres(np.array([[np.nan, 0.0, 1.25]], dtype=np.float32))
    assert np.isnan(f[0, :2]).all() and f[0, 2] == 1.25
    with pytest.raises(GeometryError, match="float64.*uint16.*float32"):
        depth_to_metres(np.zeros((2, 2)))


def test_robust_depth_median_of_valid_window():
    depth = np.full((10, 10), np.nan)
    depth[4:7, 4:7] = [[1.0, 2.0, 3.0], [4.0, np.nan, 5.0], [6.0, 7.0, 100.0]]
    assert robust_depth(depth, 5, 5, window=3) == pytest.approx(4.5)
    out = robust_depth(depth, [5.2, 0.0, -3.0], [4.9, 0.0, 2.0], window=3)
    assert out[0] == pytest.approx(4.5) and np.isnan(out[1]) and np.isnan(out[2])
    with pytest.raises(GeometryError, match="odd"):
        robust_depth(depth, 5, 5, window=4)


def test_bad_intrinsics_name_the_field():
    with pytest.raises(GeometryError, match="fx"):
        PinholeCamera(0.0, 1.0, 0.0, 0.0, 10, 10)
    with pytest.raises(GeometryError, match="cy"):
        PinholeCamera(1.0, 1.0, 0.0, float("nan"), 10, 10)


def test_from_yaml_uses_the_projection_matrix_of_rectified_images(tmp_path):
    path = tmp_path / "thermal.yaml"
    path.write_text(
        KINECT_YAML
        + "projection_matrix:\n  rows: 3\n  cols: 4\n"
        + "  data: [500.0, 0.0, 321.0, 0.0, 0.0, 502.0, 241.0, 0.0, 0.0, 0.0, 1.0, 0.0]\n"
    )
    cam = PinholeCamera.from_yaml(path)
    assert (cam.fx, cam.fy, cam.cx, cam.cy) == (500.0, 502.0, 321.0, 241.0)
