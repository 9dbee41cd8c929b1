"""The topic names of the graph (issue 12; thesis 5: one ROS topic per stream).

===================================  ==========================================
``<robot>/sensors/<cam>/<kind>``     ``sensor_msgs/Image`` CDR (color, depth, thermal)
``<robot>/sensors/<cam>/camera_info`` ``sensor_msgs/CameraInfo`` CDR; attachment:
                                     the frame (sequence, stamp, kinds, pose, map)
``<robot>/sensors/end``              JSON: the source's last frame
``<robot>/tf``                       ``tf2_msgs/TFMessage`` CDR (each frame's pose)
``<robot>/features/<type>``          FeatureBatch JSON; attachment: frame, index
``<robot>/detections/<cam>``         JSON: a frame is done (how many batches)
``world/tracks``, ``world/objects``  documents.py JSON; ``world/objects`` latched
``<robot>/world/...``                a robot's own world model under a merge node (team.py)
``world/verification``               request: Verification JSON; reply: new id or error
``world/map``                        ``nav_msgs/OccupancyGrid`` CDR, latched
``nodes/<name>/status``              the status line (status.py)
``nodes/<name>/detectors``           request: ``{"detector", "enabled"}`` (start/stop)
===================================  ==========================================
"""

from __future__ import annotations

__all__ = [
    "DETECTOR_CONTROL",
    "WORLD_MAP",
    "WORLD_OBJECTS",
    "WORLD_TRACKS",
    "WORLD_VERIFICATION",
    "camera_info",
    "detections",
    "end",
    "features",
    "image",
    "tf",
    "world_prefix",
]

WORLD_TRACKS = "world/tracks"
WORLD_OBJECTS = "world/objects"
WORLD_VERIFICATION = "world/verification"
WORLD_MAP = "world/map"
DETECTOR_CONTROL = "nodes/*/detectors"


def image(robot: str, camera: str, kind: str) -> str:
    return f"{robot}/sensors/{camera}/{kind}"


def camera_info(robot: str, camera: str) -> str:
    return f"{robot}/sensors/{camera}/camera_info"


def end(robot: str) -> str:
    return f"{robot}/sensors/end"


def tf(robot: str) -> str:
    return f"{robot}/tf"


def features(robot: str, feature_type: str) -> str:
    return f"{robot}/features/{feature_type}"


def detections(robot: str, camera: str) -> str:
    return f"{robot}/detections/{camera}"


def world_prefix(prefix: str) -> str:
    """``world`` or ``<robot>/world``: where a world model publishes (checked).

    Raises:
        ConfigError: anything else (a wildcard, an empty chunk).
    """
    import re

    from ..errors import ConfigError

    if re.fullmatch(r"(?:[A-Za-z0-9_-]+/)?world", prefix) is None:
        raise ConfigError(f"world model prefix {prefix!r}: accepted are 'world' and "
                          "'<robot>/world' (letters, digits, _ and -)")
    return prefix
