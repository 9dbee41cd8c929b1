"""Heat detection: areas of a temperature range in the thermal image (thesis 4.2.6, Figure 4.15).

The temperature range (default 25-50 °C, the thesis' values) is converted
once to the thermal image's raw units (eq. 4.4: value = °C·10 + 1000,
:func:`~victimfusion.geometry.thermal.celsius_to_raw`) so the
mask is a single comparison of the raw 16-bit image. The mask is cleaned by
opening and closing like the colour detector's and segmented into areas. A
thermal camera has no depth, so areas are placed by ray casting over the
occupancy map (4.1.2); without a map, at ``default_distance_m`` along their
rays.

``segmentation: warm`` (the default profile) segments everything warmer than
the ambient temperature instead (``warm_above_ambient_c`` over the frame's
median temperature, or over ``ambient_c``), without an upper limit: a 60 °C
radiator or a 75 °C engine is one blob, its hot core and cooler rim merged,
and the blob's mean and maximum temperature (eq. 4.5) are its true ones, so
the classifier's person band (not the detector's range) decides what is a
person. The thesis' 25-50 °C range would find such a radiator only as rim
blobs at about 35 °C, which say "person".
"""

from __future__ import annotations

from typing import Literal

import cv2
import numpy as np
from pydantic import Field, model_validator

from ..geometry.thermal import celsius_to_raw
from ..settings.types import Integer, Number
from .base import BlobSettings, Detector, DetectorSettings, PlacementSettings, register_detector
from .blobs import Blob
from .frame import Frame

__all__ = [
    "HeatDetector", "HeatSettings", "blob_temperature", "raw_range", "temperature_mask",
    "warm_range",
]


def raw_range(min_c: float, max_c: float) -> tuple[int, int]:
    """The raw thermal values (eq. 4.4) of the temperature range min_c .. max_c."""
    return int(celsius_to_raw(min_c)), int(celsius_to_raw(max_c))  # eq. 4.4, 0.1 °C steps


def temperature_mask(thermal: np.ndarray, min_c: float, max_c: float) -> np.ndarray:
    """The pixels of a uint16 thermal image with min_c <= temperature <= max_c (4.2.6).

    Returns:
        A uint8 mask, 255 inside the range.
    """
    return _raw_mask(thermal, *raw_range(min_c, max_c))


def _raw_mask(thermal: np.ndarray, lo: int, hi: int) -> np.ndarray:
    """255 where lo <= raw value <= hi (one comparison of the raw 16-bit image)."""
    if lo > hi:
        return np.zeros(thermal.shape, dtype=np.uint8)
    return cv2.inRange(thermal, lo, hi)


class HeatSettings(DetectorSettings, BlobSettings, PlacementSettings):
    """Settings of the heat detector (4.2.6).

    Attributes:
        temperature_min_c: Lower temperature in °C (25 in the thesis).
        temperature_max_c: Upper temperature in °C (50 in the thesis).
    """

    type: Literal["heat"] = Field(
        default="heat",
        description="The detector type (the registry key: color, face, co2, ...).",
    )
    feature_type: str = Field(
        default="heat", pattern=r"^[a-z][a-z0-9_]*$",
        description="The feature type it publishes (face, heat, ...); Table 5.1's \"name of the "
        "detected feature\".",
    )
    temperature_min_c: Number = Field(
        default=25.0, ge=-100.0, le=6453.5,
        description="Lower temperature in °C (25 in the thesis).",
    )
    temperature_max_c: Number = Field(
        default=50.0, ge=-100.0, le=6453.5,
        description="Upper temperature in °C (50 in the thesis).",
    )
    placement: Literal["raycast"] = Field(
        default="raycast",
        description="depth (TransformationWithDepth, needs a depth image), raycast "
        "(TransformationWithRaycasting over the frame's map), or auto (depth when "
        "the frame has one).",
    )
    min_area_px: Integer = Field(
        default=6, ge=1,
        description="Areas with fewer pixels are dropped.",
    )
    opening_px: Integer = Field(
        default=3, ge=0, le=101,
        description="Size of the opening element (removes areas thinner than this).",
    )
    closing_px: Integer = Field(
        default=3, ge=0, le=101,
        description="Size of the closing element (merges areas closer than this).",
    )
    min_range_m: Number = Field(
        default=0.3, ge=0.0,
        description="Near plane of the field of view in the batch (4.3.2).",
    )
    max_range_m: Number = Field(
        default=8.0, gt=0.0,
        description="Far plane of the field of view: the farthest a feature of this detector can"
        " be found (for a sphere view its radius).",
    )
    annotation_color_bgr: tuple[Integer, Integer, Integer] = Field(
        default=(0, 255, 0),
        description="Colour of the ellipses in the annotated image (Figures 4.7-4.15) (green, "
        "Figure 4.15(c)).",
    )
    segmentation: Literal["range", "warm"] = Field(
        default="range",
        description=(
            "range: pixels within temperature_min_c..temperature_max_c (4.2.6, the thesis). "
            "warm: every pixel warm_above_ambient_c above the ambient temperature, however "
            "hot (a hot core merged with its rim; the blob's true mean and maximum)."
        ),
    )
    warm_above_ambient_c: Number = Field(
        default=3.0,
        gt=0.0,
        le=100.0,
        description="segmentation warm: degrees C above the ambient that count as warm.",
    )
    ambient_c: Number | None = Field(
        default=None,
        ge=-100.0,
        le=200.0,
        description=(
            "segmentation warm: the ambient temperature in C; null: each frame's median "
            "(most of a scene is at ambient temperature), at most ambient_max_c."
        ),
    )
    hot_c: Number = Field(
        default=45.0,
        ge=-100.0,
        le=6453.5,
        description=(
            "segmentation warm: regions hotter than this (a radiator, an engine), with a rim "
            "of rim_px pixels around them, are blobs of their own, apart from the cooler warm "
            "regions they touch (a person in front of an engine)."
        ),
    )
    rim_px: Integer = Field(
        default=3,
        ge=0,
        le=50,
        description="segmentation warm: pixels around a hot region that are its rim.",
    )
    ambient_max_c: Number = Field(
        default=26.0,
        ge=-100.0,
        le=200.0,
        description=(
            "segmentation warm: the warmest a frame's median is taken for as the ambient "
            "(a body filling most of the view is not the ambient)."
        ),
    )

    @model_validator(mode="after")
    def _range(self) -> HeatSettings:
        if self.temperature_min_c > self.temperature_max_c:
            raise ValueError(
                f"temperature_min_c ({self.temperature_min_c}) must not exceed "
                f"temperature_max_c ({self.temperature_max_c})"
            )
        return self


@register_detector
class HeatDetector(Detector):
    """Finds areas in a temperature range in the thermal image (4.2.6)."""

    type_name = "heat"
    settings_model = HeatSettings
    image = "thermal"

    def __init__(self, settings: HeatSettings) -> None:
        super().__init__(settings)
        # The range in raw units once (eq. 4.4), not at every frame and blob.
        self._raw_range = raw_range(settings.temperature_min_c, settings.temperature_max_c)

    def find_blobs(self, frame: Frame) -> list[Blob]:
        s: HeatSettings = self.settings  # type: ignore[assignment]
        assert frame.thermal is not None
        small, su, sv = self.downscale(frame.thermal, cv2.INTER_NEAREST)
        self._frame_range = self._raw_range
        self._parts: list[tuple[np.ndarray, list[Blob]]] = []
        if s.segmentation != "warm":
            mask = _raw_mask(small, *self._frame_range)
            return self.mask_blobs(mask, s, su, sv)
        self._frame_range = warm_range(small, s.warm_above_ambient_c, s.ambient_c, s.ambient_max_c)
        warm = _raw_mask(small, *self._frame_range)
        hot = _raw_mask(small, int(celsius_to_raw(s.hot_c)), 65535)
        parts = [warm]
        if cv2.countNonZero(hot):
            # a hot region and its rim (the blur between it and the ambient) are one blob;
            # the cooler warm regions beside it are others
            r = max(0, round(s.rim_px / max(su, 1e-9)))
            near_hot = cv2.dilate(hot, np.ones((2 * r + 1, 2 * r + 1), np.uint8)) if r else hot
            parts = [
                cv2.bitwise_and(warm, near_hot),
                cv2.bitwise_and(warm, cv2.bitwise_not(near_hot)),
            ]
        out: list[Blob] = []
        for part in parts:
            blobs = self.mask_blobs(part, s, su, sv)
            self._parts.append((part, blobs))
            out.extend(blobs)
        return out

    def attributes(self, frame: Frame, blob: Blob) -> dict[str, float]:
        """Mean and maximum temperature over the blob's pixels in the range (eq. 4.5)."""
        assert frame.thermal is not None
        lo_hi = getattr(self, "_frame_range", self._raw_range)  # this frame's (find_blobs)
        for part, blobs in getattr(self, "_parts", ()):
            if any(b is blob for b in blobs) and len(self._parts) > 1:
                return _blob_temperature_in(frame.thermal, blob, part)
        return _blob_temperature_raw(frame.thermal, blob, *lo_hi)


def warm_range(
    thermal: np.ndarray, above_c: float, ambient_c: float | None, ambient_max_c: float = 26.0
) -> tuple[int, int]:
    """The raw range (eq. 4.4) of "warmer than ambient": from ambient + above_c, unbounded.

    Args:
        thermal: the uint16 thermal image (its median, at most ``ambient_max_c``, is the
            ambient when ambient_c is None).
        above_c: degrees C above the ambient.
        ambient_c: the ambient temperature in C, or None.
    """
    if ambient_c is None:
        cap = float(celsius_to_raw(ambient_max_c))
        ambient_raw = min(float(np.median(thermal)), cap) if thermal.size else cap
    else:
        ambient_raw = float(celsius_to_raw(ambient_c))
    lo = int(np.ceil(ambient_raw + above_c * 10.0))  # eq. 4.4: 0.1 C per raw unit
    return min(lo, 65535), 65535


def blob_temperature(
    thermal: np.ndarray, blob: Blob, min_c: float, max_c: float
) -> dict[str, float]:
    """``temperature_c`` (mean) and ``temperature_max_c`` of the blob's in-range pixels.

    The pixels are those of the blob's box (full resolution) inside the
    detector's temperature range, converted by eq. 4.5 (C = (value - 1000) / 10).

    Returns:
        The two attributes, or {} when no pixel of the box is in the range.
    """
    return _blob_temperature_raw(thermal, blob, *raw_range(min_c, max_c))


def _blob_temperature_in(thermal: np.ndarray, blob: Blob, part: np.ndarray) -> dict[str, float]:
    """Mean and maximum (eq. 4.5) over the blob's box pixels that are in ``part``.

    ``part`` is the (possibly downscaled) mask the blob was found in: a hot
    region with its rim, or the cooler warm regions beside hot ones.
    """
    rows, cols = thermal.shape[:2]
    if part.shape != (rows, cols):
        part = cv2.resize(part, (cols, rows), interpolation=cv2.INTER_NEAREST)
    u0 = max(0, int(np.floor(blob.u + 0.5 - blob.width_px / 2.0)))
    u1 = min(cols, int(np.ceil(blob.u + 0.5 + blob.width_px / 2.0)))
    v0 = max(0, int(np.floor(blob.v + 0.5 - blob.height_px / 2.0)))
    v1 = min(rows, int(np.ceil(blob.v + 0.5 + blob.height_px / 2.0)))
    box, inside = thermal[v0:v1, u0:u1], part[v0:v1, u0:u1]
    if box.size == 0 or not cv2.countNonZero(inside):
        return {}
    raw_mean = cv2.mean(box, mask=inside)[0]
    _, raw_max, _, _ = cv2.minMaxLoc(box, mask=inside)
    return {
        "temperature_c": round((raw_mean - 1000.0) / 10.0, 2),
        "temperature_max_c": round((raw_max - 1000.0) / 10.0, 2),
    }


def _blob_temperature_raw(thermal: np.ndarray, blob: Blob, lo: int, hi: int) -> dict[str, float]:
    rows, cols = thermal.shape[:2]
    u0 = max(0, int(np.floor(blob.u + 0.5 - blob.width_px / 2.0)))
    u1 = min(cols, int(np.ceil(blob.u + 0.5 + blob.width_px / 2.0)))
    v0 = max(0, int(np.floor(blob.v + 0.5 - blob.height_px / 2.0)))
    v1 = min(rows, int(np.ceil(blob.v + 0.5 + blob.height_px / 2.0)))
    box = thermal[v0:v1, u0:u1]
    if box.size == 0:
        return {}
    inside = _raw_mask(box, lo, hi)
    if not cv2.countNonZero(inside):
        return {}
    # Mean and maximum of the raw values, then eq. 4.5 once: C = (value - 1000) / 10.
    raw_mean = cv2.mean(box, mask=inside)[0]
    _, raw_max, _, _ = cv2.minMaxLoc(box, mask=inside)
    return {
        "temperature_c": round((raw_mean - 1000.0) / 10.0, 2),
        "temperature_max_c": round((raw_max - 1000.0) / 10.0, 2),
    }
