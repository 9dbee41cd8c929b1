"""Colour detection: areas of a target colour in HSV space (thesis 4.2.1, Figure 4.7).

The colour image is converted from BGR to HSV; a mask keeps the pixels whose
hue, saturation and value lie in the configured ranges. The hue is an angle,
so a range may wrap around 0°/360° (red: ``hue_min_deg: 340``,
``hue_max_deg: 20``). The mask is cleaned by opening and closing and
segmented into areas (:mod:`~victimfusion.detectors.blobs`); each area is
placed with the depth image (4.1.1).
"""

from __future__ import annotations

import math
from typing import Literal

import cv2
import numpy as np
from pydantic import Field, model_validator

from ..settings.types import Integer, Number
from .base import BlobSettings, Detector, DetectorSettings, PlacementSettings, register_detector
from .blobs import Blob
from .frame import Frame

__all__ = ["ColorDetector", "ColorSettings", "hsv_mask"]

# OpenCV's 8-bit "full" HSV stores hue as deg · 256/360 in 0..255.
_HUE_UNITS_PER_DEG = 256.0 / 360.0


def hsv_mask(
    bgr: np.ndarray,
    hue_min_deg: float,
    hue_max_deg: float,
    saturation_min: float = 0.0,
    saturation_max: float = 1.0,
    value_min: float = 0.0,
    value_max: float = 1.0,
) -> np.ndarray:
    """The pixels of a BGR uint8 image inside an HSV box (4.2.1).

    Args:
        bgr: H×W×3 uint8 image.
        hue_min_deg: Lower hue, degrees in [0, 360].
        hue_max_deg: Upper hue, degrees in [0, 360]; a value below
            ``hue_min_deg`` wraps around red (e.g. 340..20).
        saturation_min: Lower saturation, 0..1.
        saturation_max: Upper saturation, 0..1.
        value_min: Lower value (brightness), 0..1.
        value_max: Upper value, 0..1.

    Returns:
        A uint8 mask, 255 inside the box.
    """
    hsv = cv2.cvtColor(bgr, cv2.COLOR_BGR2HSV_FULL)
    s_lo, s_hi = math.ceil(saturation_min * 255 - 1e-9), math.floor(saturation_max * 255 + 1e-9)
    v_lo, v_hi = math.ceil(value_min * 255 - 1e-9), math.floor(value_max * 255 + 1e-9)
    h_lo = round(hue_min_deg * _HUE_UNITS_PER_DEG) % 256
    h_hi = round(hue_max_deg * _HUE_UNITS_PER_DEG)
    h_hi = 255 if h_hi >= 256 else h_hi
    if hue_max_deg - hue_min_deg >= 360.0:
        h_lo, h_hi = 0, 255
    if h_lo <= h_hi:
        return cv2.inRange(hsv, (h_lo, s_lo, v_lo), (h_hi, s_hi, v_hi))
    upper = cv2.inRange(hsv, (h_lo, s_lo, v_lo), (255, s_hi, v_hi))
    lower = cv2.inRange(hsv, (0, s_lo, v_lo), (h_hi, s_hi, v_hi))
    return cv2.bitwise_or(upper, lower)


class ColorSettings(DetectorSettings, BlobSettings, PlacementSettings):
    """Settings of the colour detector (4.2.1).

    Attributes:
        hue_min_deg: Lower hue in degrees (0 red, 60 yellow, 120 green, 240 blue).
        hue_max_deg: Upper hue in degrees; below ``hue_min_deg`` the range wraps
            around 360 (red).
        saturation_min: Lower saturation, 0..1 (low values accept greys).
        saturation_max: Upper saturation, 0..1.
        value_min: Lower value (brightness), 0..1 (low values accept black).
        value_max: Upper value, 0..1.
    """

    type: Literal["color"] = Field(
        default="color",
        description="The detector type (the registry key: color, face, co2, ...).",
    )
    feature_type: str = Field(
        default="color", pattern=r"^[a-z][a-z0-9_]*$",
        description="The feature type it publishes (face, heat, ...); Table 5.1's \"name of the "
        "detected feature\".",
    )
    hue_min_deg: Number = Field(
        ge=0.0, le=360.0,
        description="Lower hue in degrees (0 red, 60 yellow, 120 green, 240 blue).",
    )
    hue_max_deg: Number = Field(
        ge=0.0, le=360.0,
        description="Upper hue in degrees; below hue_min_deg the range wraps around 360 (red).",
    )
    saturation_min: Number = Field(
        default=0.4, ge=0.0, le=1.0,
        description="Lower saturation, 0..1 (low values accept greys).",
    )
    saturation_max: Number = Field(
        default=1.0, ge=0.0, le=1.0,
        description="Upper saturation, 0..1.",
    )
    value_min: Number = Field(
        default=0.2, ge=0.0, le=1.0,
        description="Lower value (brightness), 0..1 (low values accept black).",
    )
    value_max: Number = Field(
        default=1.0, ge=0.0, le=1.0,
        description="Upper value, 0..1.",
    )
    annotation_color_bgr: tuple[Integer, Integer, Integer] = Field(
        default=(255, 0, 255),
        description="Colour of the ellipses in the annotated image (Figures 4.7-4.15) (magenta, "
        "Figure 4.7(d)).",
    )

    @model_validator(mode="after")
    def _ranges(self) -> ColorSettings:
        for key in ("saturation", "value"):
            lo, hi = getattr(self, f"{key}_min"), getattr(self, f"{key}_max")
            if lo > hi:
                raise ValueError(f"{key}_min ({lo}) must not exceed {key}_max ({hi})")
        return self


@register_detector
class ColorDetector(Detector):
    """Finds areas of a colour in the colour image (4.2.1)."""

    type_name = "color"
    settings_model = ColorSettings
    image = "color"

    def find_blobs(self, frame: Frame) -> list[Blob]:
        s: ColorSettings = self.settings  # type: ignore[assignment]
        assert frame.color is not None
        small, su, sv = self.downscale(frame.color)
        mask = hsv_mask(
            small, s.hue_min_deg, s.hue_max_deg,
            s.saturation_min, s.saturation_max, s.value_min, s.value_max,
        )
        return self.mask_blobs(mask, s, su, sv)
