"""Hole detection (4.2.3): a recessed box is a hole at the right place, a protruding one is not."""

from __future__ import annotations

import numpy as np
import pytest

from victimfusion.detectors import Frame, build_detector
from victimfusion.geometry.transforms import Transform


def _hole_detector(**extra):
    return build_detector({"type": "hole", "name": "hole", **extra})


def test_recessed_box_is_a_hole_at_its_place(kinect, box_on_wall):
    # A wall 2 m ahead with a 0.3 m recess, 40x40 px around pixel (400, 200).
    depth = box_on_wall(kinect, wall_m=2.0, box_m=2.3, center_px=(400, 200), half_px=20)
    pose = Transform([1.0, -1.0, 0.4])
    frame = Frame(stamp=0.0, camera=kinect, pose=pose, depth=depth)
    result = _hole_detector().process(frame)
    (blob,) = result.blobs
    assert (blob.u, blob.v) == pytest.approx((399.5, 199.5), abs=0.6)
    (feature,) = result.batch.features
    # At the opening (the wall's depth, 2 m), eq. 4.2 then the pose.
    x = 2.0
    y = -(399.5 - kinect.cx) / kinect.fx * 2.0
    z = -(199.5 - kinect.cy) / kinect.fy * 2.0
    assert feature.position == pytest.approx((1.0 + x, -1.0 + y, 0.4 + z), abs=0.01)
    opening_m = 40 / kinect.fx * 2.0  # 0.139 m
    assert feature.radius == pytest.approx(opening_m / 2, rel=0.1)


def test_inside_position_uses_the_depth_seen_through_the_hole(kinect, box_on_wall):
    depth = box_on_wall(kinect, wall_m=2.0, box_m=2.3, center_px=(320, 240), half_px=20)
    frame = Frame(stamp=0.0, camera=kinect, depth=depth)
    (feature,) = _hole_detector(hole_position="inside").detect(frame).features
    assert feature.position[0] == pytest.approx(2.3, abs=0.01)


def test_protruding_box_is_not_a_hole(kinect, box_on_wall):
    depth = box_on_wall(kinect, wall_m=2.0, box_m=1.7, center_px=(400, 200), half_px=20)
    batch = _hole_detector().detect(Frame(stamp=0.0, camera=kinect, depth=depth))
    assert batch.features == ()


def test_a_recess_touching_the_border_is_not_enclosed(kinect, box_on_wall):
    depth = box_on_wall(kinect, wall_m=2.0, box_m=2.3, center_px=(20, 240), half_px=20)
    assert _hole_detector().detect(Frame(stamp=0.0, camera=kinect, depth=depth)).features == ()


@pytest.mark.parametrize(("half_px", "found"), [(3, False), (20, True), (150, False)])
def test_metric_size_range(kinect, box_on_wall, half_px, found):
    # 6 px = 0.02 m (too small), 40 px = 0.14 m, 300 px = 1.04 m (too big) at 2 m.
    depth = box_on_wall(kinect, wall_m=2.0, box_m=2.3, center_px=(320, 240), half_px=half_px)
    det = _hole_detector(hole_size_min_m=0.05, hole_size_max_m=0.8, min_area_px=1)
    assert bool(det.detect(Frame(stamp=0.0, camera=kinect, depth=depth)).features) is found


def test_sloped_floor_is_not_a_step(kinect):
    # A plane tilted away from the camera: smooth depth gradient, no enclosed area.
    rows = np.linspace(1.0, 3.0, 480)[:, None] * np.ones((1, 640))
    depth = np.round(rows * 1000).astype(np.uint16)
    assert _hole_detector().detect(Frame(stamp=0.0, camera=kinect, depth=depth)).features == ()


def test_invalid_depth_is_never_a_hole(kinect, box_on_wall):
    depth = box_on_wall(kinect, wall_m=2.0, box_m=0.0, center_px=(320, 240), half_px=20)
    assert _hole_detector().detect(Frame(stamp=0.0, camera=kinect, depth=depth)).features == ()


def test_use_scaling_finds_the_same_hole_in_full_resolution_pixels(kinect, box_on_wall):
    depth = box_on_wall(kinect, wall_m=2.0, box_m=2.3, center_px=(400, 200), half_px=20)
    frame = Frame(stamp=0.0, camera=kinect, depth=depth)
    (full,) = _hole_detector().process(frame).blobs
    (half,) = _hole_detector(use_scaling=True).process(frame).blobs
    assert half.u == pytest.approx(full.u, abs=1.5) and half.v == pytest.approx(full.v, abs=1.5)
    assert half.width_px == pytest.approx(full.width_px, abs=3)
