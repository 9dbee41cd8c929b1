"""Pairing images by stamp and the pose from tf at the image stamp."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from victimfusion.geometry.camera import PinholeCamera
from victimfusion.geometry.transforms import OPTICAL_TO_BODY, Transform, TransformBuffer
from victimfusion.runtime.sensors import ApproximateSync, CameraStream, Dropped, Image, Made

PIXELS = np.zeros((4, 4, 3), np.uint8)
DEPTH = np.full((4, 4), 1000, np.uint16)


def _img(kind, stamp):
    return Image(kind, stamp, PIXELS if kind == "color" else DEPTH, "cam_optical_frame",
                 f"@{stamp} {kind}")


def _pairs(sync, events, now_after=0.0):
    out = []
    for kind, stamp in events:
        sync.add(_img(kind, stamp))
        out += sync.pop(stamp)
    out += sync.pop(now_after, final=True)
    return [(g["color"].stamp, g["depth"].stamp) for g in out]


def test_each_colour_image_gets_its_closest_depth_image():
    sync = ApproximateSync(("color", "depth"), slop_s=0.02)
    depth = [("depth", round(i / 30, 4)) for i in range(31)]  # 30 Hz
    color = [("color", round(i / 10 + 0.004, 4)) for i in range(10)]  # 10 Hz, 4 ms late
    events = sorted(depth + color, key=lambda e: e[1])
    pairs = _pairs(sync, events)
    assert pairs == [(round(i / 10 + 0.004, 4), round(i / 10, 4)) for i in range(10)]
    assert sync.unpaired["depth"] == 31 - 10 and sync.unpaired["color"] == 0


def test_images_without_a_partner_within_the_slop_are_dropped_and_counted():
    sync = ApproximateSync(("color", "depth"), slop_s=0.01)
    events = [("color", 0.0), ("depth", 0.05), ("color", 0.1), ("depth", 0.1)]
    assert _pairs(sync, events) == [(0.1, 0.1)]
    assert sync.unpaired == {"color": 1, "depth": 1}


@given(st.lists(st.floats(0, 10, allow_nan=False), max_size=30),
       st.lists(st.floats(0, 10, allow_nan=False), max_size=30),
       st.floats(0.0, 0.2))
def test_pairs_are_within_the_slop_in_order_and_use_each_image_once(cs, ds, slop):
    sync = ApproximateSync(("color", "depth"), slop_s=slop)
    events = sorted([("color", c) for c in cs] + [("depth", d) for d in ds], key=lambda e: e[1])
    pairs = _pairs(sync, events, now_after=20.0)
    assert all(abs(c - d) <= slop for c, d in pairs)
    assert [c for c, _ in pairs] == sorted(c for c, _ in pairs)
    assert sync.pending() == 0
    assert len(pairs) + sync.unpaired["color"] == len(cs)
    assert len(pairs) + sync.unpaired["depth"] == len(ds)


def _stream(tf, wait=0.5, optical=None):
    stream = CameraStream("rgbd", ("color",), tf, tf_wait_s=wait, optical=optical)
    stream.set_camera_info(PinholeCamera.from_fov(4, 4))
    return stream


def test_a_frame_waits_for_its_transform_and_gets_the_interpolated_pose():
    tf = TransformBuffer()
    tf.set_static("base_link", "cam_optical_frame", OPTICAL_TO_BODY)
    tf.set_transform("map", "base_link", Transform([0.0, 0.0, 0.0]), 0.0)
    stream = _stream(tf)
    stream.add(_img("color", 0.5))
    assert stream.poll(0.5) == []  # tf known up to 0.0 only: it waits
    tf.set_transform("map", "base_link", Transform([1.0, 0.0, 0.0]), 1.0)
    (made,) = stream.poll(1.0)
    assert isinstance(made, Made)
    # the optical frame's pose turned into the body frame's: identity rotation, x = 0.5
    assert made.frame.pose.is_close(Transform([0.5, 0.0, 0.0]), atol=1e-9)
    assert made.frame.sensor == "rgbd"


def test_a_frame_is_dropped_once_the_stream_moved_past_the_wait():
    tf = TransformBuffer()
    tf.set_transform("map", "cam_optical_frame", Transform(), 1.0)
    stream = _stream(tf, wait=0.5)
    stream.add(_img("color", 0.2))  # before the first transform: never extrapolated
    assert stream.poll(0.6) == []
    (dropped,) = stream.poll(0.75)
    assert isinstance(dropped, Dropped) and dropped.reason == "no_transform"
    assert stream.counts["no_transform"] == 1 and stream.counts["frames"] == 0


@pytest.mark.parametrize(("name", "optical", "body_rotated"), [
    ("cam_optical_frame", None, False), ("cam_link", None, True), ("cam_link", True, False)])
def test_optical_frames_are_recognised_by_name_or_setting(name, optical, body_rotated):
    tf = TransformBuffer()
    tf.set_static("map", name, OPTICAL_TO_BODY)  # an optical frame's usual rotation
    stream = CameraStream("rgbd", ("color",), tf, optical=optical)
    stream.set_camera_info(PinholeCamera.from_fov(4, 4))
    stream.add(Image("color", 1.0, PIXELS, name, "w"))
    (made,) = stream.poll(1.0)
    identity = made.frame.pose.is_close(Transform(), atol=1e-9)
    assert identity != body_rotated
