"""Face detection (4.2.2) on the astronaut photo, with the metric face-height filter."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
import skimage.data

from victimfusion.detectors import Frame, build_detectors
from victimfusion.geometry.camera import PinholeCamera
from victimfusion.sim.depth_noise import KINECT

from .conftest import noisy

CAMERA = PinholeCamera.from_fov(512, 512, 58.0, name="kinect")


@pytest.fixture(scope="module")
def astronaut() -> np.ndarray:
    return cv2.cvtColor(skimage.data.astronaut(), cv2.COLOR_RGB2BGR)


def _frame(image: np.ndarray, depth_m: float, kind: str = "clean") -> Frame:
    depth = np.full(image.shape[:2], round(depth_m * 1000), np.uint16)
    depth = noisy(depth, CAMERA, kind, color=image)
    return Frame(stamp=0.0, camera=CAMERA, color=image, depth=depth)


@pytest.fixture(scope="module")
def detectors():
    return build_detectors({
        "face_person": {"type": "face", "face_height_min_m": 0.15, "face_height_max_m": 0.35},
        "face_doll": {"type": "face", "face_height_min_m": 0.05, "face_height_max_m": 0.15},
    })


def test_the_astronaut_has_one_face_where_her_face_is(astronaut):
    (det,) = build_detectors({"face": {"type": "face", "face_height_min_m": None,
                                       "face_height_max_m": None}})
    result = det.process(_frame(astronaut, 2.0))
    (blob,) = result.blobs
    # Her face is around column 220, row 110 of the 512x512 photo.
    assert 190 < blob.u < 260 and 80 < blob.v < 150
    assert 70 < blob.height_px < 130


def _face_px(astronaut) -> float:
    (det,) = build_detectors({"face": {"type": "face", "face_height_min_m": None,
                                       "face_height_max_m": None}})
    return det.process(_frame(astronaut, 1.0)).blobs[0].height_px


@pytest.mark.parametrize(("height_m", "instance"), [(0.22, "face_person"), (0.10, "face_doll")])
def test_face_height_from_depth_picks_the_matching_instance(astronaut, detectors, height_m,
                                                            instance, depth_kind):
    # The depth that makes the detected face height_m tall: metres = px · depth / fy.
    depth_m = height_m * CAMERA.fy / _face_px(astronaut)
    frame = _frame(astronaut, depth_m, depth_kind)  # noisy: her dark hair has no depth
    found = {d.name: d.detect(frame).features for d in detectors}
    if depth_kind == "kinect" and depth_m < KINECT.min_range_m:
        # A doll's face this near (0.46 m) is inside a Kinect's blind zone: no
        # depth, so no height and no feature (never a guess).
        assert not any(found.values())
        return
    assert {name for name, feats in found.items() if feats} == {instance}
    (feature,) = found[instance]
    tol = 1e-3 if depth_kind == "clean" else 0.01  # mm-rounded, or quantised depth
    assert feature.position[0] == pytest.approx(depth_m, abs=tol)  # ahead
    assert feature.radius == pytest.approx(height_m / 2.0, rel=0.05)
    # the face's metric size travels with the feature (FeatureBatch size_m)
    assert feature.size_m == pytest.approx(height_m, rel=0.05)


def test_no_face_in_a_blank_image():
    (det,) = build_detectors({"face": {"type": "face"}})
    batch = det.detect(_frame(np.full((512, 512, 3), 90, np.uint8), 1.0))
    assert batch.features == ()


def test_use_scaling_reports_full_resolution_pixels(astronaut):
    full, half = build_detectors({
        "full": {"type": "face", "face_height_min_m": None, "face_height_max_m": None},
        "half": {"type": "face", "use_scaling": True, "face_height_min_m": None,
                 "face_height_max_m": None},
    })
    frame = _frame(astronaut, 1.0)
    (a,), (b,) = full.process(frame).blobs, half.process(frame).blobs
    assert abs(a.u - b.u) < 10 and abs(a.v - b.v) < 10
    assert b.height_px == pytest.approx(a.height_px, rel=0.2)


def test_instances_with_the_same_cascade_settings_share_one_run(astronaut, detectors):
    frame = _frame(astronaut, 1.0)
    for d in detectors:  # persons and dolls: same cascade, different height ranges
        d.detect(frame)
    assert len([k for k in frame.memo if k[0] == "face"]) == 1
    other = build_detectors({"strict": {"type": "face", "min_neighbors": 9}})[0]
    other.detect(frame)
    assert len([k for k in frame.memo if k[0] == "face"]) == 2  # other settings: own run
