"""Hole detection in the depth image (thesis 4.2.3, Figure 4.10), robust to missing depth.

1. The gradient of the depth image (metres) with the Sobel operator, as
   metres of depth change per full-resolution pixel.
2. A threshold makes a binary image of strong gradients (depth steps). A
   pixel without a reading, or next to one, is *unknown*: neither a step nor
   a smooth surface (a real depth camera has hundreds of such dropouts per
   frame, at edges, on dark and shiny surfaces; calling them steps makes a
   hole of every dropout-enclosed patch).
3. The connected areas of valid, low gradient that do not touch the image
   border are candidates: holes or extrusions.
4. A candidate is a hole only if it is deeper than a closed rim of *valid*
   readings (the thesis: "completely surrounded", "higher depth values"):

   a. the ring 3 .. 2 + ``surround_width_px`` pixels around it (past the
      Sobel band of the step and the dropouts a camera leaves along it) is,
      over at least ``min_rim_fraction`` of its pixels, a valid surface at
      least ``min_depth_difference_m`` nearer than the candidate's mean
      depth. Missing readings count against it, so an area enclosed by
      dropouts is never a hole, and neither is an extrusion (its
      surroundings are deeper);
   b. at least ``min_step_fraction`` of its valid border pixels are a jump of
      ``min_depth_difference_m`` to a neighbour: a step, not a steep slope
      (a floor seen at a grazing angle under a table has a strong gradient,
      but no jump);
   c. its depth lies ``min_contrast`` standard deviations of the ring's
      depth below the ring's mean (a flat wall around a hole: far more; a
      frame of near and far things: less).
5. Its size in metres (at the depth of the surrounding surface, where the
   opening is) must be inside a configured range.

Every step works on the whole image at once: one labelling
(``cv2.connectedComponentsWithStats``), the pixels around all candidates
from one dilation of the label image, and per-area sums with
``np.bincount``; there is no loop over areas, so a frame with 250 dropout
areas costs what a clean one does. With ``use_scaling`` the detector
searches an image downscaled by the mean of the valid readings
(:func:`downscale_depth`).

The feature is placed at the centre of the opening (``hole_position:
opening``, the surface around the hole: where the wall and a heat source
behind it meet the occupancy map) or at the depth of what is seen through it
(``inside``, the thesis' depth at the hole's 2D position).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, replace
from typing import Literal

import cv2
import numpy as np
from pydantic import Field, model_validator

from ..errors import DetectorError
from ..settings.types import Integer, Number
from .base import Detector, DetectorSettings, register_detector
from .blobs import Blob
from .frame import Frame

__all__ = [
    "HoleCandidate",
    "HoleDetector",
    "HoleSettings",
    "depth_gradient",
    "downscale_depth",
    "find_holes",
]

_SQUARE3 = np.ones((3, 3), np.uint8)
_SQUARE5 = np.ones((5, 5), np.uint8)
_SPECK_DR = np.array([[-3, 3, 0, 0]])
_SPECK_DC = np.array([[0, 0, -3, 3]])


def depth_gradient(depth_m: np.ndarray, pixel_scale: float = 1.0) -> np.ndarray:
    """Magnitude of the Sobel gradient of a depth image in metres per pixel (4.2.3).

    Pixels whose 3x3 neighbourhood holds a pixel without a reading get NaN: no
    reading is *unknown*, neither a depth step nor a smooth surface.

    Args:
        depth_m: Depth in metres, NaN = no reading.
        pixel_scale: Size of this image relative to the full-resolution one;
            the gradient is returned per full-resolution pixel.

    Returns:
        float32 metres per full-resolution pixel, NaN where unknown.
    """
    gradient, known = _gradient_known(depth_m.astype(np.float32, copy=False), pixel_scale)
    gradient[~known] = np.nan
    return gradient


def _gradient_known(depth: np.ndarray, pixel_scale: float) -> tuple[np.ndarray, np.ndarray]:
    """The Sobel gradient magnitude (m per full-resolution pixel; meaningless where not
    known) and whether each pixel and its 8 neighbours have readings."""
    valid_u8 = np.isfinite(depth).view(np.uint8)
    # The 3x3 Sobel kernel sums to 8 times the central difference per pixel. It
    # runs on the depth as it is: a missing reading (NaN) spoils only the 3x3
    # neighbourhood around it, exactly the pixels that are not known.
    scale = pixel_scale / 8.0
    gx = cv2.Sobel(depth, cv2.CV_32F, 1, 0, ksize=3, scale=scale)
    gy = cv2.Sobel(depth, cv2.CV_32F, 0, 1, ksize=3, scale=scale)
    known = cv2.erode(valid_u8, _SQUARE3, borderType=cv2.BORDER_REPLICATE)
    return cv2.magnitude(gx, gy), known.view(bool)


def downscale_depth(depth_m: np.ndarray, width: int, height: int) -> np.ndarray:
    """A depth image resized to ``width`` x ``height`` by the mean of the valid readings.

    Each small pixel is the mean of the readings it covers (INTER_AREA over the
    valid ones); it has no reading when fewer than half of them do. Averaging
    lowers a real camera's noise and fills single dropouts, which nearest-pixel
    resizing (``use_scaling`` of the other depth detectors) keeps.
    """
    depth = depth_m.astype(np.float32, copy=False)
    valid = np.isfinite(depth)
    filled = np.where(valid, depth, np.float32(0.0))
    total = cv2.resize(filled, (width, height), interpolation=cv2.INTER_AREA)
    share = cv2.resize(valid.astype(np.float32), (width, height), interpolation=cv2.INTER_AREA)
    with np.errstate(invalid="ignore", divide="ignore"):
        out = total / share
    out[share < 0.5] = np.nan
    return out


@dataclass(frozen=True)
class HoleCandidate:
    """A hole found by :func:`find_holes`.

    Attributes:
        blob: Its area in the searched image's pixels.
        inside_m: Mean depth of the area (what is seen through the hole).
        surround_m: Mean depth of the near side of its rim (the surface with the opening).
        size_m: Larger side of the opening in metres.
        rim_fraction: Share of the ring around it that is a valid surface nearer
            than it by the minimum depth difference.
        step_fraction: Share of its valid border pixels that are a jump of the
            minimum depth difference (a step, not a slope).
        contrast: Its depth below the ring's mean in the ring's standard deviations.
    """

    blob: Blob
    inside_m: float
    surround_m: float
    size_m: float
    rim_fraction: float = 1.0
    step_fraction: float = 1.0
    contrast: float = math.inf


def find_holes(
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
    backend: str = "auto",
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
        backend: How the per-area sums are made: ``numba`` (one compiled pass
            over the image for the areas, one for the band around them),
            ``numpy`` (gathers and ``np.bincount``) or ``auto`` (numba when it
            is installed). Both give the same holes.

    Returns:
        The holes, in order of their labels (top to bottom).

    Raises:
        DetectorError: An unknown backend, or ``numba`` without numba.
    """
    depth = depth_m.astype(np.float32, copy=False)
    h, w = depth.shape
    gradient, known = _gradient_known(depth, pixel_scale)  # known: no missing neighbour
    # The masks with OpenCV's element-wise operations (uint8 0/255): a few times
    # faster than numpy's boolean arrays on a 640x480 frame.
    step = cv2.compare(gradient, float(gradient_threshold_m_per_px), cv2.CMP_GT)
    low = cv2.bitwise_and(known.view(np.uint8), cv2.bitwise_not(step))
    # Areas touching the image border are never candidates: a one-pixel frame of
    # low pixels around the image joins them all into one area, the frame's, which
    # is labelled first (label 1).
    padded = cv2.copyMakeBorder(low, 1, 1, 1, 1, cv2.BORDER_CONSTANT, value=1)
    n, labels_padded = cv2.connectedComponents(padded, connectivity=4, ltype=cv2.CV_32S)
    labels = labels_padded[1:-1, 1:-1]
    candidates, rim_sums = _stages(backend)
    area, x, y, x_end, y_end, sum_u, sum_v, sum_depth, keep, cand = candidates(
        labels, depth, n, float(min_area_px))
    if not keep.any():
        return []
    bw, bh = x_end - x + 1, y_end - y + 1
    with np.errstate(invalid="ignore", divide="ignore"):
        centroids = np.stack([sum_u / area, sum_v / area], axis=1)
        inside = sum_depth / np.maximum(area, 1)  # all pixels of a candidate are readings

    # Everything judged lies around a candidate, inside one dilation of them all.
    width = max(1, int(surround_width_px))
    outer = cv2.dilate(cand, np.ones((2 * width + 5, 2 * width + 5), np.uint8))
    near3 = cv2.dilate(cand, _SQUARE3)  # the border: next to a candidate
    near5 = cv2.dilate(cand, _SQUARE5)  # the ring starts outside this
    args = (labels, cand, outer, near3, near5, low, known, depth, inside,
            float(min_depth_difference_m), n)
    rim = rim_sums(*args)
    n_known, n_jump, n_ring, n_down, n_valid, near_sum, ring_sum, ring_sq = rim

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


@functools.cache
def _stages(backend: str):
    """The two per-area stages for ``backend``: (candidates, rim sums), numba or numpy."""
    if backend not in ("auto", "numpy", "numba"):
        raise DetectorError(f"hole backend {backend!r} is not known; accepted: auto, numpy, numba")
    if backend == "numpy":
        return _candidates_numpy, _rim_sums_numpy
    try:
        from . import _hole_numba
    except ImportError as exc:
        if backend == "numba":
            raise DetectorError(f"hole backend 'numba' needs numba ({exc})") from exc
        return _candidates_numpy, _rim_sums_numpy

    def candidates(labels: np.ndarray, depth: np.ndarray, n: int, min_area_px: float):
        sums = _hole_numba.area_sums(labels, depth, n)
        keep = _keep(sums[0], min_area_px)
        return (*sums, keep, _hole_numba.paint(labels, _candidate_values(keep, n)))

    return candidates, _hole_numba.rim_sums


def _keep(area: np.ndarray, min_area_px: float) -> np.ndarray:
    """The candidates: labels above 1 (0: the non-low pixels; 1: the areas at the
    border) with at least ``min_area_px`` pixels."""
    keep = area >= min_area_px
    keep[:2] = False
    return keep


def _candidate_values(keep: np.ndarray, n: int) -> np.ndarray:
    """Each label's value in the candidates' label image: itself if kept, else 0.

    uint16 when the labels fit (half the memory to dilate), else float32 (exact to 2^24).
    """
    return np.where(keep, np.arange(n), 0).astype(np.uint16 if n < 65536 else np.float32)


def _candidates_numpy(labels: np.ndarray, depth: np.ndarray, n: int, min_area_px: float):
    """Area, box, sums and the candidates' label image, from the candidates' own pixels.

    OpenCV's statistics pass costs more than the labelling itself and runs over
    every pixel; here the statistics come from the pixels of labels above 1
    only, a few percent of the image.
    """
    h, w = labels.shape
    points = cv2.findNonZero(cv2.compare(labels, 1, cv2.CMP_GT))  # (x, y), row-major order
    if points is None:
        points = np.zeros((0, 2), np.int32)
    points = points.reshape(-1, 2)
    c_rows, c_cols = points[:, 1], points[:, 0]
    c_lab = labels[c_rows, c_cols].astype(np.intp)
    area = np.bincount(c_lab, minlength=n)
    keep = _keep(area, min_area_px)
    # Same dtype as the coordinates (int32): ufunc.at has a fast path only then.
    x = np.full(n, w, c_cols.dtype)
    y = np.full(n, h, c_cols.dtype)
    x_end = np.zeros(n, c_cols.dtype)
    y_end = np.zeros(n, c_cols.dtype)
    np.minimum.at(x, c_lab, c_cols)
    np.minimum.at(y, c_lab, c_rows)
    np.maximum.at(x_end, c_lab, c_cols)
    np.maximum.at(y_end, c_lab, c_rows)
    sum_u = np.bincount(c_lab, weights=c_cols, minlength=n)
    sum_v = np.bincount(c_lab, weights=c_rows, minlength=n)
    mine = keep[c_lab]
    c_rows, c_cols, c_lab = c_rows[mine], c_cols[mine], c_lab[mine]
    values = _candidate_values(keep, n)
    cand = np.zeros((h, w), values.dtype)
    cand[c_rows, c_cols] = values[c_lab]
    sum_depth = np.bincount(c_lab, weights=depth[c_rows, c_cols], minlength=n)
    return area, x, y, x_end, y_end, sum_u, sum_v, sum_depth, keep, cand


def _rim_sums_numpy(labels, cand, outer, near3_image, near5_image, low, known, depth, inside,
                    min_depth_difference_m, n):
    """The border and rim sums of every candidate from the gathered pixels around them.

    See :func:`victimfusion.detectors._hole_numba.rim_sums` for what they are.
    """
    h, w = cand.shape
    around = cv2.bitwise_and(cv2.compare(outer, 0, cv2.CMP_GT), cv2.compare(cand, 0, cv2.CMP_EQ))
    points = cv2.findNonZero(around)  # (x, y) in row-major order, as np.nonzero
    if points is None:
        points = np.zeros((0, 2), np.int32)
    points = points.reshape(-1, 2)
    rows, cols = points[:, 1], points[:, 0]
    lab_outer = outer[rows, cols].astype(np.intp)
    near_depth = depth[rows, cols]

    # (1) The border, non-low pixels next to an area: of those whose readings are all
    # valid, how many are a real discontinuity (a 4-neighbour at least
    # min_depth_difference_m away)? A steep slope (a floor at a grazing angle, a
    # ceiling far away) has a strong gradient too, but no jump between neighbours.
    near3 = near3_image[rows, cols]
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
    n_jump = np.bincount(blab, weights=jump >= np.float32(min_depth_difference_m), minlength=n)

    # (2) The rim: a ring 3 .. 2 + surround_width_px pixels out, past the 2-pixel
    # Sobel band of a step and the dropouts a real camera leaves along it. How much
    # of it is a valid surface at least min_depth_difference_m nearer than the area
    # (a step down into it, not up onto an extrusion, nor a border of no readings)?
    r = near5_image[rows, cols] == 0
    lab, ring_depth = lab_outer[r], near_depth[r]
    with np.errstate(invalid="ignore"):
        down = inside[lab] - ring_depth >= min_depth_difference_m  # NaN: False
    n_ring = np.bincount(lab, minlength=n)
    n_down = np.bincount(lab, weights=down, minlength=n)
    near_sum = np.bincount(lab, weights=np.where(down, ring_depth, 0.0), minlength=n)
    # (3) The ring's valid depths, for how clearly the area stands out: its depth
    # below the ring's mean in units of the ring's spread (a flat wall around a
    # hole: large; a slope, or a frame of near and far things such as a table's
    # legs in front of a floor: small).
    finite = np.isfinite(ring_depth)
    ring_lab, ring_valid = lab[finite], ring_depth[finite].astype(np.float64)
    n_valid = np.bincount(ring_lab, minlength=n)
    ring_sum = np.bincount(ring_lab, weights=ring_valid, minlength=n)
    ring_sq = np.bincount(ring_lab, weights=ring_valid * ring_valid, minlength=n)
    return n_known, n_jump, n_ring, n_down, n_valid, near_sum, ring_sum, ring_sq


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
            the surroundings', starting 3 pixels out (past the Sobel band of
            the step), in full-resolution pixels.
        min_rim_fraction: Share of that ring that must be a valid surface
            nearer than the candidate by ``min_depth_difference_m`` (1.0:
            completely surrounded, as the thesis; a real camera's shadow band
            hides about one side).
        min_step_fraction: Share of a candidate's valid border pixels that must
            be a jump of ``min_depth_difference_m`` to a neighbour (a step, not a
            steep slope such as a floor seen at a grazing angle).
        min_contrast: A hole's depth below the mean of the ring around it, in
            standard deviations of the ring's depth (at least 0.5 % of it).
        max_range_m: Openings farther than this are not reported (beyond it a
            depth camera's noise makes holes of plateaus).
        hole_position: ``opening`` (at the depth of the surrounding surface) or
            ``inside`` (at the depth seen through the hole).
    """

    type: Literal["hole"] = Field(
        default="hole",
        description="The detector type (the registry key: color, face, co2, ...).",
    )
    feature_type: str = Field(
        default="hole", pattern=r"^[a-z][a-z0-9_]*$",
        description="The feature type it publishes (face, heat, ...); Table 5.1's \"name of the "
        "detected feature\".",
    )
    gradient_threshold_m_per_px: Number = Field(
        default=0.03, gt=0.0,
        description="Depth steps are Sobel gradients above this, in metres per full-resolution "
        "pixel.",
    )
    min_depth_difference_m: Number = Field(
        default=0.05, ge=0.0,
        description="How much deeper than its surroundings a hole must be.",
    )
    hole_size_min_m: Number = Field(
        default=0.05, gt=0.0,
        description="Smallest hole (larger side) in metres.",
    )
    hole_size_max_m: Number = Field(
        default=0.8, gt=0.0,
        description="Largest hole in metres.",
    )
    min_area_px: Integer = Field(
        default=30, ge=1,
        description="Candidates with fewer full-resolution pixels are ignored.",
    )
    surround_width_px: Integer = Field(
        default=6, ge=1, le=50,
        description="Width of the ring around a candidate whose depth is the surroundings', "
        "starting 3 pixels out (past the Sobel band of the step), in full-resolution"
        " pixels.",
    )
    min_rim_fraction: Number = Field(
        default=0.6, gt=0.0, le=1.0,
        description="Share of that ring that must be a valid surface nearer than the candidate "
        "by min_depth_difference_m (1.0: completely surrounded, as the thesis; a "
        "real camera's shadow band hides about one side).",
    )
    min_step_fraction: Number = Field(
        default=0.8, ge=0.0, le=1.0,
        description="Share of a candidate's valid border pixels that must be a jump of "
        "min_depth_difference_m to a neighbour (a step, not a steep slope such as a "
        "floor seen at a grazing angle).",
    )
    min_contrast: Number = Field(
        default=5.0, ge=0.0,
        description="A hole's depth below the mean of the ring around it, in standard deviations"
        " of the ring's depth (at least 0.5 % of it).",
    )
    hole_position: Literal["opening", "inside"] = Field(
        default="opening",
        description="opening (at the depth of the surrounding surface) or inside (at the depth "
        "seen through the hole).",
    )
    annotation_color_bgr: tuple[Integer, Integer, Integer] = Field(
        default=(255, 0, 0),
        description="Colour of the ellipses in the annotated image (Figures 4.7-4.15) (blue, "
        "Figure 4.10(d)).",
    )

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
        small, su, sv = frame.depth_m, 1.0, 1.0
        if self.scale != 1.0:
            h, w = frame.depth_m.shape
            ws, hs = max(1, round(w * self.scale)), max(1, round(h * self.scale))
            small, su, sv = downscale_depth(frame.depth_m, ws, hs), ws / w, hs / h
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
            min_rim_fraction=s.min_rim_fraction,
            min_step_fraction=s.min_step_fraction,
            min_contrast=s.min_contrast,
        )
        blobs = []
        for hole in holes:
            if not s.min_range_m <= hole.surround_m <= s.max_range_m:
                continue  # an opening beyond the detector's range (its field of view, 4.3.2)
            depth = hole.surround_m if s.hole_position == "opening" else hole.inside_m
            blobs.append(replace(hole.blob, depth_m=depth))
        return self.upscale_blobs(blobs, su, sv)

