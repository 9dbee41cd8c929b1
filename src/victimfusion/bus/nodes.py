"""The nodes of the graph (thesis 1.2, 5.3-5.5): sensors, detectors, the world model.

Each node has named inputs and outputs (topics.py) and knows nothing of
where the other nodes run: on a :class:`~.transport.LocalBus` the whole
graph is one process (``victimfusion live``), on a :class:`~.transport.
ZenohBus` each node is its own process (``victimfusion node NAME``).

* :class:`SensorNode` plays a recording (``runtime.recording``): it makes
  the same frames as ``victimfusion replay`` (pairing, tf) and publishes each
  frame's images, camera info and pose, numbered in the order they were made.
* :class:`DetectorNode` runs :class:`~victimfusion.runtime.detect_stage.
  DetectorStage` on the frames of its cameras (5.3, 5.4: a detector node per
  sensor head) and publishes the FeatureBatches and a "frame done" line.
  Images wait in a bounded queue that keeps the newest; a dropped frame is
  counted and announced, so nobody waits for it.
* :class:`WorldNode` is the world model (5.5): a :class:`victimfusion.runtime.
  pipeline.Pipeline` with a source that reads the bus. It takes the frames' batches in the
  sensor's frame order (so the objects equal those of the in-process replay),
  skips the frames of a detector node that went stale, and answers
  verification requests with the new id or the named error.
"""

from __future__ import annotations

import itertools
import json
import threading
import time
import uuid
from collections import deque
from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass, field
from typing import Any

from ..config import Config
from ..detectors.frame import Frame
from ..errors import MessageError, VictimFusionError
from ..geometry.camera import PinholeCamera
from ..runtime.detect_stage import DetectorStage, Sensor
from ..runtime.events import SAMPLE_TYPES, MapUpdate, Transforms
from ..runtime.loop import Input, RunStats, Sink
from ..runtime.maps import MapOcclusion, caster_for, occlusion_for
from ..runtime.merge import decision_reply
from ..world import Update, WorldModel
from . import codec, inbound, topics
from .status import NodeStatus, StatusBoard
from .transport import Bus, Request

__all__ = [
    "DetectorNode", "SensorNode", "SimulatorNode", "WorldNode", "caster_for", "occlusion_for",
]

KINDS = ("color", "depth", "thermal")
# The world node sleeps until a message arrives; without one it wakes for its periodic
# duties after at most IDLE_WAKE_S (nothing waiting: the stop flag, the stale list) or
# BUSY_WAKE_S (frames waiting for their features: a detector node may go stale).
IDLE_WAKE_S = 0.5
BUSY_WAKE_S = 0.25


# ----------------------------------------------------------------------------- sensors


@dataclass(frozen=True)
class _FrameGroup:
    """The simulator's batches of one frame (one stamp and sensor)."""

    batches: tuple[dict[str, Any], ...]


class SensorNode:
    """Plays a recording onto the bus: images, camera info, tf, the map (latched).

    Args:
        bus: Where to publish.
        config: The config (``sensors``, ``map``, ``bus.robot``).
        recording: A ROS 1/2 bag or MCAP file.
        rate: Play at this multiple of the recording's speed; None: as fast as possible.
        name: The node's name.
    """

    kind = "sensor"

    def __init__(self, bus: Bus, config: Config, recording: Any, rate: float | None = 1.0,
                 name: str = "sensors") -> None:
        self.bus, self.config, self.recording, self.rate = bus, config, recording, rate
        self.robot = config.bus.robot
        self.name = name
        self.status = NodeStatus(bus, name, self.kind)
        self.run_id = uuid.uuid4().hex[:12]
        self.fseq = 0
        self.map_seq = 0
        self._map: tuple[bytes, bytes] | None = None
        bus.serve(topics.WORLD_MAP, self._serve_map)

    def _serve_map(self, request: Request) -> None:
        if self._map is not None:
            payload, attachment = self._map  # the attachment, length first, then the grid
            request.reply(len(attachment).to_bytes(4, "big") + attachment + payload)
        request.finish()

    def publish_frame(self, frame: Frame) -> None:
        """Publish one frame: its tf, images, then its camera info (which closes it)."""
        cam = frame.sensor
        kinds = [k for k in KINDS if getattr(frame, k) is not None]
        c = frame.camera
        meta = {
            "run": self.run_id, "fseq": self.fseq, "stamp": float(frame.stamp), "sensor": cam,
            "kinds": kinds, "pose": codec.transform_values(frame.pose), "map_seq": self.map_seq,
            "camera": {"fx": c.fx, "fy": c.fy, "cx": c.cx, "cy": c.cy, "width": c.width,
                       "height": c.height, "name": c.name},
        }
        small = json.dumps({"run": self.run_id, "fseq": self.fseq}).encode()
        stamp = float(frame.stamp)
        self.bus.publish(topics.tf(self.robot),
                         codec.encode_tf(stamp, self.config.sensors.map_frame, cam, frame.pose))
        for kind in kinds:
            self.bus.publish(topics.image(self.robot, cam, kind),
                             codec.encode_image(kind, getattr(frame, kind), stamp, cam), small,
                             droppable=self.config.bus.drop_images_when_congested)
        self.bus.publish(topics.camera_info(self.robot, cam),
                         codec.encode_camera_info(c, stamp, cam), json.dumps(meta).encode())
        self.fseq += 1
        self.status.counts["frames_out"] += 1

    def _publish(self, item: Input, stamp: float) -> None:
        """One input of the recording: its frame and its map onto the bus."""
        frame = item.event(Frame)
        sample = item.event(SAMPLE_TYPES)
        if frame is not None:
            self.publish_frame(frame)
        elif sample is not None:  # a CO2 reading or an audio block (7.1)
            self.status.error(f"{item.where}: sensor {sample.sensor!r}: the bus carries camera "
                              "frames only; CO2 and audio samples are detected by replay in "
                              "one process")
        new_map = item.event(MapUpdate)
        if new_map is not None:
            self.publish_map(new_map.grid, stamp)
        if item.error is not None:
            self.status.error(f"{item.where}: {item.error}")

    def publish_map(self, grid: Any, stamp: float) -> None:
        """Publish a new map on ``world/map`` (latched: a late node asks for it)."""
        self.map_seq += 1
        payload, attachment = codec.encode_grid(grid, stamp, self.map_seq, self.robot)
        self._map = (payload, attachment)
        self.bus.publish(topics.WORLD_MAP, payload, attachment)

    def run(self, stop: threading.Event, wait_for: Sequence[str] = (),
            wait_s: float = 60.0) -> None:
        """Play the recording until its end or ``stop``; then announce the end.

        Args:
            stop: Set to stop early.
            wait_for: Node names to hear (their status) before the first frame.
            wait_s: How long to wait for them.

        Raises:
            RecordingError: the recording cannot be read.
            ConfigError: a node of ``wait_for`` was not heard within ``wait_s``.
        """
        from ..errors import ConfigError
        from ..runtime.pacing import paced
        from ..runtime.recording import Recording, RecordingSource

        self.status.start()
        try:
            if wait_for:
                board = StatusBoard(self.bus, self.config.bus.stale_after_s)
                deadline = time.monotonic() + wait_s
                while not all(board.live(n) for n in wait_for):
                    if stop.is_set():
                        return
                    if time.monotonic() > deadline:
                        missing = [n for n in wait_for if not board.live(n)]
                        raise ConfigError(f"bus: nodes {missing} not heard within {wait_s} s")
                    time.sleep(0.05)
            with Recording(self.recording) as rec:
                source = RecordingSource(rec, self.config)
                items = source if self.rate is None else paced(source, self.rate)
                for item in items:  # the recording's frames, not detected: published
                    self._publish(item, source.stamp or 0.0)
                    if stop.is_set():
                        break
            self.bus.publish(topics.end(self.robot), json.dumps(
                {"run": self.run_id, "frames": self.fseq}).encode())
        finally:
            self.status.stop()


class SimulatorNode:
    """The simulator (thesis 5.6) as the sensors and detectors of a robot: its FeatureBatch
    stream, grouped into frames by stamp and sensor, and its map on ``world/map``.

    Args:
        bus: Where to publish.
        config: The config (its ``bus.robot``).
        scenario: A built-in scenario name or a scenario file.
        rate: Play at this multiple of stream time; None: as fast as possible.
        seed: The simulator's seed (None: the scenario's).
        name: The node's name.

    Raises:
        ScenarioError: an unknown or invalid scenario.
    """

    kind = "detector"  # it stands in for the detector nodes of its robot

    def __init__(self, bus: Bus, config: Config, scenario: str, rate: float | None = 1.0,
                 seed: int | None = None, name: str = "simulator") -> None:
        from ..sim.scenario import load_scenario

        self.bus, self.config, self.rate, self.seed = bus, config, rate, seed
        self.scenario = load_scenario(scenario)
        self.robot = config.bus.robot
        self.name = name
        self.status = NodeStatus(bus, name, self.kind)
        self.status.extra.update(cameras=None, robot=self.robot)
        self.run_id = uuid.uuid4().hex[:12]
        self._sensors = SensorNode.__new__(SensorNode)  # only its latched map
        self._sensors.bus, self._sensors.robot, self._sensors.map_seq = bus, self.robot, 0
        self._sensors._map = None
        bus.serve(topics.WORLD_MAP, self._sensors._serve_map)

    def _frames(self, messages: list[dict[str, Any]]) -> Iterator[list[dict[str, Any]]]:
        group: list[dict[str, Any]] = []
        for m in messages:
            key = (m["stamp"], m.get("sensor", {}).get("frame"))
            if group and key != (group[0]["stamp"], group[0].get("sensor", {}).get("frame")):
                yield group
                group = []
            group.append(m)
        if group:
            yield group

    def run(self, stop: threading.Event, wait_for: Sequence[str] = ()) -> None:
        """Simulate, then publish the stream (paced) until its end or ``stop``."""
        from ..runtime.pacing import paced
        from ..sim.simulator import simulate

        self.status.start()
        try:
            board = StatusBoard(self.bus, self.config.bus.stale_after_s)
            while wait_for and not all(board.live(n) for n in wait_for):
                if stop.wait(0.05):
                    return
            sim = simulate(self.scenario, seed=self.seed, config=self.config)
            SensorNode.publish_map(self._sensors, sim.grid, 0.0)
            frames = [Input(f"{self.scenario.name}@{g[0]['stamp']:.3f}s",
                            events=(_FrameGroup(tuple(g)),), stamp=float(g[0]["stamp"]))
                      for g in self._frames(sim.messages)]
            items = frames if self.rate is None else paced(frames, self.rate)
            for fseq, item in enumerate(items):
                group = item.event(_FrameGroup).batches
                meta = {"run": self.run_id, "fseq": fseq, "stamp": group[0]["stamp"],
                        "sensor": group[0].get("sensor", {}).get("frame", "sim"),
                        "map_seq": 1}
                for index, batch in enumerate(group):
                    att = {"run": self.run_id, "fseq": fseq, "index": index,
                           "count": len(group), "node": self.name, "meta": meta}
                    self.bus.publish(topics.features(self.robot, batch["feature_type"]),
                                     json.dumps(batch).encode(), json.dumps(att).encode())
                self.bus.publish(topics.detections(self.robot, meta["sensor"]), json.dumps(
                    {**meta, "batches": len(group), "node": self.name}).encode())
                self.status.counts["frames_out"] += 1
                if stop.is_set():
                    break
            self.bus.publish(topics.end(self.robot), json.dumps(
                {"run": self.run_id, "frames": self.status.counts["frames_out"]}).encode())
        finally:
            self.status.stop()


# ----------------------------------------------------------------------------- detectors


@dataclass
class _Assembly:
    meta: dict[str, Any] | None = None
    images: dict[str, bytes] = field(default_factory=dict)


class DetectorNode:
    """The detectors of one or more cameras (5.3, 5.4), fed from the bus.

    Args:
        bus: Where to listen and publish.
        config: The config (``detectors``, ``sensors.cameras.*.detectors``, ``bus``).
        cameras: Only these cameras; None: every camera heard.
        name: The node's name (its status topic, its ``detector start|stop`` key).
    """

    kind = "detector"

    def __init__(self, bus: Bus, config: Config, cameras: Sequence[str] | None = None,
                 name: str = "detectors") -> None:
        self.bus, self.config, self.name = bus, config, name
        self.robot = config.bus.robot
        self.cameras = list(cameras) if cameras is not None else None
        self.status = NodeStatus(bus, name, self.kind)
        self.status.extra["cameras"] = self.cameras
        self.status.extra["robot"] = self.robot
        self.status.extra["disabled"] = []
        self.queue: deque[tuple[dict[str, Any], dict[str, bytes]]] = deque()
        self.limit = config.bus.image_queue
        self._assembly: dict[tuple[str, str, int], _Assembly] = {}
        self._cond = threading.Condition()
        self._maps: dict[int, Any] = {}
        self.stage = DetectorStage.from_config(config, {})
        self.disabled = self.stage.disabled
        self.high_water = 0
        bus.subscribe(f"{self.robot}/sensors/*/*", self._on_sensor)
        bus.subscribe(topics.WORLD_MAP, self._on_map)
        bus.serve(f"nodes/{name}/detectors", self._on_control)

    # -- inputs (bus threads)
    def _on_map(self, key: str, payload: bytes, attachment: bytes | None) -> None:
        try:
            if json.loads(attachment or b"{}").get("robot", self.robot) != self.robot:
                return  # another robot's map
            seq, grid = codec.decode_grid(payload, attachment)
        except (MessageError, ValueError, AttributeError) as exc:
            self.status.error(str(exc))
            return
        with self._cond:
            self._maps[seq] = caster_for(self.config, grid)
            self._cond.notify_all()

    def _on_sensor(self, key: str, payload: bytes, attachment: bytes | None) -> None:
        parts = key.split("/")
        if len(parts) != 4 or attachment is None:
            return
        cam, kind = parts[2], parts[3]
        if self.cameras is not None and cam not in self.cameras:
            return
        try:
            head = inbound.json_object(key, attachment, "attachment")
            if kind == "camera_info":
                head = inbound.frame_meta(key, head, images=True)
            slot_key = (cam, *inbound.frame_number(key, head))
        except inbound.InboundError as exc:
            self.status.dropped["malformed"] += 1
            self.status.error(f"dropped: {exc}")
            return
        with self._cond:
            slot = self._assembly.setdefault(slot_key, _Assembly())
            if kind == "camera_info":
                slot.meta = head
            elif kind in KINDS:
                slot.images[kind] = payload
            if slot.meta is not None and set(slot.meta["kinds"]) <= set(slot.images):
                del self._assembly[slot_key]
                for older in [k for k in self._assembly if k[:2] == slot_key[:2]
                              and k[2] < slot_key[2]]:
                    # an image of it was lost on the way: a newer frame is here
                    lost = self._assembly.pop(older)
                    self.status.dropped["incomplete_frames"] += 1
                    if lost.meta is not None:
                        self._done(lost.meta, 0, dropped=True)
                self.status.counts["frames_in"] += 1
                self.queue.append((slot.meta, slot.images))
                while len(self.queue) > self.limit:  # images: keep the newest
                    meta, _ = self.queue.popleft()
                    self.status.dropped["images"] += 1
                    self._done(meta, 0, dropped=True)
                self.high_water = max(self.high_water, len(self.queue))
                self.status.extra["queue_max"] = self.high_water
                self._cond.notify_all()
            while len(self._assembly) > 4 * self.limit:  # parts of frames that never closed
                self._assembly.pop(next(iter(self._assembly)))
                self.status.dropped["incomplete_frames"] += 1

    def _on_control(self, request: Request) -> None:
        try:
            order = json.loads(request.payload)
            detector, enabled = str(order["detector"]), bool(order["enabled"])
        except (ValueError, KeyError, TypeError):
            request.finish()
            return
        if detector in self.stage.names():
            with self._cond:
                (self.disabled.discard if enabled else self.disabled.add)(detector)
                self.status.extra["disabled"] = sorted(self.disabled)
            request.reply(json.dumps({"node": self.name, "detector": detector,
                                      "enabled": enabled}).encode())
        request.finish()

    # -- outputs
    def _done(self, meta: dict[str, Any], n: int, dropped: bool = False) -> None:
        line = {"run": meta["run"], "fseq": meta["fseq"], "stamp": meta["stamp"],
                "sensor": meta["sensor"], "batches": n, "node": self.name, "dropped": dropped}
        self.bus.publish(topics.detections(self.robot, meta["sensor"]),
                         json.dumps(line).encode())

    def _stage(self, cam: str, kinds: Sequence[str]) -> DetectorStage:
        """The detector stage, with the detectors of ``cam`` built on its first frame."""
        if cam not in self.stage.detectors:
            camcfg = self.config.sensors.active_cameras.get(cam)
            names = camcfg.detectors if camcfg is not None else None
            self.stage.add_sensor(cam, Sensor(tuple(kinds), names))
        return self.stage

    def _frame(self, meta: dict[str, Any], images: dict[str, bytes]) -> Frame:
        where = f"{self.robot}/{meta['sensor']}@{meta['stamp']:.3f}s"
        arrays = {k: codec.decode_image_msg(images[k], k, where) for k in meta["kinds"]}
        seq = int(meta["map_seq"])
        caster = self._maps.get(seq) if seq else caster_for(self.config, None)
        return Frame(float(meta["stamp"]), PinholeCamera(**meta["camera"]),
                     codec.exact_transform(meta["pose"]), sensor=meta["sensor"],
                     raycaster=caster, **arrays)

    def process(self, meta: dict[str, Any], images: dict[str, bytes]) -> None:
        """Run the camera's detectors on one frame; publish its batches and its done line."""
        where = f"{self.robot}/{meta['sensor']}@{meta['stamp']:.3f}s"
        try:
            frame = self._frame(meta, images)
            inputs = self._stage(meta["sensor"], meta["kinds"]).process(where, frame)
        except VictimFusionError as exc:
            self.status.error(f"{where}: {exc}")
            self._done(meta, 0)
            return
        batches = [i.message for i in inputs if i.message is not None]
        for item in inputs:
            if item.error is not None:
                self.status.error(f"{item.where}: {item.error}")
        for index, batch in enumerate(batches):
            att = json.dumps({"run": meta["run"], "fseq": meta["fseq"], "index": index,
                              "count": len(batches), "node": self.name}).encode()
            self.bus.publish(topics.features(self.robot, batch.feature_type),
                             batch.model_dump_json().encode(), att)
        self.status.counts["frames_out"] += 1
        self.status.counts["batches_out"] += len(batches)
        self._done(meta, len(batches))

    def run(self, stop: threading.Event) -> None:
        """Take frames from the queue until ``stop``."""
        self.status.start()
        self._ask_for_map()
        try:
            while not stop.is_set():
                with self._cond:
                    if not self.queue:
                        self._cond.wait(0.1)
                        continue
                    meta, images = self.queue[0]
                    seq = int(meta["map_seq"])
                    if seq and seq not in self._maps and self.config.map.file is None:
                        self._cond.wait(0.1)  # the frame's map is on its way
                        if seq not in self._maps:
                            self._ask_for_map()
                            continue
                    self.queue.popleft()
                self.process(meta, images)
        finally:
            self.status.stop()

    def _ask_for_map(self) -> None:
        for answer in self.bus.request(topics.WORLD_MAP, timeout_s=1.0):
            n = int.from_bytes(answer[:4], "big")
            self._on_map(topics.WORLD_MAP, answer[4 + n:], answer[4:4 + n])


# ----------------------------------------------------------------------------- world


@dataclass
class _Slot:
    meta: dict[str, Any] | None = None
    batches: dict[int, tuple[bytes, dict[str, Any]]] = field(default_factory=dict)
    expected: int | None = None
    node: str | None = None
    since: float = field(default_factory=time.monotonic)


class _Inbox:
    """A bounded queue of what arrived; when full, the new item is dropped and counted."""

    def __init__(self, limit: int, status: NodeStatus) -> None:
        self.items: deque[tuple[str, Any]] = deque()
        self.limit = limit
        self.status = status
        self.cond = threading.Condition()
        self.high_water = 0
        self.dropped_unreported = 0

    def put(self, kind: str, value: Any) -> None:
        with self.cond:
            if len(self.items) >= self.limit and kind not in ("end", "input"):
                self.status.dropped[kind] += 1
                self.dropped_unreported += 1
                if kind == "verification":
                    req: Request = value[1]
                    req.reply(json.dumps({"ok": False, "error": "world model queue full; "
                                          "verification dropped, send it again"}).encode())
                    req.finish()
                return
            self.items.append((kind, value))
            self.high_water = max(self.high_water, len(self.items))
            self.status.extra["queue_max"] = self.high_water
            self.cond.notify()

    def get(self, timeout: float) -> tuple[str, Any] | None:
        with self.cond:
            if not self.items and timeout > 0:
                self.cond.wait(timeout)
            return self.items.popleft() if self.items else None


@dataclass
class _Stream:
    """One robot's frames as they arrive, until released in the sensor's frame order."""

    slots: dict[int, _Slot] = field(default_factory=dict)
    run_id: str | None = None
    next: int = 0
    end_frames: int | None = None
    gap_since: float | None = None

    def slot(self, head: dict[str, Any]) -> _Slot | None:
        run = str(head.get("run"))
        if self.run_id != run:  # a new sensor run: start from its first frame
            self.run_id, self.next, self.end_frames = run, 0, None
            self.slots.clear()
        fseq = int(head["fseq"])
        if fseq < self.next:
            return None
        return self.slots.setdefault(fseq, _Slot())

    def finished(self) -> bool:
        return self.end_frames is not None and self.next >= self.end_frames


class _BusSource:
    """The world model's input: the bus, each robot's batches put back in frame order."""

    def __init__(self, node: WorldNode) -> None:
        self.node = node
        self.streams: dict[str, _Stream] = {r: _Stream() for r in node.robots}
        self.maps: dict[tuple[str, int], Any] = {}
        self.map_key: tuple[str, int] | None = None
        self.replies: dict[int, Request] = {}
        self.stale_said: set[tuple[str, str]] = set()
        self._said_stale = 0.0

    def _serving(self, robot: str, cam: str) -> bool | None:
        """True: a live detector node takes ``cam``; False: only stale ones; None: none heard."""
        board = self.node.board
        seen = False
        for line in board.snapshot().values():
            if line.get("kind") != "detector" or line.get("robot", robot) != robot:
                continue
            cams = line.get("cameras")
            if cams is not None and cam not in cams:
                continue
            seen = True
            if not line["stale"]:
                return True
        return False if seen else None

    def _take(self, kind: str, robot: str, value: Any) -> Iterator[Input]:
        status = self.node.status
        stream = self.streams.get(robot)
        if kind == "frame" and stream is not None:
            slot = stream.slot(value)
            if slot is not None:
                slot.meta = value
        elif kind == "batch" and stream is not None:
            payload, att = value
            status.counts["batches_in"] += 1
            slot = stream.slot(att)
            if slot is not None:
                slot.batches[int(att["index"])] = (payload, att)
                if slot.meta is None and isinstance(att.get("meta"), dict):
                    slot.meta = att["meta"]  # a source without camera info (the simulator)
        elif kind == "done" and stream is not None:
            slot = stream.slot(value)
            if slot is not None:
                slot.expected, slot.node = int(value["batches"]), value["node"]
                if value.get("dropped"):
                    status.counts["frames_dropped_by_detector"] += 1
        elif kind == "end" and stream is not None:
            if str(value.get("run")) == stream.run_id or stream.run_id is None:
                stream.run_id = str(value.get("run"))
                stream.end_frames = int(value["frames"])
        elif kind == "map":
            seq, grid = value
            self.maps[(robot, seq)] = grid
            yield Input(f"world/map {robot} #{seq}", events=(MapUpdate(grid),))
        elif kind == "tf":
            if self.node.namespaced:  # each robot's tf apart
                value = [(s, f"{robot}/{p}", f"{robot}/{c}", t) for s, p, c, t in value]
            yield Input(f"{robot}/tf", events=(Transforms(value),))
        elif kind == "input":  # the operator console's (WorldNode.submit)
            yield value
        elif kind == "verification":
            req: Request = value
            message: dict[str, Any] | None = None
            error = None
            try:
                message = inbound.json_object(req.key, req.payload, "verification")
            except inbound.InboundError as exc:
                error = str(exc)
            now = self.node.world.stamp
            if message is not None and now is not None:
                # the stream's time, never the peer's: a stamp ahead would move the world's
                # clock past the stream (fusion frozen until it caught up), as the console
                message = {**message, "stamp": now}
            item = Input("world/verification", message=message, error=error)
            self.replies[id(item)] = req
            yield item

    def _release(self, robot: str, slot: _Slot, complete: bool) -> Iterator[Input]:
        status = self.node.status
        key = (robot, int(slot.meta["map_seq"])) if slot.meta else None
        if key and key[1] and key != self.map_key and key in self.maps:
            self.map_key = key
            self.node.occlusion.test = occlusion_for(self.node.config, self.maps[key])
        if not complete:
            status.counts["frames_incomplete"] += 1
        for index in sorted(slot.batches):
            payload, att = slot.batches[index]
            try:
                message = json.loads(payload)
            except (ValueError, RecursionError) as exc:
                yield Input(f"{robot}/features", error=f"not JSON: {str(exc)[:80]}")
                continue
            if self.node.namespaced and isinstance(message, dict):
                # the robot's name in the batch: its detector and sensor frame
                message["detector"] = f"{robot}/{message.get('detector')}"
                sensor = message.get("sensor")
                if isinstance(sensor, dict) and "frame" in sensor:
                    sensor["frame"] = f"{robot}/{sensor['frame']}"
            status.counts["frames_out"] += index == 0
            kind = message.get("feature_type") if isinstance(message, dict) else None
            yield Input(f"{robot}/features/{kind} #{att['fseq']}.{index} from "
                        f"{att.get('node')}", message=message)

    def _ready(self, robot: str, stream: _Stream) -> Iterator[Input]:
        cfg = self.node.config.bus
        now = time.monotonic()
        while True:
            if len(stream.slots) > cfg.feature_queue:  # far behind: let the head go
                stream.next = min(stream.slots)
            slot = stream.slots.get(stream.next)
            if slot is None:
                later = [f for f in stream.slots if f > stream.next]
                if not later:
                    stream.gap_since = None
                    return
                stream.gap_since = stream.gap_since or now
                if now - stream.gap_since < cfg.stale_after_s:
                    return
                # never heard of: jump the gap to the next frame heard, not walk it
                first = min(later)
                self.node.status.counts["frames_missing"] += first - stream.next
                stream.next = first
                continue
            stream.gap_since = None
            complete = (slot.meta is not None and slot.expected is not None
                        and len(slot.batches) >= slot.expected)
            cam = slot.meta["sensor"] if slot.meta else None
            if complete:
                seq = int(slot.meta["map_seq"])
                if (seq and (robot, seq) not in self.maps and self.node.config.map.file is None
                        and now - slot.since < cfg.frame_timeout_s):
                    return  # its map is on its way
            else:
                serving = self._serving(robot, cam) if cam else None
                waited = now - slot.since
                if serving is True and waited < cfg.frame_timeout_s:
                    return
                if serving is None and waited < cfg.stale_after_s:
                    return
                if serving is False and self.node.inbox.items and waited < cfg.stale_after_s:
                    return  # what a node sent before it stopped is still to be taken
                if serving is False and (robot, cam) not in self.stale_said:
                    self.stale_said.add((robot, cam))
                    self.node.report(f"world: the detectors of {robot}/{cam} are stale; "
                                     "their frames are skipped until they are back")
                if serving is False:
                    self.node.status.counts["frames_skipped_stale"] += 1
            if cam is not None and (robot, cam) in self.stale_said and self._serving(robot, cam):
                self.stale_said.discard((robot, cam))
            del stream.slots[stream.next]
            stream.next += 1
            yield from self._release(robot, slot, complete)

    def finished(self) -> bool:
        return all(s.finished() for s in self.streams.values())

    def _wait_s(self, now: float) -> float:
        """How long the loop may sleep when nothing arrives: until the next periodic duty.

        The loop wakes at once on every arriving message (the inbox's condition); the
        timeout is only for what no message announces: a frame whose features are late
        (``frame_timeout_s``), a gap in the frame sequence, a detector node that went
        silent (``stale_after_s``), the stop flag and the status' stale list.
        """
        cfg = self.node.config.bus
        wait = IDLE_WAKE_S
        for stream in self.streams.values():
            if not stream.slots:
                continue
            wait = min(wait, BUSY_WAKE_S)  # a detector node may go stale meanwhile
            head = stream.slots.get(stream.next)
            if head is not None:
                due = head.since + min(cfg.frame_timeout_s, cfg.stale_after_s)
            else:
                due = (stream.gap_since or now) + cfg.stale_after_s
            wait = min(wait, max(due - now, 0.0))
        return wait

    def __iter__(self) -> Iterator[Input]:
        node = self.node
        wait = 0.0
        while not node.stop.is_set():
            got = node.inbox.get(max(wait, 1e-3))  # blocks until a message or a duty
            node.status.counts["wakeups"] += 1
            if node.inbox.dropped_unreported:
                n, node.inbox.dropped_unreported = node.inbox.dropped_unreported, 0
                yield Input("world inbox", error=f"queue full ({node.inbox.limit}): {n} "
                            "messages dropped (counted in nodes/world/status)")
            taken = 0
            while got is not None:  # what arrived first, then judge who is stale
                kind, (robot, value) = got
                yield from self._take(kind, robot, value)
                taken += 1
                got = node.inbox.get(0.0) if taken < 1000 else None
            for robot, stream in self.streams.items():
                yield from self._ready(robot, stream)
            node.status.extra["waiting_frames"] = sum(len(s.slots) for s in
                                                      self.streams.values())
            now = time.monotonic()
            if now - self._said_stale > BUSY_WAKE_S:
                self._said_stale = now
                node.status.extra["stale_nodes"] = sorted(
                    n for n, line in node.board.snapshot().items() if line["stale"])
            if node.until_end and self.finished():
                return
            wait = self._wait_s(now)


class _WorldOutputs(Sink):
    """Publishes tracks and objects after each fusion, keeps them for late subscribers,
    and answers the verification requests."""

    def __init__(self, node: WorldNode) -> None:
        self.node = node
        self.objects = b'{"objects": []}'
        self.tracks = b'{"tracks": []}'

    def start(self, world: WorldModel) -> None:
        self._publish(world)

    def _publish(self, world: WorldModel) -> None:
        from ..output import json_document

        self.objects = json_document(world.objects_document())
        self.tracks = json_document(world.tracks_document())
        prefix = self.node.prefix
        self.node.bus.publish(f"{prefix}/tracks", self.tracks)
        self.node.bus.publish(f"{prefix}/objects", self.objects)

    def update(self, item: Input | None, update: Update) -> None:
        if item is not None:
            self.node.status.counts["handled"] += 1
            req = self.node.source.replies.pop(id(item), None)
            if req is not None:  # the console's answer (runtime.merge.decision_reply)
                req.reply(json.dumps(decision_reply(update)).encode())
                req.finish()
        if update.fused:
            self._publish(self.node.world)

    def skipped(self, item: Input, reason: str) -> None:
        req = self.node.source.replies.pop(id(item), None)
        if req is not None:
            req.reply(json.dumps({"ok": False, "error": reason}).encode())
            req.finish()

    def finish(self, world: WorldModel, stats: RunStats) -> None:
        self._publish(world)
        for req in self.node.source.replies.values():
            req.reply(json.dumps({"ok": False, "error": "world model stopped"}).encode())
            req.finish()
        self.node.source.replies.clear()


class WorldNode:
    """The world model on the bus (5.5): tracking, fusion, classification, verification.

    Args:
        bus: Where to listen and publish.
        config: The config.
        sinks: More sinks of the loop (result files, MCAP, Foxglove).
        until_end: Stop once the sensors' last frame is handled (replays, tests).
        report: Gets one line per skipped input or warning.
        name: The node's name.
        robots: The robots whose features it takes (default: ``bus.robot``); with
            more than one, each batch's detector and sensor frame get the robot's
            name (``a/kinect_face``) and each robot's frames keep their own order.
        prefix: Where it publishes and serves ``tracks``, ``objects`` and
            ``verification``: ``world`` (the team's one world model), or
            ``<robot>/world`` for a robot's own world model under a merge node
            (:class:`~victimfusion.bus.team.TeamNode`).
        token: The decision token a verification request from the bus must carry
            (:mod:`~victimfusion.bus.authority`); None: ``$VICTIMFUSION_TOKEN`` or a
            new one (:attr:`token`; print it).
    """

    kind = "world"

    def __init__(self, bus: Bus, config: Config, sinks: Sequence[Sink] = (),
                 until_end: bool = False, report: Any = None, name: str = "world",
                 robots: Sequence[str] | None = None, prefix: str = "world",
                 token: str | None = None) -> None:
        from .authority import DecisionAuthority, decision_token

        self.bus, self.config, self.name = bus, config, name
        self.prefix = topics.world_prefix(prefix)
        self.robot = config.bus.robot
        self.robots = list(robots) if robots else [self.robot]
        # several robots: their names go into the batches' detector and sensor frame
        self.namespaced = len(self.robots) > 1
        self.until_end = until_end
        self.report = report or (lambda line: None)
        self.stop = threading.Event()
        self.status = NodeStatus(bus, name, self.kind)
        # a message from the bus without the fields its topic carries (bus/inbound.py)
        self.malformed = inbound.MalformedCounter(self.status, self.report)
        self.token, self.token_made = decision_token(token)
        self.authority = DecisionAuthority(self.token, self._refused)
        self.board = StatusBoard(bus, config.bus.stale_after_s)
        self.inbox = _Inbox(config.bus.feature_queue, self.status)
        self.occlusion = MapOcclusion()
        self.occlusion.test = occlusion_for(config, None)
        self.world = WorldModel(config, occlusion=self.occlusion)
        self.source = _BusSource(self)
        # taken before the bus's inputs: a resumed run's journal (the console's --resume)
        self.prelude: Iterable[Input] = ()
        self.outputs = _WorldOutputs(self)
        # last: a verification is journaled (a sink before) before its request is answered
        self.sinks = [*sinks, self.outputs]
        for r in self.robots:
            bus.subscribe(f"{r}/sensors/*/camera_info", self._on_frame)
            bus.subscribe(f"{r}/features/*", self._on_batch)
            bus.subscribe(f"{r}/detections/*", self._on_json("done"))
            bus.subscribe(topics.end(r), self._on_json("end"))
            bus.subscribe(topics.tf(r), self._on_tf)
        bus.subscribe(topics.WORLD_MAP, self._on_map)
        bus.serve(f"{self.prefix}/verification", self._on_verification)
        bus.serve(f"{self.prefix}/objects", self._serve(lambda: self.outputs.objects))
        bus.serve(f"{self.prefix}/tracks", self._serve(lambda: self.outputs.tracks))

    @staticmethod
    def _serve(current: Any) -> Any:
        def answer(request: Request) -> None:
            request.reply(current())
            request.finish()
        return answer

    def _on_verification(self, request: Request) -> None:
        checked = self.authority.check(request)  # without the token: answered and dropped
        if checked is not None:
            self.inbox.put("verification", ("", checked))

    def _refused(self, line: str) -> None:
        self.status.counts["verifications_refused"] += 1
        self.status.error(line)
        self.report(line)

    def _on_json(self, kind: str) -> Any:
        read = inbound.done_line if kind == "done" else inbound.end_line

        def handler(key: str, payload: bytes, attachment: bytes | None) -> None:
            line = inbound.checked(lambda: read(key, payload), self.malformed)
            if line is not None:
                self.inbox.put(kind, (key.split("/", 1)[0], line))
        return handler

    def _on_frame(self, key: str, payload: bytes, attachment: bytes | None) -> None:
        meta = inbound.checked(lambda: inbound.frame_meta(
            key, inbound.json_object(key, attachment, "attachment")), self.malformed)
        if meta is not None:
            self.inbox.put("frame", (key.split("/", 1)[0], meta))

    def _on_batch(self, key: str, payload: bytes, attachment: bytes | None) -> None:
        head = inbound.checked(lambda: inbound.batch_head(key, attachment), self.malformed)
        if head is not None:
            self.inbox.put("batch", (key.split("/", 1)[0], (payload, head)))

    def _on_map(self, key: str, payload: bytes, attachment: bytes | None) -> None:
        try:
            robot = str(json.loads(attachment or b"{}").get("robot", self.robot))
            self.inbox.put("map", (robot, codec.decode_grid(payload, attachment)))
        except (MessageError, ValueError, AttributeError) as exc:
            self.status.error(str(exc))

    def _on_tf(self, key: str, payload: bytes, attachment: bytes | None) -> None:
        from ..runtime.ros_decode import transforms_from_tf

        try:
            msg = codec.typestore().deserialize_cdr(payload, "tf2_msgs/msg/TFMessage")
            self.inbox.put("tf", (key.split("/", 1)[0], transforms_from_tf(msg, key)))
        except Exception as exc:
            self.status.error(f"{key}: not a tf2_msgs/TFMessage: {exc}")

    def submit(self, item: Input) -> None:
        """Give the loop one input from this process (the operator console's verifications).

        It is taken in the order it arrived, like the bus's messages, and never
        dropped when the queue is full; the console's own sinks answer it.
        """
        self.inbox.put("input", ("", item))

    def run(self) -> RunStats:
        """The runtime loop over the bus until :attr:`stop` (or the end, with ``until_end``)."""
        from ..runtime.pipeline import Pipeline

        self.status.start()
        try:
            source = itertools.chain(self.prelude, self.source)
            return Pipeline(source, self.world, sinks=list(self.sinks), report=self._report).run()
        finally:
            self.status.stop()

    def _report(self, line: str) -> None:
        self.status.error(line) if ": skipped:" in line else None
        self.report(line)
