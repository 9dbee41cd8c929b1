"""Face detection (4.2.2) on the astronaut photo, with the metric face-height filter."""

from __future__ import annotations

import hashlib

import cv2
import numpy as np
import pytest
import skimage.data

from victimfusion.detectors import Frame, build_detectors
from victimfusion.detectors.yunet import YUNET_MODEL, YUNET_SHA256, read_verified_model
from victimfusion.errors import ConfigError, DetectorError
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


# --- YuNet (method: yunet): OpenCV's CNN face detector with the bundled model ---------------

NO_FILTER = {"face_height_min_m": None, "face_height_max_m": None}


def test_yunet_finds_the_astronauts_face(astronaut):
    (det,) = build_detectors({"face": {"type": "face", "method": "yunet", **NO_FILTER}})
    (blob,) = det.process(_frame(astronaut, 2.0)).blobs
    assert 190 < blob.u < 260 and 80 < blob.v < 150
    assert 70 < blob.height_px < 140


def test_yunet_finds_the_lfw_faces_the_cascade_finds_and_more():
    # 24 faces of Labeled Faces in the Wild, 64 px tall, on a mid-grey 640x480 image.
    crops = (255 * skimage.data.lfw_subset()[:24]).astype(np.uint8)
    grey = np.full((480, 640), 110, np.uint8)
    boxes = []
    for k, crop in enumerate(crops):
        r, c = divmod(k, 6)
        x, y = 20 + c * 104, 20 + r * 115
        grey[y:y + 64, x:x + 64] = cv2.resize(crop, (64, 64), interpolation=cv2.INTER_CUBIC)
        boxes.append((x, y))
    image = cv2.cvtColor(grey, cv2.COLOR_GRAY2BGR)
    camera = PinholeCamera.from_fov(640, 480, 58.0, name="kinect")
    frame = Frame(stamp=0.0, camera=camera, color=image,
                  depth=np.full((480, 640), 1000, np.uint16))

    def found(method: str) -> int:
        (det,) = build_detectors({"f": {"type": "face", "method": method, **NO_FILTER}})
        blobs = det.process(frame).blobs
        return sum(any(x <= b.u <= x + 64 and y <= b.v <= y + 64 for b in blobs)
                   for x, y in boxes)

    yunet, haar = found("yunet"), found("haar")
    assert yunet >= 22
    assert yunet >= haar


@pytest.mark.parametrize(("height_m", "instance"), [(0.22, "face_person"), (0.10, "face_doll")])
def test_the_height_filter_applies_to_yunet_faces(astronaut, height_m, instance):
    dets = build_detectors({
        "face_person": {"type": "face", "method": "yunet", "face_height_min_m": 0.15,
                        "face_height_max_m": 0.35},
        "face_doll": {"type": "face", "method": "yunet", "face_height_min_m": 0.05,
                      "face_height_max_m": 0.15},
    })
    (free,) = build_detectors({"face": {"type": "face", "method": "yunet", **NO_FILTER}})
    px = free.process(_frame(astronaut, 1.0)).blobs[0].height_px
    depth_m = height_m * CAMERA.fy / px
    frame = _frame(astronaut, depth_m)
    found = {d.name: d.detect(frame).features for d in dets}
    assert {name for name, feats in found.items() if feats} == {instance}
    (feature,) = found[instance]
    assert feature.position[0] == pytest.approx(depth_m, abs=1e-3)
    assert feature.radius == pytest.approx(height_m / 2.0, rel=0.05)


def test_yunet_min_and_max_size_apply_to_its_faces(astronaut):
    frame = _frame(astronaut, 1.0)
    small, large = build_detectors({
        "small": {"type": "face", "method": "yunet", "max_size_px": 60, **NO_FILTER},
        "large": {"type": "face", "method": "yunet", "min_size_px": 60, **NO_FILTER},
    })
    assert small.process(frame).blobs == ()  # her face is ~110 px
    assert len(large.process(frame).blobs) == 1


def test_yunet_with_use_scaling_reports_full_resolution_pixels(astronaut):
    full, half = build_detectors({
        "full": {"type": "face", "method": "yunet", **NO_FILTER},
        "half": {"type": "face", "method": "yunet", "use_scaling": True, **NO_FILTER},
    })
    frame = _frame(astronaut, 1.0)
    (a,), (b,) = full.process(frame).blobs, half.process(frame).blobs
    assert abs(a.u - b.u) < 10 and abs(a.v - b.v) < 10
    assert b.height_px == pytest.approx(a.height_px, rel=0.2)


def test_yunet_finds_no_face_in_a_blank_image():
    (det,) = build_detectors({"face": {"type": "face", "method": "yunet"}})
    assert det.detect(_frame(np.full((512, 512, 3), 90, np.uint8), 1.0)).features == ()


def test_yunet_and_the_cascade_do_not_share_a_run(astronaut):
    frame = _frame(astronaut, 1.0)
    for det in build_detectors({"y": {"type": "face", "method": "yunet"},
                                "h": {"type": "face", "method": "haar"}}):
        det.detect(frame)
    assert len([k for k in frame.memo if k[0] == "face"]) == 2


def test_the_bundled_model_is_the_opencv_zoo_file():
    data = YUNET_MODEL.read_bytes()
    assert len(data) == 232589
    assert hashlib.sha256(data).hexdigest() == YUNET_SHA256
    licence = (YUNET_MODEL.parent / "LICENSE-YuNet").read_text()
    assert "MIT License" in licence and "Shiqi Yu" in licence
    assert YUNET_SHA256 in (YUNET_MODEL.parent / "README.md").read_text()


def _corrupted_copy(tmp_path, how: str):
    data = bytearray(YUNET_MODEL.read_bytes())
    if how == "flipped byte":
        data[len(data) // 2] ^= 0xFF
    else:
        data = data[: len(data) // 2]
    path = tmp_path / "yunet.onnx"
    path.write_bytes(bytes(data))
    return path


@pytest.mark.parametrize("how", ["flipped byte", "truncated"])
def test_a_corrupted_model_fails_its_sha256_check_with_a_detector_error(tmp_path, how):
    path = _corrupted_copy(tmp_path, how)
    with pytest.raises(DetectorError, match=r"detectors\.face: YuNet model .*SHA-256") as info:
        build_detectors({"face": {"type": "face", "method": "yunet", "yunet_model": str(path),
                                  "yunet_sha256": YUNET_SHA256}})
    assert str(path) in str(info.value) and YUNET_SHA256 in str(info.value)


def test_a_corrupted_bundled_model_is_refused(tmp_path, monkeypatch):
    import victimfusion.detectors.face as face_module

    monkeypatch.setattr(face_module, "YUNET_MODEL", _corrupted_copy(tmp_path, "flipped byte"))
    with pytest.raises(DetectorError, match="SHA-256"):
        build_detectors({"face": {"type": "face", "method": "yunet"}})


def test_a_file_that_is_no_model_fails_cleanly_without_a_checksum(tmp_path):
    path = tmp_path / "not_a_model.onnx"
    path.write_bytes(b"this is not an ONNX file")
    with pytest.raises(DetectorError, match="could not be loaded by OpenCV"):
        build_detectors({"face": {"type": "face", "method": "yunet", "yunet_model": str(path)}})


def test_read_verified_model_names_an_unreadable_file(tmp_path):
    with pytest.raises(DetectorError, match="cannot be read"):
        read_verified_model(tmp_path / "missing.onnx", YUNET_SHA256)


@pytest.mark.parametrize(("settings", "message"), [
    ({"method": "dnn"}, "method"),
    ({"method": "yunet", "yunet_model": "/no/such/model.onnx"}, "yunet_model"),
    ({"method": "yunet", "yunet_sha256": "abc"}, "yunet_sha256"),
    ({"method": "yunet", "score_threshold": 1.5}, "score_threshold"),
])
def test_bad_face_settings_are_config_errors(settings, message):
    with pytest.raises(ConfigError, match=message):
        build_detectors({"face": {"type": "face", **settings}})


@pytest.mark.parametrize(("settings", "named"), [
    ({"method": "yunet", "cascade": "haarcascade_frontalface_alt.xml"}, "cascade is a setting"),
    ({"method": "yunet", "scale_factor": 1.2, "min_neighbors": 3},
     "min_neighbors, scale_factor are settings"),
    ({"method": "yunet", "equalize_histogram": False}, "equalize_histogram"),
    ({"score_threshold": 0.7}, "score_threshold is a setting of method 'yunet', not of 'haar'"),
    ({"method": "haar", "nms_threshold": 0.4}, "nms_threshold"),
])
def test_a_setting_of_the_other_face_method_is_an_error_not_ignored(settings, named):
    with pytest.raises(ConfigError, match=named):
        build_detectors({"face": {"type": "face", **settings}})


def test_an_overlay_that_switches_the_face_method_drops_the_old_methods_settings(tmp_path):
    from victimfusion import load_config

    # The thesis base has a Haar face detector with cascade, scale_factor, ...;
    # the default profile switches it to YuNet and loads.
    default = load_config(profile="default").detectors["kinect_face_person"]
    assert default["method"] == "yunet" and "cascade" not in default
    assert "scale_factor" not in default and default["min_size_px"] == 16  # shared: kept
    # A user file that switches it back gets the cascade's defaults, not YuNet's settings.
    path = tmp_path / "haar.yaml"
    path.write_text("detectors:\n  kinect_face_person: {method: haar, score_threshold: 0.5}\n")
    with pytest.raises(ConfigError, match="score_threshold is a setting of method 'yunet'"):
        load_config(path)
    path.write_text("detectors:\n  kinect_face_person: {method: haar}\n")
    haar = load_config(path).detectors["kinect_face_person"]
    assert haar["method"] == "haar" and haar["frame_rate"] == 30.0
