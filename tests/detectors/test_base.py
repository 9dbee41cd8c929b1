"""The framework: Table 5.1 settings, frame_rate, use_scaling, the registry, config errors."""

from __future__ import annotations

import numpy as np
import pytest

from victimfusion.detectors import (
    ColorDetector,
    Frame,
    build_detector,
    build_detectors,
    detector_types,
    select_detectors,
)
from victimfusion.errors import ConfigError, DetectorError


def _red_frame(kinect, stamp=0.0):
    image = np.full((480, 640, 3), 128, np.uint8)
    image[201:263, 301:381] = (0, 0, 255)
    depth = np.full((480, 640), 2000, np.uint16)
    return Frame(stamp=stamp, camera=kinect, color=image, depth=depth)


RED = {"type": "color", "hue_min_deg": 340, "hue_max_deg": 20}


def test_all_thesis_detectors_are_registered():
    assert set(detector_types()) >= {"color", "face", "hole", "motion", "qr", "heat"}


def test_frame_rate_skips_frames_that_come_faster(kinect):
    det = build_detector({**RED, "name": "red", "frame_rate": 10.0})
    stamps = [i / 30.0 for i in range(31)]  # one second of a 30 Hz camera
    ran = [s for s in stamps if det.detect(_red_frame(kinect, s)) is not None]
    assert len(ran) == 11  # 0.0, 0.1, ..., 1.0
    assert ran[:3] == pytest.approx([0.0, 0.1, 0.2])


def test_without_frame_rate_every_frame_runs(kinect):
    det = build_detector({**RED, "name": "red"})
    assert all(det.detect(_red_frame(kinect, i / 30.0)) is not None for i in range(5))


def test_use_scaling_reports_full_resolution_pixels(kinect):
    frame = _red_frame(kinect)
    full = build_detector({**RED, "name": "full"}).process(frame)
    half = build_detector({**RED, "name": "half", "use_scaling": True}).process(frame)
    quarter = build_detector({**RED, "name": "quarter", "use_scaling": True,
                              "scaling_factor": 0.25}).process(frame)
    (a,), (b,), (c,) = full.blobs, half.blobs, quarter.blobs
    assert (a.u, a.v) == pytest.approx((340.5, 231.5))
    for blob in (b, c):
        assert (blob.u, blob.v) == pytest.approx((a.u, a.v), abs=2.0)
        assert blob.width_px == pytest.approx(80, abs=4)
    assert half.batch.features[0].position == pytest.approx(full.batch.features[0].position,
                                                            abs=0.01)


def test_batch_carries_the_shared_settings(kinect):
    det = build_detector({**RED, "name": "red", "feature_type": "red_thing",
                          "probability_seen": 0.8, "probability_unseen": 0.3,
                          "min_range_m": 0.7, "max_range_m": 6.0})
    batch = det.detect(_red_frame(kinect, 3.5))
    assert (batch.stamp, batch.detector, batch.feature_type) == (3.5, "red", "red_thing")
    assert (batch.p_seen, batch.p_unseen) == (0.8, 0.3)
    assert (batch.sensor.fov.min_range, batch.sensor.fov.max_range) == (0.7, 6.0)


def test_build_detectors_from_a_config_mapping():
    dets = build_detectors({
        "kinect_red": RED,
        "kinect_face_adult": {"type": "face"},
        "removed": None,  # deleted by a config merge
    }, source="robot.yaml")
    assert [d.name for d in dets] == ["kinect_red", "kinect_face_adult"]
    assert isinstance(dets[0], ColorDetector)
    assert [d.name for d in select_detectors(dets, ["kinect_face_adult"])] == ["kinect_face_adult"]


@pytest.mark.parametrize(
    ("config", "message"),
    [
        ({"x": {"type": "colour"}}, "robot.yaml: detectors.x.type = \"colour\": unknown detector "
                                    "type; known: co2, color, face"),
        ({"x": {"hue_min_deg": 1}}, "detectors.x.type: missing"),
        ({"x": {**RED, "hue_mim_deg": 3}}, "detectors.x.hue_mim_deg: unknown key; accepted keys: "),
        ({"x": {**RED, "frame_rate": -1}}, "detectors.x.frame_rate = -1"),
        ({"x": {**RED, "probability_seen": 0.3}}, "must be greater than probability_unseen"),
        ({"x": {"type": "face", "cascade": "nope.xml"}}, "haarcascade_frontalface_default.xml"),
        ({"x": {"type": "face", "placement": "raycast"}}, "need placement: depth"),
        ({"x": {"type": "heat", "temperature_min_c": 60}}, "must not exceed temperature_max_c"),
        ({"Bad Name": RED}, "detectors.Bad Name.name"),
    ],
)
def test_config_errors_name_source_key_value_and_what_is_accepted(config, message):
    with pytest.raises(ConfigError) as err:
        build_detectors(config, source="robot.yaml")
    assert message in str(err.value)
    assert str(err.value).startswith("robot.yaml: ")


def test_unknown_detector_name_lists_the_configured_ones():
    dets = build_detectors({"a": RED})
    with pytest.raises(ConfigError, match="no detector named 'b'; configured: a"):
        select_detectors(dets, ["b"])


def test_a_detector_without_its_image_says_which_it_needs(kinect):
    det = build_detector({**RED, "name": "red"})
    frame = Frame(stamp=0.0, camera=kinect, depth=np.full((480, 640), 2000, np.uint16))
    assert det.missing_inputs(frame) == ["color"]
    with pytest.raises(DetectorError, match="'red' \\(color\\) needs a color image"):
        det.detect(frame)
