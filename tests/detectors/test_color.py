"""Colour detection (4.2.1): HSV ranges incl. red across the hue wrap, placement with depth."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from victimfusion.detectors import Frame, build_detector, hsv_mask

from .conftest import noisy


def _hsv_bgr(hue_deg: float, s: float = 1.0, v: float = 1.0) -> tuple[int, int, int]:
    """The BGR colour of an HSV triple (hue in degrees)."""
    hsv = np.array([[[hue_deg / 2.0, s * 255, v * 255]]], np.uint8)
    return tuple(int(c) for c in cv2.cvtColor(hsv, cv2.COLOR_HSV2BGR)[0, 0])


@pytest.fixture
def patches(kinect):
    """Grey background, patches of hue 350° (red, below 360), 8° (red, above 0), 120° (green)."""
    image = np.full((480, 640, 3), 128, np.uint8)
    image[100:160, 100:180] = _hsv_bgr(350)
    image[100:160, 300:380] = _hsv_bgr(8)
    image[300:360, 100:180] = _hsv_bgr(120)
    image[300:302, 400:402] = _hsv_bgr(8)  # too small
    depth = np.full((480, 640), 2000, np.uint16)
    return Frame(stamp=0.0, camera=kinect, color=image, depth=depth)


def test_red_range_wraps_around_zero(patches):
    mask = hsv_mask(patches.color, 340.0, 20.0, 0.5, 1.0, 0.3, 1.0)
    assert mask[130, 140] == 255 and mask[130, 340] == 255  # 350° and 8°
    assert mask[330, 140] == 0  # green
    assert mask[10, 10] == 0  # grey: no saturation


def test_detector_finds_both_red_patches_not_green(patches):
    det = build_detector({"type": "color", "name": "red", "feature_type": "red",
                          "hue_min_deg": 340, "hue_max_deg": 20})
    result = det.process(patches)
    assert result.batch.feature_type == "red"
    assert sorted(round(b.u) for b in result.blobs) == [140, 340]  # both, the speck dropped
    assert all(round(b.v) == 130 for b in result.blobs)


def test_green_only(patches):
    det = build_detector({"type": "color", "name": "green", "hue_min_deg": 100, "hue_max_deg": 140})
    (blob,) = det.process(patches).blobs
    assert (round(blob.u), round(blob.v)) == (140, 330)


def test_colour_feature_is_placed_with_depth(patches, kinect, depth_kind):
    det = build_detector({"type": "color", "name": "green", "hue_min_deg": 100, "hue_max_deg": 140})
    depth = noisy(patches.depth, kinect, depth_kind, color=patches.color)
    frame = Frame(stamp=0.0, camera=kinect, color=patches.color, depth=depth)
    (feature,) = det.detect(frame).features
    # eq. 4.2 at 2 m; identity pose: optical z → map x, optical x → −y, optical y → −z.
    u, v = 139.5, 329.5
    expected = (2.0, -(u - kinect.cx) / kinect.fx * 2.0, -(v - kinect.cy) / kinect.fy * 2.0)
    tol = 1e-6 if depth_kind == "clean" else 0.01  # the median of quantised, noisy readings
    assert feature.position == pytest.approx(expected, abs=tol)
    # 80x60 px at 2 m: half the larger side.
    assert feature.radius == pytest.approx(0.5 * 80 / kinect.fx * 2.0, rel=0.02)


def test_nothing_found_still_sends_an_empty_batch(patches):
    det = build_detector({"type": "color", "name": "blue", "hue_min_deg": 220, "hue_max_deg": 260})
    batch = det.detect(patches)
    assert batch.features == ()
    assert batch.sensor.fov is not None and batch.p_seen == 0.7 and batch.p_unseen == 0.4
