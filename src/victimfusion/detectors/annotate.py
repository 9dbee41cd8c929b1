"""Draw detections: each feature as an ellipse in its detector's colour (Figures 4.7-4.15, 5.6).

The base image is the frame's colour image; a thermal-only frame is drawn on
a false-colour rendering of its thermal image (as the thermal camera's
driver publishes one for people, 4.1.2), a depth-only frame on a grey
rendering of its depth.
"""

from __future__ import annotations

from collections.abc import Iterable

import cv2
import numpy as np

from .base import Detection
from .frame import Frame

__all__ = ["base_image", "draw_detections", "thermal_to_bgr", "depth_to_bgr"]


def thermal_to_bgr(thermal: np.ndarray, min_c: float = 15.0, max_c: float = 45.0) -> np.ndarray:
    """A false-colour BGR image of a thermal image (eq. 4.5), ``min_c``..``max_c`` mapped to the
    colour map, cold blue to hot white-yellow."""
    celsius = (thermal.astype(np.float32) - 1000.0) / 10.0  # eq. 4.5
    scaled = np.clip((celsius - min_c) / (max_c - min_c) * 255.0, 0, 255).astype(np.uint8)
    return cv2.applyColorMap(scaled, cv2.COLORMAP_INFERNO)


def depth_to_bgr(depth_m: np.ndarray, max_m: float = 6.0) -> np.ndarray:
    """A grey BGR image of a depth image in metres: near is bright, no reading is black."""
    scaled = np.nan_to_num(255.0 * (1.0 - np.clip(depth_m / max_m, 0.0, 1.0)), nan=0.0)
    return cv2.cvtColor(scaled.astype(np.uint8), cv2.COLOR_GRAY2BGR)


def base_image(frame: Frame) -> np.ndarray:
    """A BGR copy of the frame's best image for drawing on."""
    if frame.color is not None:
        return frame.color.copy()
    if frame.thermal is not None:
        return thermal_to_bgr(frame.thermal)
    assert frame.depth_m is not None
    return depth_to_bgr(frame.depth_m)


def draw_detections(image: np.ndarray, detections: Iterable[Detection]) -> np.ndarray:
    """Draw every feature's blob as an ellipse with its detector's name (in place; returned)."""
    scale = max(image.shape[0] / 480.0, 0.5)
    thickness = max(1, round(2 * scale))
    for detection in detections:
        color = tuple(int(c) for c in detection.color_bgr)
        for blob in detection.blobs:
            center = (round(blob.u), round(blob.v))
            axes = (max(1, round(blob.width_px / 2)), max(1, round(blob.height_px / 2)))
            cv2.ellipse(image, center, axes, blob.angle_deg, 0, 360, color, thickness, cv2.LINE_AA)
            label = detection.detector
            if blob.text is not None:
                label = f"{label}: {blob.text}"
            org = (max(0, center[0] - axes[0]), max(10, center[1] - axes[1] - 4))
            cv2.putText(
                image, label, org, cv2.FONT_HERSHEY_SIMPLEX, 0.4 * scale, color,
                max(1, thickness // 2), cv2.LINE_AA,
            )
    return image
