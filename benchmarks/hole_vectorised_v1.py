"""The vectorised hole detector before its profile-driven speed-up: a baseline for the benchmark.

A copy of :func:`victimfusion.detectors.hole.find_holes` as it was (one
``cv2.connectedComponentsWithStats``, ``np.where``/``np.bincount`` over the
whole image), same arguments and results; ``bench_detectors.py`` times both
on the same frames and checks that they find the same holes.
"""

from __future__ import annotations

import cv2
import numpy as np

from victimfusion.detectors.blobs import Blob
from victimfusion.detectors.hole import HoleCandidate

__all__ = ["find_holes_v1"]

_SQUARE3 = np.ones((3, 3), np.uint8)
_SQUARE5 = np.ones((5, 5), np.uint8)
_SPECK_DR = np.array([[-3, 3, 0, 0]])
_SPECK_DC = np.array([[0, 0, -3, 3]])


def _gradient_known_v1(depth: np.ndarray, pixel_scale: float) -> tuple[np.ndarray, np.ndarray]:
    """The Sobel gradient magnitude (m per full-resolution pixel; meaningless where not
    known) and whether each pixel and its 8 neighbours have readings."""
    valid = np.isfinite(depth)
    filled = np.where(valid, depth, np.float32(0.0))
    # The 3x3 Sobel kernel sums to 8 times the central difference per pixel.
    scale = pixel_scale / 8.0
    gx = cv2.Sobel(filled, cv2.CV_32F, 1, 0, ksize=3, scale=scale)
    gy = cv2.Sobel(filled, cv2.CV_32F, 0, 1, ksize=3, scale=scale)
    known = cv2.erode(valid.view(np.uint8), _SQUARE3, borderType=cv2.BORDER_REPLICATE)
    return cv2.magnitude(gx, gy), known.view(bool)



def find_holes_v1(
    depth_m: np.ndarray,
    fx: float,
    fy: float,
    gradient_threshold_m_per_px: float,
    min_depth_difference_m: float,
    hole_size_min_m: float,
    hole_size_max_m: float,
    min_area_px: float = 20,
    surround_width_px: int = 6,
    pixel_scale: float = 1.0,
    min_rim_fraction: float = 0.6,
    min_step_fraction: float = 0.8,
    min_contrast: float = 5.0,
) -> list[HoleCandidate]:
    """The holes of a depth image, in its own pixels (4.2.3), vectorised over all areas.

    Args:
        depth_m: Depth in metres, NaN = no reading.
        fx: Focal length along u of this image, in its pixels.
        fy: Focal length along v.
        gradient_threshold_m_per_px: Depth steps are gradients above this, in
            metres per full-resolution pixel.
        min_depth_difference_m: A hole is at least this much deeper than its rim.
        hole_size_min_m: Smallest size (larger side of its box) in metres.
        hole_size_max_m: Largest size in metres.
        min_area_px: Smaller candidates (in this image's pixels) are ignored.
        surround_width_px: Width of the ring whose depth is the surroundings',
            starting 3 pixels out (past the 2-pixel Sobel band of the step), in
            this image's pixels.
        pixel_scale: Size of this image relative to the full-resolution one
            (a downscaled pixel spans ``1/pixel_scale`` full pixels).
        min_rim_fraction: Share of the ring around an area that must be a
            valid surface nearer than it by ``min_depth_difference_m``
            ("completely surrounded", allowing for the shadow band a real
            camera leaves along one side of a hole); missing readings count
            against it.
        min_step_fraction: Share of the valid border pixels that must be a
            jump of ``min_depth_difference_m`` to a neighbour (a step, not a
            slope); pixels next to missing readings are not counted, and the
            test is skipped when fewer than a quarter of the border is left.
        min_contrast: The area's depth below the mean of the ring around it, in
            standard deviations of the ring's depth, must be at least this.

    Returns:
        The holes, in order of their labels (top to bottom).
    """
    depth = depth_m.astype(np.float32, copy=False)
    h, w = depth.shape
    gradient, known = _gradient_known_v1(depth, pixel_scale)  # known: no missing neighbour
    step = gradient > gradient_threshold_m_per_px
    low = (known & ~step).view(np.uint8)
    n, labels, stats, centroids = cv2.connectedComponentsWithStats(low, connectivity=4)
    if n <= 1:
        return []
    x, y = stats[:, cv2.CC_STAT_LEFT], stats[:, cv2.CC_STAT_TOP]
    bw, bh = stats[:, cv2.CC_STAT_WIDTH], stats[:, cv2.CC_STAT_HEIGHT]
    area = stats[:, cv2.CC_STAT_AREA]
    keep = (area >= min_area_px) & (x > 0) & (y > 0) & (x + bw < w) & (y + bh < h)
    keep[0] = False  # label 0: the non-low pixels
    if not keep.any():
        return []
    # Label image with only the candidates (others 0), for the dilations.
    # uint16 when the labels fit (half the memory to dilate), else float32 (exact to 2^24).
    lut = np.where(keep, np.arange(n), 0).astype(np.uint16 if n < 65536 else np.float32)
    cand = np.take(lut, labels)
    # Mean depth of each candidate (all its pixels are valid readings).
    inside_px = cand > 0
    inside_sum = np.bincount(cand[inside_px].astype(np.intp), weights=depth[inside_px],
                             minlength=n)
    inside = inside_sum / np.maximum(area, 1)

    # Everything judged lies around a candidate: one extraction of those pixels.
    width = max(1, int(surround_width_px))
    outer = cv2.dilate(cand, np.ones((2 * width + 5, 2 * width + 5), np.uint8))
    rows, cols = np.nonzero((outer > 0) & (cand == 0))
    lab_outer = outer[rows, cols].astype(np.intp)
    near_depth = depth[rows, cols]

    # (1) The border, non-low pixels next to an area: of those whose readings are all
    # valid, how many are a real discontinuity (a 4-neighbour at least
    # min_depth_difference_m away)? A steep slope (a floor at a grazing angle, a
    # ceiling far away) has a strong gradient too, but no jump between neighbours.
    near3 = cv2.dilate(cand, _SQUARE3)[rows, cols]
    b = (near3 > 0) & known[rows, cols] & (low[rows, cols] == 0)
    br, bc, blab = rows[b], cols[b], near3[b].astype(np.intp)
    # A speck of noisy gradient inside an area (the area on all four sides, 3 px
    # away) is no part of its border.
    ry = np.clip(br[:, None] + _SPECK_DR, 0, h - 1)
    cx = np.clip(bc[:, None] + _SPECK_DC, 0, w - 1)
    inside_speck = (labels[ry, cx] == blab[:, None]).all(axis=1)
    br, bc, blab = br[~inside_speck], bc[~inside_speck], blab[~inside_speck]
    centre = depth[br, bc]
    jump = np.zeros(len(br), dtype=np.float32)
    for dr, dc in ((-1, 0), (1, 0), (0, -1), (0, 1)):  # all valid: these pixels are known
        jump = np.maximum(jump, np.abs(depth[np.clip(br + dr, 0, h - 1),
                                             np.clip(bc + dc, 0, w - 1)] - centre))
    n_known = np.bincount(blab, minlength=n)
    n_jump = np.bincount(blab, weights=jump >= min_depth_difference_m, minlength=n)

    # (2) The rim: a ring 3 .. 2 + surround_width_px pixels out, past the 2-pixel
    # Sobel band of a step and the dropouts a real camera leaves along it. How much
    # of it is a valid surface at least min_depth_difference_m nearer than the area
    # (a step down into it, not up onto an extrusion, nor a border of no readings)?
    r = cv2.dilate(cand, _SQUARE5)[rows, cols] == 0
    lab, ring_depth = lab_outer[r], near_depth[r]
    with np.errstate(invalid="ignore"):
        down = inside[lab] - ring_depth >= min_depth_difference_m  # NaN: False
    n_ring = np.bincount(lab, minlength=n)
    n_down = np.bincount(lab, weights=down, minlength=n)
    near_sum = np.bincount(lab, weights=np.where(down, ring_depth, 0.0), minlength=n)
    # (3) How clearly the area stands out: its depth below the ring's mean in units
    # of the ring's spread (a flat wall around a hole: large; a slope, or a frame of
    # near and far things such as a table's legs in front of a floor: small).
    finite = np.isfinite(ring_depth)
    ring_lab, ring_valid = lab[finite], ring_depth[finite].astype(np.float64)
    n_valid = np.bincount(ring_lab, minlength=n)
    ring_sum = np.bincount(ring_lab, weights=ring_valid, minlength=n)
    ring_sq = np.bincount(ring_lab, weights=ring_valid * ring_valid, minlength=n)
    with np.errstate(invalid="ignore", divide="ignore"):
        rim_fraction = n_down / n_ring
        # Judged only where enough of the border has readings: along a rim of
        # dropouts, a few stray valid pixels say nothing.
        enough = n_known >= 0.5 * (bw + bh)  # a quarter of the box's perimeter
        step_fraction = np.where(enough, n_jump / n_known, 1.0)
        ring_mean = ring_sum / n_valid
        ring_std = np.sqrt(np.maximum(ring_sq / n_valid - ring_mean * ring_mean, 0.0))
        # The spread is at least 0.5 % of the depth (a depth camera's noise and
        # quantisation): a ring of a few equal readings is no certainty.
        contrast = (inside - ring_mean) / np.maximum(ring_std, 0.005 * ring_mean)
        surround = near_sum / n_down
    # The opening spans the area plus the one-pixel Sobel band on each side.
    width_px, height_px = bw + 2.0, bh + 2.0
    size_m = np.maximum(width_px / fx, height_px / fy) * surround
    with np.errstate(invalid="ignore"):
        ok = keep & (n_ring > 0) & (rim_fraction >= min_rim_fraction)
        ok &= (step_fraction >= min_step_fraction) & (contrast >= min_contrast)
        ok &= (size_m >= hole_size_min_m) & (size_m <= hole_size_max_m)
    holes = []
    for i in np.flatnonzero(ok):
        blob = Blob(
            u=float(centroids[i, 0]), v=float(centroids[i, 1]),
            width_px=float(width_px[i]), height_px=float(height_px[i]), area_px=float(area[i]),
        )
        holes.append(HoleCandidate(blob, float(inside[i]), float(surround[i]), float(size_m[i]),
                                   float(rim_fraction[i]), float(step_fraction[i]),
                                   float(contrast[i])))
    return holes
