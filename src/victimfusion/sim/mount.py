"""Where a sensor mounted on a robot is in ``map``: the mount-to-sensor pose maths, once.

A sensor sits at ``mount`` (x forward, y left, metres) on the robot, at
``height`` above the floor, turned by ``yaw_deg`` (and tilted down by
``pitch_deg``) against the robot's heading. The robot's pose is
``(x, y, yaw)`` in ``map`` (5.6: the simulated robots drive on the floor).
Every simulator (feature level, sensor level, the life sensors) takes its
sensors' poses from here.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation

from ..geometry.transforms import Transform

__all__ = ["mount_frame", "mount_pose"]


def mount_frame(sensor: Any, robot_pose: tuple[float, float, float]
                ) -> tuple[tuple[float, float, float], tuple[float, float, float, float]]:
    """The sensor's position and its yaw-only orientation (x, y, z, w) in ``map``.

    ``sensor`` has ``mount``, ``height`` and ``yaw_deg`` (a scenario's SensorSpec
    or LifeSensorSpec).
    """
    x, y, yaw = robot_pose
    mx, my = sensor.mount
    c, s = math.cos(yaw), math.sin(yaw)
    yaw_s = yaw + math.radians(sensor.yaw_deg)
    return ((x + c * mx - s * my, y + s * mx + c * my, sensor.height),
            (0.0, 0.0, math.sin(yaw_s / 2.0), math.cos(yaw_s / 2.0)))


def mount_pose(sensor: Any, robot_pose: tuple[float, float, float]) -> Transform:
    """The sensor's body frame in ``map``: :func:`mount_frame`, tilted by ``pitch_deg``
    when the sensor has one (about its own y axis, after the yaw)."""
    position, orientation = mount_frame(sensor, robot_pose)
    pitch = float(getattr(sensor, "pitch_deg", 0.0) or 0.0)
    if pitch:
        yaw_s = robot_pose[2] + math.radians(sensor.yaw_deg)
        orientation = tuple(Rotation.from_euler("ZY", [yaw_s, math.radians(pitch)]).as_quat())
    return Transform(np.array(position), np.array(orientation))
