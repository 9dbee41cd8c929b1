"""Write the rendered stream of a sensor-level run as a ROS 2 bag (rosbags' writer).

What a robot would record, so a bag replay can be tested on it:

* ``/<sensor>/color/image_raw`` (``bgr8``), ``/<sensor>/depth/image_raw``
  (``16UC1`` millimetres, eq. 4.1), ``/<sensor>/thermal/image_raw``
  (``mono16``, value = °C·10 + 1000, eq. 4.4), each with its
  ``…/camera_info`` (``sensor_msgs/CameraInfo``: the pinhole's K and P);
* ``/tf``: ``map`` → ``<sensor>`` (the camera's body frame) at every frame,
  ``/tf_static``: ``<sensor>`` → ``<sensor>_optical`` (REP-103), once per sensor.

Image headers carry ``frame_id = <sensor>_optical`` and the frame's stamp.
``/tf_static`` is recorded as offered transient_local (reliable, keep last
:data:`LATCHED_DEPTH`), as tf2's static broadcaster offers it, so ``ros2 bag
play`` latches it: a node started after the bag began still gets the mounts.
Needs ``pip install victimfusion[ros]`` (rosbags).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from ..errors import VictimFusionError
from ..geometry.camera import PinholeCamera
from ..geometry.transforms import OPTICAL_TO_BODY, Transform
from .sensor_level import RenderedFrame

__all__ = ["LATCHED_DEPTH", "LATCHED_TOPICS", "RenderedBagWriter", "latched_qos"]

#: The topics a robot publishes latched (transient_local), with the depth recorded for each
LATCHED_DEPTH = 100  # tf2_ros' static listener's depth: every sensor's mount is kept
LATCHED_TOPICS = {"/tf_static": LATCHED_DEPTH, "/map": 1}  # nav2's map server: depth 1


def latched_qos(depth: int = LATCHED_DEPTH) -> list[Any]:
    """The offered QoS of a latched topic in a rosbag2 connection (what ``ros2 bag play``
    re-offers): reliable, transient_local, keep last ``depth``."""
    from rosbags.interfaces import (
        Qos,
        QosDurability,
        QosHistory,
        QosLiveliness,
        QosReliability,
        QosTime,
    )

    never = QosTime(sec=0x7FFFFFFF, nsec=0xFFFFFFFF)  # rmw's "infinite" as ros2 bag writes it
    return [Qos(QosHistory.KEEP_LAST, depth, QosReliability.RELIABLE,
                QosDurability.TRANSIENT_LOCAL, never, never, QosLiveliness.AUTOMATIC, never,
                False)]


class RenderedBagWriter:
    """A ROS 2 bag (sqlite3, version 8) of rendered frames; use :meth:`write` and :meth:`close`.

    Args:
        path: The bag's folder; it must not exist yet.

    Raises:
        VictimFusionError: rosbags is not installed, or the folder exists.
    """

    def __init__(self, path: str | Path) -> None:
        try:
            from rosbags.rosbag2 import Writer
            from rosbags.typesys import Stores, get_typestore
        except ImportError as exc:
            raise VictimFusionError(
                "--write-bag needs rosbags: pip install victimfusion[ros]"
            ) from exc
        path = Path(path)
        if path.exists():
            raise VictimFusionError(f"{path}: exists already, not overwriting; pick a new folder")
        self.path = path
        self.typestore = get_typestore(Stores.ROS2_HUMBLE)
        self._types = self.typestore.types
        self.writer = Writer(path, version=8)
        self.writer.open()
        self._connections: dict[str, Any] = {}
        self._static_sent: set[str] = set()
        self.n_messages = 0

    # --------------------------------------------------------------- messages
    def _conn(self, topic: str, msgtype: str) -> Any:
        conn = self._connections.get(topic)
        if conn is None:
            conn = self._connections[topic] = self.writer.add_connection(
                topic, msgtype, typestore=self.typestore,
                offered_qos_profiles=latched_qos(LATCHED_TOPICS[topic])
                if topic in LATCHED_TOPICS else (),
            )
        return conn

    def _put(self, topic: str, msgtype: str, msg: Any, stamp: float) -> None:
        data = self.typestore.serialize_cdr(msg, msgtype)
        self.writer.write(self._conn(topic, msgtype), int(round(stamp * 1e9)), data)
        self.n_messages += 1

    def _header(self, stamp: float, frame_id: str) -> Any:
        t = self._types
        sec = int(np.floor(stamp))
        nanosec = int(round((stamp - sec) * 1e9))
        if nanosec >= 1_000_000_000:
            sec, nanosec = sec + 1, nanosec - 1_000_000_000
        return t["std_msgs/msg/Header"](
            stamp=t["builtin_interfaces/msg/Time"](sec=sec, nanosec=nanosec), frame_id=frame_id
        )

    def _image(self, header: Any, image: np.ndarray, encoding: str) -> Any:
        image = np.ascontiguousarray(image)
        h, w = image.shape[:2]
        step = w * image.itemsize * (image.shape[2] if image.ndim == 3 else 1)
        return self._types["sensor_msgs/msg/Image"](
            header=header, height=h, width=w, encoding=encoding, is_bigendian=0, step=step,
            data=image.view(np.uint8).reshape(-1),
        )

    def _camera_info(self, header: Any, cam: PinholeCamera) -> Any:
        t = self._types
        k = np.array([cam.fx, 0, cam.cx, 0, cam.fy, cam.cy, 0, 0, 1], dtype=np.float64)
        p = np.array([cam.fx, 0, cam.cx, 0, 0, cam.fy, cam.cy, 0, 0, 0, 1, 0], dtype=np.float64)
        return t["sensor_msgs/msg/CameraInfo"](
            header=header, height=cam.height, width=cam.width, distortion_model="plumb_bob",
            d=np.zeros(5), k=k, r=np.eye(3).reshape(-1), p=p, binning_x=0, binning_y=0,
            roi=t["sensor_msgs/msg/RegionOfInterest"](
                x_offset=0, y_offset=0, height=0, width=0, do_rectify=False
            ),
        )

    def _tf(self, header: Any, child: str, tr: Transform) -> Any:
        t = self._types
        x, y, z = (float(c) for c in tr.position)
        qx, qy, qz, qw = (float(c) for c in tr.orientation)
        return t["geometry_msgs/msg/TransformStamped"](
            header=header,
            child_frame_id=child,
            transform=t["geometry_msgs/msg/Transform"](
                translation=t["geometry_msgs/msg/Vector3"](x=x, y=y, z=z),
                rotation=t["geometry_msgs/msg/Quaternion"](x=qx, y=qy, z=qz, w=qw),
            ),
        )

    # --------------------------------------------------------------- public
    def write(self, rendered: RenderedFrame) -> None:
        """Write one rendered frame: its images, camera info and tf."""
        frame = rendered.frame
        name = frame.sensor
        stamp = frame.stamp
        tf_type = "tf2_msgs/msg/TFMessage"
        if name not in self._static_sent:
            self._static_sent.add(name)
            msg = self._types[tf_type](
                transforms=[self._tf(self._header(stamp, name), f"{name}_optical", OPTICAL_TO_BODY)]
            )
            self._put("/tf_static", tf_type, msg, stamp)
        tf = self._types[tf_type](transforms=[self._tf(self._header(stamp, "map"), name,
                                                       frame.pose)])
        self._put("/tf", tf_type, tf, stamp)
        header = self._header(stamp, f"{name}_optical")
        images = (
            ("color", frame.color, "bgr8"),
            ("depth", frame.depth, "16UC1"),
            ("thermal", frame.thermal, "mono16"),
        )
        for kind, image, encoding in images:
            if image is None:
                continue
            self._put(f"/{name}/{kind}/image_raw", "sensor_msgs/msg/Image",
                      self._image(header, image, encoding), stamp)
            self._put(f"/{name}/{kind}/camera_info", "sensor_msgs/msg/CameraInfo",
                      self._camera_info(header, frame.camera), stamp)

    def close(self) -> None:
        """Finish the bag (writes its metadata.yaml)."""
        self.writer.close()
