"""victimfusion in a ROS 2 system on rmw_zenoh: a robot's sensors in, markers and objects out.

``victimfusion live --ros2`` (or ``bus.ros2.enabled: true``) opens a Zenoh
session of its own and takes part in the ROS 2 graph as rmw_zenoh does
(:mod:`.rmw_zenoh`: keys, CDR, attachments, liveliness tokens):

* :class:`Ros2SensorNode` subscribes to each camera's topics of
  ``sensors.cameras`` (``sensor_msgs/Image`` or ``CompressedImage``,
  ``CameraInfo``), to ``sensors.tf_topics``/``tf_static_topics``
  (``tf2_msgs/TFMessage``) and ``sensors.map_topics`` (``nav_msgs/
  OccupancyGrid``). The images are paired and posed exactly as a replay does
  (:class:`~victimfusion.runtime.sensors.CameraStream`: stamps within
  ``slop_s``, the pose from tf at the stamp, never extrapolated) and each frame
  goes onto victimfusion's bus as :class:`~.nodes.SensorNode` publishes it, so
  the detector and world nodes are the ones of a replay.
* :class:`Ros2Outputs` (a sink of the world node) publishes, after each
  fusion cycle, ``visualization_msgs/MarkerArray`` on ``markers_topic`` in the
  layout of thesis 5.5.4: one sphere per feature track and per object at its
  position with its radius (diameter ``2 r``), one namespace per type
  (``tracks/<feature type>``, ``objects/<object type>``) so RViz toggles each
  type, the colour of eq. 5.1/5.2 (:func:`victimfusion.colors.marker_color`
  of the type's colour and the probability); the first marker of each array
  is a DELETEALL, so a merged or removed track disappears. The objects go out
  as ``std_msgs/String`` holding objects.json on ``objects_topic`` (ROS has no
  message type for them; ``ros2 topic echo`` shows the JSON).

Written against ros2/rmw_zenoh's docs/design.md and tested on loopback with
rosbags decoding what goes out; not tried against a live ROS 2 system.
"""

from __future__ import annotations

import json
import math
import queue
import threading
from collections.abc import Sequence
from typing import Any

from ..config import Config, Ros2Config
from ..errors import ConfigError, VictimFusionError
from ..ids import TrackId
from ..runtime.loop import Input, RunStats, Sink
from ..world import Update, WorldModel
from . import rmw_zenoh as rz
from .transport import Bus

__all__ = ["Ros2Outputs", "Ros2SensorNode", "Ros2Verification", "marker_array", "open_ros2"]

IMAGE = "sensor_msgs/msg/Image"
COMPRESSED = "sensor_msgs/msg/CompressedImage"
CAMERA_INFO = "sensor_msgs/msg/CameraInfo"
TF = "tf2_msgs/msg/TFMessage"
GRID = "nav_msgs/msg/OccupancyGrid"
MARKERS = "visualization_msgs/msg/MarkerArray"
STRING = "std_msgs/msg/String"
SPHERE, ADD, DELETEALL = 2, 0, 3
TRACK_ALPHA, OBJECT_ALPHA = 0.5, 0.8  # an object's sphere lets its tracks show through

# The QoS of each topic (what tf2_ros, image_transport and nav2's map server use on a robot)
SENSOR_QOS = rz.Qos("best_effort", depth=5)  # rclcpp's SensorDataQoS
TF_QOS = rz.Qos(depth=100)  # tf2_ros' DynamicListenerQoS
TF_STATIC_QOS = rz.Qos(durability="transient_local", depth=100)  # tf2_ros' StaticListenerQoS
MAP_QOS = rz.Qos(durability="transient_local", depth=1)  # nav2 map_server's
# victimfusion's outputs are latched: an RViz or `ros2 topic echo` started later gets the last
OUTPUT_QOS = rz.Qos(durability="transient_local", depth=1)
# an operator's decisions in and their answers out: reliable, keep last 10 (congestion
# control DROP: an answer is sent from the world model's loop, which must never block; the
# objects topic and the journal keep what it said)
REQUEST_QOS = rz.Qos(depth=10)
ANSWER_QOS = rz.Qos(depth=10)


class Ros2:
    """The Zenoh session and the ROS 2 node victimfusion is in a ROS 2 graph."""

    def __init__(self, session: Any, node: rz.RosNode, config: Ros2Config) -> None:
        self.session, self.node, self.config = session, node, config

    def close(self) -> None:
        self.node.close()
        self.session.close()


def open_ros2(config: Ros2Config) -> Ros2:
    """Open a Zenoh session for ``config`` and declare the ROS 2 node (its NN token).

    Raises:
        ConfigError: Zenoh is missing or refuses the endpoints.
    """
    try:
        import zenoh
    except ImportError:  # pragma: no cover - depends on the install
        raise ConfigError("bus.ros2 needs Zenoh: pip install 'victimfusion[bus]'") from None
    cfg = zenoh.Config()
    cfg.insert_json5("mode", json.dumps(config.mode))
    cfg.insert_json5("scouting/multicast/enabled", "false")  # as rmw_zenoh's default
    listen = config.listen or (["tcp/127.0.0.1:0"] if config.mode == "peer" else [])
    if listen:
        cfg.insert_json5("listen/endpoints", json.dumps(listen))
    if config.connect:
        cfg.insert_json5("connect/endpoints", json.dumps(config.connect))
    try:
        session = zenoh.open(cfg)
    except Exception as exc:  # zenoh.ZError
        raise ConfigError(f"bus.ros2: cannot open a Zenoh session (listen {config.listen}, "
                          f"connect {config.connect}): {exc}") from None
    return Ros2(session, rz.RosNode(session, config.domain_id, config.node, config.namespace),
                config)


# ----------------------------------------------------------------------------- sensors in


def _stamp(header: Any) -> float:
    return float(header.stamp.sec) + 1e-9 * float(header.stamp.nanosec)


class Ros2SensorNode:
    """A ROS 2 robot's cameras, tf and map, taken from rmw_zenoh, as frames on victimfusion's bus.

    Args:
        bus: victimfusion's bus (the detector nodes listen there).
        config: The config (``sensors``, ``bus.robot``).
        ros: The ROS 2 session (:func:`open_ros2`).
        name: The node's name (its status topic).

    Raises:
        ConfigError: no camera configured, or a topic that is not a ROS name.
    """

    kind = "sensor"

    def __init__(self, bus: Bus, config: Config, ros: Ros2, name: str = "sensors") -> None:
        from ..geometry.transforms import TransformBuffer
        from ..runtime.sensors import CameraStream
        from .nodes import SensorNode

        cameras = config.sensors.active_cameras
        if not cameras:
            raise ConfigError("bus.ros2: no camera in sensors.cameras to subscribe to")
        self.config, self.ros, self.name = config, ros, name
        self.out = SensorNode(bus, config, recording=None, rate=None, name=name)
        self.status = self.out.status
        s = config.sensors
        self.tf = TransformBuffer(cache_seconds=s.tf_cache_s)
        self.inbox: queue.Queue[tuple[str, str, str, Any]] = queue.Queue(
            maxsize=max(4 * config.bus.image_queue, 64))
        self.streams = {}
        self.now: float | None = None
        for cam, cc in cameras.items():
            kinds = tuple(k for k in ("color", "depth", "thermal") if getattr(cc, k))
            self.streams[cam] = CameraStream(
                name=cam, kinds=kinds, tf=self.tf, map_frame=s.map_frame, slop_s=cc.slop_s,
                tf_wait_s=s.tf_wait_s, frame=cc.frame, optical=cc.optical,
                raycaster=self._caster)
        self._caster_value: Any = None

    def _subscribe(self) -> None:
        """Declare the subscriptions (and their MS tokens: ROS 2 sees victimfusion listen)."""
        node, s = self.ros.node, self.config.sensors
        for cam, cc in self.config.sensors.active_cameras.items():
            for kind in self.streams[cam].kinds:
                for topic in getattr(cc, kind):
                    msgtype = COMPRESSED if topic.endswith(("/compressed", "/compressedDepth")) \
                        else IMAGE
                    node.subscription(topic, msgtype, self._put(kind, cam, topic, msgtype),
                                      SENSOR_QOS, on_error=self.status.error)
            for topic in cc.camera_info:
                node.subscription(topic, CAMERA_INFO, self._put("camera_info", cam, topic),
                                  SENSOR_QOS, on_error=self.status.error)
        for topic in s.tf_topics:
            node.subscription(topic, TF, self._put("tf", "", topic), TF_QOS,
                              on_error=self.status.error)
        for topic in s.tf_static_topics:  # latched: the mounts published at the robot's boot
            node.subscription(topic, TF, self._put("tf_static", "", topic), TF_STATIC_QOS,
                              on_error=self.status.error)
        for topic in s.map_topics:
            node.subscription(topic, GRID, self._put("map", "", topic), MAP_QOS,
                              on_error=self.status.error)

    def _caster(self) -> Any:
        return self._caster_value

    def _put(self, route: str, cam: str, topic: str, msgtype: str = "") -> Any:
        def callback(msg: Any, attachment: Any, cdr: bytes) -> None:
            try:
                self.inbox.put_nowait((route, cam, f"{topic} ({msgtype or route})", msg))
            except queue.Full:  # the detectors are behind: images are dropped, counted
                self.status.dropped[route] += 1
        return callback

    def _take(self, route: str, cam: str, where: str, msg: Any) -> None:
        from ..runtime.ros_decode import (
            camera_from_info,
            decode_compressed,
            decode_image,
            grid_from_message,
            transforms_from_tf,
        )
        from ..runtime.sensors import Image

        if route in ("color", "depth", "thermal"):
            stamp = _stamp(msg.header)
            where = f"{where}@{stamp:.3f}s"
            array = (decode_compressed(msg, route, where) if hasattr(msg, "format")
                     else decode_image(msg, route, where))
            self.streams[cam].add(Image(route, stamp, array, msg.header.frame_id.lstrip("/"),
                                        where))
            self.status.counts["frames_in"] += route == self.streams[cam].kinds[0]
        elif route == "camera_info":
            self.streams[cam].set_camera_info(camera_from_info(msg, where))
        elif route in ("tf", "tf_static"):
            for stamp, parent, child, transform in transforms_from_tf(msg, where):
                if route == "tf_static":
                    self.tf.set_static(parent, child, transform)
                else:
                    self.tf.set_transform(parent, child, transform, stamp)
                    self.now = stamp if self.now is None else max(self.now, stamp)
            return
        elif route == "map":
            grid = grid_from_message(msg, where)
            from ..runtime.maps import caster_for

            self._caster_value = caster_for(self.config, grid)
            self.out.publish_map(grid, _stamp(msg.header))
            return
        if route != "camera_info":
            self.now = max(self.now or stamp, stamp)

    def _poll(self) -> None:
        from ..runtime.sensors import Dropped

        if self.now is None:
            return
        for stream in self.streams.values():
            for made in stream.poll(self.now):
                if isinstance(made, Dropped):
                    self.status.dropped[made.reason] += 1
                    self.status.error(made.message)
                else:
                    self.out.publish_frame(made.frame)

    def run(self, stop: threading.Event, wait_for: Sequence[str] = ()) -> None:
        """Take the ROS 2 messages until ``stop``; sleeps until one arrives."""
        from .status import StatusBoard

        self.status.start()
        try:
            board = StatusBoard(self.out.bus, self.config.bus.stale_after_s)
            while wait_for and not all(board.live(n) for n in wait_for):
                if stop.wait(0.05):
                    return
            self._subscribe()  # once the detectors and the world model listen
            while not stop.is_set():
                try:
                    item = self.inbox.get(timeout=0.5)
                except queue.Empty:
                    continue
                try:
                    self._take(*item)
                except VictimFusionError as exc:
                    self.status.error(str(exc))
                self._poll()
        finally:
            self.status.stop()


# ----------------------------------------------------------------------------- outputs


def _marker(t: Any, ns: str, mid: int, position: Sequence[float], radius: float,
            color: Sequence[float], alpha: float, header: Any) -> Any:
    from ..colors import marker_color

    T = rz.typestore().types
    r, g, b = marker_color(color, float(getattr(t, "probability", 1.0)))
    d = max(2.0 * float(radius), 1e-3)  # the sphere's diameter from the radius (5.5.4)
    x, y, z = (float(c) for c in position)
    return T["visualization_msgs/msg/Marker"](
        header=header, ns=ns, id=mid, type=SPHERE, action=ADD,
        pose=T["geometry_msgs/msg/Pose"](
            position=T["geometry_msgs/msg/Point"](x=x, y=y, z=z),
            orientation=T["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0)),
        scale=T["geometry_msgs/msg/Vector3"](x=d, y=d, z=d),
        color=T["std_msgs/msg/ColorRGBA"](r=r, g=g, b=b, a=alpha),
        lifetime=T["builtin_interfaces/msg/Duration"](sec=0, nanosec=0),
        frame_locked=False, points=[], colors=[], texture_resource="",
        texture=T[COMPRESSED](header=header, format="", data=_empty()),
        uv_coordinates=[], text="", mesh_resource="",
        mesh_file=T["visualization_msgs/msg/MeshFile"](filename="", data=_empty()),
        mesh_use_embedded_materials=False)


def _empty() -> Any:
    import numpy as np

    return np.zeros(0, dtype=np.uint8)


def _number(identifier: str, fallback: int) -> int:
    parsed = TrackId.try_parse(identifier)
    return parsed.number if parsed is not None else fallback


def marker_array(config: Config, tracks: Sequence[Any], objects: Sequence[Any],
                 stamp: float | None) -> Any:
    """The MarkerArray of thesis 5.5.4 for ``tracks`` and ``objects`` (snapshots).

    The first marker deletes the previous ones (DELETEALL); then one sphere per
    track in namespace ``tracks/<feature type>`` (id: the track's number) and
    per object in ``objects/<object type>`` (id: the object's number).
    """
    T = rz.typestore().types
    stamp = float(stamp or 0.0)
    sec = math.floor(stamp)
    header = T["std_msgs/msg/Header"](
        stamp=T["builtin_interfaces/msg/Time"](
            sec=sec, nanosec=min(int(round((stamp - sec) * 1e9)), 999_999_999)),
        frame_id=config.sensors.map_frame)
    clear = _marker(None, "", 0, (0.0, 0.0, 0.0), 0.0, (0.0, 0.0, 0.0), 0.0, header)
    clear.action = DELETEALL
    markers = [clear]
    for k, t in enumerate(tracks):
        ft = config.feature_types.get(t.feature_type)
        base = ft.color if ft is not None else (1.0, 1.0, 1.0)
        markers.append(_marker(t, f"tracks/{t.feature_type}", _number(t.id, k), t.position,
                               t.radius, base, TRACK_ALPHA, header))
    for k, o in enumerate(objects):
        ot = config.object_types.get(o.type)
        base = ot.color if ot is not None else (1.0, 1.0, 1.0)
        markers.append(_marker(o, f"objects/{o.type}", _number(o.id, k), o.position, o.radius,
                               base, OBJECT_ALPHA, header))
    return T[MARKERS](markers=markers)


class Ros2Outputs(Sink):
    """A sink of the world node: MarkerArray and the objects on ROS 2 after each fusion."""

    def __init__(self, ros: Ros2, config: Config) -> None:
        self.config = config
        node = ros.node
        self.markers = node.publisher(ros.config.markers_topic, MARKERS, OUTPUT_QOS)
        self.objects = node.publisher(ros.config.objects_topic, STRING, OUTPUT_QOS)
        self.published = 0

    def _publish(self, world: WorldModel) -> None:
        from ..output import json_document

        T = rz.typestore().types
        self.markers.publish(marker_array(self.config, world.tracks(), world.objects(),
                                          world.stamp))
        doc = json_document(world.objects_document()).decode()
        self.objects.publish(T[STRING](data=doc))
        self.published += 1

    def start(self, world: WorldModel) -> None:
        self._world = world
        self._publish(world)

    def update(self, item: Input | None, update: Update) -> None:
        if update.fused:
            self._publish(self._world)

    def finish(self, world: WorldModel, stats: RunStats) -> None:
        self._publish(world)


# ----------------------------------------------------------------------------- verification in


class Ros2Verification:
    """An operator's decisions from a ROS 2 station, through the loop and journal of the console.

    Each ``std_msgs/String`` on ``verification_topic`` holds one decision as JSON,
    as the bus takes it (:mod:`~victimfusion.bus.authority`): the run's decision
    token and a Verification, ``{"token": "...", "stamp": 12.0, "verification":
    {"action": "add", "object": "object/2", "type": "verified_victim"}}`` (the
    stamp may be left out: the world model's latest). ``request_id``, if given, is
    echoed in the answer. Without the token, or with another, the decision is
    refused at this door by the bus's :class:`~victimfusion.bus.authority.
    DecisionAuthority` (it never reaches the loop or the journal). A decision
    with it goes to ``submit`` (an :meth:`~victimfusion.runtime.merge.OperatorInbox.
    submit`, the console's when there is one: the loop takes it between the other
    inputs and the journal records it before the answer goes out). The answer is a
    ``std_msgs/String`` on ``verification_result_topic``: the one of every door
    (:func:`~victimfusion.runtime.merge.decision_reply`, ``{"ok": true, "kind",
    "id", "stamp", "objects"}``) or ``{"ok": false, "error"}``, with
    ``request_id``; the objects it changed are on the objects topic after the
    fusion cycle it triggers. Nothing raises in Zenoh's thread.

    Args:
        ros: The ROS 2 session (:func:`open_ros2`).
        submit: Takes ``{"stamp", "verification"}``; returns a future of the
            :class:`~victimfusion.world.Update` (or of its ``MessageError``).
        token: The run's decision token (the world node's :attr:`token`).
        stamp: The world model's latest stamp, for a request without one.
        on_error: Gets one line per refused request (the node's status).
    """

    def __init__(self, ros: Ros2, submit: Any, token: str, stamp: Any = lambda: None,
                 on_error: Any = None) -> None:
        from .authority import DecisionAuthority

        node, cfg = ros.node, ros.config
        self.submit, self.stamp, self.on_error = submit, stamp, on_error or (lambda line: None)
        self.authority = DecisionAuthority(token, self.on_error)
        self.results = node.publisher(cfg.verification_result_topic, STRING, ANSWER_QOS)
        self.topic = cfg.verification_topic
        self.n_requests = 0
        node.subscription(self.topic, STRING, self._on_message, REQUEST_QOS,
                          on_error=self.on_error)

    def _answer(self, answer: dict[str, Any]) -> None:
        T = rz.typestore().types
        self.results.publish(T[STRING](data=json.dumps(answer, separators=(",", ":"))))

    def _on_message(self, msg: Any, attachment: Any, cdr: bytes) -> None:
        from .transport import Request

        self.n_requests += 1
        where = f"{self.topic} #{self.n_requests}"
        try:
            body = json.loads(msg.data)
        except ValueError:
            body = None
        request_id = body.get("request_id") if isinstance(body, dict) else None

        def refused(data: bytes) -> None:  # the authority's answer, with the request's id
            self._answer({**json.loads(data), "request_id": request_id})

        checked = self.authority.check(Request(where, msg.data.encode(), refused, lambda: None))
        if checked is None:
            return
        body = json.loads(checked.payload)  # a JSON object, its token taken out
        action = body.get("verification")
        if not isinstance(action, dict):
            return self._refuse(request_id, f"{where}: 'verification' must be an object "
                                            "(action, type, object or position and radius, id)")
        stamp = body.get("stamp")
        stamp = stamp if stamp is not None else (self.stamp() or 0.0)
        try:
            future = self.submit({"stamp": stamp, "verification": action})
        except VictimFusionError as exc:  # the run has ended
            return self._refuse(request_id, f"{where}: {exc}")
        future.add_done_callback(lambda f: self._done(f, request_id, where))

    def _done(self, future: Any, request_id: Any, where: str) -> None:
        from ..runtime.merge import decision_reply

        try:
            update = future.result()
        except Exception as exc:  # the world model's MessageError: said, never raised
            return self._refuse(request_id, f"{where}: {exc}")
        self._answer({**decision_reply(update), "request_id": request_id})

    def _refuse(self, request_id: Any, error: str) -> None:
        self.on_error(error)
        self._answer({"ok": False, "error": error, "request_id": request_id})
