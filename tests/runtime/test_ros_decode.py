"""Decoding ROS messages (built with rosbags' real types) into images, cameras, tf and grids."""

from __future__ import annotations

import struct

import cv2
import numpy as np
import pytest

pytest.importorskip("rosbags")
from rosbags.typesys import Stores, get_typestore  # noqa: E402

from victimfusion.errors import RecordingError  # noqa: E402
from victimfusion.runtime.ros_decode import (  # noqa: E402
    camera_from_info,
    decode_compressed,
    decode_image,
    grid_from_message,
    stamp_seconds,
    transforms_from_tf,
)

from .bagdata import _Messages, ros1_store  # noqa: E402

ROS2 = _Messages(get_typestore(Stores.ROS2_HUMBLE), ros1=False)
ROS1 = _Messages(ros1_store(), ros1=True)


def _raw(array, encoding, step=None, bigendian=False):
    msg = ROS2.image(12.5, "cam", array, encoding)
    data = np.ascontiguousarray(array)
    if bigendian:
        data = data.astype(data.dtype.newbyteorder(">"))
    rows = data.view(np.uint8).reshape(array.shape[0], -1)
    if step is not None:
        rows = np.pad(rows, ((0, 0), (0, step - rows.shape[1])), constant_values=7)
    msg.data = rows.reshape(-1)
    msg.step = rows.shape[1]
    msg.is_bigendian = int(bigendian)
    return msg


def test_rgb8_becomes_bgr_and_row_padding_is_dropped():
    rgb = np.zeros((4, 5, 3), np.uint8)
    rgb[..., 0] = 200  # red
    image = decode_image(_raw(rgb, "rgb8", step=16), "color", "x")
    assert image.shape == (4, 5, 3) and (image[..., 2] == 200).all() and (image[..., 0] == 0).all()


def test_mono8_colour_becomes_three_channels():
    image = decode_image(_raw(np.full((3, 4), 9, np.uint8), "mono8"), "color", "x")
    assert image.shape == (3, 4, 3) and (image == 9).all()


def test_big_endian_16uc1_depth_and_32fc1():
    mm = np.array([[1000, 0], [2500, 65535]], np.uint16)
    depth = decode_image(_raw(mm, "16UC1", bigendian=True), "depth", "x")
    assert depth.dtype == np.uint16 and (depth == mm).all()
    metres = np.array([[1.5, np.nan]], np.float32)
    depth = decode_image(_raw(metres, "32FC1"), "depth", "x")
    assert depth.dtype == np.float32 and depth[0, 0] == 1.5 and np.isnan(depth[0, 1])


def test_an_encoding_the_input_does_not_accept_names_the_accepted_ones():
    msg = _raw(np.zeros((2, 2), np.uint16), "16UC1")
    with pytest.raises(RecordingError) as err:
        decode_image(msg, "color", "run.bag@12.500s /camera/rgb/image_color")
    text = str(err.value)
    assert text.startswith("run.bag@12.500s /camera/rgb/image_color: encoding '16UC1'")
    assert "accepted: rgb8, bgr8, mono8" in text


def test_too_little_data_is_an_error_not_a_crash():
    msg = _raw(np.zeros((4, 4), np.uint8), "mono8")
    msg.data = msg.data[:5]
    with pytest.raises(RecordingError, match="needs 16 bytes, the message has 5"):
        decode_image(msg, "color", "x")


def test_compressed_jpeg_colour_and_png_thermal():
    bgr = np.zeros((8, 8, 3), np.uint8)
    bgr[..., 1] = 255
    ok, jpg = cv2.imencode(".jpg", bgr)
    image = decode_compressed(ROS2.compressed(1.0, "c", jpg.tobytes(), "jpeg"), "color", "x")
    assert image.shape == (8, 8, 3) and image[..., 1].min() > 240
    thermal = np.full((6, 8), 1370, np.uint16)  # 37 °C, eq. 4.4
    ok, png = cv2.imencode(".png", thermal)
    image = decode_compressed(ROS2.compressed(1.0, "t", png.tobytes(), "mono16; png"),
                              "thermal", "x")
    assert image.dtype == np.uint16 and (image == 1370).all()
    with pytest.raises(RecordingError, match="16-bit single-channel png"):
        decode_compressed(ROS2.compressed(1.0, "t", jpg.tobytes(), "jpeg"), "thermal", "x")


def test_compressed_depth_16uc1_and_quantised_32fc1():
    mm = np.array([[0, 1500], [2000, 3000]], np.uint16)
    ok, png = cv2.imencode(".png", mm)
    header = struct.pack("<iff", 0, 0.0, 0.0)
    msg = ROS2.compressed(1.0, "d", header + png.tobytes(), "16UC1; compressedDepth")
    assert (decode_compressed(msg, "depth", "x") == mm).all()
    # 32FC1: compressed_depth_image_transport stores quantA / (depth) + quantB as uint16
    quant_a, quant_b = 100.0, 0.5
    metres = np.array([[1.0, 2.0]], np.float32)
    inv = np.round(quant_a / metres + quant_b).astype(np.uint16)
    inv[0, 1] = 0  # no reading
    ok, png = cv2.imencode(".png", inv)
    msg = ROS2.compressed(1.0, "d", struct.pack("<iff", 0, quant_a, quant_b) + png.tobytes(),
                          "32FC1; compressedDepth png")
    depth = decode_compressed(msg, "depth", "x")
    assert depth[0, 0] == pytest.approx(1.0, abs=0.01) and np.isnan(depth[0, 1])
    with pytest.raises(RecordingError, match="RVL"):
        decode_compressed(ROS2.compressed(1.0, "d", b"xx", "16UC1; compressedDepth rvl"),
                          "depth", "x")


@pytest.mark.parametrize("msgs", [ROS1, ROS2], ids=["ros1", "ros2"])
def test_camera_info_of_ros1_and_ros2(msgs):
    camera = camera_from_info(msgs.camera_info(3.0, "/kinect_rgb", 640, 480, 58.0), "x")
    assert (camera.width, camera.height, camera.name) == (640, 480, "kinect_rgb")
    assert camera.h_fov_deg == pytest.approx(58.0)


def test_an_uncalibrated_camera_info_is_reported():
    msg = ROS2.camera_info(3.0, "cam", 640, 480, 58.0)
    msg.k = np.zeros(9)
    msg.p = np.zeros(12)
    with pytest.raises(RecordingError, match=r"^here: the camera is not calibrated"):
        camera_from_info(msg, "here")


def test_tf_frames_lose_the_ros1_slash_and_keep_their_stamps():
    msg = ROS1.tf([(5.25, "/map", "/base_link", (1.0, 2.0, 0.0), (0.0, 0.0, 0.0, 1.0))])
    ((stamp, parent, child, transform),) = transforms_from_tf(msg, "x")
    assert (stamp, parent, child) == (5.25, "map", "base_link")
    assert transform.position.tolist() == [1.0, 2.0, 0.0]


def test_a_zero_quaternion_in_tf_is_reported():
    msg = ROS2.tf([(1.0, "map", "base_link", (0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 0.0))])
    with pytest.raises(RecordingError, match="'map' -> 'base_link'"):
        transforms_from_tf(msg, "x")


def test_unset_header_stamp_falls_back_to_the_log_time():
    header = ROS2.header(0.0, "cam")
    assert stamp_seconds(header, fallback_ns=2_500_000_000) == 2.5


def test_occupancy_grid_keeps_rows_origin_and_yaw():
    msg = ROS2.grid(1.0)
    grid = grid_from_message(msg, "x")
    assert (grid.width, grid.height, grid.resolution) == (120, 80, 0.05)
    assert grid.origin == (-3.0, -1.0, 0.0)
    assert grid.value_at([[0.0, 1.52, 0.0]])[0] == 100  # the wall at y = 1.5
    assert grid.value_at([[0.0, 1.0, 0.0]])[0] == 0
    msg.info.origin.orientation.x = 0.3
    with pytest.raises(RecordingError, match="tilted"):
        grid_from_message(msg, "x")
