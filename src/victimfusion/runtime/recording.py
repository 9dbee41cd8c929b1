"""Recorded robot runs in: ROS 1 bags, ROS 2 bags (sqlite3, MCAP) and plain ROS 2 MCAP files.

    with Recording("run.bag") as rec:
        source = RecordingSource(rec, config)
        for item in source:  # Inputs with Frame, Sample, Transforms, MapUpdate events
            ...

(:func:`victimfusion.runtime.pipeline.replay_pipeline` puts it together with
the detector stage, the world model and the sinks.)

:class:`Recording` opens a recording with rosbags
(``rosbags.highlevel.AnyReader``; a plain ``.mcap`` file is opened as a
one-file ROS 2 bag) and lists its topics. :func:`plan_topics` picks, for
every camera of the config's ``sensors:`` section, the first candidate topic
of each input that the recording holds. :class:`RecordingSource` reads the
messages in log-time order, decodes them (:mod:`.ros_decode`), fills a
:class:`~victimfusion.geometry.transforms.TransformBuffer` from /tf and
/tf_static and makes detector frames and samples (:mod:`.sensors`,
:mod:`.life_topics`); it yields runtime :class:`~victimfusion.runtime.loop.Input`
pieces with typed events (:mod:`.events`): a ``Frame`` or ``Sample`` with its
``Progress`` and the ``Transforms`` read since the last one, ``MapUpdate``.
It runs no detector: that is the :class:`~.detect_stage.DetectorStage`'s job.

A message that cannot be used (an image encoding that is not accepted, a
frame without a transform) is reported with its topic and stamp and
skipped; the first few of each kind are reported, all are counted
(:attr:`RecordingSource.counts`).

rosbags is an optional dependency (``pip install 'victimfusion[ros]'``); it
is imported here only, when a recording is opened.
"""

from __future__ import annotations

import tempfile
import time
from collections import Counter
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from ..config import CameraConfig, Config
from ..errors import GeometryError, RecordingError, VictimFusionError
from ..geometry.camera import PinholeCamera
from ..geometry.grid import OccupancyGrid
from ..geometry.transforms import TransformBuffer
from .detect_stage import Sensor
from .events import MapUpdate, Progress, Transforms
from .life_topics import (
    AUDIO_TYPES,
    CO2_TYPES,
    SampleStream,
    audio_block,
    co2_ppm,
    register_life_types,
)
from .loop import Input
from .maps import MapOcclusion, caster_for, occlusion_of
from .ros_decode import (
    camera_from_info,
    decode_compressed,
    decode_image,
    grid_from_message,
    stamp_seconds,
    transforms_from_tf,
)
from .sensors import CameraStream, Dropped, Image

__all__ = [
    "CameraPlan",
    "MapOcclusion",
    "Recording",
    "RecordingSource",
    "TopicInfo",
    "TopicPlan",
    "plan_topics",
]

INSTALL_HINT = "pip install 'victimfusion[ros]'"

IMAGE_TYPES = ("sensor_msgs/msg/Image", "sensor_msgs/msg/CompressedImage")
TYPES = {
    "image": IMAGE_TYPES,
    "camera_info": ("sensor_msgs/msg/CameraInfo",),
    "tf": ("tf2_msgs/msg/TFMessage",),
    "map": ("nav_msgs/msg/OccupancyGrid",),
    "co2": CO2_TYPES,
    "audio": AUDIO_TYPES,
}
#: How many problems of one kind (per topic) are reported; the rest are counted.
REPORT_FIRST = 3


def _import_rosbags() -> Any:
    try:
        from rosbags import highlevel, typesys
    except ImportError:
        raise RecordingError(
            f"reading ROS bags and MCAP files needs rosbags: {INSTALL_HINT}"
        ) from None
    return highlevel, typesys


@dataclass(frozen=True)
class TopicInfo:
    """One topic of a recording: its message type, count and mean rate."""

    name: str
    msgtype: str
    count: int
    rate_hz: float | None


class Recording:
    """A recorded run, opened with rosbags (a context manager).

    Args:
        path: A ROS 1 ``.bag`` file, a ROS 2 bag folder (with ``metadata.yaml``;
            sqlite3 or MCAP storage) or one of its ``.db3``/``.mcap`` files, or
            a plain MCAP file with ROS 2 (CDR) messages.

    Raises:
        RecordingError: on entering: a missing path, a file that is not a
            recording, an unsupported format; rosbags not installed.
    """

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self.name = self.path.name
        self._reader: Any = None
        self._tmp: tempfile.TemporaryDirectory | None = None

    # ----------------------------------------------------------------- opening
    def __enter__(self) -> Recording:
        highlevel, typesys = _import_rosbags()
        bag = self._bag_path()
        default = typesys.get_typestore(typesys.Stores.ROS2_HUMBLE)
        register_life_types(default)  # audio_common_msgs/AudioData from its .msg definition
        try:
            reader = highlevel.AnyReader([bag], default_typestore=default)
            reader.open()
        except FileNotFoundError as exc:
            self._cleanup()
            raise RecordingError(f"{self.path}: cannot open the recording: {exc}") from None
        except Exception as exc:  # rosbags' reader errors carry the reason
            self._cleanup()
            raise RecordingError(
                f"{self.path}: not a readable ROS bag or MCAP file: {exc or type(exc).__name__}"
            ) from None
        self._reader = reader
        return self

    def __exit__(self, *exc: object) -> None:
        if self._reader is not None:
            self._reader.close()
            self._reader = None
        self._cleanup()

    def _cleanup(self) -> None:
        if self._tmp is not None:
            self._tmp.cleanup()
            self._tmp = None

    def _bag_path(self) -> Path:
        path = self.path
        if not path.exists():
            raise RecordingError(f"{path}: no such recording")
        if path.is_dir():
            if not (path / "metadata.yaml").is_file():
                raise RecordingError(
                    f"{path}: a folder without metadata.yaml is not a ROS 2 bag; give a ROS 1 "
                    ".bag, a ROS 2 bag folder or an .mcap file"
                )
            return path
        head = _head(path)
        if head.startswith(b"#ROSBAG V2.0"):
            if path.suffix != ".bag":  # rosbags tells the formats apart by the suffix
                link = self._tmpdir() / (path.stem + ".bag")
                link.symlink_to(path.resolve())
                return link
            return path
        if path.suffix in (".db3", ".mcap") and (path.parent / "metadata.yaml").is_file():
            return path.parent
        if head.startswith(b"\x89MCAP"):
            return self._wrap_mcap(path)
        if head.startswith(b"SQLite format 3"):
            raise RecordingError(
                f"{path}: an SQLite database without the metadata.yaml of its ROS 2 bag; give "
                "the bag's folder"
            )
        raise RecordingError(
            f"{path}: not a recording (a ROS 1 .bag, a ROS 2 bag folder or an .mcap file); "
            f"it starts with {head[:12]!r}"
        )

    def _tmpdir(self) -> Path:
        if self._tmp is None:
            self._tmp = tempfile.TemporaryDirectory(prefix="victimfusion-recording-")
        return Path(self._tmp.name)

    def _wrap_mcap(self, path: Path) -> Path:
        """A plain MCAP file as a one-file ROS 2 bag: a folder with a link to it and a
        metadata.yaml made from the file's summary (what ``ros2 bag reindex`` writes)."""
        from rosbags.rosbag2.metadata import dump_qos_v8
        from rosbags.rosbag2.storage_mcap import McapReader

        storage = McapReader(path.resolve())
        try:
            storage.open()
        except Exception as exc:
            raise RecordingError(
                f"{path}: an MCAP file rosbags cannot read as ROS 2 messages: {exc}; accepted: "
                "profile ros2 with CDR messages and ros2msg/ros2idl schemas"
            ) from None
        try:
            meta = storage.metadata
            topics = []
            for conn in storage.connections:
                topics.append({
                    "topic_metadata": {
                        "name": conn.topic,
                        "type": conn.msgtype,
                        "serialization_format": "cdr",
                        # as the file has them (a latched /tf_static is transient_local):
                        # rosbags pairs the file's channels with these by their QoS too
                        "offered_qos_profiles": dump_qos_v8(
                            list(getattr(conn.ext, "offered_qos_profiles", []))),
                    },
                    "message_count": conn.msgcount,
                })
        finally:
            storage.close()
        folder = self._tmpdir() / "bag"
        folder.mkdir()
        (folder / path.name).symlink_to(path.resolve())
        count = meta.message_count
        info = {
            "rosbag2_bagfile_information": {
                "version": 8,
                "storage_identifier": "mcap",
                "relative_file_paths": [path.name],
                "duration": {"nanoseconds": max(meta.duration - 1, 0)},
                "starting_time": {"nanoseconds_since_epoch": meta.start_time if count else 0},
                "message_count": count,
                "topics_with_message_count": topics,
                "compression_format": "",
                "compression_mode": "",
                "files": [],
            }
        }
        (folder / "metadata.yaml").write_text(yaml.safe_dump(info), encoding="utf-8")
        return folder

    # ------------------------------------------------------------------- reads
    @property
    def reader(self) -> Any:
        if self._reader is None:
            raise RuntimeError("use Recording as a context manager: with Recording(path) as rec")
        return self._reader

    @property
    def start(self) -> float | None:
        """Log time of the first message, in seconds (None: no messages)."""
        r = self.reader
        return r.start_time * 1e-9 if r.message_count else None

    @property
    def duration(self) -> float:
        """Seconds between the first and the last message."""
        r = self.reader
        return max(r.duration - 1, 0) * 1e-9 if r.message_count else 0.0

    def topics(self) -> list[TopicInfo]:
        """The topics with their types, message counts and mean rates, by name."""
        out = []
        duration = self.duration
        for name, info in sorted(self.reader.topics.items()):
            rate = (info.msgcount - 1) / duration if duration > 0 and info.msgcount > 1 else None
            out.append(TopicInfo(name, info.msgtype or "?", info.msgcount, rate))
        return out

    def messages(self, topics: set[str]) -> Iterator[tuple[str, str, int, Any]]:
        """``(topic, msgtype, log_time_ns, message)`` in log-time order; ``message`` is a
        :class:`RecordingError` for one that cannot be deserialised.

        Raises:
            RecordingError: the file is damaged (reading cannot go on).
        """
        reader = self.reader
        connections = [c for c in reader.connections if c.topic in topics]
        if not connections:
            return
        messages = reader.messages(connections=connections)
        n = 0
        while True:
            try:
                conn, log_ns, raw = next(messages)
            except StopIteration:
                return
            except Exception as exc:  # a damaged file: rosbags' reader errors, struct, zstd, ...
                raise RecordingError(
                    f"{self.path}: the recording is damaged after {n} messages: "
                    f"{exc or type(exc).__name__}"
                ) from None
            n += 1
            try:
                msg = reader.deserialize(raw, conn.msgtype)
            except Exception as exc:
                msg = RecordingError(f"cannot decode a {conn.msgtype} message: {exc}")
            yield conn.topic, conn.msgtype, log_ns, msg


def _head(path: Path) -> bytes:
    with path.open("rb") as fh:
        return fh.read(16)


# --------------------------------------------------------------------------- plan


@dataclass
class CameraPlan:
    """The topics one camera reads: input (``color``, ...) -> topic, and its CameraInfo topic."""

    name: str
    config: CameraConfig
    images: dict[str, str] = field(default_factory=dict)
    camera_info: str | None = None


@dataclass
class TopicPlan:
    """Which topic feeds what (``victimfusion replay --list``)."""

    cameras: dict[str, CameraPlan]
    tf: list[str]
    tf_static: list[str]
    maps: list[str]
    problems: list[str] = field(default_factory=list)
    #: Sensors that are not cameras (7.1): sensor name -> its topic.
    co2: dict[str, str] = field(default_factory=dict)
    audio: dict[str, str] = field(default_factory=dict)

    def feeds(self) -> dict[str, str]:
        """Topic -> what it feeds (``rgbd.color``, ``tf``, ``map``)."""
        out = {}
        for cam in self.cameras.values():
            for kind, topic in cam.images.items():
                out[topic] = f"{cam.name}.{kind}"
            if cam.camera_info:
                out[cam.camera_info] = f"{cam.name}.camera_info"
        for topic in self.tf:
            out[topic] = "tf"
        for topic in self.tf_static:
            out[topic] = "tf (static)"
        for topic in self.maps:
            out[topic] = "map"
        for name, topic in self.co2.items():
            out[topic] = f"{name}.co2"
        for name, topic in self.audio.items():
            out[topic] = f"{name}.audio"
        return out

    @property
    def active(self) -> dict[str, CameraPlan]:
        """The cameras with at least one image topic in the recording."""
        return {k: v for k, v in self.cameras.items() if v.images}


def plan_topics(config: Config, topics: list[TopicInfo]) -> TopicPlan:
    """For every configured camera, the first candidate topic of each input the recording has.

    A candidate of the wrong message type, or without messages, is passed over with a
    note in ``problems``.
    """
    problems: list[str] = []
    types = {}
    for t in topics:
        if t.count > 0:
            types[t.name] = t.msgtype
        else:
            problems.append(f"{t.name} has no messages; it is not used")
    sensors = config.sensors

    def pick(candidates: list[str], what: str, accepted: tuple[str, ...]) -> str | None:
        for topic in candidates:
            if topic not in types:
                continue
            if types[topic] not in accepted:
                problems.append(
                    f"{topic} ({types[topic]}) is not used as {what}: accepted types "
                    f"{', '.join(accepted)}"
                )
                continue
            return topic
        return None

    cameras = {}
    for name, cam in sensors.active_cameras.items():
        plan = CameraPlan(name, cam)
        for kind, candidates in cam.topics().items():
            if kind == "camera_info":
                plan.camera_info = pick(candidates, f"{name}.camera_info", TYPES["camera_info"])
            else:
                topic = pick(candidates, f"{name}.{kind}", TYPES["image"])
                if topic is not None:
                    plan.images[kind] = topic
        cameras[name] = plan

    def present(candidates: list[str], what: str, key: str) -> list[str]:
        out = []
        for topic in candidates:
            if topic in types:
                if types[topic] in TYPES[key]:
                    out.append(topic)
                else:
                    problems.append(f"{topic} ({types[topic]}) is not used as {what}")
        return out

    co2 = {}
    for name, c in sensors.co2.items():
        if c is not None and (topic := pick(c.topic, f"{name}.co2", TYPES["co2"])) is not None:
            co2[name] = topic
    audio = {}
    for name, a in sensors.audio.items():
        if a is not None and (topic := pick(a.topic, f"{name}.audio", TYPES["audio"])) is not None:
            audio[name] = topic
    return TopicPlan(
        cameras,
        present(sensors.tf_topics, "tf", "tf"),
        present(sensors.tf_static_topics, "tf_static", "tf"),
        present(sensors.map_topics, "map", "map"),
        problems,
        co2,
        audio,
    )


# --------------------------------------------------------------------------- source


class RecordingSource:
    """A recording as runtime inputs: decode, pair, look up tf, make frames (see the module).

    Args:
        recording: An open :class:`Recording`.
        config: The config: its ``sensors`` and ``map`` sections.

    To play at the recording's speed, wrap it: ``paced(source, rate=1.0)``
    (:mod:`victimfusion.runtime.pacing`); each frame's input carries its ``stamp``.

    Raises:
        RecordingError: no configured camera topic is in the recording (naming
            the image topics it has), or a calibration file cannot be read.

    Attributes:
        plan: Which topic feeds what.
        occlusion: Pass it to the world model (``WorldModel(config,
            occlusion=source.occlusion)``): the occlusion test through the
            config's map, or else the recording's latest one.
        counts: What was read, made and dropped (``frames``, ``no_transform``, ...).
        grid: The latest map (an OccupancyGrid) or None.
        sensors: What each sensor gives and which detectors it feeds (for the
            :class:`~.detect_stage.DetectorStage`).
    """

    def __init__(
        self,
        recording: Recording,
        config: Config,
    ) -> None:
        self.recording = recording
        self.config = config
        self.plan = plan_topics(config, recording.topics())
        if not (self.plan.active or self.plan.co2 or self.plan.audio):
            images = [t.name for t in recording.topics() if t.msgtype in IMAGE_TYPES]
            raise RecordingError(
                f"{recording.path}: none of the configured camera topics is in the recording; "
                f"its image topics: {', '.join(images) or '(none)'}; name them in the config's "
                "sensors.cameras (victimfusion replay --list shows what each topic feeds)"
            )
        self.counts: Counter[str] = Counter()
        self._reported: Counter[str] = Counter()
        s = config.sensors
        self.tf = TransformBuffer(cache_seconds=s.tf_cache_s)
        self.occlusion = MapOcclusion()
        self.grid: OccupancyGrid | None = None
        self._caster: Any = caster_for(config, None)  # the config's map wins over the recording's
        self.occlusion.test = occlusion_of(config, self._caster)
        self.streams: dict[str, CameraStream] = {}
        self.sensors: dict[str, Sensor] = {}
        for name, cam in self.plan.active.items():
            fixed = None
            if cam.config.camera_file is not None:
                try:
                    fixed = PinholeCamera.from_yaml(cam.config.camera_file)
                except GeometryError as exc:
                    raise RecordingError(f"sensors.cameras.{name}.camera_file: {exc}") from None
            self.streams[name] = CameraStream(
                name=name,
                kinds=tuple(cam.images),
                tf=self.tf,
                map_frame=s.map_frame,
                slop_s=cam.config.slop_s,
                tf_wait_s=s.tf_wait_s,
                frame=cam.config.frame,
                optical=cam.config.optical,
                camera=fixed,
                raycaster=lambda: self._caster,
            )
            self.sensors[name] = Sensor(tuple(cam.images), cam.config.detectors)
        self.life: dict[str, SampleStream] = {}
        for kind, plan, section in (("co2", self.plan.co2, s.co2), ("audio", self.plan.audio,
                                                                     s.audio)):
            for name in plan:
                cfg: Any = section[name]
                self.life[name] = SampleStream(
                    name=name, kind=kind, tf=self.tf, map_frame=s.map_frame,
                    tf_wait_s=s.tf_wait_s, frame=cfg.frame,
                    sample_rate_hz=getattr(cfg, "sample_rate_hz", None),
                    mic_positions=getattr(cfg, "mic_positions", None),
                    raycaster=lambda: self._caster,
                )
                self.sensors[name] = Sensor((kind,), cfg.detectors, where=f"sensors.{kind}.{name}")
        self._routes: dict[str, tuple[str, str, str]] = {}
        for cam in self.plan.active.values():
            for kind, topic in cam.images.items():
                self._routes[topic] = ("image", cam.name, kind)
            if cam.camera_info:
                self._routes[cam.camera_info] = ("camera_info", cam.name, "")
        for topic in self.plan.tf:
            self._routes[topic] = ("tf", "", "")
        for topic in self.plan.tf_static:
            self._routes[topic] = ("tf_static", "", "")
        for topic in self.plan.maps:
            self._routes[topic] = ("map", "", "")
        for name, topic in self.plan.co2.items():
            self._routes[topic] = ("co2", name, "")
        for name, topic in self.plan.audio.items():
            self._routes[topic] = ("audio", name, "")
        self.decode_seconds = 0.0
        self.stamp: float | None = None

    # ------------------------------------------------------------------ helpers
    def _where(self, stamp: float, topic: str) -> str:
        return f"{self.recording.name}@{stamp:.3f}s {topic}"

    def _problem(self, key: str, where: str, message: str) -> Input | None:
        """An error input for the first few problems of each ``key``; all are counted."""
        self.counts[key.split(":", 1)[0]] += 1
        self._reported[key] += 1
        n = self._reported[key]
        if n > REPORT_FIRST:
            return None
        if n == REPORT_FIRST:
            message += " (further ones like this are counted, not reported)"
        return Input(where, error=message)

    def _set_map(self, grid: OccupancyGrid) -> None:
        self.grid = grid
        if self.config.map.file is not None:
            return
        self._caster = caster_for(self.config, grid)
        self.occlusion.test = occlusion_of(self.config, self._caster)

    # ------------------------------------------------------------------ reading
    def __iter__(self) -> Iterator[Input]:
        total = self.recording.duration
        tf_pending: list[tuple[float, str, str, Any]] = []
        # "now" is the stream time: the newest image or tf stamp seen so far, so that
        # stamps in another time base than the log's (sim time, a recorder with
        # another clock) wait and drop as they should.
        now: float | None = None
        start: float | None = None
        for topic, msgtype, log_ns, msg in self.recording.messages(set(self._routes)):
            route, cam, kind = self._routes[topic]
            self.counts["messages"] += 1
            logged = self._where(log_ns * 1e-9, topic)
            if isinstance(msg, RecordingError):
                item = self._problem(f"bad_message:{topic}", logged, str(msg))
                if item is not None:
                    yield item
                continue
            t0 = time.perf_counter()
            where = logged
            try:
                stamp = stamp_seconds(msg.header, log_ns) if hasattr(msg, "header") else None
                if stamp is not None:
                    where = self._where(stamp, topic)
                if route == "image":
                    if msgtype.endswith("CompressedImage"):
                        array = decode_compressed(msg, kind, where)
                    else:
                        array = decode_image(msg, kind, where)
                    self.streams[cam].add(
                        Image(kind, stamp, array, msg.header.frame_id.lstrip("/"), where)
                    )
                elif route == "camera_info":
                    self.streams[cam].set_camera_info(camera_from_info(msg, where))
                elif route in ("tf", "tf_static"):
                    for t_stamp, parent, child, transform in transforms_from_tf(msg, where, log_ns):
                        if route == "tf":
                            now = t_stamp if now is None else max(now, t_stamp)
                        try:
                            if route == "tf_static":
                                self.tf.set_static(parent, child, transform)
                            else:
                                self.tf.set_transform(parent, child, transform, t_stamp)
                        except GeometryError as exc:
                            raise RecordingError(f"{where}: {exc}") from None
                        tf_pending.append((t_stamp, parent, child, transform))
                elif route == "map":
                    grid = grid_from_message(msg, where)
                    if grid.frame != self.config.sensors.map_frame:
                        raise RecordingError(
                            f"{where}: the grid is in frame {grid.frame!r}, not in "
                            f"{self.config.sensors.map_frame!r} (sensors.map_frame)"
                        )
                    self._set_map(grid)
                    self.counts["maps"] += 1
                    yield Input(where, events=(MapUpdate(grid),))
                elif route in ("co2", "audio"):  # no header: the log time, the config's frame
                    if stamp is None:
                        stamp = log_ns * 1e-9
                    header = getattr(msg, "header", None)
                    frame = header.frame_id.lstrip("/") if header is not None else ""
                    cfg = (self.config.sensors.co2 if route == "co2"
                           else self.config.sensors.audio)[cam]
                    value = (co2_ppm(msg, msgtype, cfg, where) if route == "co2"
                             else audio_block(msg, cfg, where))
                    self.life[cam].add(stamp, value, frame, where)
                    self.counts[f"{route}_readings"] += 1
            except VictimFusionError as exc:
                self.decode_seconds += time.perf_counter() - t0
                text = str(exc).removeprefix(f"{where}: ")
                reason = "bad_encoding" if text.startswith("encoding ") else "bad_message"
                item = self._problem(f"{reason}:{topic}", where, text)
                if item is not None:
                    yield item
                continue
            self.decode_seconds += time.perf_counter() - t0
            if route in ("image", "co2", "audio"):
                now = stamp if now is None else max(now, stamp)
                start = stamp if start is None else min(start, stamp)
            if now is None:
                continue
            self.stamp = now
            first = now if start is None else start  # a stamp of 0 is a stamp
            for stream in self.streams.values():
                yield from self._frames(stream.poll(now), tf_pending, first, total)
            for life in self.life.values():
                yield from self._frames(life.poll(now), tf_pending, first, total)
            if len(tf_pending) >= 100:  # no frame for a while: the sinks get the tf anyway
                yield Input(logged, events=(Transforms(tf_pending),))
                tf_pending.clear()
        last, first = (self.stamp or 0.0), (0.0 if start is None else start)
        for stream in self.streams.values():
            yield from self._frames(stream.poll(last, final=True), tf_pending, first, total)
        for life in self.life.values():
            yield from self._frames(life.poll(last, final=True), tf_pending, first, total)
        if tf_pending:
            yield Input(f"{self.recording.name}@end", events=(Transforms(tf_pending),))
        for stream in self.streams.values():
            for kind, n in stream.sync.unpaired.items():
                self.counts[f"unpaired_{kind}"] += n

    def _frames(self, ready: list, tf_pending: list, start: float, total: float
                ) -> Iterator[Input]:
        for made in ready:
            if isinstance(made, Dropped):
                item = self._problem(f"{made.reason}:{made.where.split(' ', 1)[-1]}",
                                     made.where, made.message)
                if item is not None:
                    yield item
                continue
            frame = made.frame
            events: list[Any] = [frame, Progress(max(frame.stamp - start, 0.0), total, "s")]
            if tf_pending:
                events.append(Transforms(tf_pending))
                tf_pending.clear()
            yield Input(made.where, events=tuple(events), stamp=float(frame.stamp))
