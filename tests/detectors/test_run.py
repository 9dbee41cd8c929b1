"""Frames from files, running several detectors, the annotated image (what the CLI uses)."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
import skimage.data

from victimfusion.detectors import (
    build_detectors,
    load_frame,
    load_frames,
    parse_pose,
    run_detectors,
    unrunnable,
)
from victimfusion.errors import DetectorError, GeometryError
from victimfusion.geometry.thermal import celsius_to_raw

CAMERA_YAML = """\
image_width: 512
image_height: 512
camera_name: kinect
camera_matrix:
  rows: 3
  cols: 3
  data: [460.0, 0.0, 255.5, 0.0, 460.0, 255.5, 0.0, 0.0, 1.0]
distortion_model: plumb_bob
distortion_coefficients: {rows: 1, cols: 5, data: [0, 0, 0, 0, 0]}
"""

CONFIG = {
    "kinect_face": {"type": "face", "face_height_min_m": 0.1, "face_height_max_m": 0.5},
    "kinect_red": {"type": "color", "feature_type": "red", "hue_min_deg": 340,
                   "hue_max_deg": 20, "min_area_px": 400},
    "kinect_hole": {"type": "hole"},
    "thermal_heat": {"type": "heat"},
}


@pytest.fixture
def files(tmp_path):
    colour = cv2.cvtColor(skimage.data.astronaut(), cv2.COLOR_RGB2BGR)
    cv2.imwrite(str(tmp_path / "color.png"), colour)
    cv2.imwrite(str(tmp_path / "depth.png"), np.full((512, 512), 1000, np.uint16))
    thermal = np.full((120, 160), 20.0)
    thermal[50:70, 70:90] = 36.0
    cv2.imwrite(str(tmp_path / "thermal.png"), celsius_to_raw(thermal))
    (tmp_path / "kinect.yaml").write_text(CAMERA_YAML)
    return tmp_path


def test_frames_from_files_and_a_run_over_both_sensors(files):
    frames = load_frames(color=files / "color.png", depth=files / "depth.png",
                         thermal=files / "thermal.png", camera=files / "kinect.yaml",
                         pose="1,2,0.5,0,0,0,1")
    rgbd, thermal = frames
    assert (rgbd.sensor, rgbd.camera.fx, thermal.sensor) == ("kinect", 460.0, "thermal")
    assert thermal.camera.width == 160  # no calibration: an ideal 48° camera
    detectors = build_detectors(CONFIG)
    assert unrunnable(detectors, frames) == {}
    batches, image = run_detectors(detectors, frames, annotate=True)
    by_name = {b.detector: b for b in batches}
    assert set(by_name) == set(CONFIG)  # each detector ran on the frame with its images
    assert len(by_name["kinect_face"].features) == 1
    assert by_name["kinect_red"].features  # her red-orange suit... or the flag
    assert len(by_name["thermal_heat"].features) == 1
    assert by_name["kinect_hole"].features == ()  # a flat depth image
    assert by_name["kinect_face"].sensor.position == (1.0, 2.0, 0.5)
    # Both frames side by side, the thermal one scaled to 512 rows.
    assert image.shape == (512, 512 + round(160 * 512 / 120), 3)
    assert not np.array_equal(image[:, :512], rgbd.color)  # ellipses were drawn


def test_without_annotation_no_image(files):
    frame = load_frame(thermal=files / "thermal.png")
    batches, image = run_detectors(build_detectors(CONFIG), frame)
    assert image is None and [b.detector for b in batches] == ["thermal_heat"]


def test_unrunnable_reports_detectors_without_their_images(files):
    frame = load_frame(thermal=files / "thermal.png")
    missing = unrunnable(build_detectors(CONFIG), [frame])
    assert missing["kinect_face"] == ["color", "depth"]
    assert missing["kinect_hole"] == ["depth"]


def test_missing_file(files):
    with pytest.raises(DetectorError, match=r"color image .*nope.png: file not found"):
        load_frame(color=files / "nope.png")


def test_undecodable_file(files):
    (files / "junk.png").write_text("not an image")
    with pytest.raises(DetectorError, match="OpenCV cannot decode"):
        load_frame(depth=files / "junk.png")


def test_8_bit_depth_file_is_rejected_with_what_is_accepted(files):
    cv2.imwrite(str(files / "depth8.png"), np.full((512, 512), 10, np.uint8))
    with pytest.raises(DetectorError) as err:
        load_frame(depth=files / "depth8.png")
    msg = str(err.value)
    assert "depth8.png" in msg and "uint8" in msg and "(512, 512)" in msg
    assert "uint16 (16UC1, millimetres) or float32 (32FC1, metres)" in msg


def test_colour_and_depth_files_of_different_sizes(files):
    cv2.imwrite(str(files / "small.png"), np.full((240, 320), 1000, np.uint16))
    with pytest.raises(DetectorError, match=r"different sizes.*inputs: color .*color.png, depth "):
        load_frame(color=files / "color.png", depth=files / "small.png")


def test_calibration_of_another_resolution(files):
    with pytest.raises(DetectorError, match=r"camera 'kinect' is 512x512.*kinect.yaml"):
        load_frame(thermal=files / "thermal.png", camera=files / "kinect.yaml")


def test_bad_calibration_file(files):
    (files / "bad.yaml").write_text("image_width: 512\n")
    with pytest.raises(GeometryError, match="bad.yaml: missing key 'image_height'"):
        load_frame(color=files / "color.png", camera=files / "bad.yaml")


def test_float_depth_npy(files):
    np.save(files / "depth.npy", np.full((512, 512), 1.25, np.float32))
    frame = load_frame(depth=files / "depth.npy")
    assert frame.depth_m[0, 0] == pytest.approx(1.25)


@pytest.mark.parametrize("text", ["1,2", "1,2,3,0,0,0,0", "a,b,c", "1,2,3,4"])
def test_bad_pose(text):
    with pytest.raises(DetectorError, match="pose"):
        parse_pose(text)


def test_pose_forms():
    assert parse_pose("1, 2, 3").position.tolist() == [1.0, 2.0, 3.0]
    q = parse_pose("0,0,0,0,0,1,1").orientation
    assert q == pytest.approx([0, 0, 0.7071068, 0.7071068])
