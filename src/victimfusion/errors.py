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
