"""What travels on the bus: ROS 2 CDR for images, camera info, tf and maps; JSON for the rest.

Images, ``CameraInfo``, ``TFMessage`` and ``OccupancyGrid`` are ROS 2
``sensor_msgs``/``tf2_msgs``/``nav_msgs`` messages serialised as CDR with
rosbags' serializers (no encoding is invented; ``ros2 topic echo`` on the
same wire can read them). A JSON attachment beside them carries what ROS's
messages round off (the pose and intrinsics as float64, the grid's float32
resolution as float64) and the frame's place in the sensor's sequence, so a
frame rebuilt on the far side is bit for bit the frame that was published.
Feature batches, tracks, objects and verifications are the project's JSON
models (messages.py, documents.py).
"""

from __future__ import annotations

import json
import math
from functools import cache
from typing import Any

import numpy as np

from ..errors import MessageError
from ..geometry.camera import PinholeCamera
from ..geometry.grid import OccupancyGrid
from ..geometry.transforms import Transform

__all__ = [
    "decode_grid",
    "decode_image_msg",
    "encode_camera_info",
    "encode_grid",
    "encode_image",
    "encode_tf",
    "exact_transform",
    "typestore",
]

_ENCODING = {("color", "uint8"): "bgr8", ("depth", "uint16"): "16UC1",
             ("depth", "float32"): "32FC1", ("thermal", "uint16"): "mono16"}


@cache
def typestore() -> Any:
    """The ROS 2 Humble type store of rosbags (``victimfusion[ros]``)."""
    from rosbags.typesys import Stores, get_typestore

    return get_typestore(Stores.ROS2_HUMBLE)


def _header(stamp: float, frame: str) -> Any:
    ts = typestore()
    sec = math.floor(stamp)
    nanosec = min(int(round((stamp - sec) * 1e9)), 999_999_999)
    Time = ts.types["builtin_interfaces/msg/Time"]
    Header = ts.types["std_msgs/msg/Header"]
    return Header(stamp=Time(sec=sec, nanosec=nanosec), frame_id=frame)


def encode_image(kind: str, image: np.ndarray, stamp: float, frame: str) -> bytes:
    """A ``sensor_msgs/Image`` (CDR) of a ``kind`` image (BGR8, 16UC1/32FC1, mono16)."""
    ts = typestore()
    encoding = _ENCODING[(kind, str(image.dtype))]
    data = np.ascontiguousarray(image)
    height, width = data.shape[:2]
    msg = ts.types["sensor_msgs/msg/Image"](
        header=_header(stamp, frame), height=height, width=width, encoding=encoding,
        is_bigendian=0, step=data.strides[0], data=data.view(np.uint8).reshape(-1),
    )
    return bytes(ts.serialize_cdr(msg, "sensor_msgs/msg/Image"))


def decode_image_msg(payload: bytes, kind: str, where: str) -> np.ndarray:
    """The ``kind`` image of a ``sensor_msgs/Image`` (CDR).

    Raises:
        MessageError: bytes that are not such a message, or an encoding not accepted.
    """
    from ..errors import VictimFusionError
    from ..runtime.ros_decode import decode_image

    try:
        msg = typestore().deserialize_cdr(payload, "sensor_msgs/msg/Image")
        return decode_image(msg, kind, where)
    except VictimFusionError as exc:
        raise MessageError(str(exc)) from None
    except Exception as exc:  # a broken CDR buffer
        raise MessageError(f"{where}: not a sensor_msgs/Image in CDR: {exc}") from None


def encode_camera_info(camera: PinholeCamera, stamp: float, frame: str) -> bytes:
    """A ``sensor_msgs/CameraInfo`` (CDR) of a pinhole camera (no distortion)."""
    ts = typestore()
    k = np.array([camera.fx, 0.0, camera.cx, 0.0, camera.fy, camera.cy, 0.0, 0.0, 1.0])
    p = np.array([camera.fx, 0.0, camera.cx, 0.0, 0.0, camera.fy, camera.cy, 0.0,
                  0.0, 0.0, 1.0, 0.0])
    roi = ts.types["sensor_msgs/msg/RegionOfInterest"](
        x_offset=0, y_offset=0, height=0, width=0, do_rectify=False)
    msg = ts.types["sensor_msgs/msg/CameraInfo"](
        header=_header(stamp, frame), height=camera.height, width=camera.width,
        distortion_model="plumb_bob", d=np.zeros(5), k=k, r=np.eye(3).reshape(-1), p=p,
        binning_x=0, binning_y=0, roi=roi,
    )
    return bytes(ts.serialize_cdr(msg, "sensor_msgs/msg/CameraInfo"))


def encode_tf(stamp: float, parent: str, child: str, transform: Transform) -> bytes:
    """A ``tf2_msgs/TFMessage`` (CDR) with one transform."""
    ts = typestore()
    t = ts.types
    x, y, z = (float(v) for v in transform.position)
    qx, qy, qz, qw = (float(v) for v in transform.orientation)
    stamped = t["geometry_msgs/msg/TransformStamped"](
        header=_header(stamp, parent), child_frame_id=child,
        transform=t["geometry_msgs/msg/Transform"](
            translation=t["geometry_msgs/msg/Vector3"](x=x, y=y, z=z),
            rotation=t["geometry_msgs/msg/Quaternion"](x=qx, y=qy, z=qz, w=qw),
        ),
    )
    msg = t["tf2_msgs/msg/TFMessage"](transforms=[stamped])
    return bytes(ts.serialize_cdr(msg, "tf2_msgs/msg/TFMessage"))


def exact_transform(values: list[float]) -> Transform:
    """The Transform whose position and quaternion are exactly ``values`` (x y z qx qy qz qw).

    :class:`Transform` normalises its quaternion, which can move the last bit
    of one already normalised; a pose sent over the bus must come back equal.
    """
    transform = Transform(values[:3], values[3:])
    for name, part in (("position", values[:3]), ("orientation", values[3:])):
        array = np.array(part, dtype=float)
        array.setflags(write=False)
        object.__setattr__(transform, name, array)
    return transform


def transform_values(transform: Transform) -> list[float]:
    """The 7 numbers :func:`exact_transform` takes."""
    return [float(v) for v in (*transform.position, *transform.orientation)]


def encode_grid(grid: OccupancyGrid, stamp: float, seq: int, robot: str = "robot"
                ) -> tuple[bytes, bytes]:
    """A ``nav_msgs/OccupancyGrid`` (CDR) and its attachment (exact origin, resolution, seq,
    the robot that mapped it)."""
    ts = typestore()
    t = ts.types
    x, y, yaw = grid.origin
    pose = t["geometry_msgs/msg/Pose"](
        position=t["geometry_msgs/msg/Point"](x=x, y=y, z=0.0),
        orientation=t["geometry_msgs/msg/Quaternion"](
            x=0.0, y=0.0, z=math.sin(yaw / 2), w=math.cos(yaw / 2)),
    )
    info = t["nav_msgs/msg/MapMetaData"](
        map_load_time=_header(stamp, "").stamp, resolution=grid.resolution,
        width=grid.width, height=grid.height, origin=pose,
    )
    msg = t["nav_msgs/msg/OccupancyGrid"](
        header=_header(stamp, grid.frame), info=info,
        data=np.ascontiguousarray(grid.data, dtype=np.int8).reshape(-1),
    )
    attachment = {"seq": seq, "resolution": grid.resolution, "origin": list(grid.origin),
                  "frame": grid.frame, "robot": robot}
    return bytes(ts.serialize_cdr(msg, "nav_msgs/msg/OccupancyGrid")), json.dumps(
        attachment).encode()


def decode_grid(payload: bytes, attachment: bytes | None) -> tuple[int, OccupancyGrid]:
    """The map sequence number and grid of a ``world/map`` message.

    Raises:
        MessageError: not an OccupancyGrid with its attachment.
    """
    try:
        meta = json.loads(attachment or b"")
        msg = typestore().deserialize_cdr(payload, "nav_msgs/msg/OccupancyGrid")
        data = np.asarray(msg.data, dtype=np.int8).reshape(int(msg.info.height),
                                                           int(msg.info.width))
        grid = OccupancyGrid(data, float(meta["resolution"]), tuple(meta["origin"]),
                             frame=str(meta["frame"]))
        return int(meta["seq"]), grid
    except Exception as exc:
        raise MessageError(f"world/map: not an OccupancyGrid with its attachment: {exc}") from None
