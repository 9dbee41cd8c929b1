"""Realistic depth-camera noise: turn an ideal depth image into a Kinect-like or stereo-like one.

Detectors that pass on clean synthetic depth can fail on real frames (thesis
4.1.1: the Kinect's depth is a structured-light disparity image). A real RGB-D
camera gives no reading, or a wrong one, in predictable places; this module
reproduces them as pure functions over numpy arrays with a seeded
``numpy.random.Generator``, so tests, benchmarks and a sensor-level simulator
get the same noisy frame for the same seed:

* **Disparity quantisation** (:func:`quantise_depth`): depth comes from a
  disparity measured in sub-pixel steps, so its resolution falls with the
  square of the distance, Δz = q·z² (Kinect: ~1.7 mm at 1 m, ~2.7 cm at 4 m).
* **Axial noise**: Gaussian, σ = σ₁·z² before quantisation.
* **Shadowing** (:func:`shadow_mask`): behind every depth edge, a band that the
  projector (Kinect) or the second camera (stereo) cannot see has no reading;
  it is f·b·(1/z_near − 1/z_far) pixels wide, on the side away from the
  emitter.
* **Edge dropouts** (:func:`edge_mask`): mixed pixels right at depth steps
  are invalid with some probability.
* **Dark and specular surfaces** (:func:`dark_mask`): IR-absorbing black
  surfaces (Kinect) or textureless ones (stereo) give no reading; a mask of
  specular surfaces (glass, metal) can be passed as well.
* **Speckle** (:func:`speckle_mask`): small clumps of dropouts scattered over
  the image, hundreds of invalid components per frame as in real depth.
* **Range**: readings nearer than ``min_range_m`` or farther than
  ``max_range_m`` are invalid.

:func:`add_depth_noise` applies all of them with a :class:`DepthNoise` model
(:data:`KINECT`, :data:`STEREO`); :func:`to_millimetres` gives the 16UC1
image a camera driver publishes (0 = no reading).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Literal

import cv2
import numpy as np

__all__ = [
    "KINECT",
    "STEREO",
    "DepthNoise",
    "add_depth_noise",
    "dark_mask",
    "edge_mask",
    "noisy_depth_mm",
    "quantise_depth",
    "shadow_mask",
    "speckle_mask",
    "to_millimetres",
]


@dataclass(frozen=True)
class DepthNoise:
    """The noise of one kind of depth camera.

    Attributes:
        name: A label (``kinect``, ``stereo``).
        min_range_m: Nearer readings are invalid.
        max_range_m: Farther readings are invalid.
        quantisation_per_m: q of the depth resolution Δz = q·z² (1/m); 0: none.
        sigma_per_m: σ₁ of the axial noise σ = σ₁·z² (1/m); 0: none.
        baseline_m: Distance of emitter (projector, second camera) and camera;
            sets the width of the shadow bands. 0: no shadows.
        shadow_side: Where the shadow falls behind a near object, in the image:
            ``left`` when the emitter sits to the camera's right (Kinect).
        edge_step_m: A depth step larger than this between neighbours is an edge.
        edge_dropout_probability: Chance that a pixel at an edge has no reading.
        speckle_per_megapixel: Clumps of dropouts per million pixels.
        speckle_max_radius_px: Clumps have radii 0 .. this (0: single pixels).
        dark_threshold: Grey values (0-255) of the colour image at or below this
            are dark (IR-absorbing); None: no dark dropouts.
        dark_dropout_probability: Chance that a dark pixel has no reading.
        texture_threshold: Stereo only: pixels whose grey value varies less than
            this (standard deviation in a 7x7 window) have no reading; None: off.
    """

    name: str
    min_range_m: float
    max_range_m: float
    quantisation_per_m: float
    sigma_per_m: float
    baseline_m: float
    shadow_side: Literal["left", "right"]
    edge_step_m: float
    edge_dropout_probability: float
    speckle_per_megapixel: float
    speckle_max_radius_px: int
    dark_threshold: int | None
    dark_dropout_probability: float
    texture_threshold: float | None = None

    def with_(self, **changes: object) -> DepthNoise:
        """A copy with some parameters changed."""
        return replace(self, **changes)  # type: ignore[arg-type]


#: A Kinect-like structured-light camera (projector 7.5 cm right of the IR camera;
#: Khoshelham & Elberink 2012: resolution ~1.5-2 mm at 1 m, ~3 cm at 4 m).
KINECT = DepthNoise(
    name="kinect",
    min_range_m=0.5,
    max_range_m=4.5,
    quantisation_per_m=0.0017,
    sigma_per_m=0.0012,
    baseline_m=0.075,
    shadow_side="left",
    edge_step_m=0.04,
    edge_dropout_probability=0.5,
    speckle_per_megapixel=700.0,
    speckle_max_radius_px=2,
    dark_threshold=35,
    dark_dropout_probability=0.85,
)

#: A stereo camera (12 cm baseline, 1/10 px sub-pixel disparity): coarser far away,
#: blind on textureless surfaces, invalid bands on the left of near objects.
STEREO = DepthNoise(
    name="stereo",
    min_range_m=0.3,
    max_range_m=10.0,
    quantisation_per_m=0.0015,
    sigma_per_m=0.002,
    baseline_m=0.12,
    shadow_side="left",
    edge_step_m=0.05,
    edge_dropout_probability=0.7,
    speckle_per_megapixel=900.0,
    speckle_max_radius_px=3,
    dark_threshold=20,
    dark_dropout_probability=0.6,
    texture_threshold=2.0,
)


def _as_metres(depth: np.ndarray) -> np.ndarray:
    """float64 metres with NaN for no reading, from 16UC1 mm or float metres."""
    if depth.dtype == np.uint16:
        out = depth.astype(np.float64) / 1000.0
        out[depth == 0] = np.nan
        return out
    out = depth.astype(np.float64, copy=True)
    out[~(out > 0.0)] = np.nan  # 0, negative and NaN: no reading
    return out


def quantise_depth(depth_m: np.ndarray, quantisation_per_m: float) -> np.ndarray:
    """Depth measured as a quantised disparity: Δz = q·z² (structured light, stereo).

    The inverse depth 1/z (proportional to disparity) is rounded to steps of
    ``q``; a step of q in 1/z is a step of q·z² in z.

    Args:
        depth_m: Depth in metres, NaN = no reading.
        quantisation_per_m: q in 1/m (0 returns a copy).
    """
    if quantisation_per_m <= 0.0:
        return depth_m.copy()
    with np.errstate(divide="ignore", invalid="ignore"):
        steps = np.maximum(np.round(1.0 / (depth_m * quantisation_per_m)), 1.0)
        return 1.0 / (steps * quantisation_per_m)


def shadow_mask(
    depth_m: np.ndarray, fx: float, baseline_m: float, side: Literal["left", "right"] = "left"
) -> np.ndarray:
    """The pixels the emitter cannot see: the band behind each near object (occlusion).

    With the emitter ``baseline_m`` to the camera's right, a pixel at column u
    with disparity d(u) = fx·b/z lands at u − d(u) in the emitter's view. It is
    hidden when a pixel to its right lands at or left of it (a nearer surface
    covers it): the band is fx·b·(1/z_near − 1/z_far) pixels wide on the left
    of the near object. ``side="right"`` mirrors this.

    Returns:
        A boolean mask of the shadowed pixels (readings that exist but are hidden).
    """
    if baseline_m <= 0.0:
        return np.zeros(depth_m.shape, dtype=bool)
    img = depth_m if side == "left" else depth_m[:, ::-1]
    h, w = img.shape
    with np.errstate(divide="ignore", invalid="ignore"):
        disparity = fx * baseline_m / img
    emitter_u = np.arange(w, dtype=np.float64)[None, :] - disparity
    emitter_u[~np.isfinite(emitter_u)] = np.inf  # no reading: hides nothing
    # Smallest emitter column among the pixels strictly to the right.
    right_min = np.minimum.accumulate(emitter_u[:, ::-1], axis=1)[:, ::-1]
    right_min = np.concatenate([right_min[:, 1:], np.full((h, 1), np.inf)], axis=1)
    hidden = np.isfinite(img) & (emitter_u > right_min)
    return hidden if side == "left" else hidden[:, ::-1]


def edge_mask(depth_m: np.ndarray, step_m: float) -> np.ndarray:
    """Pixels with a 4-neighbour whose depth differs by more than ``step_m`` (mixed pixels)."""
    d = np.nan_to_num(depth_m, nan=0.0)
    edge = np.zeros(d.shape, dtype=bool)
    dv = np.abs(np.diff(d, axis=0)) > step_m
    du = np.abs(np.diff(d, axis=1)) > step_m
    edge[1:] |= dv
    edge[:-1] |= dv
    edge[:, 1:] |= du
    edge[:, :-1] |= du
    return edge & np.isfinite(depth_m)


def speckle_mask(
    shape: tuple[int, int], rng: np.random.Generator, per_megapixel: float, max_radius_px: int
) -> np.ndarray:
    """Small clumps of dropouts: Poisson many centres, each a disc of random radius.

    Returns:
        A boolean mask of the dropped pixels.
    """
    h, w = shape
    mask = np.zeros(shape, dtype=bool)
    n = int(rng.poisson(per_megapixel * h * w / 1e6))
    if n == 0:
        return mask
    us = rng.integers(0, w, n)
    vs = rng.integers(0, h, n)
    radii = rng.integers(0, max_radius_px + 1, n)
    for r in range(max_radius_px + 1):
        pick = radii == r
        if not pick.any():
            continue
        seeds = np.zeros(shape, dtype=np.uint8)
        seeds[vs[pick], us[pick]] = 1
        if r > 0:
            kernel = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * r + 1, 2 * r + 1))
            seeds = cv2.dilate(seeds, kernel)
        mask |= seeds.astype(bool)
    return mask


def dark_mask(
    color_bgr: np.ndarray, dark_threshold: int | None, texture_threshold: float | None = None
) -> np.ndarray:
    """Pixels a depth camera cannot measure from their colour: dark, or (stereo) textureless.

    Args:
        color_bgr: The registered colour image (uint8, BGR).
        dark_threshold: Grey values at or below this are dark; None: none are.
        texture_threshold: Pixels whose grey standard deviation in a 7x7 window
            is below this have no texture to match; None: not tested.
    """
    grey = cv2.cvtColor(color_bgr, cv2.COLOR_BGR2GRAY)
    mask = np.zeros(grey.shape, dtype=bool)
    if dark_threshold is not None:
        mask |= grey <= dark_threshold
    if texture_threshold is not None:
        g = grey.astype(np.float32)
        mean = cv2.blur(g, (7, 7))
        var = cv2.blur(g * g, (7, 7)) - mean * mean
        mask |= np.sqrt(np.maximum(var, 0.0)) < texture_threshold
    return mask


def add_depth_noise(
    depth: np.ndarray,
    fx: float,
    rng: np.random.Generator,
    model: DepthNoise = KINECT,
    color_bgr: np.ndarray | None = None,
    specular_mask: np.ndarray | None = None,
) -> np.ndarray:
    """An ideal depth image as ``model``'s camera would measure it.

    Args:
        depth: Ideal depth: 16UC1 millimetres or float metres (0/NaN = none).
        fx: Focal length in pixels along u (the shadow bands' width).
        rng: The random generator (seed it for reproducible frames).
        model: The camera's noise (:data:`KINECT`, :data:`STEREO`, or your own).
        color_bgr: The registered colour image, for dark/textureless dropouts;
            None skips them.
        specular_mask: Pixels of specular surfaces (glass, polished metal): no
            reading; None: none.

    Returns:
        float32 depth in metres with NaN where there is no reading.

    Raises:
        ValueError: when an image does not have the depth image's size.
    """
    ideal = _as_metres(depth)
    shape = ideal.shape
    for name, img in (("color_bgr", color_bgr), ("specular_mask", specular_mask)):
        if img is not None and img.shape[:2] != shape:
            raise ValueError(f"{name} has shape {img.shape[:2]}, the depth image {shape}")
    invalid = shadow_mask(ideal, fx, model.baseline_m, model.shadow_side)
    if model.edge_dropout_probability > 0.0:
        edges = edge_mask(ideal, model.edge_step_m)
        invalid |= edges & (rng.random(shape) < model.edge_dropout_probability)
    if color_bgr is not None:
        dark = dark_mask(color_bgr, model.dark_threshold, model.texture_threshold)
        invalid |= dark & (rng.random(shape) < model.dark_dropout_probability)
    if specular_mask is not None:
        invalid |= specular_mask.astype(bool)
    invalid |= speckle_mask(shape, rng, model.speckle_per_megapixel, model.speckle_max_radius_px)
    noisy = ideal
    if model.sigma_per_m > 0.0:
        noisy = ideal + rng.standard_normal(shape) * (model.sigma_per_m * ideal * ideal)
    noisy = quantise_depth(noisy, model.quantisation_per_m)
    with np.errstate(invalid="ignore"):
        invalid |= ~((noisy >= model.min_range_m) & (noisy <= model.max_range_m))
    noisy[invalid] = np.nan
    return noisy.astype(np.float32)


def to_millimetres(depth_m: np.ndarray) -> np.ndarray:
    """float metres (NaN = none) → 16UC1 millimetres (0 = none), as camera drivers publish."""
    mm = np.nan_to_num(np.round(np.asarray(depth_m, dtype=np.float64) * 1000.0), nan=0.0)
    return np.clip(mm, 0, 65535).astype(np.uint16)


def noisy_depth_mm(
    depth: np.ndarray,
    fx: float,
    seed: int | np.random.Generator,
    model: DepthNoise = KINECT,
    color_bgr: np.ndarray | None = None,
    specular_mask: np.ndarray | None = None,
) -> np.ndarray:
    """:func:`add_depth_noise` with a seed, as a 16UC1 image (the tests' and benchmarks' form)."""
    rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
    return to_millimetres(add_depth_noise(depth, fx, rng, model, color_bgr, specular_mask))
