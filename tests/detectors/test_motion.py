"""Motion detection (4.2.4) and the camera-motion gate (5.2)."""

from __future__ import annotations

import numpy as np
import pytest

from victimfusion.detectors import CameraMotionGate, Frame, build_detector
from victimfusion.geometry.transforms import Transform

from .conftest import noisy


def _depth(patch_u: int | None) -> np.ndarray:
    """A wall at 3 m with a person-sized patch at 1.5 m whose left edge is at ``patch_u``."""
    depth = np.full((480, 640), 3000, np.uint16)
    if patch_u is not None:
        depth[150:350, patch_u : patch_u + 60] = 1500
    return depth


def _frame(kinect, stamp, patch_u, x=0.0, kind="clean", seed=0):
    depth = noisy(_depth(patch_u), kinect, kind, seed)
    return Frame(stamp=stamp, camera=kinect, pose=Transform([x, 0.0, 0.5]), depth=depth)


def test_moved_patch_is_motion_at_old_and_new_place(kinect, depth_kind):
    det = build_detector({"type": "motion", "name": "motion"})
    assert det.detect(_frame(kinect, 0.0, 200, kind=depth_kind, seed=1)) is None  # no reference
    result = det.process(_frame(kinect, 0.1, 300, kind=depth_kind, seed=2))
    us = sorted(b.u for b in result.blobs)
    # Where it was (now wall) and where it is now; a real camera's shadow band
    # beside the patch (~14 px at 1.5 m against 3 m) and its dropouts shift the areas.
    tol = 1e-6 if depth_kind == "clean" else 8.0
    assert us == pytest.approx([229.5, 329.5], abs=tol)
    assert all(b.v == pytest.approx(249.5, abs=tol) for b in result.blobs)
    distances = sorted(round(f.position[0], 2) for f in result.batch.features)
    assert distances == pytest.approx([1.5, 3.0], abs=0.02)


def test_still_scene_gives_an_empty_batch(kinect, depth_kind):
    det = build_detector({"type": "motion", "name": "motion"})
    det.detect(_frame(kinect, 0.0, 200, kind=depth_kind, seed=1))
    # Another frame of the same scene: other dropouts and noise, no motion.
    batch = det.detect(_frame(kinect, 0.1, 200, kind=depth_kind, seed=2))
    assert batch is not None and batch.features == ()


def test_moving_camera_suppresses_motion(kinect):
    det = build_detector({"type": "motion", "name": "motion", "camera_still_time_s": 0.5})
    det.detect(_frame(kinect, 0.0, 200, x=0.0))
    # The robot drives at 1 m/s: everything "moves", nothing is reported.
    assert det.detect(_frame(kinect, 0.1, 300, x=0.1)) is None
    assert det.detect(_frame(kinect, 0.2, 300, x=0.2)) is None
    # Stopped, but within the hold time.
    assert det.detect(_frame(kinect, 0.5, 300, x=0.2)) is None
    # After the hold time the first frame is the new reference, then detection resumes.
    assert det.detect(_frame(kinect, 0.8, 300, x=0.2)) is None
    batch = det.detect(_frame(kinect, 0.9, 300, x=0.2))
    assert batch is not None and batch.features == ()


def test_without_the_gate_a_moving_camera_sees_motion_everywhere(kinect):
    det = build_detector({"type": "motion", "name": "motion", "max_camera_speed_m_s": None})
    det.detect(_frame(kinect, 0.0, 200))
    batch = det.detect(Frame(stamp=0.1, camera=kinect, depth=np.full((480, 640), 2500, np.uint16)))
    assert batch.features  # the whole wall "moved"


def test_gate_counts_turning_on_the_spot():
    gate = CameraMotionGate(max_speed_m_s=0.1, hold_time_s=0.0)
    assert gate.update(0.0, Transform()) is False
    # 0.1 rad in 0.1 s: the point 1 m ahead moves at ~1 m/s.
    yaw = 0.1
    turned = Transform([0, 0, 0], [0, 0, np.sin(yaw / 2), np.cos(yaw / 2)])
    assert gate.update(0.1, turned) is True
    assert gate.speed_m_s == pytest.approx(1.0, rel=0.01)
    assert gate.update(0.2, turned) is False


def test_gate_restarts_when_time_goes_backwards():
    gate = CameraMotionGate(max_speed_m_s=0.1, hold_time_s=10.0)
    gate.update(5.0, Transform())
    assert gate.update(5.1, Transform([1.0, 0, 0])) is True
    assert gate.update(0.0, Transform([1.0, 0, 0])) is False  # a new replay
