"""ROS messages of a recording -> victimfusion's types (images, cameras, transforms, grids).

The functions take deserialised messages as rosbags gives them (objects with
the ROS field names) and never import rosbags, so they work on ROS 1 and
ROS 2 messages alike (ROS 1's ``K``/``P`` and ROS 2's ``k``/``p``):

* ``sensor_msgs/Image`` -> a colour (BGR uint8), depth (uint16 mm or float32 m,
  eq. 4.1) or thermal (uint16, eq. 4.4) image (:func:`decode_image`),
* ``sensor_msgs/CompressedImage`` (jpeg, png, ``compressedDepth``) -> the same
  (:func:`decode_compressed`),
* ``sensor_msgs/CameraInfo`` -> :class:`~victimfusion.geometry.camera.PinholeCamera`,
* ``tf2_msgs/TFMessage`` -> ``(stamp, parent, child, Transform)`` tuples,
* ``nav_msgs/OccupancyGrid`` -> :class:`~victimfusion.geometry.grid.OccupancyGrid`.

Anything that cannot be used raises :class:`~victimfusion.errors.RecordingError`
naming the place (``run.bag@12.300s /camera/color/image_raw``), the value
and what is accepted.
"""

from __future__ import annotations

import math
import struct
from typing import Any

import cv2
import numpy as np

from ..errors import GeometryError, RecordingError
from ..geometry.camera import PinholeCamera
from ..geometry.grid import OccupancyGrid
from ..geometry.transforms import Transform

__all__ = [
    "ACCEPTED_ENCODINGS",
    "camera_from_info",
    "decode_compressed",
    "decode_image",
    "frame_id",
    "grid_from_message",
    "stamp_seconds",
    "transforms_from_tf",
]

#: The ``sensor_msgs/Image`` encodings each input accepts.
ACCEPTED_ENCODINGS: dict[str, tuple[str, ...]] = {
    "color": ("rgb8", "bgr8", "mono8"),
    "depth": ("16UC1", "mono16", "32FC1"),
    "thermal": ("mono16", "16UC1"),
}

#: tf2's QUATERNION_NORMALIZATION_TOLERANCE: |x² + y² + z² + w² - 1| must be below it.
QUATERNION_TOLERANCE = 0.01

_NAMES = {"color": "colour", "depth": "depth", "thermal": "thermal"}
_BYTES = {"rgb8": 3, "bgr8": 3, "mono8": 1, "16UC1": 2, "mono16": 2, "32FC1": 4}
_PNG = b"\x89PNG\r\n\x1a\n"
_JPEG = b"\xff\xd8"


def stamp_seconds(header: Any, fallback_ns: int | None = None) -> float:
    """A header's stamp in seconds; an unset stamp (0) gives the log time ``fallback_ns``."""
    stamp = header.stamp
    sec = getattr(stamp, "sec", None)
    if sec is None:  # ROS 1 time as secs/nsecs
        sec, nsec = stamp.secs, stamp.nsecs
    else:
        nsec = stamp.nanosec
    if sec == 0 and nsec == 0 and fallback_ns is not None:
        return fallback_ns * 1e-9
    return sec + nsec * 1e-9


def frame_id(name: str) -> str:
    """A tf frame name without the leading ``/`` of ROS 1 (tf2 names have none)."""
    return name.lstrip("/")


def decode_image(msg: Any, kind: str, where: str) -> np.ndarray:
    """A ``sensor_msgs/Image`` as a ``kind`` image (``color``, ``depth`` or ``thermal``).

    Row padding (``step``) and big-endian data are handled.

    Raises:
        RecordingError: an encoding the input does not accept (naming the accepted
            ones), or data that does not fit width, height and step.
    """
    encoding = str(msg.encoding)
    accepted = ACCEPTED_ENCODINGS[kind]
    if encoding not in accepted:
        raise RecordingError(
            f"{where}: encoding {encoding!r} is not accepted for a {_NAMES[kind]} image; "
            f"accepted: {', '.join(accepted)}"
        )
    height, width, step = int(msg.height), int(msg.width), int(msg.step)
    pixel = _BYTES[encoding]
    data = np.asarray(msg.data, dtype=np.uint8).reshape(-1)
    if height < 1 or width < 1 or step < width * pixel or data.size < height * step:
        raise RecordingError(
            f"{where}: {encoding} image of {width}x{height} with step {step} needs "
            f"{height * max(step, width * pixel)} bytes, the message has {data.size}"
        )
    if data.size > height * step:  # sensor_msgs/Image: data is exactly height x step
        raise RecordingError(
            f"{where}: {encoding} image of {width}x{height} with step {step} has "
            f"{data.size} bytes, more than height x step = {height * step}: width, height "
            "or step is wrong"
        )
    rows = data[: height * step].reshape(height, step)[:, : width * pixel]
    if encoding in ("rgb8", "bgr8"):
        image = np.ascontiguousarray(rows.reshape(height, width, 3))
        return cv2.cvtColor(image, cv2.COLOR_RGB2BGR) if encoding == "rgb8" else image
    if encoding == "mono8":
        return cv2.cvtColor(np.ascontiguousarray(rows), cv2.COLOR_GRAY2BGR)
    big = bool(msg.is_bigendian)
    if encoding == "32FC1":
        return np.ascontiguousarray(rows).view(">f4" if big else "<f4").astype(np.float32)
    return np.ascontiguousarray(rows).view(">u2" if big else "<u2").astype(np.uint16)


def decode_compressed(msg: Any, kind: str, where: str) -> np.ndarray:
    """A ``sensor_msgs/CompressedImage`` as a ``kind`` image.

    Colour: jpeg or png (decoded to BGR). Depth: a 16-bit png (millimetres) or
    ``compressedDepth`` of ``compressed_depth_image_transport`` (16UC1 png, or
    32FC1 as quantised inverse depth). Thermal: a 16-bit png (eq. 4.4).

    Raises:
        RecordingError: a format that is not accepted, data OpenCV cannot
            decode, or a decoded image of the wrong type for the input.
    """
    fmt = str(msg.format)
    data = bytes(np.asarray(msg.data, dtype=np.uint8).reshape(-1))
    lower = fmt.lower()
    if "compresseddepth" in lower:
        if kind != "depth":
            raise RecordingError(
                f"{where}: format {fmt!r} is a depth image, not a {_NAMES[kind]} image"
            )
        return _decode_compressed_depth(data, fmt, where)
    is_png, is_jpeg = data.startswith(_PNG), data.startswith(_JPEG)
    if not (is_png or is_jpeg):
        raise RecordingError(
            f"{where}: compressed image format {fmt!r} is not accepted (data is neither "
            "jpeg nor png); accepted: jpeg, png, compressedDepth"
        )
    buf = np.frombuffer(data, dtype=np.uint8)
    if kind == "color":
        image = cv2.imdecode(buf, cv2.IMREAD_COLOR)
    else:
        image = cv2.imdecode(buf, cv2.IMREAD_UNCHANGED)
    if image is None:
        raise RecordingError(f"{where}: OpenCV cannot decode the {fmt!r} data")
    if kind != "color" and not (image.dtype == np.uint16 and image.ndim == 2):
        raise RecordingError(
            f"{where}: a {_NAMES[kind]} image must be a 16-bit single-channel png, got "
            f"{image.dtype} with shape {image.shape} ({fmt!r})"
        )
    return image


def _decode_compressed_depth(data: bytes, fmt: str, where: str) -> np.ndarray:
    # compressed_depth_image_transport: a 12-byte ConfigHeader (format enum,
    # depthQuantA, depthQuantB) and a png; RVL is not supported.
    if "rvl" in fmt.lower():
        raise RecordingError(
            f"{where}: compressedDepth format {fmt!r} (RVL) is not accepted; accepted: "
            "compressedDepth png (16UC1 or 32FC1)"
        )
    header = None
    if data.startswith(_PNG):
        payload = data
    elif len(data) > 12 and data[12:20] == _PNG:
        header, payload = data[:12], data[12:]
    else:
        raise RecordingError(f"{where}: compressedDepth data {fmt!r} holds no png image")
    image = cv2.imdecode(np.frombuffer(payload, dtype=np.uint8), cv2.IMREAD_UNCHANGED)
    if image is None or image.dtype != np.uint16 or image.ndim != 2:
        raise RecordingError(f"{where}: OpenCV cannot decode the compressedDepth png")
    if fmt.split(";")[0].strip().upper() == "32FC1":
        if header is None:
            raise RecordingError(f"{where}: 32FC1 compressedDepth without its quantisation header")
        _, quant_a, quant_b = struct.unpack("<iff", header)
        with np.errstate(divide="ignore", invalid="ignore"):
            depth = quant_a / (image.astype(np.float32) - quant_b)
        depth[image == 0] = np.nan
        return depth.astype(np.float32)
    return image


def camera_from_info(msg: Any, where: str, name: str | None = None) -> PinholeCamera:
    """The pinhole camera of a ``sensor_msgs/CameraInfo`` (K, P, width, height).

    Raises:
        RecordingError: an uncalibrated camera (K all zeros) or a bad value.
    """
    k = getattr(msg, "k", None)
    if k is None:
        k = msg.K
    p = getattr(msg, "p", None)
    if p is None:
        p = getattr(msg, "P", None)
    cam_name = name or frame_id(msg.header.frame_id) or "camera"
    d = getattr(msg, "d", None)
    if d is None:
        d = getattr(msg, "D", None)
    r = getattr(msg, "r", None)
    if r is None:
        r = getattr(msg, "R", None)
    # every number of the calibration, also those not used (K when P is given, D, R):
    # a NaN or infinity anywhere says the calibration is broken
    for field, values in (("K", k), ("P", p), ("D", d), ("R", r)):
        if values is None:
            continue
        array = np.asarray(values, dtype=float).reshape(-1)
        bad = np.flatnonzero(~np.isfinite(array))
        if bad.size:
            raise RecordingError(
                f"{where}: CameraInfo {field}[{int(bad[0])}] is {array[bad[0]]}: every "
                "number of K, P, D and R must be finite"
            )
    try:
        return PinholeCamera.from_camera_info(
            k, int(msg.width), int(msg.height), p, name=cam_name, where=where
        )
    except GeometryError as exc:
        raise RecordingError(str(exc)) from None


def transforms_from_tf(
    msg: Any, where: str, fallback_ns: int | None = None
) -> list[tuple[float, str, str, Transform]]:
    """The transforms of a ``tf2_msgs/TFMessage``: ``(stamp, parent, child, Transform)``.

    Raises:
        RecordingError: a transform with an empty frame, NaN, a zero quaternion, or one
            whose norm is not 1 within tf2's tolerance (:data:`QUATERNION_TOLERANCE`).
    """
    out = []
    for ts in msg.transforms:
        parent, child = frame_id(ts.header.frame_id), frame_id(ts.child_frame_id)
        t, r = ts.transform.translation, ts.transform.rotation
        try:
            transform = Transform([t.x, t.y, t.z], [r.x, r.y, r.z, r.w])
        except GeometryError as exc:
            raise RecordingError(f"{where}: transform {parent!r} -> {child!r}: {exc}") from None
        squared = float(r.x) ** 2 + float(r.y) ** 2 + float(r.z) ** 2 + float(r.w) ** 2
        if abs(squared - 1.0) >= QUATERNION_TOLERANCE:
            raise RecordingError(
                f"{where}: transform {parent!r} -> {child!r}: the quaternion ({r.x}, {r.y}, "
                f"{r.z}, {r.w}) has norm {math.sqrt(squared):.4g}, "
                f"not 1 (tf2 refuses it too: TF_DENORMALIZED_QUATERNION, |x²+y²+z²+w² - 1| "
                f"must be below {QUATERNION_TOLERANCE})"
            )
        if not parent or not child:
            raise RecordingError(
                f"{where}: transform with an empty frame name ({parent!r} -> {child!r})"
            )
        out.append((stamp_seconds(ts.header, fallback_ns), parent, child, transform))
    return out


def grid_from_message(msg: Any, where: str) -> OccupancyGrid:
    """A ``nav_msgs/OccupancyGrid`` as an :class:`OccupancyGrid` (row 0 = lowest y, as ROS).

    Raises:
        RecordingError: data that does not fit width x height, an origin that
            is not a rotation about z, values outside -1..100.
    """
    info = msg.info
    width, height = int(info.width), int(info.height)
    data = np.asarray(msg.data).reshape(-1).astype(np.int16)
    if width < 1 or height < 1 or data.size != width * height:
        raise RecordingError(
            f"{where}: occupancy grid of {width}x{height} cells holds {data.size} values"
        )
    q = info.origin.orientation
    if abs(q.x) > 1e-6 or abs(q.y) > 1e-6:
        raise RecordingError(
            f"{where}: the grid's origin is tilted (orientation {q.x}, {q.y}, {q.z}, {q.w}); "
            "accepted: a rotation about z"
        )
    yaw = 2.0 * math.atan2(q.z, q.w)
    p = info.origin.position
    try:
        return OccupancyGrid(
            data.reshape(height, width),
            float(info.resolution),
            (float(p.x), float(p.y), yaw),
            frame=frame_id(msg.header.frame_id) or "map",
        )
    except GeometryError as exc:
        raise RecordingError(f"{where}: {exc}") from None
