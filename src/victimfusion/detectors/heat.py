"""Heat detection: areas of a temperature range in the thermal image (thesis 4.2.6, Figure 4.15).

The temperature range (default 25-50 °C, the thesis' values) is converted
once to the thermal image's raw units (eq. 4.4: value = °C·10 + 1000,
:func:`~victimfusion.geometry.thermal.celsius_to_raw`) so the
mask is a single comparison of the raw 16-bit image. The mask is cleaned by
opening and closing like the colour detector's and segmented into areas. A
thermal camera has no depth, so areas are placed by ray casting over the
occupancy map (4.1.2); without a map, at ``default_distance_m`` along their
rays.
"""

from __future__ import annotations

from typing import Literal

import cv2
import numpy as np
from pydantic import Field, model_validator

from ..geometry.thermal import celsius_to_raw, raw_to_celsius
from .base import BlobSettings, Detector, DetectorSettings, PlacementSettings, register_detector
from .blobs import Blob
from .frame import Frame

__all__ = ["HeatDetector", "HeatSettings", "blob_temperature", "temperature_mask"]


def temperature_mask(thermal: np.ndarray, min_c: float, max_c: float) -> np.ndarray:
    """The pixels of a uint16 thermal image with min_c <= temperature <= max_c (4.2.6).

    Returns:
        A uint8 mask, 255 inside the range.
    """
    lo = int(celsius_to_raw(min_c))  # eq. 4.4, in 0.1 °C steps
    hi = int(celsius_to_raw(max_c))
    if lo > hi:
        return np.zeros(thermal.shape, dtype=np.uint8)
    return cv2.inRange(thermal, lo, hi)


class HeatSettings(DetectorSettings, BlobSettings, PlacementSettings):
    """Settings of the heat detector (4.2.6).

    Attributes:
        temperature_min_c: Lower temperature in °C (25 in the thesis).
        temperature_max_c: Upper temperature in °C (50 in the thesis).
    """

    type: Literal["heat"] = "heat"
    feature_type: str = Field(default="heat", pattern=r"^[a-z][a-z0-9_]*$")
    temperature_min_c: float = Field(default=25.0, ge=-100.0, le=6453.5)
    temperature_max_c: float = Field(default=50.0, ge=-100.0, le=6453.5)
    placement: Literal["raycast"] = "raycast"
    min_area_px: int = Field(default=6, ge=1)
    opening_px: int = Field(default=3, ge=0, le=101)
    closing_px: int = Field(default=3, ge=0, le=101)
    min_range_m: float = Field(default=0.3, ge=0.0)
    max_range_m: float = Field(default=8.0, gt=0.0)
    annotation_color_bgr: tuple[int, int, int] = (0, 255, 0)  # green, Figure 4.15(c)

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

    def find_blobs(self, frame: Frame) -> list[Blob]:
        s: HeatSettings = self.settings  # type: ignore[assignment]
        assert frame.thermal is not None
        small, su, sv = self.downscale(frame.thermal, cv2.INTER_NEAREST)
        mask = temperature_mask(small, s.temperature_min_c, s.temperature_max_c)
        return self.mask_blobs(mask, s, su, sv)

    def attributes(self, frame: Frame, blob: Blob) -> dict[str, float]:
        """Mean and maximum temperature over the blob's pixels in the range (eq. 4.5)."""
        s: HeatSettings = self.settings  # type: ignore[assignment]
        assert frame.thermal is not None
        return blob_temperature(frame.thermal, blob, s.temperature_min_c, s.temperature_max_c)


def blob_temperature(
    thermal: np.ndarray, blob: Blob, min_c: float, max_c: float
) -> dict[str, float]:
    """``temperature_c`` (mean) and ``temperature_max_c`` of the blob's in-range pixels.

    The pixels are those of the blob's box (full resolution) inside the
    detector's temperature range, converted by eq. 4.5 (C = (value - 1000) / 10).

    Returns:
        The two attributes, or {} when no pixel of the box is in the range.
    """
    rows, cols = thermal.shape[:2]
    u0 = max(0, int(np.floor(blob.u + 0.5 - blob.width_px / 2.0)))
    u1 = min(cols, int(np.ceil(blob.u + 0.5 + blob.width_px / 2.0)))
    v0 = max(0, int(np.floor(blob.v + 0.5 - blob.height_px / 2.0)))
    v1 = min(rows, int(np.ceil(blob.v + 0.5 + blob.height_px / 2.0)))
    box = thermal[v0:v1, u0:u1]
    inside = temperature_mask(box, min_c, max_c) > 0 if box.size else np.zeros(0, dtype=bool)
    if not inside.any():
        return {}
    celsius = raw_to_celsius(box[inside])  # eq. 4.5
    return {
        "temperature_c": round(float(celsius.mean()), 2),
        "temperature_max_c": round(float(celsius.max()), 2),
    }
