"""The hole detector before it became robust to missing depth: the benchmark's baseline.

This is ``find_holes`` (thesis 4.2.3) as it was: pixels without a reading
count as depth steps, and every enclosed area goes through a Python loop with
a dilation and two ``nanmedian`` calls. Kept only to measure the new
:func:`victimfusion.detectors.hole.find_holes` against it on the same frames.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass

import cv2
import numpy as np

from victimfusion.detectors.blobs import Blob

__all__ = ["find_holes_loop"]


def depth_gradient_zero_filled(depth_m: np.ndarray) -> np.ndarray:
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


def find_holes_loop(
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
    gradient = depth_gradient_zero_filled(depth_m) * pixel_scale  # m per full-resolution pixel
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
