"""One camera's image streams -> detector frames: pairing by stamp, intrinsics, pose from tf.

A :class:`CameraStream` gets the decoded images of one camera (colour, depth,
thermal: whichever it has) as they arrive, the camera's intrinsics (the
latest CameraInfo) and the shared :class:`~victimfusion.geometry.transforms.
TransformBuffer`, and hands out :class:`~victimfusion.detectors.frame.Frame`
objects in stamp order:

1. **Pairing** (:class:`ApproximateSync`): images of different inputs are
   grouped by stamp when they lie within ``slop_s`` of each other, as
   ``message_filters.ApproximateTimeSynchronizer`` does: an image that can
   no longer be matched (the other inputs have moved past it by more than
   the slop) is dropped and counted; of two candidates the closer one wins.
2. **Pose**: the camera's body pose in ``map`` at the image stamp from tf
   (REP-103; an optical frame is turned into its body frame with
   :data:`~victimfusion.geometry.transforms.BODY_TO_OPTICAL`, see
   :mod:`victimfusion.detectors.frame`). A frame whose transform (or
   CameraInfo) is not known yet waits until the stream has moved ``tf_wait_s``
   past its stamp, then it is dropped and counted. Poses are interpolated,
   never extrapolated (tf2's rule).

No I/O and no clock: "now" is the stamp of the newest message of the stream.
"""

from __future__ import annotations

from collections import Counter, deque
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..errors import DetectorError, GeometryError
from ..geometry.camera import PinholeCamera
from ..geometry.transforms import BODY_TO_OPTICAL, TransformBuffer

__all__ = ["ApproximateSync", "CameraStream", "Dropped", "Image", "Made", "is_optical_frame"]

#: The order in which a frame's stamp and tf frame are taken from its images.
KINDS = ("color", "depth", "thermal")


def is_optical_frame(name: str) -> bool:
    """Whether a tf frame is a camera's optical frame (z forward) by the ROS naming rule."""
    return "optical" in name


@dataclass(frozen=True)
class Image:
    """One decoded image of a camera stream.

    Attributes:
        kind: ``color``, ``depth`` or ``thermal``.
        stamp: Its header stamp in seconds.
        array: The image (see :mod:`victimfusion.detectors.frame` for the types).
        frame_id: Its ``header.frame_id``.
        where: Its place in the recording, for reports.
    """

    kind: str
    stamp: float
    array: np.ndarray
    frame_id: str
    where: str


@dataclass(frozen=True)
class Made:
    """A frame ready for the detectors, with the place of its first image."""

    where: str
    frame: Any


@dataclass(frozen=True)
class Dropped:
    """A frame that could not be made: ``reason`` is the counter's key, ``message`` the report."""

    where: str
    reason: str
    message: str


class ApproximateSync:
    """Groups one image of every input by stamp within ``slop_s`` (ApproximateTimeSynchronizer).

    Args:
        kinds: The inputs to group (e.g. ``("color", "depth")``); one input
            passes every image through.
        slop_s: The largest stamp difference inside a group.

    Images of each input must arrive in stamp order (a recording's order).
    """

    def __init__(self, kinds: Sequence[str], slop_s: float) -> None:
        self.kinds = tuple(kinds)
        self.slop_s = float(slop_s)
        self._queues: dict[str, deque[Image]] = {k: deque() for k in self.kinds}
        self.unpaired: Counter[str] = Counter()

    def add(self, image: Image) -> None:
        """Queue one image."""
        queue = self._queues[image.kind]
        if queue and image.stamp < queue[-1].stamp:
            self.unpaired[image.kind] += 1  # out of order: could only pair backwards
            return
        queue.append(image)

    def pop(self, now: float, final: bool = False) -> list[dict[str, Image]]:
        """The groups that are complete; ``final`` at the end of the stream (no more images)."""
        groups = []
        queues = self._queues
        while all(queues.values()):
            heads = [q[0] for q in queues.values()]
            lo = min(h.stamp for h in heads)
            hi = max(h.stamp for h in heads)
            if hi - lo > self.slop_s:
                oldest = min(heads, key=lambda h: h.stamp)
                queues[oldest.kind].popleft()  # the others moved past it: it can never pair
                self.unpaired[oldest.kind] += 1
                continue
            if self._improve(hi - lo):
                continue
            # A later image of an input whose head is older than the group's newest
            # one could still be closer: wait for it, unless the stream moved on.
            if not final and any(
                len(q) == 1 and q[0].stamp < hi and now <= hi + self.slop_s
                for q in queues.values()
            ):
                break
            groups.append({k: q.popleft() for k, q in queues.items()})
        if final:  # nothing more comes: what is left can never pair
            for kind, queue in queues.items():
                self.unpaired[kind] += len(queue)
                queue.clear()
        return groups

    def _improve(self, spread: float) -> bool:
        """Drop a head whose successor makes a tighter group (the closer candidate wins)."""
        queues = self._queues
        for kind, queue in queues.items():
            if len(queue) < 2:
                continue
            others = [q[0].stamp for k, q in queues.items() if k != kind]
            stamps = [*others, queue[1].stamp]
            if max(stamps) - min(stamps) < spread:
                queue.popleft()
                self.unpaired[kind] += 1
                return True
        return False

    def pending(self) -> int:
        """Images still queued."""
        return sum(len(q) for q in self._queues.values())


@dataclass
class _Pending:
    images: dict[str, Image]
    stamp: float
    frame_id: str
    where: str


@dataclass
class CameraStream:
    """One camera: images in, frames with intrinsics and a pose from tf out.

    Args:
        name: The camera's name (``FeatureBatch.sensor.frame``).
        kinds: The inputs the recording has for this camera.
        tf: The transform buffer the recording's /tf and /tf_static fill.
        map_frame: The world frame (``map``).
        slop_s: Pairing tolerance between the inputs.
        tf_wait_s: How long (stream time past its stamp) a frame waits for its
            transform and CameraInfo before it is dropped.
        frame: The camera's tf frame; None: the images' ``header.frame_id``.
        optical: Whether that frame is an optical frame; None: by its name.
        camera: Fixed intrinsics (a calibration file); None: the latest CameraInfo.
        raycaster: Called with no arguments, returns the current map's ray
            caster for the frame (or None).
    """

    name: str
    kinds: tuple[str, ...]
    tf: TransformBuffer
    map_frame: str = "map"
    slop_s: float = 0.05
    tf_wait_s: float = 0.5
    frame: str | None = None
    optical: bool | None = None
    camera: PinholeCamera | None = None
    raycaster: Callable[[], Any] = lambda: None
    counts: Counter[str] = field(default_factory=Counter)

    def __post_init__(self) -> None:
        self.sync = ApproximateSync(self.kinds, self.slop_s)
        self._pending: deque[_Pending] = deque()
        self._info: PinholeCamera | None = None

    def set_camera_info(self, camera: PinholeCamera) -> None:
        """The latest CameraInfo's intrinsics (ignored when a calibration file is fixed)."""
        self._info = camera

    def add(self, image: Image) -> None:
        """One decoded image of this camera."""
        self.sync.add(image)

    def poll(self, now: float, final: bool = False) -> list[Made | Dropped]:
        """The :class:`Made` frames and the :class:`Dropped` ones that are due, in stamp order.

        Args:
            now: The stream's newest stamp (seconds).
            final: The stream ended: nothing more will come; waiting frames
                are made now or dropped.
        """
        for group in self.sync.pop(now, final):
            first = next(group[k] for k in KINDS if k in group)
            self._pending.append(_Pending(group, first.stamp, first.frame_id, first.where))
        out: list[Made | Dropped] = []
        while self._pending:
            head = self._pending[0]
            made = self._make(head, now, final)
            if made is None:
                break
            self._pending.popleft()
            out.append(made)
        return out

    def _make(self, p: _Pending, now: float, final: bool) -> Any:
        """The frame, a Dropped, or None to wait."""
        from ..detectors.frame import Frame

        late = final or now > p.stamp + self.tf_wait_s
        camera = self.camera or self._info
        if camera is None:
            if not late:
                return None
            self.counts["no_camera_info"] += 1
            return Dropped(
                p.where,
                "no_camera_info",
                f"no CameraInfo for camera {self.name!r} yet (waited {self.tf_wait_s} s of "
                "stream time); the frame is dropped",
            )
        frame_name = self.frame or p.frame_id
        try:
            pose = self.tf.lookup(self.map_frame, frame_name, p.stamp)
        except GeometryError as exc:
            if not late:
                return None
            self.counts["no_transform"] += 1
            return Dropped(
                p.where,
                "no_transform",
                f"no transform {self.map_frame} -> {frame_name} at stamp {p.stamp:.3f} "
                f"(waited {self.tf_wait_s} s of stream time, never extrapolated): {exc}",
            )
        optical = self.optical if self.optical is not None else is_optical_frame(frame_name)
        if optical:
            pose = pose.compose(BODY_TO_OPTICAL)  # the optical frame's pose -> its body frame
        try:
            frame = Frame(
                stamp=p.stamp,
                camera=camera,
                pose=pose,
                sensor=self.name,
                raycaster=self.raycaster(),
                **{k: im.array for k, im in p.images.items()},
            )
        except DetectorError as exc:
            self.counts["bad_frame"] += 1
            return Dropped(p.where, "bad_frame", str(exc))
        self.counts["frames"] += 1
        return Made(p.where, frame)

    def waiting(self) -> int:
        """Frames waiting for their transform or CameraInfo."""
        return len(self._pending)
