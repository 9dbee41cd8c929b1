"""Shared fixtures: an ideal Kinect-like camera and synthetic frames with known answers."""

from __future__ import annotations

import numpy as np
import pytest

from victimfusion.geometry.camera import PinholeCamera
from victimfusion.sim.depth_noise import KINECT, STEREO, noisy_depth_mm


@pytest.fixture
def kinect() -> PinholeCamera:
    """640x480 with the Kinect's 58° horizontal opening angle (f ≈ 577 px)."""
    return PinholeCamera.from_fov(640, 480, 58.0, name="kinect")


@pytest.fixture
def thermal_camera() -> PinholeCamera:
    """160x120 thermal camera with a 48° lens (f ≈ 180 px)."""
    return PinholeCamera.from_fov(160, 120, 48.0, name="thermal")


def _box_on_wall(
    camera: PinholeCamera, wall_m: float, box_m: float, center_px: tuple[int, int], half_px: int
) -> np.ndarray:
    """A 16UC1 depth image of a wall facing the camera with a square of depth ``box_m``
    covering pixels center - half_px .. center + half_px - 1."""
    depth = np.full((camera.height, camera.width), wall_m, dtype=np.float64)
    u, v = center_px
    depth[v - half_px : v + half_px, u - half_px : u + half_px] = box_m
    return np.round(depth * 1000.0).astype(np.uint16)


@pytest.fixture
def box_on_wall():
    """``box_on_wall(camera, wall_m, box_m, center_px, half_px)`` → a 16UC1 depth image."""
    return _box_on_wall


#: The depth cameras every depth-using detector test runs on: ideal depth, and
#: Kinect-like and stereo-like depth with dropouts, shadows, speckle and
#: quantisation (victimfusion.sim.depth_noise).
DEPTH_KINDS = ("clean", "kinect", "stereo")


def noisy(depth: np.ndarray, camera: PinholeCamera, kind: str, seed: int = 0,
          color: np.ndarray | None = None) -> np.ndarray:
    """``depth`` (16UC1) as the ``kind`` camera measures it (``clean``: unchanged)."""
    if kind == "clean":
        return depth
    model = {"kinect": KINECT, "stereo": STEREO}[kind]
    return noisy_depth_mm(depth, camera.fx, seed, model, color)


@pytest.fixture(params=DEPTH_KINDS)
def depth_kind(request) -> str:
    """Each test that uses it runs on clean, Kinect-like and stereo-like depth."""
    return request.param
