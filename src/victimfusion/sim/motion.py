"""Moving victims in the simulator (thesis 7.1: "track objects that move").

An object of a scenario may carry ``motion``:

* ``walking`` / ``crawling``: it moves from its ``position`` through the
  ``path`` waypoints (x, y; its height stays) at ``speed`` m/s, starting at
  ``start`` stream seconds, and stays at the last waypoint;
* ``waving``: only a limb moves; the object keeps its place, and its type
  must have a feature of the config type ``motion`` (motion features without
  displacement).

:class:`ObjectPath` gives an object's position at a stream time; the ground
truth of a moving object carries its ``trajectory``. :class:`MovingRecorder`
is the sink that keeps, while the world model runs, what the evaluation of a
moving object needs (:mod:`victimfusion.evaluation.trajectory`): the objects
of every fusion cycle and which tracks took the object's features.
"""

from __future__ import annotations

import math
from typing import Any, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, model_validator

from ..runtime import Input, Sink
from ..settings.types import Number

#: The highest speed of each kind of motion, m/s (a sprint; a fast crawl).
MAX_SPEED = {"walking": 3.0, "crawling": 1.0}
#: The speed when none is given, m/s.
DEFAULT_SPEED = {"walking": 0.5, "crawling": 0.2}
#: Ground-truth trajectories are sampled this often, s.
TRAJECTORY_STEP_S = 0.1
_MAX_COORD_M = 1.0e4


class MotionSpec(BaseModel):
    """How an object moves (``objects.<i>.motion`` of a scenario)."""

    model_config = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False)

    kind: Literal["walking", "crawling", "waving"]
    path: tuple[tuple[Number, Number], ...] = Field(default=(), max_length=10_000)
    speed: Number | None = Field(default=None, gt=0.0, strict=True)
    start: Number = Field(default=0.0, ge=0.0, le=1.0e5, strict=True)

    @model_validator(mode="after")
    def _consistent(self) -> MotionSpec:
        for i, point in enumerate(self.path):
            if not all(abs(c) <= _MAX_COORD_M for c in point):
                raise ValueError(
                    f"path.{i} = {list(point)}: coordinates within ±{_MAX_COORD_M:g} m"
                )
        if self.kind == "waving":
            if self.path or self.speed is not None:
                raise ValueError(
                    "kind waving moves only a limb: no path and no speed (use walking or "
                    "crawling to move the object)"
                )
            return self
        if not self.path:
            raise ValueError(f"kind {self.kind} needs a path: at least one [x, y] waypoint")
        if self.speed is not None and self.speed > MAX_SPEED[self.kind]:
            raise ValueError(
                f"speed = {self.speed}: {self.kind} is at most {MAX_SPEED[self.kind]} m/s"
            )
        return self

    @property
    def moves(self) -> bool:
        """Whether the object's place changes (walking, crawling)."""
        return self.kind != "waving"


class ObjectPath:
    """The position of a (possibly moving) object over stream time.

    Args:
        position: the object's start (x, y, z); z stays.
        motion: its motion, or None for a static object.
    """

    def __init__(self, position: tuple[float, float, float], motion: MotionSpec | None) -> None:
        self.start_position = np.asarray(position, dtype=float)
        self.moves = motion is not None and motion.moves
        if not self.moves:
            return
        assert motion is not None
        self.start = motion.start
        speed = motion.speed if motion.speed is not None else DEFAULT_SPEED[motion.kind]
        points = np.array([position[:2], *motion.path], dtype=float)
        legs = np.linalg.norm(np.diff(points, axis=0), axis=1)
        self._points = points
        self._times = self.start + np.concatenate([[0.0], np.cumsum(legs)]) / speed

    @property
    def end_time(self) -> float:
        """When the object stops (its start for a static object)."""
        return float(self._times[-1]) if self.moves else 0.0

    def position(self, t: float) -> np.ndarray:
        """(x, y, z) at stream time ``t``."""
        if not self.moves:
            return self.start_position.copy()
        x = np.interp(t, self._times, self._points[:, 0])
        y = np.interp(t, self._times, self._points[:, 1])
        return np.array([x, y, self.start_position[2]])

    def trajectory(self, duration: float) -> list[list[float]]:
        """``[[t, x, y, z], ...]`` every TRAJECTORY_STEP_S from 0 to ``duration``."""
        n = int(math.floor(duration / TRAJECTORY_STEP_S + 1e-9)) + 1
        out = []
        for k in range(n):
            t = round(k * TRAJECTORY_STEP_S, 9)
            out.append([t, *(float(c) for c in self.position(t))])
        return out


class MovingRecorder(Sink):
    """Keeps what the trajectory evaluation needs while the world model runs.

    Args:
        frames: the ground truth's ``frames`` (one per message, with the
            labels of its features in the batch's order).

    Attributes:
        history: ``(stamp, [(object id, type, position), ...])`` per fusion cycle.
        features: ``{track id: {true feature id: features of it assigned}}``.
    """

    def __init__(self, frames: list[dict[str, Any]]) -> None:
        self.frames = frames
        self.history: list[tuple[float, list[tuple[str, str, list[float]]]]] = []
        self.features: dict[str, dict[str, int]] = {}
        self._line = 0

    def update(self, item: Input | None, update: Any) -> None:
        if item is not None and item.message is not None:
            line, self._line = self._line, self._line + 1
            if update.kind == "batch" and update.batch is not None and line < len(self.frames):
                self._count(self.frames[line], update.batch)
        if update.fused and update.objects is not None:
            self.history.append(
                (
                    float(update.stamp),
                    [(o.id, o.type, list(o.position)) for o in update.objects],
                )
            )

    def _count(self, frame: dict[str, Any], batch: Any) -> None:
        labels = frame["labels"]
        track_of = dict(batch.assigned)
        free = [i for i in range(len(labels)) if i not in track_of]
        if len(free) != len(batch.created):  # identical features were dropped: not this frame
            return
        track_of.update(zip(free, batch.created, strict=True))
        for i, number in track_of.items():
            label = labels[i]
            if label["source"] != "object":
                continue
            per_track = self.features.setdefault(f"{frame['feature_type']}/{number}", {})
            per_track[label["id"]] = per_track.get(label["id"], 0) + 1
