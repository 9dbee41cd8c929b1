"""Is the camera moving? The ``CameraMotionDetector`` of the thesis (5.2).

The same local point, a fixed distance in front of the camera, is transformed
into ``map`` at every update; its displacement since the previous update
divided by the elapsed time is its speed. The camera counts as moving while
that speed is above a maximum, and for a hold time after it last was (5.2:
"continues to return true for a certain duration, even after the camera has
stopped moving"). A point in front of the camera, rather than the camera's
origin, makes turning on the spot count as motion too.

The motion detector (4.2.4) is the main user: a moving camera makes the whole
background "move". Any detector can be gated by setting its
``max_camera_speed_m_s``.
"""

from __future__ import annotations

import math

import numpy as np

from ..geometry.transforms import Transform

__all__ = ["CameraMotionGate"]


class CameraMotionGate:
    """Tracks the speed of a point in front of the camera and says when it moves (5.2).

    Args:
        max_speed_m_s: The camera moves when the point is faster than this.
        hold_time_s: It still counts as moving this long after the last fast update.
        probe_distance_m: Distance of the point in front of the camera (along
            the body x axis).

    Example:
        >>> gate = CameraMotionGate(max_speed_m_s=0.05, hold_time_s=1.0)
        >>> gate.update(0.0, Transform())
        False
        >>> gate.update(0.1, Transform([0.1, 0.0, 0.0]))  # 1 m/s
        True
        >>> gate.update(0.6, Transform([0.1, 0.0, 0.0]))  # stopped, but held
        True
        >>> gate.update(1.2, Transform([0.1, 0.0, 0.0]))
        False
    """

    def __init__(
        self, max_speed_m_s: float, hold_time_s: float = 0.5, probe_distance_m: float = 1.0
    ) -> None:
        if not (math.isfinite(max_speed_m_s) and max_speed_m_s >= 0.0):
            raise ValueError(f"max_speed_m_s must be finite and >= 0, got {max_speed_m_s!r}")
        if not (math.isfinite(hold_time_s) and hold_time_s >= 0.0):
            raise ValueError(f"hold_time_s must be finite and >= 0, got {hold_time_s!r}")
        self.max_speed_m_s = float(max_speed_m_s)
        self.hold_time_s = float(hold_time_s)
        self.probe = np.array([float(probe_distance_m), 0.0, 0.0])
        self.speed_m_s: float | None = None
        self._last: tuple[float, np.ndarray] | None = None
        self._moving_until = -math.inf

    def reset(self) -> None:
        """Forget the previous pose (e.g. after a jump back in time in a replay)."""
        self.speed_m_s = None
        self._last = None
        self._moving_until = -math.inf

    def update(self, stamp: float, pose: Transform) -> bool:
        """Feed the camera's body pose in ``map`` at ``stamp``; return whether it moves."""
        point = pose.apply(self.probe)
        if self._last is not None and stamp < self._last[0]:
            self.reset()  # time went backwards: a new replay
        if self._last is not None:
            dt = stamp - self._last[0]
            if dt > 0.0:
                self.speed_m_s = float(np.linalg.norm(point - self._last[1])) / dt
                if self.speed_m_s > self.max_speed_m_s:
                    self._moving_until = stamp + self.hold_time_s
        self._last = (stamp, point)
        return stamp <= self._moving_until
