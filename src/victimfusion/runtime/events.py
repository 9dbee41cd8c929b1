"""The typed events of a pipeline: what sources make, stages transform and sinks read.

A source (a recording, the sensor-level simulator, the bus) yields
:class:`~victimfusion.runtime.loop.Input` pieces. Each carries at most one
message for the world model (``Input.message``: a :class:`FeatureBatch` or a
:class:`Verification`, or its JSON dict) and any number of events for the
stages and the sinks (``Input.events``), found by type with
:meth:`~victimfusion.runtime.loop.Input.event`:

* :class:`Frame` — a camera frame (images, intrinsics, pose); the
  :class:`~victimfusion.runtime.detect_stage.DetectorStage` turns it into
  FeatureBatches.
* :data:`Sample` — a reading of a sensor that is not a camera (a CO2 value,
  an audio block, thesis 7.1); the detector stage takes it like a frame.
* :class:`Transforms` — tf edges read since the last piece (for the scene sinks).
* :class:`MapUpdate` — a new occupancy grid (the recording's ``/map``, the
  simulated arena's map).
* :class:`Progress` — how far the source is (``done`` of ``total`` ``unit``).
* :class:`Annotated` — the detectors' images with their features drawn.

    item.event(MapUpdate)          # the MapUpdate of this piece, or None
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from ..detectors.frame import Frame
from ..detectors.sample import AudioBlock, ScalarSample
from ..geometry.grid import OccupancyGrid
from ..messages import FeatureBatch, Verification

__all__ = [
    "Annotated",
    "FeatureBatch",
    "Frame",
    "MapUpdate",
    "Progress",
    "SAMPLE_TYPES",
    "Sample",
    "Transforms",
    "Verification",
]

#: A reading of a sensor that is not a camera: a CO2 value or an audio block (7.1).
Sample = ScalarSample | AudioBlock
SAMPLE_TYPES = (ScalarSample, AudioBlock)


@dataclass(frozen=True)
class MapUpdate:
    """A new occupancy grid in the map frame (it replaces the previous one)."""

    grid: OccupancyGrid


@dataclass(frozen=True)
class Transforms:
    """tf edges: ``(stamp, parent, child, Transform)`` each, in the order they were read."""

    entries: tuple[tuple[float, str, str, Any], ...]

    def __post_init__(self) -> None:
        object.__setattr__(self, "entries", tuple(self.entries))

    @property
    def latest(self) -> float | None:
        """The newest stamp among the edges (None: no edges)."""
        return max((e[0] for e in self.entries), default=None)


@dataclass(frozen=True)
class Progress:
    """How far a source is: ``done`` of ``total`` (None: unknown) in ``unit`` (``s``)."""

    done: float
    total: float | None
    unit: str

    def as_tuple(self) -> tuple[float, float | None, str]:
        return (self.done, self.total, self.unit)


@dataclass(frozen=True)
class Annotated:
    """Each image detector's image with its features drawn (Figures 4.7-4.15).

    Attributes:
        stamp: The frame's stamp.
        images: Detector name -> BGR image.
        features: Detector name -> the drawn features (the FeatureBatch's feature
            dicts with their blob's ``u``, ``v``, ``width_px``, ``height_px``).
    """

    stamp: float
    images: Mapping[str, Any]
    features: Mapping[str, Sequence[Mapping[str, Any]]] = field(default_factory=dict)
