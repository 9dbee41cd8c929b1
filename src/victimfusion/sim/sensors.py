"""From ray hits to sensor images: colour, 16UC1 depth and thermal (thesis 4.1).

* :func:`color_image`: the texel of each hit, lit by a head lamp
  (``ambient + diffuse·|cos|``), with Gaussian pixel noise; BGR uint8.
* :func:`depth_image`: the hit distance along the optical axis (eq. 4.2's z)
  through a pluggable depth-noise function, as ``16UC1`` millimetres
  (eq. 4.1: value = depth · 1000, 0 = no reading). Surfaces marked
  ``depth_valid: false`` (black, specular) give no reading.
* :func:`thermal_image`: each surface's temperature, blurred by the lens,
  with sensor noise, as the TIM 160's ``value = temperature·10 + 1000``
  (eq. 4.4).

A depth-noise function has the signature ``noisy(depth_m, rng, **params) ->
depth_m`` (float metres in and out, NaN = no reading) and is named in the
scenario (``depth_noise: {model: NAME, ...params}``) as a key of
:data:`DEPTH_NOISE` or as ``package.module:function``, so a fuller Kinect
model plugs in without changing the renderer.
"""

from __future__ import annotations

import importlib
import math
from collections.abc import Callable
from typing import Any

import cv2
import numpy as np

from ..errors import ScenarioError
from ..geometry.thermal import RAW_MAX_CELSIUS, RAW_MIN_CELSIUS, celsius_to_raw
from .render import Hits

__all__ = [
    "DEPTH_NOISE",
    "basic_depth_noise",
    "color_image",
    "depth_image",
    "depth_noise_function",
    "ideal_depth",
    "thermal_image",
]

DepthNoise = Callable[..., np.ndarray]


def basic_depth_noise(
    depth_m: np.ndarray,
    rng: np.random.Generator,
    *,
    min_range_m: float = 0.5,
    max_range_m: float = 6.0,
    focal_px: float = 580.0,
    baseline_m: float = 0.075,
    subpixel: float = 0.125,
    sigma_disparity_px: float = 0.05,
) -> np.ndarray:
    """A MINIMAL built-in stand-in for a Kinect depth model: range limits and quantisation.

    The structured-light Kinect measures disparity ``d = f·b / z`` in steps
    of ``subpixel`` pixels, so depth comes in steps of about
    ``subpixel · z² / (f·b)`` (2.9 mm at 1 m, 4.6 cm at 4 m); a little
    Gaussian disparity noise is added before rounding. Readings outside
    ``min_range_m`` .. ``max_range_m`` (4.1.1: about 0.7-6 m) are dropped.
    Shadows at depth edges and speckle are NOT modelled here; plug in a
    fuller model through ``depth_noise: {model: package.module:function}``.

    Args:
        depth_m: Depth in metres, NaN = no reading.
        rng: The random generator.
        min_range_m: Nearest reading.
        max_range_m: Farthest reading.
        focal_px: Focal length of the IR camera in pixels.
        baseline_m: Projector-camera baseline.
        subpixel: Disparity step in pixels.
        sigma_disparity_px: Disparity noise (standard deviation) in pixels.

    Returns:
        Depth in metres (float32), NaN = no reading.
    """
    fb = focal_px * baseline_m
    with np.errstate(divide="ignore", invalid="ignore"):
        disparity = fb / depth_m
        if sigma_disparity_px > 0.0:
            disparity += np.float32(sigma_disparity_px) * rng.standard_normal(
                depth_m.shape, dtype=np.float32
            )
        disparity = np.round(disparity / subpixel) * subpixel
        out = (fb / disparity).astype(np.float32)
        out[~((out >= min_range_m) & (out <= max_range_m))] = np.nan
    return out


def ideal_depth(depth_m: np.ndarray, rng: np.random.Generator, **_: Any) -> np.ndarray:
    """No noise at all (for tests with exact depths)."""
    return depth_m.astype(np.float32)


def _camera_model_noise(model_name: str) -> DepthNoise:
    def noise(depth_m: np.ndarray, rng: np.random.Generator, *, focal_px: float = 580.0,
              **_: Any) -> np.ndarray:
        from . import depth_noise

        model = getattr(depth_noise, model_name)
        return depth_noise.add_depth_noise(depth_m, focal_px, rng, model)

    noise.__doc__ = (
        f"The {model_name.lower()}-like depth camera of :mod:`victimfusion.sim.depth_noise` "
        "(shadows at depth edges, edge dropouts, speckle, axial noise, quantisation, range)."
    )
    return noise


#: Depth-noise models by name: ``kinect`` and ``stereo`` are the cameras of
#: :mod:`victimfusion.sim.depth_noise`; ``basic`` only quantises and limits range.
DEPTH_NOISE: dict[str, DepthNoise] = {
    "kinect": _camera_model_noise("KINECT"),
    "stereo": _camera_model_noise("STEREO"),
    "basic": basic_depth_noise,
    "ideal": ideal_depth,
}


def depth_noise_function(name: str, where: str = "depth_noise.model") -> DepthNoise:
    """The noise function ``name``: a key of :data:`DEPTH_NOISE` or ``package.module:function``.

    Raises:
        ScenarioError: unknown name, module or function, naming ``where``.
    """
    if name in DEPTH_NOISE:
        return DEPTH_NOISE[name]
    if ":" in name:
        module_name, _, attr = name.partition(":")
        try:
            module = importlib.import_module(module_name)
            function = getattr(module, attr)
        except (ImportError, AttributeError) as exc:
            raise ScenarioError(f"{where} = {name!r}: cannot import it: {exc}") from None
        if not callable(function):
            raise ScenarioError(f"{where} = {name!r}: not a function")
        return function
    raise ScenarioError(
        f"{where} = {name!r}: unknown; accepted: {', '.join(DEPTH_NOISE)} or "
        "package.module:function"
    )


_BANK: dict[str, np.ndarray] = {}


def _noise(rng: np.random.Generator, n: int) -> np.ndarray:
    """``n`` standard-normal values: a random window of a bank drawn once (pixel noise only)."""
    bank = _BANK.get("normal")
    if bank is None or bank.size < 2 * n:
        bank = _BANK["normal"] = np.random.default_rng(0).standard_normal(
            2 * n, dtype=np.float32
        )
    start = int(rng.integers(0, bank.size - n))
    return bank[start : start + n]


def color_image(
    hits: Hits,
    rng: np.random.Generator,
    ambient: float = 0.45,
    noise_sigma: float = 2.0,
) -> np.ndarray:
    """The colour image (BGR uint8) of ``hits``: texels lit by a lamp at the camera."""
    light = (ambient + (1.0 - ambient) * hits.cos).astype(np.float32)
    image = hits.texels() * light[..., None]
    if noise_sigma > 0.0:
        image += np.float32(noise_sigma) * _noise(rng, image.size).reshape(image.shape)
    image += np.float32(0.5)
    return np.clip(image, 0, 255, out=image).astype(np.uint8)


def depth_image(
    hits: Hits,
    rng: np.random.Generator,
    noise: DepthNoise = basic_depth_noise,
    params: dict[str, Any] | None = None,
    max_incidence_deg: float = 78.0,
) -> np.ndarray:
    """The ``16UC1`` depth image (uint16 mm, 0 = no reading, eq. 4.1) of ``hits``.

    Surfaces marked ``depth_valid: false`` and surfaces seen at more than
    ``max_incidence_deg`` from their normal (the projected pattern is too
    stretched to match) give no reading, before ``noise`` is applied.
    """
    depth = hits.depth_m.astype(np.float32)
    hit = hits.surface >= 0
    invalid = np.zeros(depth.shape, bool)
    invalid[hit] = ~hits.scene.depth_valid[hits.surface[hit]]
    invalid |= hit & (hits.cos < math.cos(math.radians(max_incidence_deg)))
    depth[invalid] = np.nan  # dark, specular and grazing surfaces give no reading
    noisy = np.asarray(noise(depth, rng, **(params or {})), dtype=np.float32)
    if noisy.shape != depth.shape:
        raise ScenarioError(
            f"depth noise returned shape {noisy.shape} for an image of shape {depth.shape}"
        )
    with np.errstate(invalid="ignore"):
        mm = np.where(np.isfinite(noisy) & (noisy > 0), np.rint(noisy * 1000.0), 0.0)
    return np.clip(mm, 0, 65535).astype(np.uint16)


def thermal_image(
    hits: Hits,
    rng: np.random.Generator,
    ambient_c: float = 20.0,
    blur_sigma_px: float = 0.7,
    noise_c: float = 0.1,
) -> np.ndarray:
    """The thermal image (uint16, value = °C·10 + 1000, eq. 4.4) of ``hits``.

    Pixels that hit nothing see ``ambient_c``; the lens blurs by a Gaussian of
    ``blur_sigma_px`` pixels; ``noise_c`` is the sensor noise (NETD).
    """
    temp = np.full(hits.surface.shape, ambient_c, np.float32)
    hit = hits.surface >= 0
    temp[hit] = hits.scene.temperature_c[hits.surface[hit]]
    if blur_sigma_px > 0.0:
        temp = cv2.GaussianBlur(temp, (0, 0), blur_sigma_px)
    if noise_c > 0.0:
        temp += np.float32(noise_c) * rng.standard_normal(temp.shape, dtype=np.float32)
    temp = np.clip(temp, RAW_MIN_CELSIUS, RAW_MAX_CELSIUS)
    return celsius_to_raw(temp)  # eq. 4.4

