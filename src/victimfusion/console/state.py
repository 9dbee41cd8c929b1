"""What the operator console shows, kept up to date by the loop (a runtime Sink).

:class:`ConsoleState` receives the loop's events in the loop's thread and keeps
a copy of everything the page draws: the map, each sensor's path and pose
(from the batches' sensor poses), the area the fields of view have covered
(a coarse grid), the tracks and objects with their eq. 5.1/5.2 colours, when
each was first and last seen, evidence crops from annotated frames, the
verification results and the source's progress. The web server reads it from
its own thread through :meth:`ConsoleState.snapshot` (under a lock); it never
touches the world model, so reading cannot change the results (DESIGN.md).
"""

from __future__ import annotations

import math
import threading
import time
from collections import deque
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np

from ..config import Config
from ..geometry.fov import points_in_view
from ..geometry.grid import OccupancyGrid
from ..ids import TrackId, id_type
from ..messages import FeatureBatch, ObjectSnapshot, SensorView, SphereFov, TrackSnapshot
from ..report import marker_color
from ..runtime.events import Annotated, MapUpdate, Progress
from ..runtime.loop import Input, RunStats, Sink
from ..world import Update, WorldModel

__all__ = ["COVER_CELL_M", "ConsoleState", "Sightings", "object_priority", "rgb_hex"]

#: Edge of a cell of the covered-area grid, metres.
COVER_CELL_M = 0.25
#: The covered area is updated when a sensor moved this far (metres) or turned this much.
COVER_STEP_M = 0.1
COVER_TURN_DEG = 5.0
#: A path point is kept when the sensor moved at least this far, metres.
PATH_STEP_M = 0.05
#: Tracks are re-read at most this often (seconds, wall clock) between fusion cycles.
TRACKS_REFRESH_S = 0.5
#: Largest side of an evidence crop, pixels.
CROP_MAX_PX = 160
#: Object types that are victims the operator must look at first (a possible victim
#: is a place a team must go to look: an uncertain place is never silence).
VICTIM_TYPES = ("victim", "possible_victim")
#: Radius of a "victim here" verification placed by clicking the map (metres).
HERE_RADIUS_M = 0.3


def rgb_hex(rgb: Sequence[float]) -> str:
    """``#rrggbb`` of an RGB colour in 0..1."""
    return "#" + "".join(f"{round(min(max(c, 0.0), 1.0) * 255):02x}" for c in rgb[:3])


def object_priority(
    obj: Mapping[str, Any], confirm: str = "verified_victim", reject: str = "false_victim"
) -> tuple[int, float, int]:
    """Sort key: what needs the operator first.

    Unverified victims by probability, then other unverified objects by
    probability, then confirmed victims, then rejected ones (``confirm`` and
    ``reject``: the config's ``operator`` verification types).
    """
    kind = obj["type"]
    if kind in VICTIM_TYPES:
        group = 0
    elif kind == confirm:
        group = 2
    elif kind == reject:
        group = 3
    else:
        group = 1
    parsed = TrackId.try_parse(obj["id"])
    return group, -float(obj["probability"]), parsed.number if parsed is not None else 0


class Sightings:
    """When each track (and so each object) was first and last seen, in stream seconds.

    A track is seen when a feature is assigned to it (thesis 4.3, Algorithm 1);
    a verification track when the operator added it.
    """

    def __init__(self) -> None:
        self.first: dict[str, float] = {}
        self.last: dict[str, float] = {}

    def update(self, item: Input | None, update: Update) -> None:
        """Record the tracks an accepted message saw."""
        stamp = update.stamp
        if stamp is None:
            return
        seen: list[str] = []
        if update.batch is not None and item is not None:
            feature_type = _field(item.message, "feature_type")
            if feature_type is not None:
                numbers = set(update.batch.assigned.values()) | set(update.batch.created)
                seen = [f"{feature_type}/{n}" for n in numbers]
        elif update.kind == "verification_add" and update.track_id is not None:
            seen = [update.track_id]
        for track_id in seen:
            self.first.setdefault(track_id, stamp)
            self.last[track_id] = stamp

    def of_object(self, tracks: Sequence[str]) -> tuple[float | None, float | None]:
        """(first seen, last seen) of an object made of ``tracks``."""
        firsts = [self.first[t] for t in tracks if t in self.first]
        lasts = [self.last[t] for t in tracks if t in self.last]
        return (min(firsts) if firsts else None, max(lasts) if lasts else None)


def _field(message: Any, name: str) -> Any:
    if isinstance(message, dict):
        return message.get(name)
    return getattr(message, name, None)


def _yaw(q: Sequence[float]) -> float:
    x, y, z, w = q
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


class ConsoleState(Sink):
    """The console's copy of the mission (see the module docstring).

    Args:
        config: The world model's config (colours of feature and object types).
        grid: The map, if known before the stream starts (a map may also
            arrive as a ``MapUpdate`` event).
        max_log: How many verification results are kept for the page.
    """

    def __init__(self, config: Config, grid: OccupancyGrid | None = None, max_log: int = 50):
        self.config = config
        self.lock = threading.Lock()
        self.on_change: Callable[[], None] | None = None
        self.version = 0
        self.grid: OccupancyGrid | None = None
        self.map_version = 0
        self.map_png: bytes | None = None
        self.map_size: tuple[float, float] = (0.0, 0.0)
        self.paths: dict[str, list[tuple[float, float]]] = {}
        self.poses: dict[str, tuple[float, float, float, float]] = {}  # x, y, z, yaw
        self.covered: set[tuple[int, int]] = set()
        self.coverage: list[tuple[int, int]] = []  # in the order covered (page deltas)
        self.objects: tuple[ObjectSnapshot, ...] = ()
        self.tracks: list[TrackSnapshot] = []
        self.sightings = Sightings()
        self.appeared: dict[str, float] = {}  # object id -> wall time it first appeared
        self.crops: dict[str, tuple[float, bytes]] = {}  # track id -> (pixel area, JPEG)
        self.log: deque[dict[str, Any]] = deque(maxlen=max_log)
        self.stamp: float | None = None
        self.start_stamp: float | None = None  # the stream's first stamp (times on the page)
        # a resumed run going past the inputs it had taken: (done, of them), else None
        self.catching_up: tuple[int, int] | None = None
        self.progress: tuple[float, float | None, str] | None = None
        self.counts = {"messages": 0, "accepted": 0, "skipped": 0}
        self.last_error: str | None = None
        self.running = False
        self.finished = False
        self.source_done: Callable[[], bool] | None = None
        # the bus's status lines (bus.status.StatusBoard.snapshot), when there is a bus
        self.nodes_status: Callable[[], Mapping[str, Mapping[str, Any]]] | None = None
        self._rates: deque[float] = deque(maxlen=200)
        # detector -> [batches, skipped, recent stream stamps] (the per-detector status line)
        self.detectors: dict[str, list[Any]] = {}
        self._annotated: dict[str, tuple[Any, Sequence[Mapping[str, Any]]]] = {}
        self._last_view: dict[str, tuple[float, float, float, Any]] = {}
        self._tracks_read = 0.0
        self._signal_pending = False
        self._world: WorldModel | None = None
        if grid is not None:
            self._set_map(grid)

    # ------------------------------------------------------------------ sink
    def start(self, world: WorldModel) -> None:
        with self.lock:
            self._world = world
            self.running = True
            self.objects = tuple(world.objects())
            self.tracks = world.tracks()
        self._changed()

    def show_world(self, world: WorldModel) -> None:
        """Show a world model's objects and tracks before the loop starts (a resumed run's
        snapshot: the operator sees every decision at once)."""
        with self.lock:
            self.objects = tuple(world.objects())
            self.tracks = world.tracks()
        self._changed()

    def data(self, item: Input) -> None:
        with self.lock:
            new_map = item.event(MapUpdate)
            if new_map is not None and isinstance(new_map.grid, OccupancyGrid):
                self._set_map(new_map.grid)
            progress = item.event(Progress)
            if progress is not None:
                self.progress = progress.as_tuple()  # type: ignore[assignment]
            annotated = item.event(Annotated)
            if annotated is not None:
                features = annotated.features or {}
                for detector, image in annotated.images.items():
                    self._annotated[detector] = (image, features.get(detector) or [])
        self._changed()

    def update(self, item: Input | None, update: Update) -> None:
        now = time.time()
        with self.lock:
            if item is not None:
                self.counts["messages"] += 1
                self.counts["accepted"] += 1
                self._rates.append(time.monotonic())
            self.stamp = update.stamp
            if update.stamp is not None and (self.start_stamp is None
                                             or update.stamp < self.start_stamp):
                self.start_stamp = update.stamp
            self.sightings.update(item, update)
            if item is not None and update.batch is not None:
                self._batch_seen(item, update)
                detector = _field(item.message, "detector")
                if detector is not None and update.stamp is not None:
                    entry = self._detector(str(detector))
                    entry[0] += 1
                    entry[2].append(float(_field(item.message, "stamp") or update.stamp))
            if update.kind in ("verification_add", "verification_delete") and item is not None:
                v = _field(item.message, "verification")
                v = v if isinstance(v, dict) else (v.model_dump() if v is not None else {})
                self.log.append(
                    {
                        "ok": True,
                        "where": item.where,
                        "stamp": update.stamp,
                        "action": v.get("action"),
                        "type": v.get("type"),
                        "object": v.get("object"),
                        "track_id": update.track_id,
                    }
                )
            if update.fused:
                assert update.objects is not None
                self.objects = update.objects
                for o in update.objects:
                    self.appeared.setdefault(o.id, now)
            world = self._world
            if world is not None and (
                update.fused or time.monotonic() - self._tracks_read >= TRACKS_REFRESH_S
            ):
                self.tracks = world.tracks()
                self._tracks_read = time.monotonic()
        self._changed()

    def skipped(self, item: Input, reason: str) -> None:
        with self.lock:
            self.counts["messages"] += 1
            self.counts["skipped"] += 1
            self.last_error = f"{item.where}: {reason}"
            detector = _field(item.message, "detector") if item.message is not None else None
            if isinstance(detector, str):
                self._detector(detector)[1] += 1
            if item.where.startswith("operator#"):
                self.log.append({"ok": False, "where": item.where, "error": reason})
        self._changed()

    def finish(self, world: WorldModel, stats: RunStats) -> None:
        with self.lock:
            self.running = False
            self.finished = True
            self.objects = tuple(world.objects())
            self.tracks = world.tracks()
        self._changed()

    # ------------------------------------------------------------------ helpers
    def _changed(self) -> None:
        with self.lock:
            self.version += 1
            if self._signal_pending or self.on_change is None:
                return
            self._signal_pending = True
            callback = self.on_change
        callback()

    def touch(self) -> None:
        """Something the page shows changed outside the loop (a node's status line)."""
        self._changed()

    def set_catching_up(self, progress: tuple[int, int] | None) -> None:
        """A resumed run is going past the inputs it had taken ((done, of them)), or is done."""
        with self.lock:
            self.catching_up = progress
        self._changed()

    def node_lines(self) -> list[dict[str, Any]]:
        """One status line per node heard on the bus (empty without a bus), by name.

        ``state`` is ``alive``, ``stale`` (silent for longer than ``bus.stale_after_s``)
        or ``stopped``; ``dropped`` sums the dropped messages over topic kinds.
        """
        if self.nodes_status is None:
            return []
        lines = []
        for name, line in sorted(self.nodes_status().items()):
            stopped = line.get("state") == "stopped"
            dropped = line.get("dropped") or {}
            lines.append({
                "name": name,
                "kind": line.get("kind"),
                "state": "stopped" if stopped else ("stale" if line.get("stale") else "alive"),
                "rate_hz": line.get("rate_hz"),
                "frames_in": line.get("frames_in", 0),
                "frames_out": line.get("frames_out", 0),
                "dropped": int(sum(v for v in dropped.values() if isinstance(v, (int, float)))),
                "dropped_by": dict(dropped),
                "errors": (line.get("counts") or {}).get("errors", 0),
                "last_error": line.get("last_error"),
            })
        return lines

    def signal_taken(self) -> None:
        """The server has seen the change signal; the next change signals again."""
        with self.lock:
            self._signal_pending = False

    def _detector(self, name: str) -> list[Any]:
        entry = self.detectors.get(name)
        if entry is None:
            entry = self.detectors[name] = [0, 0, deque(maxlen=30)]
        return entry

    def detector_status(self) -> dict[str, dict[str, Any]]:
        """Per detector: batches taken, inputs skipped, last frame's stamp, rate (stream Hz)."""
        out = {}
        for name, (n, skipped, stamps) in self.detectors.items():
            span = stamps[-1] - stamps[0] if len(stamps) > 1 else 0.0
            out[name] = {
                "batches": n,
                "skipped": skipped,
                "last_stamp": stamps[-1] if stamps else None,
                "rate_hz": (len(stamps) - 1) / span if span > 0 else None,
            }
        return out

    def _set_map(self, grid: OccupancyGrid) -> None:
        from .render import map_image_size, map_png

        self.grid = grid
        self.map_png = map_png(grid)
        self.map_size = map_image_size(grid)
        self.map_version += 1

    def _batch_seen(self, item: Input, update: Update) -> None:
        message = item.message
        batch = message if isinstance(message, FeatureBatch) else None
        sensor = _field(message, "sensor")
        if sensor is None:
            return
        if batch is None and isinstance(sensor, dict):
            sensor = SensorView.model_validate(sensor)
        frame = sensor.frame
        x, y, z = (float(c) for c in sensor.position)
        yaw = _yaw(sensor.orientation)
        self.poses[frame] = (x, y, z, yaw)
        path = self.paths.setdefault(frame, [])
        if not path or math.hypot(x - path[-1][0], y - path[-1][1]) >= PATH_STEP_M:
            path.append((x, y))
        last = self._last_view.get(frame)
        if (
            last is None
            or last[3] != sensor.fov
            or math.hypot(x - last[0], y - last[1]) >= COVER_STEP_M
            or abs(math.remainder(yaw - last[2], math.tau)) >= math.radians(COVER_TURN_DEG)
        ):
            self._last_view[frame] = (x, y, yaw, sensor.fov)
            self._cover(sensor)
        detector = _field(message, "detector")
        if detector in self._annotated:
            image, features = self._annotated.pop(detector)
            feature_type = _field(message, "feature_type")
            assert update.batch is not None
            for index, number in update.batch.assigned.items():
                if index < len(features):
                    self._crop(f"{feature_type}/{number}", image, features[index])

    def _cover(self, sensor: SensorView) -> None:
        """Mark the coarse cells whose centres (at the sensor's height) the sensor could see.

        In its field of view and, with the world model's occlusion test, not
        hidden by the map (the visibility test of 4.3).
        """
        fov = sensor.fov
        if fov is None:
            return
        reach = fov.radius if isinstance(fov, SphereFov) else fov.max_range
        x, y, z = sensor.position
        c = COVER_CELL_M
        i0, i1 = math.floor((x - reach) / c), math.floor((x + reach) / c)
        j0, j1 = math.floor((y - reach) / c), math.floor((y + reach) / c)
        ii, jj = np.meshgrid(np.arange(i0, i1 + 1), np.arange(j0, j1 + 1))
        ii, jj = ii.ravel(), jj.ravel()
        pts = np.column_stack([(ii + 0.5) * c, (jj + 0.5) * c, np.full(ii.size, z)])
        inside = points_in_view(sensor, pts)
        occlusion = self._world.occlusion if self._world is not None else None
        if occlusion is not None and inside.any():  # walls hide what lies behind them
            seen = np.zeros_like(inside)
            seen[inside] = occlusion(sensor, pts[inside])
            inside = seen
        for cell in zip(ii[inside].tolist(), jj[inside].tolist(), strict=True):
            if cell not in self.covered:
                self.covered.add(cell)
                self.coverage.append(cell)

    def _crop(self, track_id: str, image: Any, feature: Mapping[str, Any]) -> None:
        """Keep the largest view of a track's feature as its evidence crop (JPEG)."""
        try:
            u, v = float(feature["u"]), float(feature["v"])
            w = float(feature.get("width_px", 32.0))
            h = float(feature.get("height_px", 32.0))
        except (KeyError, TypeError, ValueError):
            return
        area = w * h
        if track_id in self.crops and self.crops[track_id][0] >= area:
            return
        img = np.asarray(image)
        if img.ndim < 2:
            return
        half = max(w, h) * 0.75 + 8.0
        r0, r1 = max(0, int(v - half)), min(img.shape[0], int(v + half) + 1)
        c0, c1 = max(0, int(u - half)), min(img.shape[1], int(u + half) + 1)
        if r1 <= r0 or c1 <= c0:
            return
        import cv2

        crop = np.ascontiguousarray(img[r0:r1, c0:c1])
        scale = CROP_MAX_PX / max(crop.shape[:2])
        if scale < 1.0:
            crop = cv2.resize(crop, None, fx=scale, fy=scale, interpolation=cv2.INTER_AREA)
        ok, jpeg = cv2.imencode(".jpg", crop, [cv2.IMWRITE_JPEG_QUALITY, 85])
        if ok:
            self.crops[track_id] = (area, jpeg.tobytes())

    # ------------------------------------------------------------------ snapshots
    _SAVED = (
        "paths",
        "poses",
        "covered",
        "coverage",
        "sightings",
        "appeared",
        "crops",
        "log",
        "stamp",
        "progress",
        "counts",
        "last_error",
        "_last_view",
    )

    def operator_message(self, message: dict[str, Any]) -> dict[str, Any]:
        """The Verification of what the operator clicked: a point of the map (x, y) becomes a
        place at the sensors' mean height with the "victim here" radius (HERE_RADIUS_M); an
        object id, a place or a delete stay as they are. Called by the run as it takes the
        message (:class:`~victimfusion.runtime.merge.OperatorInbox`), not by the web server."""
        action = message.get("verification")
        if not isinstance(action, dict) or action.get("action") != "add":
            return message
        pos = action.get("position")
        if not (isinstance(pos, list) and len(pos) == 2):
            return message
        with self.lock:
            heights = [p[2] for p in self.poses.values()]
        z = sum(heights) / len(heights) if heights else 0.0
        placed = {**action, "position": [*pos, z]}
        placed.setdefault("radius", HERE_RADIUS_M)
        return {**message, "verification": placed}

    def save(self) -> dict[str, Any]:
        """What a snapshot keeps of the page's state (the loop's thread; picklable)."""
        with self.lock:
            return {name: getattr(self, name) for name in self._SAVED}

    def load(self, saved: dict[str, Any]) -> None:
        """Take the state of :meth:`save` (before the loop starts)."""
        with self.lock:
            for name in self._SAVED:
                if name in saved:
                    setattr(self, name, saved[name])

    # ------------------------------------------------------------------ reading
    def object_dicts(self) -> list[dict[str, Any]]:
        """The objects as the page and the export show them, most urgent first (lock held)."""
        out = []
        verification_types = {n for n, t in self.config.feature_types.items() if t.verification}
        exclusive = {n for n, t in self.config.feature_types.items()
                     if t.exclusive and not t.verification}
        for o in self.objects:
            cfg = self.config.object_types.get(o.type)
            base = cfg.color if cfg is not None else (0.5, 0.5, 0.5)
            first, last = self.sightings.of_object(o.tracks)
            d = o.to_dict()
            d.update(
                color=rgb_hex(marker_color(base, o.probability)),  # eq. 5.1/5.2
                base_color=rgb_hex(base),
                first_seen=first,
                last_seen=last,
                verifications=[t for t in o.tracks if id_type(t) in verification_types],
                crops=[t for t in o.tracks if t in self.crops],
                appeared=self.appeared.get(o.id),
                # the world model refuses a decision the fusion rules would not put on it
                undecidable=sorted({id_type(t) for t in o.tracks} & exclusive),
            )
            out.append(d)
        operator = self.config.operator
        out.sort(key=lambda o: object_priority(o, operator.confirm, operator.reject))
        return out

    def snapshot(self, path_from: Mapping[str, int] | None = None, cover_from: int = 0) -> dict:
        """Everything the page draws; paths and coverage from the given offsets (deltas)."""
        path_from = path_from or {}
        nodes = self.node_lines()  # the board has its own lock
        with self.lock:
            tracks = []
            for t in self.tracks:
                cfg = self.config.feature_types.get(t.feature_type)
                base = cfg.color if cfg is not None else (0.5, 0.5, 0.5)
                d = t.to_dict()
                d["color"] = rgb_hex(marker_color(base, t.probability))  # eq. 5.1/5.2
                tracks.append(d)
            done = self.source_done() if self.source_done is not None else False
            now = time.monotonic()
            recent = [t for t in self._rates if now - t <= 5.0]
            rate = len(recent) / 5.0 if recent else 0.0
            grid = self.grid
            return {
                "version": self.version,
                "stamp": self.stamp,
                "start_stamp": self.start_stamp,
                "catching_up": None if self.catching_up is None else list(self.catching_up),
                "running": self.running,
                "finished": self.finished,
                "source_done": done,
                "map": None
                if grid is None
                else {
                    "version": self.map_version,
                    "width": grid.width,
                    "height": grid.height,
                    "resolution": grid.resolution,
                    "origin": list(grid.origin[:2]),
                    "yaw": grid.origin[2],  # the map turned about its origin (map_server)
                    "image_size": list(self.map_size),
                },
                "poses": {k: list(v) for k, v in self.poses.items()},
                "paths": {k: p[path_from.get(k, 0) :] for k, p in self.paths.items()},
                "path_lengths": {k: len(p) for k, p in self.paths.items()},
                "cover_cell": COVER_CELL_M,
                "coverage": self.coverage[cover_from:],
                "coverage_length": len(self.coverage),
                "objects": self.object_dicts(),
                "operator": {"confirm": self.config.operator.confirm,
                             "reject": self.config.operator.reject},
                "tracks": tracks,
                "log": list(self.log),
                "status": {
                    **self.counts,
                    "rate": rate,
                    "progress": None if self.progress is None else list(self.progress),
                    "last_error": self.last_error,
                    "detectors": self.detector_status(),
                },
                "nodes": nodes,
                "server_time": time.time(),
            }

    def crop(self, track_id: str) -> bytes | None:
        """The JPEG evidence crop of a track, or None."""
        with self.lock:
            found = self.crops.get(track_id)
        return None if found is None else found[1]
