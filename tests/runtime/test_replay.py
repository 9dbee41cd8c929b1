"""Replaying robot recordings (ROS 1 bag, ROS 2 bag with sqlite3 / MCAP storage) end to end.

The synthetic recordings of :mod:`tests.runtime.bagdata` hold a face with a
37 °C blob, a hole and a QR sheet on a wall the robot drives past, and a box
that moves only while the robot stands still.
"""

from __future__ import annotations

import math

import pytest

from victimfusion.runtime.events import Annotated, MapUpdate, Progress, Transforms
from victimfusion.runtime.pipeline import Pipeline

from . import bagdata
from .conftest import FORMATS, config_with, replay, write_recording


def _distance(a, b) -> float:
    return math.dist(a, b)


def _features(batches, feature_type):
    return [(b.stamp, f) for b in batches if b.feature_type == feature_type for f in b.features]


@pytest.mark.parametrize("storage", FORMATS)
def test_the_victim_is_found_at_its_true_position(replays, bags, storage):
    truth = bags[storage][1]
    result = replays[storage]
    victims = [o for o in result.world.objects() if o.type == "victim"]
    near = [o for o in victims if _distance(o.position, truth.face) < 0.1]
    assert len(near) == 1, [(o.type, o.position) for o in result.world.objects()]
    (victim,) = near
    kinds = {t.split("/")[0] for t in victim.tracks}
    assert kinds == {"face", "heat"}  # the face (colour + depth) and the heat (thermal, ray cast)
    assert result.stats.skipped == 0 and result.reports == []


@pytest.mark.parametrize("storage", FORMATS)
def test_the_hole_and_the_qr_text_are_found(replays, bags, storage):
    truth = bags[storage][1]
    objects = replays[storage].world.objects()
    holes = [o for o in objects if o.type == "hole"]
    assert any(_distance(o.position, truth.hole) < 0.1 for o in holes)
    qr_tracks = [t for t in replays[storage].world.tracks() if t.feature_type == "qr"]
    assert [t.text for t in qr_tracks] == [truth.qr_text]
    assert _distance(qr_tracks[0].position, truth.qr) < 0.1
    assert any(o.type == "qr_code" and o.tracks == (qr_tracks[0].id,) for o in objects)


@pytest.mark.parametrize("storage", FORMATS)
def test_every_frame_is_made_and_every_detector_runs_at_its_rate(replays, bags, storage):
    truth = bags[storage][1]
    source = replays[storage].source
    assert {n: s.counts["frames"] for n, s in source.streams.items()} == {
        "rgbd": truth.frames, "thermal": truth.frames
    }
    runs = {name: c["runs"] for name, c in replays[storage].stage.counts.items()}
    # Table 5.1 frame rates of the default config on a 10 Hz camera over 4 s
    # Faces in the default profile: YuNet at 30 Hz, every frame (the thesis profile: 3 Hz)
    assert runs["kinect_face_person"] == runs["kinect_face_doll"] == 40
    assert runs["kinect_qr"] == runs["kinect_hole"] == runs["thermal_heat"] == 40


def test_the_three_formats_give_the_same_features(replays):
    def key(result):
        return [(b.detector, round(b.stamp, 6), len(b.features)) for b in result.batches]

    assert key(replays["ros1"]) == key(replays["sqlite3"]) == key(replays["mcap"])


def test_motion_fires_on_the_moving_box_only_while_the_camera_stands(replays, bags):
    truth = bags["ros1"][1]
    motion = _features(replays["ros1"].batches, "motion")
    assert motion, "the moving box was not seen"
    still_from = truth.t0 + truth.drive_s + 1.0  # camera_still_time_s of the default config
    assert all(stamp > still_from for stamp, _ in motion)
    # What moved is where the box slides (its rays, seen in front of the wall or on it)
    assert all(0.6 < f.position[0] < 1.6 for _, f in motion)


def test_without_the_camera_motion_gate_the_moving_camera_makes_motion(bags, tmp_path):
    config = config_with(tmp_path, {
        # (null would remove the key in the merge and bring the default back)
        "detectors": {"kinect_motion": {"max_camera_speed_m_s": 100.0}},
        "sensors": {"cameras": {"rgbd": {"detectors": ["kinect_motion"]},
                                "thermal": {"detectors": []}}},
    })
    result = replay(bags["ros1"][0], config)
    truth = bags["ros1"][1]
    motion = _features(result.batches, "motion")
    # the whole background "moves" while the robot drives (4.2.4): the gate is what stops it
    assert any(stamp < truth.t0 + truth.drive_s for stamp, _ in motion)


def test_bad_encodings_are_counted_and_reported_not_crashes(tmp_path):
    path = tmp_path / "bad.bag"
    truth = write_recording(path, "ros1", bad_encoding_every=3, duration_s=1.5)
    config = config_with(tmp_path, {"sensors": {"cameras": {
        "rgbd": {"detectors": ["kinect_hole"]}, "thermal": {"detectors": ["thermal_heat"]}}}})
    result = replay(path, config)
    n_bad = truth.frames // 3
    assert result.source.counts["bad_encoding"] == n_bad == 5
    assert len(result.reports) == 3  # the first three; the others are counted
    first = result.reports[0]
    assert first.count("/camera/rgb/image_color") == 1 and "'yuv422'" in first
    assert "accepted: rgb8, bgr8, mono8" in first
    assert f"@{truth.t0 + 0.25:.3f}s" in first  # the stamp of the third frame
    assert "counted, not reported" in result.reports[2]
    # the other colour images had no depth partner problems: every good one made a frame
    assert result.source.streams["rgbd"].counts["frames"] == truth.frames - n_bad
    assert result.source.streams["thermal"].counts["frames"] == truth.frames


def test_frames_without_a_transform_are_dropped_and_counted_never_extrapolated(tmp_path):
    path = tmp_path / "late_tf.bag"
    truth = write_recording(path, "ros1", tf_delay_s=0.8, duration_s=1.5)
    config = config_with(tmp_path, {"sensors": {"cameras": {
        "rgbd": {"detectors": ["kinect_hole"]}, "thermal": {"detectors": ["thermal_heat"]}}}})
    result = replay(path, config)
    # 8 colour frames (0.05 .. 0.75 s) and 8 thermal frames (0.07 .. 0.77 s) come before /tf
    assert result.source.counts["no_transform"] == 16
    streams = result.source.streams
    assert streams["rgbd"].counts["frames"] == truth.frames - 8
    assert streams["thermal"].counts["frames"] == truth.frames - 8
    reported = [r for r in result.reports if "no transform" in r]
    assert len(reported) == 6  # three per camera
    assert "map -> camera_rgb_optical_frame" in reported[0] and "never extrapolated" in reported[0]
    assert all(b.stamp >= truth.t0 + 0.8 for b in result.batches)


def test_rate_plays_at_the_recordings_speed(bags, tmp_path):
    from victimfusion.runtime.pacing import paced
    from victimfusion.runtime.recording import Recording, RecordingSource

    wall = [0.0]
    sleeps = []

    def sleep(seconds):
        sleeps.append(seconds)
        wall[0] += seconds

    config = config_with(tmp_path, {"sensors": {"cameras": {
        "rgbd": {"detectors": []}, "thermal": {"detectors": []}}}})
    with Recording(bags["ros1"][0]) as rec:
        source = paced(RecordingSource(rec, config), 2.0, clock=lambda: wall[0], sleep=sleep)
        stamps = [item.event(Progress).done for item in source if item.event(Progress)]
    # an instant CPU: the waits add up to the stream's length at twice its speed
    assert sum(sleeps) == pytest.approx((max(stamps) - min(stamps)) / 2.0, abs=1e-6)
    assert len(stamps) == 2 * bagdata.RATE_HZ * (bagdata.DRIVE_S + bagdata.STAND_S)


def test_annotated_images_and_their_features_go_to_the_sinks(tmp_path):
    from victimfusion.runtime.recording import Recording

    path = tmp_path / "short.bag"
    write_recording(path, "ros1", duration_s=0.5)
    config = config_with(tmp_path, {"sensors": {"cameras": {
        "rgbd": {"detectors": ["kinect_qr"]}, "thermal": {"detectors": ["thermal_heat"]}}}})
    with Recording(path) as rec:
        items = list(Pipeline.for_recording(rec, config, annotate=True).inputs())
    shown = [i.event(Annotated) for i in items if i.event(Annotated)]
    assert len(shown) == 10  # 5 RGB-D and 5 thermal frames, each with its detector's image
    qr = [d for d in shown if "kinect_qr" in d.images]
    image = qr[0].images["kinect_qr"]
    assert image.dtype.name == "uint8" and image.shape == (480, 640, 3)
    (feature,) = qr[0].features["kinect_qr"]
    assert feature["text"] == bagdata.QR_TEXT
    heat = [d for d in shown if "thermal_heat" in d.images]
    assert heat[0].images["thermal_heat"].shape == (120, 160, 3)  # false colour
    assert isinstance(qr[0].stamp, float)
    tf = [t for i in items if i.event(Transforms) for t in i.event(Transforms).entries]
    assert {(p, c) for _, p, c, _ in tf} >= {("map", "base_link"), ("base_link", "camera_link")}
    (grid,) = [i.event(MapUpdate).grid for i in items if i.event(MapUpdate)]
    assert grid.width == 120


def test_the_recordings_map_hides_what_is_behind_the_wall(replays):
    result = replays["ros1"]
    sensor = result.batches[0].sensor  # the camera in front of the wall at y = 1.5
    behind = [[sensor.position[0], 2.5, sensor.position[2]]]
    before = [[sensor.position[0], 1.2, sensor.position[2]]]
    occlusion = result.source.occlusion
    assert occlusion(sensor, before).tolist() == [True]
    assert occlusion(sensor, behind).tolist() == [False]


def test_a_map_named_in_the_config_wins_over_the_recordings(tmp_path):
    import numpy as np

    from victimfusion.geometry.grid import OccupancyGrid

    path = tmp_path / "short.bag"
    write_recording(path, "ros1", duration_s=0.5)
    empty = tmp_path / "empty.yaml"  # the same area without the wall
    OccupancyGrid(np.zeros((80, 120), np.int8), 0.05, (-3.0, -1.0, 0.0)).save(empty)
    cameras = {"rgbd": {"detectors": []}, "thermal": {"detectors": ["thermal_heat"]}}
    with_recordings = replay(path, config_with(tmp_path, {"sensors": {"cameras": cameras}}))
    with_config = replay(path, config_with(tmp_path, {
        "sensors": {"cameras": cameras}, "map": {"file": str(empty)}}))
    (y_recording,) = {round(f.position[1], 2) for _, f in _features(with_recordings.batches,
                                                                   "heat")}
    ys = {round(f.position[1], 2) for _, f in _features(with_config.batches, "heat")}
    assert y_recording == bagdata.WALL_Y  # the ray stops at the recording's wall
    # no wall in the config's map: the heat detector's default_distance_m (2 m) along the ray
    assert all(y > bagdata.WALL_Y + 0.3 for y in ys) and ys
    sensor = with_config.batches[0].sensor
    assert with_config.source.occlusion(sensor, [[sensor.position[0], 2.5, 0.7]]).tolist() == [
        True]


@pytest.mark.parametrize("offset", [-1000.0, 1000.0])
def test_header_stamps_in_another_time_base_than_the_log(tmp_path, offset):
    path = tmp_path / "clock.bag"
    truth = write_recording(path, "ros1", duration_s=1.0, log_offset_s=offset)
    config = config_with(tmp_path, {"sensors": {"cameras": {
        "rgbd": {"detectors": ["kinect_hole"]}, "thermal": {"detectors": ["thermal_heat"]}}}})
    result = replay(path, config)
    streams = result.source.streams
    assert streams["rgbd"].counts["frames"] == streams["thermal"].counts["frames"] == truth.frames
    assert result.reports == []
    holes = [f for _, f in _features(result.batches, "hole")]
    assert holes and all(_distance(f.position, truth.hole) < 0.1 for f in holes)
