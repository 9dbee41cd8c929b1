"""Masks to blobs: morphology and segmentation shared by the detectors (thesis 4.2.1).

The colour (4.2.1), motion (4.2.4) and heat (4.2.6) detectors all end the
same way: a binary mask is cleaned with the morphological opening (removes
areas too small) and closing (merges nearby areas) operators [Ser83], then a
segmentation (connected components) finds the remaining areas, and areas
smaller than a minimum are dropped. This module is that shared tail.

Pixel coordinates follow OpenCV/ROS: (u, v) are column and row and (0, 0) is
the centre of the top-left pixel.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import cv2
import numpy as np

__all__ = ["Blob", "clean_mask", "mask_to_blobs", "rescale_blobs", "structuring_element"]


@dataclass(frozen=True)
class Blob:
    """An area found in an image, in pixels: the image-space half of a feature.

    Attributes:
        u: Column of the area's centre (centroid), in pixels.
        v: Row of the area's centre, in pixels.
        width_px: Width of the area (its bounding box, or a code's side), in pixels.
        height_px: Height of the area, in pixels.
        area_px: Number of pixels of the area.
        angle_deg: Rotation of the area's box (drawn ellipse), degrees clockwise
            in the image; 0 for axis-aligned connected components.
        depth_m: A distance along the optical axis the detector measured itself
            (the hole and face detectors), or None to take it from the depth
            image or a ray cast.
        text: Decoded content (QR codes), else None.
    """

    u: float
    v: float
    width_px: float
    height_px: float
    area_px: float
    angle_deg: float = 0.0
    depth_m: float | None = None
    text: str | None = None


def structuring_element(size_px: int) -> np.ndarray | None:
    """An elliptical structuring element of ``size_px`` pixels, None for sizes below 2.

    Even sizes are rounded up to the next odd one: an even element has no
    centre pixel, and OpenCV's opening and closing would shift areas by a pixel.
    """
    if size_px < 2:
        return None
    size = size_px | 1
    return cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (size, size))


def clean_mask(mask: np.ndarray, opening_px: int, closing_px: int) -> np.ndarray:
    """Morphological opening, then closing, of a binary uint8 mask (4.2.1).

    Args:
        mask: A 2D uint8 mask (non-zero = set).
        opening_px: Size of the opening element in pixels: areas thinner than
            this disappear. 0 or 1 disables it.
        closing_px: Size of the closing element in pixels: gaps narrower than
            this are filled, merging nearby areas. 0 or 1 disables it.

    Returns:
        The cleaned mask (0/255, uint8).
    """
    out = mask
    kernel = structuring_element(opening_px)
    if kernel is not None:
        out = cv2.morphologyEx(out, cv2.MORPH_OPEN, kernel)
    kernel = structuring_element(closing_px)
    if kernel is not None:
        out = cv2.morphologyEx(out, cv2.MORPH_CLOSE, kernel)
    return out


def mask_to_blobs(
    mask: np.ndarray, min_area_px: float, opening_px: int = 0, closing_px: int = 0
) -> list[Blob]:
    """The areas of a binary mask as blobs (4.2.1: morphology, then segmentation).

    Args:
        mask: A 2D uint8 (or bool) mask.
        min_area_px: Areas with fewer pixels are dropped.
        opening_px: See :func:`clean_mask`.
        closing_px: See :func:`clean_mask`.

    Returns:
        One :class:`Blob` per remaining 8-connected area, largest first; its
        centre is the centroid and its size the bounding box.
    """
    if mask.dtype != np.uint8:
        mask = mask.astype(np.uint8)
    mask = clean_mask(mask, opening_px, closing_px)
    n, _labels, stats, centroids = cv2.connectedComponentsWithStats(mask, connectivity=8)
    blobs = []
    for i in range(1, n):
        area = int(stats[i, cv2.CC_STAT_AREA])
        if area < min_area_px:
            continue
        blobs.append(
            Blob(
                u=float(centroids[i, 0]),
                v=float(centroids[i, 1]),
                width_px=float(stats[i, cv2.CC_STAT_WIDTH]),
                height_px=float(stats[i, cv2.CC_STAT_HEIGHT]),
                area_px=float(area),
            )
        )
    blobs.sort(key=lambda b: -b.area_px)
    return blobs


def rescale_blobs(blobs: list[Blob], scale_u: float, scale_v: float) -> list[Blob]:
    """Blobs found in an image resized by ``scale_u``×``scale_v``, in full-resolution pixels.

    ``cv2.resize`` maps pixel centres as ``u_small = (u + 0.5)·s − 0.5``; this
    is its inverse, so a blob found at half resolution lands on the same place
    in the full image (Table 5.1, ``use_scaling``).
    """
    if scale_u == 1.0 and scale_v == 1.0:
        return list(blobs)
    return [
        replace(
            b,
            u=(b.u + 0.5) / scale_u - 0.5,
            v=(b.v + 0.5) / scale_v - 0.5,
            width_px=b.width_px / scale_u,
            height_px=b.height_px / scale_v,
            area_px=b.area_px / (scale_u * scale_v),
        )
        for b in blobs
    ]
