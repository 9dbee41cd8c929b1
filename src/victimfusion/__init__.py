"""victimfusion: victim detection for search-and-rescue robots.

Detectors find life signs (faces, heat, holes, motion, QR codes); per-type
trackers follow them over time (thesis 4.3); a rule-based fusion groups
nearby tracks into objects (4.4); a weight table names each object (4.5); an
operator confirms or rejects what the robot found (4.6).

    from victimfusion import WorldModel, load_config
    wm = WorldModel(load_config())          # or load_config("my.yaml")
    wm.handle(message)                      # a FeatureBatch or Verification (dict or object)
    wm.flush()                              # at the end of a stream: fuse what changed
    wm.tracks(), wm.objects()               # pure reads
"""

from .config import Config, load_config
from .errors import ConfigError, MessageError, VictimFusionError
from .messages import (
    Feature,
    FeatureBatch,
    ObjectSnapshot,
    SensorView,
    TrackSnapshot,
    Verification,
    parse_line,
    parse_message,
)
from .world import WorldModel

__all__ = [
    "Config",
    "ConfigError",
    "Feature",
    "FeatureBatch",
    "MessageError",
    "ObjectSnapshot",
    "SensorView",
    "TrackSnapshot",
    "Verification",
    "VictimFusionError",
    "WorldModel",
    "load_config",
    "parse_line",
    "parse_message",
]

__version__ = "0.1.0"
