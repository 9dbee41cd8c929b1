"""The exception types of victimfusion: one per boundary.

Every message names what was wrong (the file, the field, the value) and what
is accepted, so a rescue team can fix its input without reading the code.
"""

from __future__ import annotations


class VictimFusionError(Exception):
    """Base class of all errors victimfusion raises on purpose."""


class MessageError(VictimFusionError, ValueError):
    """A message (FeatureBatch, Verification) is malformed or does not fit the config.

    The world model rejects the message and keeps its state unchanged.
    """


class ConfigError(VictimFusionError, ValueError):
    """A configuration file or value is invalid."""


class GeometryError(VictimFusionError, ValueError):
    """A transform, camera, map or ray is invalid (a missing file or key, NaN, zero length)."""


class DetectorError(VictimFusionError, ValueError):
    """A detector's input is unusable: an image of the wrong dtype or shape, images of
    different sizes, a missing image the detector needs, or a file that cannot be read.

    The message names the image, its dtype/shape and what is accepted.
    """


class ScenarioError(VictimFusionError, ValueError):
    """A simulator scenario (thesis 5.6) is invalid: the message names the file, key and value."""


class RecordingError(VictimFusionError, ValueError):
    """A recorded run (ROS bag, MCAP) or one of its messages cannot be read or used.

    For the whole recording (missing, not a bag, no readable topic) the
    replay stops; for one message (an image encoding that is not accepted, an
    uncalibrated CameraInfo) it is reported with its topic and stamp and skipped.
    """
