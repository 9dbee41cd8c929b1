"""Hole detection in the depth image (thesis 4.2.3, Figure 4.10).

1. The gradient of the depth image (metres) with the Sobel operator, as
   metres of depth change per full-resolution pixel.
2. A threshold makes a binary image of strong gradients (depth steps).
   Pixels without a depth reading count as strong.
3. Areas of low gradient completely surrounded by strong gradient (not
   touching the image border) are candidates: holes or extrusions.
4. A candidate is a hole only if it is deeper than the pixels around it
   (the median depth of a ring outside the step) by a minimum.
5. Its size in metres (at the depth of the surrounding surface, where the
   opening is) must be inside a configured range.

The feature is placed at the centre of the opening (``hole_position:
opening``, the surface around the hole: where the wall and a heat source
behind it meet the occupancy map) or at the depth of what is seen through it
(``inside``, the thesis' depth at the hole's 2D position).
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, replace
from typing import Literal

import cv2
import numpy as np
from pydantic import Field, model_validator

from .base import Detector, DetectorSettings, register_detector
from .blobs import Blob
from .frame import Frame

__all__ = ["HoleCandidate", "HoleDetector", "HoleSettings", "depth_gradient", "find_holes"]


def depth_gradient(depth_m: np.ndarray) -> np.ndarray:
    """Magnitude of the Sobel gradient of a depth image, in metres per pixel (4.2.3).

    NaN (no reading) pixels are replaced by 0 first, so every edge of a
    region without readings has a strong gradient.
    """
    filled = np.nan_to_num(depth_m.astype(np.float32, copy=False), nan=0.0)
    # The 3x3 Sobel kernel sums to 8 times the central difference per pixel.
    gx = cv2.Sobel(filled, cv2.CV_32F, 1, 0, ksize=3, scale=1.0 / 8.0)
    gy = cv2.Sobel(filled, cv2.CV_32F, 0, 1, ksize=3, scale=1.0 / 8.0)
    return cv2.magnitude(gx, gy)


@dataclass(frozen=True)
class HoleCandidate:
    """A hole found by :func:`find_holes`.

    Attributes:
        blob: Its area in the searched image's pixels.
        inside_m: Median depth of the area (what is seen through the hole).
        surround_m: Median depth of the ring around it (the surface with the opening).
        size_m: Larger side of the opening in metres.
    """

    blob: Blob
    inside_m: float
    surround_m: float
    size_m: float


def _median(values: np.ndarray) -> float:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        return float(np.nanmedian(values)) if values.size else math.nan


def find_holes(
    depth_m: np.ndarray,
    fx: float,
    fy: float,
    gradient_threshold_m_per_px: float,
    min_depth_difference_m: float,
    hole_size_min_m: float,
    hole_size_max_m: float,
    min_area_px: float = 20,
    surround_width_px: int = 4,
    pixel_scale: float = 1.0,
) -> list[HoleCandidate]:
    """The holes of a depth image, in its own pixels (4.2.3).

    Args:
        depth_m: Depth in metres, NaN = no reading.
        fx: Focal length along u of this image, in its pixels.
        fy: Focal length along v.
        gradient_threshold_m_per_px: Depth steps are gradients above this, in
            metres per full-resolution pixel.
        min_depth_difference_m: A hole is at least this much deeper than its surroundings.
        hole_size_min_m: Smallest size (larger side of its box) in metres.
        hole_size_max_m: Largest size in metres.
        min_area_px: Smaller candidates (in this image's pixels) are ignored.
        surround_width_px: Width of the ring whose depth is the surroundings'.
        pixel_scale: Size of this image relative to the full-resolution one
            (a downscaled pixel spans ``1/pixel_scale`` full pixels).
    """
    valid = np.isfinite(depth_m)
    gradient = depth_gradient(depth_m) * pixel_scale  # m per full-resolution pixel
    strong = (gradient > gradient_threshold_m_per_px) | ~valid
    low = (~strong).astype(np.uint8)
    n, labels, stats, centroids = cv2.connectedComponentsWithStats(low, connectivity=4)
    h, w = depth_m.shape
    margin = surround_width_px + 3
    ring_kernel = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * margin + 1, 2 * margin + 1))
    holes = []
    for i in range(1, n):
        x, y, bw, bh, area = stats[i]
        if area < min_area_px:
            continue
        if x == 0 or y == 0 or x + bw == w or y + bh == h:
            continue  # touches the border: not completely enclosed
        x0, y0 = max(x - margin, 0), max(y - margin, 0)
        x1, y1 = min(x + bw + margin, w), min(y + bh + margin, h)
        region = labels[y0:y1, x0:x1] == i
        depth_roi = depth_m[y0:y1, x0:x1]
        ring = cv2.dilate(region.astype(np.uint8), ring_kernel).astype(bool)
        ring &= ~region & ~strong[y0:y1, x0:x1]
        inside = _median(depth_roi[region])
        surround = _median(depth_roi[ring])
        if not (math.isfinite(inside) and math.isfinite(surround)):
            continue
        if inside - surround < min_depth_difference_m:
            continue  # an extrusion, or a flat patch
        # The opening spans the area plus the one-pixel Sobel band on each side.
        width_px, height_px = bw + 2.0, bh + 2.0
        size_m = max(width_px / fx, height_px / fy) * surround
        if not hole_size_min_m <= size_m <= hole_size_max_m:
            continue
        blob = Blob(
            u=float(centroids[i, 0]), v=float(centroids[i, 1]),
            width_px=width_px, height_px=height_px, area_px=float(area),
        )
        holes.append(HoleCandidate(blob, inside, surround, size_m))
    return holes


class HoleSettings(DetectorSettings):
    """Settings of the hole detector (4.2.3).

    Attributes:
        gradient_threshold_m_per_px: Depth steps are Sobel gradients above this,
            in metres per full-resolution pixel.
        min_depth_difference_m: How much deeper than its surroundings a hole must be.
        hole_size_min_m: Smallest hole (larger side) in metres.
        hole_size_max_m: Largest hole in metres.
        min_area_px: Candidates with fewer full-resolution pixels are ignored.
        surround_width_px: Width of the ring around a candidate whose depth is
            compared, full-resolution pixels.
        hole_position: ``opening`` (at the depth of the surrounding surface) or
            ``inside`` (at the depth seen through the hole).
    """

    type: Literal["hole"] = "hole"
    feature_type: str = Field(default="hole", pattern=r"^[a-z][a-z0-9_]*$")
    gradient_threshold_m_per_px: float = Field(default=0.03, gt=0.0)
    min_depth_difference_m: float = Field(default=0.05, ge=0.0)
    hole_size_min_m: float = Field(default=0.05, gt=0.0)
    hole_size_max_m: float = Field(default=0.8, gt=0.0)
    min_area_px: int = Field(default=30, ge=1)
    surround_width_px: int = Field(default=6, ge=1, le=50)
    hole_position: Literal["opening", "inside"] = "opening"
    annotation_color_bgr: tuple[int, int, int] = (255, 0, 0)  # blue, Figure 4.10(d)

    @model_validator(mode="after")
    def _sizes(self) -> HoleSettings:
        if self.hole_size_min_m > self.hole_size_max_m:
            raise ValueError(
                f"hole_size_min_m ({self.hole_size_min_m}) must not exceed hole_size_max_m "
                f"({self.hole_size_max_m})"
            )
        return self


@register_detector
class HoleDetector(Detector):
    """Finds holes (deeper areas enclosed by depth steps) in the depth image (4.2.3)."""

    type_name = "hole"
    settings_model = HoleSettings
    image = "depth"

    def find_blobs(self, frame: Frame) -> list[Blob]:
        s: HoleSettings = self.settings  # type: ignore[assignment]
        assert frame.depth_m is not None
        small, su, sv = self.downscale(frame.depth_m, cv2.INTER_NEAREST)
        holes = find_holes(
            small,
            frame.camera.fx * su,
            frame.camera.fy * sv,
            s.gradient_threshold_m_per_px,
            s.min_depth_difference_m,
            s.hole_size_min_m,
            s.hole_size_max_m,
            min_area_px=self.min_area_scaled(s.min_area_px, su, sv),
            surround_width_px=max(1, round(s.surround_width_px * su)),
            pixel_scale=su,
        )
        blobs = []
        for hole in holes:
            depth = hole.surround_m if s.hole_position == "opening" else hole.inside_m
            blobs.append(replace(hole.blob, depth_m=depth))
        return self.upscale_blobs(blobs, su, sv)

