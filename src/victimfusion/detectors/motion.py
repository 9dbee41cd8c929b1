"""Motion detection in the depth image (thesis 4.2.4, Figure 4.11).

The absolute difference of the current and the previous depth image (both
in metres, only where both have a reading) is thresholded into a mask; the
rest works like the colour detector (opening, closing, segmentation,
placement with the current depth image). Depth is used instead of colour
because it does not see flashing lights, shadows or displays (4.2.4).

A moving camera makes the whole background "move" (4.2.4), so the detector
is gated by a camera-motion check (5.2) by default: while the camera moves,
and for ``camera_still_time_s`` after it stopped, frames are skipped and the
reference image is dropped; the first frame after that becomes the new
reference. A frame without a reference gives no batch (None): the detector
could not have seen motion.

A moving object shows up where it is now and where it was: both areas differ.
"""

from __future__ import annotations

from typing import Literal

import cv2
import numpy as np
from pydantic import Field

from ..settings.types import Integer, Number
from .base import BlobSettings, Detector, DetectorSettings, register_detector
from .blobs import Blob
from .frame import Frame

__all__ = ["MotionDetector", "MotionSettings", "depth_change_mask"]


def depth_change_mask(
    previous_m: np.ndarray, current_m: np.ndarray, threshold_m: float
) -> np.ndarray:
    """Pixels whose depth changed by more than ``threshold_m`` (4.2.4); NaN never counts.

    Returns:
        A uint8 mask, 255 where the depth changed.
    """
    with np.errstate(invalid="ignore"):
        changed = np.abs(current_m - previous_m) > threshold_m  # NaN compares False
    return changed.astype(np.uint8) * np.uint8(255)


class MotionSettings(DetectorSettings, BlobSettings):
    """Settings of the motion detector (4.2.4).

    Attributes:
        depth_change_threshold_m: A pixel moved when its depth changed by more than this.
        max_camera_speed_m_s: Skip frames while the camera moves faster than this
            (5.2); on by default for this detector.
        camera_still_time_s: ... and for this long after it stopped.
    """

    type: Literal["motion"] = Field(
        default="motion",
        description="The detector type (the registry key: color, face, co2, ...).",
    )
    feature_type: str = Field(
        default="motion", pattern=r"^[a-z][a-z0-9_]*$",
        description="The feature type it publishes (face, heat, ...); Table 5.1's \"name of the "
        "detected feature\".",
    )
    depth_change_threshold_m: Number = Field(
        default=0.1, gt=0.0,
        description="A pixel moved when its depth changed by more than this.",
    )
    max_camera_speed_m_s: Number | None = Field(
        default=0.05, ge=0.0,
        description="Skip frames while the camera moves faster than this (5.2); on by default "
        "for this detector.",
    )
    camera_still_time_s: Number = Field(
        default=1.0, ge=0.0,
        description="... and for this long after it stopped.",
    )
    min_area_px: Integer = Field(
        default=200, ge=1,
        description="Areas with fewer pixels are dropped.",
    )
    annotation_color_bgr: tuple[Integer, Integer, Integer] = Field(
        default=(0, 255, 255),
        description="Colour of the ellipses in the annotated image (Figures 4.7-4.15) (yellow, "
        "Figure 4.11(b)).",
    )


@register_detector
class MotionDetector(Detector):
    """Finds areas whose depth changed since the previous frame (4.2.4)."""

    type_name = "motion"
    settings_model = MotionSettings
    image = "depth"

    def __init__(self, settings: MotionSettings) -> None:
        super().__init__(settings)
        self._previous: np.ndarray | None = None

    def reset(self) -> None:
        super().reset()
        self._previous = None

    def on_camera_moving(self, frame: Frame) -> None:
        self._previous = None

    def find_blobs(self, frame: Frame) -> list[Blob] | None:
        s: MotionSettings = self.settings  # type: ignore[assignment]
        assert frame.depth_m is not None
        current, su, sv = self.downscale(frame.depth_m, cv2.INTER_NEAREST)
        previous, self._previous = self._previous, current
        if previous is None or previous.shape != current.shape:
            return None  # no reference yet: could not have seen motion
        mask = depth_change_mask(previous, current, s.depth_change_threshold_m)
        return self.mask_blobs(mask, s, su, sv)
