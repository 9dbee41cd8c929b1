"""Evidence strips: for every object, the detector frames where its tracks were best seen.

Chapter 6 has the detectors "save the input images with marked features for
each update" so that an evaluator can check what the system found. This sink
keeps, for every feature track, the one annotated frame in which the track's
feature was seen from the nearest sensor position (the closest view shows
the most), and when the run finishes writes one JPEG strip per object of the
best frames of its tracks, side by side (``evidence/object-2.jpg``), and
``evidence/index.json`` saying which frame shows which track.

It only does something when annotated images arrive (an
:class:`~victimfusion.runtime.events.Annotated` event: detector name -> BGR
image, with the frame's stamp and, per detector, the feature dicts drawn on
it, as the detector stage of ``victimfusion replay`` sends them). A frame is matched to the
FeatureBatch of the same detector and stamp (before or after it in the
stream); the batch's track assignment (:class:`~victimfusion.world.Update`
``batch.assigned`` and ``batch.created``) says which track each drawn feature
went to. A feature
dict may carry its pixel centre as ``"u"``/``"v"``; the strip then rings it.

Memory stays bounded: one pending frame per detector, and per track one
reduced JPEG (shared by the tracks it shows); a deleted track's frame goes.
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..world import Update, WorldModel
from .events import Annotated
from .files import atomic_write_bytes, atomic_write_json
from .loop import Input, RunStats, Sink
from .scene import batch_sensor

__all__ = ["EvidenceStrips"]

#: Position tolerance [m] when a drawn feature is matched to the batch's feature.
MATCH_TOLERANCE_M = 1e-3
#: Stamp tolerance [s] when a frame is matched to its batch.
STAMP_TOLERANCE_S = 1e-6


@dataclass
class _Frame:
    """An annotated frame of one detector, waiting for (or matched to) its batch."""

    stamp: float
    image: np.ndarray
    features: list[Mapping[str, Any]]
    jpeg: bytes | None = None
    scale: float = 1.0


@dataclass
class _Batch:
    """What a batch did: its stamp, sensor position and (feature position, track id) pairs."""

    stamp: float
    sensor: tuple[float, float, float]
    features: list[tuple[tuple[float, float, float], str]]


@dataclass(frozen=True)
class _Best:
    """A track's best view so far."""

    distance: float
    stamp: float
    detector: str
    jpeg: bytes
    pixel: tuple[float, float] | None


def _vec3(value: Any) -> tuple[float, float, float] | None:
    try:
        x, y, z = (float(c) for c in value)
    except (TypeError, ValueError):
        return None
    return (x, y, z) if all(math.isfinite(c) for c in (x, y, z)) else None


def _feature_dicts(message: Any) -> list[Any]:
    if isinstance(message, Mapping):
        return list(message.get("features") or ())
    return list(getattr(message, "features", ()) or ())


def _position_of(feature: Any) -> tuple[float, float, float] | None:
    if isinstance(feature, Mapping):
        return _vec3(feature.get("position"))
    return _vec3(getattr(feature, "position", None))


def _pixel_of(feature: Mapping[str, Any]) -> tuple[float, float] | None:
    try:
        u, v = float(feature["u"]), float(feature["v"])
    except (KeyError, TypeError, ValueError):
        return None
    return (u, v) if math.isfinite(u) and math.isfinite(v) else None


def _safe_name(object_id: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "-", object_id).strip("-") or "object"


class EvidenceStrips(Sink):
    """Writes ``<out_dir>/<object>.jpg`` strips and ``<out_dir>/index.json`` at the end of a run.

    Args:
        out_dir: The evidence folder (``<run folder>/evidence``), created when
            there is something to write.
        max_frames: At most this many frames per strip (the nearest views first).
        height: Height of every frame in the strip [px].
        quality: JPEG quality (0-100).
    """

    def __init__(
        self, out_dir: str | Path, max_frames: int = 4, height: int = 240, quality: int = 85
    ) -> None:
        if max_frames < 1 or height < 16 or not 0 <= quality <= 100:
            raise ValueError(
                f"EvidenceStrips: max_frames = {max_frames} (>= 1), height = {height} (>= 16), "
                f"quality = {quality} (0-100)"
            )
        self.out_dir = Path(out_dir)
        self.max_frames = max_frames
        self.height = height
        self.quality = quality
        self._frames: dict[str, _Frame] = {}  # detector -> its latest unmatched frame
        self._batches: dict[str, _Batch] = {}  # detector -> its latest unmatched batch
        self._best: dict[str, _Best] = {}  # track id -> its best view
        self.n_frames = 0
        self.written: list[Path] = []

    # ------------------------------------------------------------ the sink
    def data(self, item: Input) -> None:
        event = item.event(Annotated)
        if event is None or not event.images:
            return
        annotated = event.images
        stamp: Any = event.stamp
        if not isinstance(stamp, (int, float)):
            sensor = batch_sensor(item)
            stamp = sensor[2] if sensor is not None else None
        if stamp is None:
            return
        drawn = event.features or {}
        for detector, image in annotated.items():
            if not (isinstance(image, np.ndarray) and image.dtype == np.uint8 and image.size):
                continue
            if image.ndim not in (2, 3):
                continue
            features = drawn.get(detector, []) if isinstance(drawn, Mapping) else []
            frame = _Frame(float(stamp), image, [f for f in features if isinstance(f, Mapping)])
            self.n_frames += 1
            batch = self._batches.get(detector)
            if batch is not None and abs(batch.stamp - frame.stamp) <= STAMP_TOLERANCE_S:
                del self._batches[detector]
                self._credit(detector, frame, batch)
            else:
                self._frames[detector] = frame

    def update(self, item: Input | None, update: Update) -> None:
        if update.batch is None or item is None:
            return
        message = item.message
        if isinstance(message, Mapping):
            tracker_type = message.get("feature_type")
        else:
            tracker_type = getattr(message, "feature_type", None)
        result = update.batch
        deleted = set(result.deleted)
        for number in deleted:
            self._best.pop(f"{tracker_type}/{number}", None)
        sensor = batch_sensor(item)
        if sensor is None or not (result.assigned or result.created):
            return
        detector, _, stamp, pose = sensor
        features = _feature_dicts(message)
        # feature index -> track number: the assigned ones, and the ones that created a
        # track (the tracker numbers those in the order of the features left over)
        numbers = dict(result.assigned)
        left_over = [i for i in range(len(features)) if i not in result.assigned]
        numbers.update(zip(left_over, result.created, strict=False))
        pairs = []
        for index, number in sorted(numbers.items()):
            position = _position_of(features[index]) if index < len(features) else None
            if position is not None and number not in deleted:
                pairs.append((position, f"{tracker_type}/{number}"))
        if not pairs:
            return
        batch = _Batch(stamp, (pose[0], pose[1], pose[2]), pairs)
        frame = self._frames.get(detector)
        if frame is not None and abs(frame.stamp - stamp) <= STAMP_TOLERANCE_S:
            del self._frames[detector]
            self._credit(detector, frame, batch)
        else:  # the frame may come after its batch
            self._batches[detector] = batch

    def finish(self, world: WorldModel, stats: RunStats) -> None:
        self.write(world)

    # ------------------------------------------------------------ matching
    def _credit(self, detector: str, frame: _Frame, batch: _Batch) -> None:
        """Give the frame to every track of the batch that it shows better than before."""
        drawn = [(_position_of(f), _pixel_of(f)) for f in frame.features]
        for position, track_id in batch.features:
            pixel = None
            found = False
            for drawn_position, drawn_pixel in drawn:
                if drawn_position is not None and math.dist(drawn_position, position) <= (
                    MATCH_TOLERANCE_M
                ):
                    pixel, found = drawn_pixel, True
                    break
            if not found:
                continue  # this feature was not drawn on the frame
            distance = math.dist(batch.sensor, position)
            best = self._best.get(track_id)
            if best is not None and best.distance <= distance:
                continue
            jpeg = self._encoded(frame)
            if pixel is not None:
                pixel = (pixel[0] * frame.scale, pixel[1] * frame.scale)
            self._best[track_id] = _Best(distance, frame.stamp, detector, jpeg, pixel)

    def _encoded(self, frame: _Frame) -> bytes:
        """The frame reduced to :attr:`height` as JPEG (once per frame)."""
        if frame.jpeg is None:
            import cv2

            image = frame.image
            if image.ndim == 3 and image.shape[2] == 1:
                image = image[:, :, 0]
            if image.ndim == 2:
                image = cv2.cvtColor(image, cv2.COLOR_GRAY2BGR)
            scale = self.height / image.shape[0]
            width = max(1, round(image.shape[1] * scale))
            small = cv2.resize(image, (width, self.height), interpolation=cv2.INTER_AREA)
            ok, buf = cv2.imencode(".jpg", small, [cv2.IMWRITE_JPEG_QUALITY, self.quality])
            frame.jpeg = buf.tobytes() if ok else b""
            frame.scale = scale
            frame.image = small  # the full frame is no longer needed
        return frame.jpeg

    # ------------------------------------------------------------ output
    def best_views(self, track_ids: Sequence[str]) -> list[tuple[str, _Best]]:
        """The best views of these tracks, one per frame, nearest first (at most ``max_frames``)."""
        views = sorted(
            ((t, self._best[t]) for t in track_ids if t in self._best),
            key=lambda tv: (tv[1].distance, tv[1].stamp, tv[0]),
        )
        out: list[tuple[str, _Best]] = []
        seen: set[tuple[str, float]] = set()
        for track_id, best in views:
            key = (best.detector, best.stamp)
            if key in seen:
                continue
            seen.add(key)
            out.append((track_id, best))
            if len(out) == self.max_frames:
                break
        return out

    def write(self, world: WorldModel) -> list[Path]:
        """Write the strips of the world model's objects and ``index.json``; returns the files."""
        if not self._best:
            return []
        import cv2

        self.out_dir.mkdir(parents=True, exist_ok=True)
        index: dict[str, Any] = {"stamp": world.stamp, "objects": []}
        written = []
        for obj in world.objects():
            views = self.best_views(obj.tracks)
            if not views:
                continue
            type_cfg = world.config.object_types.get(obj.type)
            r, g, b = type_cfg.color if type_cfg is not None else (1.0, 1.0, 1.0)
            ring = (int(b * 255), int(g * 255), int(r * 255))
            tiles = []
            for track_id, best in views:
                tile = cv2.imdecode(np.frombuffer(best.jpeg, np.uint8), cv2.IMREAD_COLOR)
                if tile is None:
                    continue
                if best.pixel is not None:
                    centre = (round(best.pixel[0]), round(best.pixel[1]))
                    cv2.circle(tile, centre, max(8, self.height // 12), ring, 2, cv2.LINE_AA)
                tiles.append(
                    _captioned(
                        tile, f"{track_id} {best.detector} t={best.stamp:.2f}s {best.distance:.1f}m"
                    )
                )
            if not tiles:
                continue
            strip = _captioned(
                np.hstack(tiles), f"{obj.id} {obj.type} P={obj.probability:.2f}", top=True
            )
            ok, buf = cv2.imencode(".jpg", strip, [cv2.IMWRITE_JPEG_QUALITY, self.quality])
            if not ok:  # pragma: no cover - OpenCV encodes every uint8 BGR image
                continue
            path = self.out_dir / f"{_safe_name(obj.id)}.jpg"
            atomic_write_bytes(path, buf.tobytes())
            written.append(path)
            index["objects"].append(
                {
                    "id": obj.id,
                    "type": obj.type,
                    "file": path.name,
                    "frames": [
                        {
                            "track": t,
                            "detector": v.detector,
                            "stamp": v.stamp,
                            "distance": round(v.distance, 4),
                        }
                        for t, v in views
                    ],
                }
            )
        atomic_write_json(self.out_dir / "index.json", index)
        self.written = written
        return written


def _captioned(image: np.ndarray, text: str, top: bool = False) -> np.ndarray:
    """``image`` with a dark caption bar (below, or above with ``top``)."""
    import cv2

    bar = np.full((20, image.shape[1], 3), 32, np.uint8)
    cv2.putText(bar, text, (4, 14), cv2.FONT_HERSHEY_SIMPLEX, 0.42, (235, 235, 235), 1, cv2.LINE_AA)
    return np.vstack([bar, image] if top else [image, bar])
