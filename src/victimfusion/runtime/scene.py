"""The Foxglove scene of a run: what the MCAP file and the live view show (thesis 5.5.4).

:class:`SceneSink` turns the loop's events into messages on the channels of
one ``foxglove.Context``; :class:`~victimfusion.runtime.mcap_out.McapWriter`
attaches an MCAP file to that context, and
:class:`~victimfusion.runtime.foxglove_out.FoxgloveServer` a WebSocket server.
The channels (topics):

* ``/map`` (``foxglove.Grid``): when a map arrives (constructor, a ``MapUpdate`` event).
* ``/tf`` (``foxglove.FrameTransforms``): each batch (``map`` -> its sensor
  frame, from the batch's sensor pose) and each ``Transforms`` event.
* ``/markers/tracks/<type>`` (``foxglove.SceneUpdate``): each fusion cycle,
  one topic per feature type.
* ``/markers/objects/<type>`` (``foxglove.SceneUpdate``): each fusion cycle,
  one topic per object type.
* ``/markers/sensors`` (``foxglove.SceneUpdate``): each sensor's fields of
  view in its own frame (moved by ``/tf``), when a detector first appears.
* ``/annotated/<detector>`` (``foxglove.CompressedImage``, JPEG or PNG):
  each ``Annotated`` event.
* ``/objects`` (JSON with the ``victimfusion.Objects`` JSON schema,
  :class:`~victimfusion.documents.ObjectsDocument`): each fusion cycle, as
  objects.json.

The markers follow 5.5.4: a sphere of the track's or object's radius in its
type's colour darkened by its probability (eq. 5.1/5.2,
:func:`victimfusion.colors.marker_color`), with the id (and the object type)
as a label. RViz's marker namespaces become one topic per type, which the 3D
panel toggles one by one. Every fusion cycle replaces a topic's entities
(a deletion of all, then the new ones), so a track or object that went away
disappears. Messages are logged at the stream's stamp (``log_time``), so the
file plays back on the stream's clock (a map that comes without a stamp is
logged at the stream's current stamp); nothing is kept but the last state.

foxglove-sdk is an optional extra: :func:`require_foxglove` raises
:class:`VizUnavailable` naming ``pip install 'victimfusion[viz]'``.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from ..colors import marker_color
from ..config import Config
from ..documents import ObjectsDocument, json_schema
from ..errors import MessageError, VictimFusionError
from ..geometry.grid import OccupancyGrid
from ..messages import FeatureBatch, ObjectSnapshot, TrackSnapshot
from ..world import Update, WorldModel
from .events import Annotated, MapUpdate, Transforms
from .loop import Input, RunStats, Sink

__all__ = [
    "IMAGE_FORMATS",
    "MARKER_ALPHA",
    "SceneSink",
    "VizUnavailable",
    "batch_fov",
    "batch_sensor",
    "encode_image",
    "require_foxglove",
    "stamp_ns",
]

#: Opacity of the spheres (the label stays opaque), so a track inside an object shows.
MARKER_ALPHA = 0.55
#: Image formats of the ``/annotated/*`` channels.
IMAGE_FORMATS = ("jpeg", "png")
_INSTALL = "pip install 'victimfusion[viz]'"


class VizUnavailable(VictimFusionError, ImportError):
    """The MCAP writer or the Foxglove server was asked for, but foxglove-sdk is not installed."""


def require_foxglove(what: str = "the MCAP / Foxglove output") -> Any:
    """The ``foxglove`` module (foxglove-sdk).

    Raises:
        VizUnavailable: it is not installed; the message names the extra to install.
    """
    try:
        import foxglove
        import foxglove.channels
        import foxglove.messages
    except ImportError as exc:
        raise VizUnavailable(
            f"{what} needs foxglove-sdk, which is not installed ({exc}): {_INSTALL}"
        ) from None
    return foxglove


def stamp_ns(stamp: float | None) -> int:
    """A stream stamp in seconds as integer nanoseconds (MCAP ``log_time``); None -> 0."""
    if stamp is None or not math.isfinite(stamp):
        return 0
    return max(0, round(stamp * 1e9))


def encode_image(image: np.ndarray, fmt: str = "jpeg", quality: int = 85) -> bytes:
    """A BGR (or grey) uint8 image as JPEG or PNG bytes (OpenCV).

    Raises:
        MessageError: the image is not a uint8 array of shape (h, w) or (h, w, 3),
            or ``fmt`` is not jpeg/png.
    """
    import cv2  # the detectors' dependency; imported here so the core never loads it

    if fmt not in IMAGE_FORMATS:
        raise MessageError(f"image format {fmt!r}: accepted: {', '.join(IMAGE_FORMATS)}")
    if (
        not isinstance(image, np.ndarray)
        or image.dtype != np.uint8
        or not (image.ndim == 2 or (image.ndim == 3 and image.shape[2] in (1, 3)))
        or image.size == 0
    ):
        got = (
            f"{image.dtype} {image.shape}"
            if isinstance(image, np.ndarray)
            else type(image).__name__
        )
        raise MessageError(
            f"annotated image: expected a BGR uint8 array (h, w, 3) or grey (h, w), got {got}"
        )
    ext, params = (".jpg", [cv2.IMWRITE_JPEG_QUALITY, quality]) if fmt == "jpeg" else (".png", [])
    ok, buf = cv2.imencode(ext, image, params)
    if not ok:  # pragma: no cover - OpenCV encodes every uint8 image of these shapes
        raise MessageError(f"annotated image {image.shape}: OpenCV could not encode it as {fmt}")
    return buf.tobytes()


def batch_sensor(item: Input | None) -> tuple[str, str, float, tuple[float, ...]] | None:
    """``(detector, sensor frame, stamp, pose)`` of an input's FeatureBatch, else None.

    The world model has validated the message (this is called for accepted
    inputs only), so a dict is read without parsing it again; ``pose`` is
    (x, y, z, qx, qy, qz, qw) of the sensor in ``map``.
    """
    if item is None or item.message is None:
        return None
    message = item.message
    if isinstance(message, FeatureBatch):
        s = message.sensor
        pose = (*s.position, *s.orientation)
        return message.detector, s.frame, message.stamp, tuple(float(c) for c in pose)
    if not isinstance(message, Mapping) or "feature_type" not in message:
        return None  # a Verification
    sensor = message.get("sensor") or {}
    try:
        position = [float(c) for c in sensor.get("position", (0.0, 0.0, 0.0))]
        orientation = [float(c) for c in sensor.get("orientation", (0.0, 0.0, 0.0, 1.0))]
        stamp = float(message["stamp"])
    except (TypeError, ValueError, KeyError, AttributeError):
        return None
    if len(position) != 3 or len(orientation) != 4:
        return None
    frame = str(sensor.get("frame", "sensor"))
    return str(message.get("detector", "")), frame, stamp, (*position, *orientation)


def batch_fov(item: Input | None) -> tuple[Any, ...] | None:
    """The field of view of an input's FeatureBatch as a hashable tuple, else None.

    ``("frustum", h_fov_deg, v_fov_deg, min_range, max_range)`` or ``("sphere", radius)``.
    """
    if item is None or item.message is None:
        return None
    message = item.message
    if isinstance(message, FeatureBatch):
        fov: Any = message.sensor.fov
        fov = None if fov is None else fov.model_dump()
    elif isinstance(message, Mapping):
        fov = (message.get("sensor") or {}).get("fov")
    else:
        return None
    if not isinstance(fov, Mapping):
        return None
    try:
        if fov.get("kind", "frustum") == "sphere":
            return ("sphere", float(fov["radius"]))
        return (
            "frustum",
            float(fov["h_fov_deg"]),
            float(fov["v_fov_deg"]),
            float(fov.get("min_range", 0.0)),
            float(fov["max_range"]),
        )
    except (KeyError, TypeError, ValueError):
        return None


def _image_detectors(config: Config) -> list[str]:
    """The configured detectors that search images (their annotated images have a channel)."""
    from ..detectors import Detector  # the package: its detector types are registered
    from ..detectors.base import detector_class

    names = []
    for name, settings in config.detectors.items():
        kind = settings.get("type") if isinstance(settings, Mapping) else getattr(
            settings, "type", None)
        try:
            if issubclass(detector_class(str(kind)), Detector):
                names.append(str(name))
        except KeyError:
            continue  # an unknown type: the detector stage reports it
    return names


def _topic_name(name: str) -> str:
    """A type or detector name as one topic level (``/`` would add a level)."""
    return name.replace("/", "_") or "_"


class SceneSink(Sink):
    """Publishes a run on the channels of a foxglove ``Context`` (see the module docstring).

    Subclasses attach an output to :attr:`context` in :meth:`open` and detach
    it in :meth:`close`.

    Args:
        grid: A map to publish at the start (a run's map); a
            ``MapUpdate`` event replaces it.
        image_format: ``jpeg`` (default) or ``png`` for the annotated images.
        map_frame: The world frame (REP-105 ``map``).

    Raises:
        VizUnavailable: foxglove-sdk is not installed.
        MessageError: ``image_format`` is not jpeg/png.
    """

    what = "the Foxglove scene"

    def __init__(
        self,
        grid: OccupancyGrid | None = None,
        image_format: str = "jpeg",
        map_frame: str = "map",
    ) -> None:
        self._fg = require_foxglove(self.what)
        if image_format not in IMAGE_FORMATS:
            raise MessageError(
                f"image format {image_format!r}: accepted: {', '.join(IMAGE_FORMATS)}"
            )
        self.grid = grid
        self.image_format = image_format
        self.map_frame = map_frame
        self.context: Any = None
        self._channels: dict[str, Any] = {}
        self._marker_topics_used: set[str] = set()
        self._last_tf: dict[str, tuple[float, tuple[float, ...]]] = {}
        self._config: Config | None = None
        self._identity: Any = None
        self._entities: dict[str, tuple[tuple[Any, ...], Any]] = {}
        self._world: WorldModel | None = None
        self._stream_stamp: float | None = None
        self._pending_map: OccupancyGrid | None = None
        # (frame, field of view) -> the detectors that look with it
        self._sensors: dict[tuple[str, tuple[Any, ...]], set[str]] = {}
        self.n_messages = 0
        self.n_cycles = 0

    # ------------------------------------------------------------ outputs
    def open(self, context: Any) -> None:
        """Attach the output (an MCAP file, a server) to ``context``; called by :meth:`start`."""

    def close(self) -> None:
        """Detach and finish the output; called by :meth:`finish`."""

    def published(self, topic: str, message: Any, log_time: int) -> None:
        """Hook: ``message`` was logged on ``topic`` (the live server keeps the last state)."""

    # ------------------------------------------------------------ the sink
    def start(self, world: WorldModel) -> None:
        fg = self._fg
        self._config = world.config
        self._world = world  # for world.tracks() at a fusion cycle (a pure read)
        self.context = fg.Context()
        ch = fg.channels
        ctx = self.context
        self._channels = {
            "/map": ch.GridChannel("/map", context=ctx),
            "/tf": ch.FrameTransformsChannel("/tf", context=ctx),
            "/objects": fg.Channel("/objects", schema=json_schema(ObjectsDocument), context=ctx),
            "/markers/sensors": ch.SceneUpdateChannel("/markers/sensors", context=ctx),
        }
        self._identity = fg.messages.Quaternion(x=0.0, y=0.0, z=0.0, w=1.0)
        for name in world.config.feature_types:
            topic = f"/markers/tracks/{_topic_name(name)}"
            self._channels[topic] = ch.SceneUpdateChannel(topic, context=ctx)
        for name in world.config.object_types:
            topic = f"/markers/objects/{_topic_name(name)}"
            self._channels[topic] = ch.SceneUpdateChannel(topic, context=ctx)
        for name in _image_detectors(world.config):  # before a viewer can see any image
            topic = f"/annotated/{_topic_name(name)}"
            self._channels[topic] = ch.CompressedImageChannel(topic, context=ctx)
        self.open(ctx)
        self._stream_stamp = world.stamp
        if self.grid is not None:
            self.publish_map(self.grid, world.stamp)

    def data(self, item: Input) -> None:
        stamp = item.stamp
        sensor = batch_sensor(item)
        if stamp is None and sensor is not None:
            stamp = sensor[2]
        tf = item.event(Transforms)
        if stamp is None and tf is not None:
            stamp = tf.latest
        self._advance(stamp)
        new_map = item.event(MapUpdate)
        if new_map is not None and isinstance(new_map.grid, OccupancyGrid):
            self.grid = new_map.grid
            self.publish_map(self.grid, stamp)
        if tf is not None and tf.entries:
            self.publish_tf(list(tf.entries))
        annotated = item.event(Annotated)
        if annotated is not None and annotated.images:
            self.publish_images(annotated.images, stamp, sensor)

    def update(self, item: Input | None, update: Update) -> None:
        self._advance(update.stamp)
        sensor = batch_sensor(item)
        if sensor is not None:
            _, frame, stamp, pose = sensor
            self.publish_tf([(stamp, self.map_frame, frame, (pose[:3], pose[3:]))])
            fov = batch_fov(item)
            detectors = self._sensors.setdefault((frame, fov), set()) if fov else None
            if detectors is not None and sensor[0] not in detectors:
                detectors.add(sensor[0])
                self.publish_sensors(stamp)
        if update.fused and self._config is not None and self._world is not None:
            self.publish_cycle(update.stamp, self._world.tracks(), update.objects or ())

    def finish(self, world: WorldModel, stats: RunStats) -> None:
        if self.context is None:
            return
        if self._pending_map is not None:  # the stream never had a stamp
            grid, self._pending_map = self._pending_map, None
            self._publish_map(grid, 0.0)
        self.close()

    def _advance(self, stamp: float | None) -> None:
        """The stream reached ``stamp``: publish a map that waited for the stream's clock."""
        if stamp is None:
            return
        if self._stream_stamp is None or stamp > self._stream_stamp:
            self._stream_stamp = stamp
        if self._pending_map is not None:
            grid, self._pending_map = self._pending_map, None
            self._publish_map(grid, self._stream_stamp)

    # ------------------------------------------------------------ messages
    def _log(self, topic: str, message: Any, log_time: int) -> None:
        self._channels[topic].log(message, log_time=log_time)
        self.n_messages += 1
        self.published(topic, message, log_time)

    def publish_map(self, grid: OccupancyGrid, stamp: float | None) -> None:
        """The grid as ``foxglove.Grid`` (int8 cells, 0-100, -1 unknown; row 0 lowest y).

        Without a stamp the map is logged at the stream's latest stamp; before
        the stream has one, it waits for the first (a map at time 0 would
        stretch the timeline of a recording stamped in epoch seconds).
        """
        stamp = stamp if stamp is not None else self._stream_stamp
        if stamp is None:
            self._pending_map = grid
            return
        self._publish_map(grid, stamp)

    def _publish_map(self, grid: OccupancyGrid, stamp: float) -> None:
        m = self._fg.messages
        x, y, yaw = grid.origin
        pose = m.Pose(
            position=m.Vector3(x=float(x), y=float(y), z=0.0),
            orientation=m.Quaternion(x=0.0, y=0.0, z=math.sin(yaw / 2), w=math.cos(yaw / 2)),
        )
        field = m.PackedElementField(
            name="occupancy", offset=0, type=m.PackedElementFieldNumericType.Int8
        )
        msg = m.Grid(
            timestamp=self._timestamp(stamp),
            frame_id=grid.frame or self.map_frame,
            pose=pose,
            column_count=grid.width,
            cell_size=m.Vector2(x=grid.resolution, y=grid.resolution),
            row_stride=grid.width,
            cell_stride=1,
            fields=[field],
            data=np.ascontiguousarray(grid.data, dtype=np.int8).tobytes(),
        )
        self._log("/map", msg, stamp_ns(stamp))

    def publish_tf(self, transforms: Sequence[tuple[Any, ...]]) -> None:
        """``(stamp, parent, child, transform)`` tuples as one ``foxglove.FrameTransforms``.

        ``transform`` is a :class:`~victimfusion.geometry.transforms.Transform`
        or a ``(position, orientation)`` pair. A frame whose pose and stamp did
        not change since the last one is not sent again (several detectors
        share a sensor).
        """
        m = self._fg.messages
        out = []
        last_stamp = None
        for entry in transforms:
            try:
                stamp, parent, child, transform = entry
            except (TypeError, ValueError):
                continue  # not the agreed (stamp, parent, child, Transform)
            if isinstance(transform, tuple):
                position, orientation = transform
            else:
                position, orientation = transform.position, transform.orientation
            pose = (*(float(c) for c in position), *(float(c) for c in orientation))
            key = f"{parent}\x00{child}"
            if self._last_tf.get(key) == (stamp, pose):
                continue
            self._last_tf[key] = (stamp, pose)
            out.append(self._frame_transform(stamp, str(parent), str(child), pose))
            last_stamp = stamp if last_stamp is None else max(last_stamp, stamp)
        if out:
            self._log("/tf", m.FrameTransforms(transforms=out), stamp_ns(last_stamp))

    def publish_sensors(self, stamp: float | None) -> None:
        """Every sensor's field of view on ``/markers/sensors``, in the sensor's own frame.

        One entity per sensor frame and field of view, named after the frame
        and the detectors that look with it (``kinect: kinect_face, ...``). A
        frustum is drawn as lines from the sensor to the corners of its near
        and far planes (x forward, full angles centred on the x axis), a
        sphere view as a faint sphere. The entities are frame-locked, so the
        tf of the sensor frame moves them: they are sent again only when a
        detector or field of view appears.
        """
        m = self._fg.messages
        ts = self._timestamp(stamp)
        entities = []
        for (frame, fov), detectors in sorted(self._sensors.items()):
            name = f"{frame}: {', '.join(sorted(detectors))}"
            color = m.Color(r=0.55, g=0.75, b=1.0, a=0.8)
            lines, spheres = [], []
            if fov[0] == "sphere":
                d = 2.0 * fov[1]
                spheres.append(
                    m.SpherePrimitive(
                        pose=m.Pose(position=m.Vector3(), orientation=self._identity),
                        size=m.Vector3(x=d, y=d, z=d),
                        color=m.Color(r=0.55, g=0.75, b=1.0, a=0.08),
                    )
                )
            else:
                _, h_deg, v_deg, near, far = fov
                ty = math.tan(math.radians(min(h_deg, 170.0)) / 2.0)
                tz = math.tan(math.radians(min(v_deg, 170.0)) / 2.0)
                points = []
                for r in (near, far) if near > 0 else (far,):
                    corners = [
                        (r, r * ty * a, r * tz * b) for a, b in ((1, 1), (-1, 1), (-1, -1), (1, -1))
                    ]
                    for i in range(4):  # the plane's rectangle
                        points += [corners[i], corners[(i + 1) % 4]]
                    if r == far:
                        for c in corners:  # the edges from the sensor
                            points += [(0.0, 0.0, 0.0), c]
                lines.append(
                    m.LinePrimitive(
                        type=m.LinePrimitiveLineType.LineList,
                        pose=m.Pose(position=m.Vector3(), orientation=self._identity),
                        thickness=1.5,
                        scale_invariant=True,
                        points=[m.Point3(x=x, y=y, z=z) for x, y, z in points],
                        color=color,
                    )
                )
            entities.append(
                m.SceneEntity(
                    timestamp=ts,
                    frame_id=frame,
                    id=name,
                    frame_locked=True,
                    metadata=[m.KeyValuePair(key="fov", value=" ".join(map(str, fov)))],
                    lines=lines,
                    spheres=spheres,
                    texts=[
                        m.TextPrimitive(
                            pose=m.Pose(position=m.Vector3(z=0.15), orientation=self._identity),
                            billboard=True,
                            font_size=11.0,
                            scale_invariant=True,
                            color=color,
                            text=name,
                        )
                    ],
                )
            )
        deletions = [m.SceneEntityDeletion(timestamp=ts, type=m.SceneEntityDeletionType.All)]
        self._log(
            "/markers/sensors",
            m.SceneUpdate(deletions=deletions, entities=entities),
            stamp_ns(stamp),
        )

    def tf_snapshot(self) -> Any:
        """The last transform of every frame as one ``foxglove.FrameTransforms`` (None if none)."""
        m = self._fg.messages
        out = []
        for key, (stamp, pose) in dict(self._last_tf).items():
            parent, _, child = key.partition("\x00")
            out.append(self._frame_transform(stamp, parent, child, pose))
        return m.FrameTransforms(transforms=out) if out else None

    def last_tf_time(self) -> int:
        """The newest stamp of :meth:`tf_snapshot` in nanoseconds."""
        stamps = [stamp for stamp, _ in dict(self._last_tf).values()]
        return stamp_ns(max(stamps)) if stamps else 0

    def publish_images(
        self,
        annotated: Mapping[str, np.ndarray],
        stamp: float | None,
        sensor: tuple[str, str, float, tuple[float, ...]] | None = None,
    ) -> None:
        """Each detector's annotated image as ``foxglove.CompressedImage`` on ``/annotated/<name>``.

        An image that is not a uint8 BGR/grey array is skipped (the run goes on).
        """
        m = self._fg.messages
        if stamp is None and sensor is not None:
            stamp = sensor[2]
        if stamp is None:
            stamp = self._stream_stamp
        for detector, image in annotated.items():
            try:
                data = encode_image(image, self.image_format)
            except MessageError:
                continue
            topic = f"/annotated/{_topic_name(str(detector))}"
            if topic not in self._channels:
                self._channels[topic] = self._fg.channels.CompressedImageChannel(
                    topic, context=self.context
                )
            frame = sensor[1] if sensor is not None and sensor[0] == detector else ""
            msg = m.CompressedImage(
                timestamp=self._timestamp(stamp),
                frame_id=frame or str(detector),
                data=data,
                format=self.image_format,
            )
            self._log(topic, msg, stamp_ns(stamp))

    def publish_cycle(
        self,
        stamp: float | None,
        tracks: Sequence[TrackSnapshot],
        objects: Sequence[ObjectSnapshot],
    ) -> None:
        """One fusion cycle: the markers of tracks and objects, and the objects table.

        A track or object whose marker did not change since the last cycle
        keeps its entity (built once), so a cycle costs what changed; every
        type's topic still gets the whole set (a deletion of all, then its
        entities), so a viewer that seeks in the file sees the full state.
        """
        assert self._config is not None
        cfg = self._config
        t = stamp_ns(stamp)
        ts = self._timestamp(stamp)
        grey = (0.5, 0.5, 0.5)
        by_topic: dict[str, list[Any]] = {}
        cache = self._entities
        fresh: dict[str, tuple[tuple[Any, ...], Any]] = {}
        specs = []
        for track in tracks:
            type_cfg = cfg.feature_types.get(track.feature_type)
            label = track.id if track.text is None else f"{track.id} {track.text!r}"
            specs.append(
                (
                    f"/markers/tracks/{_topic_name(track.feature_type)}",
                    track.id,
                    (
                        tuple(track.position),
                        track.radius,
                        type_cfg.color if type_cfg is not None else grey,
                        track.probability,
                        label,
                        (("type", track.feature_type),),
                    ),
                )
            )
        for obj in objects:
            type_cfg = cfg.object_types.get(obj.type)
            specs.append(
                (
                    f"/markers/objects/{_topic_name(obj.type)}",
                    f"\x00{obj.id}",  # object and track ids never share a cache entry
                    (
                        tuple(obj.position),
                        obj.radius,
                        type_cfg.color if type_cfg is not None else grey,
                        obj.probability,
                        f"{obj.id} {obj.type} {obj.probability:.2f}",
                        (("type", obj.type), ("tracks", ", ".join(obj.tracks))),
                    ),
                )
            )
        for topic, key, spec in specs:
            cached = cache.get(key)
            if cached is not None and cached[0] == spec:
                entity = cached[1]  # unchanged since it was built: reuse it (and its stamp)
            else:
                entity = self._entity(ts, key.lstrip("\x00"), *spec)
            fresh[key] = (spec, entity)
            by_topic.setdefault(topic, []).append(entity)
        self._entities = fresh  # only what is shown now: bounded by the live tracks/objects
        m = self._fg.messages
        delete_all = [m.SceneEntityDeletion(timestamp=ts, type=m.SceneEntityDeletionType.All)]
        for topic in sorted(self._marker_topics_used | set(by_topic)):
            if topic not in self._channels:  # a type the config does not know
                self._channels[topic] = self._fg.channels.SceneUpdateChannel(
                    topic, context=self.context
                )
            update = m.SceneUpdate(deletions=delete_all, entities=by_topic.get(topic, []))
            self._log(topic, update, t)
        self._marker_topics_used = set(by_topic)
        table = {"stamp": stamp, "objects": [o.to_dict() for o in objects]}
        self._log("/objects", json.dumps(table, separators=(",", ":")).encode("utf-8"), t)
        self.n_cycles += 1

    def _entity(
        self,
        timestamp: Any,
        entity_id: str,
        position: Sequence[float],
        radius: float,
        base: Sequence[float],
        probability: float,
        label: str,
        metadata: Sequence[tuple[str, str]],
    ) -> Any:
        """A sphere of ``radius`` in the eq. 5.1/5.2 colour with its label above it (5.5.4)."""
        m = self._fg.messages
        r, g, b = marker_color(base, probability)  # eq. 5.1/5.2
        x, y, z = position
        d = max(2.0 * radius, 0.02)
        identity = self._identity
        sphere = m.SpherePrimitive(
            pose=m.Pose(position=m.Vector3(x=x, y=y, z=z), orientation=identity),
            size=m.Vector3(x=d, y=d, z=d),
            color=m.Color(r=r, g=g, b=b, a=MARKER_ALPHA),
        )
        text = m.TextPrimitive(
            pose=m.Pose(position=m.Vector3(x=x, y=y, z=z + d / 2 + 0.05), orientation=identity),
            billboard=True,
            font_size=12.0,
            scale_invariant=True,
            color=m.Color(r=r, g=g, b=b, a=1.0),
            text=label,
        )
        meta = [m.KeyValuePair(key=k, value=v) for k, v in metadata]
        meta.append(m.KeyValuePair(key="probability", value=f"{probability:.4f}"))
        return m.SceneEntity(
            timestamp=timestamp,
            frame_id=self.map_frame,
            id=entity_id,
            metadata=meta,
            spheres=[sphere],
            texts=[text],
        )

    def _frame_transform(
        self, stamp: float | None, parent: str, child: str, pose: Sequence[float]
    ) -> Any:
        m = self._fg.messages
        return m.FrameTransform(
            timestamp=self._timestamp(stamp),
            parent_frame_id=parent,
            child_frame_id=child,
            translation=m.Vector3(x=pose[0], y=pose[1], z=pose[2]),
            rotation=m.Quaternion(x=pose[3], y=pose[4], z=pose[5], w=pose[6]),
        )

    def _timestamp(self, stamp: float | None) -> Any:
        ns = stamp_ns(stamp)
        return self._fg.messages.Timestamp(ns // 1_000_000_000, ns % 1_000_000_000)
