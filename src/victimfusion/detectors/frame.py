"""The input of every detector: one camera's images at one stamp (thesis 4.1, 5.3, 5.4).

A :class:`Frame` is what one sensor head delivers at one instant: the Kinect
(4.1.1) gives a colour and a registered depth image, the thermal camera
(4.1.2) a thermal image. It carries the camera's intrinsics and its pose in
``map``, and optionally a ray caster over the occupancy map for detectors
without depth (4.1.2, :class:`~victimfusion.detectors.placement.RayCaster`).

Pose convention (REP-103/105): ``pose`` is the pose of the camera's **body**
frame in ``map`` (x forward, y left, z up), the same convention as
``SensorView`` in the FeatureBatch. Pixels are turned into points in the
camera's optical frame (z forward, x right, y down) and from there into
``map`` by :attr:`Frame.optical_to_map` = ``pose ∘ OPTICAL_TO_BODY``. If you
hold the optical frame's pose ``T`` instead, pass ``T.compose(BODY_TO_OPTICAL)``.

Images (DESIGN.md): colour is BGR ``uint8`` (H×W×3); depth is ``16UC1``
(uint16 millimetres, eq. 4.1) or ``32FC1`` (float32 metres), 0 or NaN = no
reading; thermal is ``uint16`` with value = °C·10 + 1000 (eq. 4.4). All images
of a frame have the camera's resolution (colour and depth are registered).
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import numpy as np

from ..errors import DetectorError
from ..geometry.camera import PinholeCamera, depth_to_metres
from ..geometry.transforms import OPTICAL_TO_BODY, Transform
from ..messages import SensorView

__all__ = ["Frame", "check_image"]

_ACCEPTED = {
    "color": "BGR uint8 with shape (height, width, 3)",
    "depth": "uint16 (16UC1, millimetres) or float32 (32FC1, metres) with shape (height, width)",
    "thermal": "uint16 (value = °C·10 + 1000, eq. 4.4) with shape (height, width)",
}


def check_image(kind: str, image: Any, source: str | None = None) -> np.ndarray:
    """Check that ``image`` is a valid ``kind`` image ("color", "depth" or "thermal").

    Raises:
        DetectorError: naming the image (and ``source``, e.g. its file), its
            dtype and shape, and what is accepted.
    """
    where = f"{kind} image" + (f" {source}" if source else "")
    if not isinstance(image, np.ndarray):
        raise DetectorError(
            f"{where}: expected a numpy array, got {type(image).__name__}; accepted: "
            f"{_ACCEPTED[kind]}"
        )
    if kind == "color":
        ok = image.dtype == np.uint8 and image.ndim == 3 and image.shape[2] == 3
    elif kind == "depth":
        ok = image.dtype in (np.uint16, np.float32) and image.ndim == 2
    elif kind == "thermal":
        ok = image.dtype == np.uint16 and image.ndim == 2
    else:  # pragma: no cover - programming error
        raise ValueError(f"unknown image kind {kind!r}")
    if not ok or min(image.shape[:2], default=0) < 1:
        raise DetectorError(
            f"{where}: dtype {image.dtype} with shape {image.shape} is not accepted; "
            f"accepted: {_ACCEPTED[kind]}"
        )
    return image


@dataclass(frozen=True, eq=False)
class Frame:
    """One camera's images at one stamp, with its intrinsics and pose in ``map``.

    Args:
        stamp: Time of the images, in seconds.
        camera: The camera's intrinsics; every image has its width × height.
        pose: Pose of the camera's body frame (x forward, REP-103) in ``map``.
        color: BGR uint8 image, or None.
        depth: Depth image registered to the colour image (uint16 mm or
            float32 m), or None.
        thermal: Thermal image (uint16, eq. 4.4), or None.
        sensor: The sensor's frame name, written to ``FeatureBatch.sensor.frame``.
        raycaster: Anything with ``cast(start, direction, max_range)`` returning a
            hit with ``distance`` (and ``kind``) or None: the occupancy map
            the ray-casting placement (4.1.2) uses. None places features at a
            detector's default distance.
        memo: Results that detectors running on this frame share (two face
            instances with the same cascade settings run the cascade once).

    Raises:
        DetectorError: an image of the wrong dtype/shape, or images whose size
            differs from each other or from the camera's.
    """

    stamp: float
    camera: PinholeCamera
    pose: Transform = field(default_factory=Transform.identity)
    color: np.ndarray | None = None
    depth: np.ndarray | None = None
    thermal: np.ndarray | None = None
    sensor: str = "camera"
    raycaster: Any = None
    memo: dict[Any, Any] = field(default_factory=dict, repr=False, compare=False)

    def __post_init__(self) -> None:
        if not isinstance(self.stamp, numbers.Real) or not math.isfinite(self.stamp):
            raise DetectorError(
                f"frame stamp must be a finite number of seconds, got {self.stamp!r}"
            )
        if not isinstance(self.camera, PinholeCamera):
            raise DetectorError(
                f"frame camera must be a PinholeCamera, got {type(self.camera).__name__}"
            )
        if not isinstance(self.pose, Transform):
            raise DetectorError(
                f"frame pose must be a Transform (the camera body frame in map), "
                f"got {type(self.pose).__name__}"
            )
        sizes = {}
        for kind in ("color", "depth", "thermal"):
            image = getattr(self, kind)
            if image is not None:
                check_image(kind, image)
                sizes[kind] = image.shape[:2]
        if not sizes:
            raise DetectorError("a frame needs at least one image (color, depth or thermal)")
        if "color" in sizes and "depth" in sizes and sizes["color"] != sizes["depth"]:
            raise DetectorError(
                f"color image {self.color.shape} and depth image {self.depth.shape} have "  # type: ignore[union-attr]
                "different sizes; the depth image must be registered to the colour image "
                "(same width and height)"
            )
        wanted = (self.camera.height, self.camera.width)
        for kind, size in sizes.items():
            if size != wanted:
                raise DetectorError(
                    f"{kind} image is {size[1]}x{size[0]} (width x height) but camera "
                    f"{self.camera.name!r} is {wanted[1]}x{wanted[0]}; use the calibration of "
                    "the resolution the images were taken at"
                )

    @property
    def height(self) -> int:
        """Image height in pixels."""
        return self.camera.height

    @property
    def width(self) -> int:
        """Image width in pixels."""
        return self.camera.width

    @cached_property
    def optical_to_map(self) -> Transform:
        """Maps points in the camera's optical frame into ``map`` (eq. 4.3, 4.7)."""
        return self.pose.compose(OPTICAL_TO_BODY)

    @cached_property
    def depth_m(self) -> np.ndarray | None:
        """The depth image in metres (float32), NaN = no reading (eq. 4.1); None without depth."""
        if self.depth is None:
            return None
        return depth_to_metres(self.depth)

    def has(self, image: str) -> bool:
        """Whether the frame holds the image ``"color"``, ``"depth"`` or ``"thermal"``
        (False for kinds a camera does not deliver: ``co2``, ``audio``)."""
        return image in _ACCEPTED and getattr(self, image) is not None

    def sensor_view(self, min_range_m: float, max_range_m: float) -> SensorView:
        """The camera's pose and field of view, for the FeatureBatch (4.3.2)."""
        return SensorView(
            frame=self.sensor,
            position=tuple(float(c) for c in self.pose.position),
            orientation=tuple(float(c) for c in self.pose.orientation),
            fov=self.camera.frustum(min_range_m, max_range_m),
        )
