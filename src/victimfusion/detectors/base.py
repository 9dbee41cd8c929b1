"""The detector framework: shared settings (Table 5.1), the Detector base, the registry.

Every detector (4.2) is configured by a frozen pydantic model whose shared
fields are those of Table 5.1 (``name``, ``type``, ``frame_rate``,
``use_scaling``, ``probability_seen``, ``probability_unseen``) plus a few more
every detector needs (the feature type it publishes, the field of view it
reports, an optional camera-motion gate), and its own parameters. Several
instances of one type can run side by side with different parameters (5.3:
"some feature detectors can run multiple times with different parameters").

A :class:`Detector` is a plain synchronous object: :meth:`Detector.detect`
takes a :class:`~victimfusion.detectors.frame.Frame` and returns a
:class:`~victimfusion.messages.FeatureBatch` (empty when nothing was found:
"the sensor looked and saw nothing", 4.3.2), or None when the frame was
skipped (``frame_rate``, a moving camera, or no reference frame yet). Its only
state is what the algorithm needs: the stamp of its last run, the motion
detector's previous depth image, the motion gate.

Types register by name in :data:`DETECTORS` (the one registry of
:mod:`victimfusion.registry`) with :func:`register_detector`;
:func:`detector_types` lists them.

Detectors of sensors that are not cameras (thesis 7.1: CO2, microphones)
subclass :class:`SampleDetector` with :class:`SensorSettings`: they take any
sample with ``stamp``, ``sensor``, ``pose`` and ``has(kind)``
(:mod:`~victimfusion.detectors.sample`) and say which kinds they read
(``inputs``); the runtime, the CLI and the simulators need no change for them.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, ClassVar, Literal

import cv2
import numpy as np
from pydantic import BaseModel, ConfigDict, Field, model_validator

from ..errors import DetectorError
from ..messages import TYPE_NAME_PATTERN, Feature, FeatureBatch, SensorView
from ..registry import Registry
from ..settings.types import Flag, Integer, Number
from .blobs import Blob, mask_to_blobs, rescale_blobs
from .camera_motion import CameraMotionGate
from .frame import Frame
from .placement import place_with_depth, place_with_rays

__all__ = [
    "DETECTORS",
    "BlobSettings",
    "Detection",
    "Detector",
    "DetectorSettings",
    "PlacementSettings",
    "SampleDetector",
    "SensorSettings",
    "detector_class",
    "detector_types",
    "register_detector",
]

#: Names of detector instances: lower-case snake case, like type names.
DETECTOR_NAME_PATTERN = TYPE_NAME_PATTERN

BGR = tuple[int, int, int]


class SensorSettings(BaseModel):
    """The settings every detector shares, whatever its sensor (Table 5.1, the FeatureBatch).

    Attributes:
        name: The instance's name (``FeatureBatch.detector``, ``--detector NAME``).
        type: The detector type (the registry key: ``color``, ``face``, ``co2``, ...).
        feature_type: The feature type it publishes (``face``, ``heat``, ...);
            Table 5.1's "name of the detected feature".
        frame_rate: Runs at most this often, in Hz, by the samples' stamps;
            samples that come faster are skipped. None runs on every sample.
        probability_seen: P_seen of the sensor model (eq. 4.19).
        probability_unseen: P_unseen of the sensor model (eq. 4.20).
        min_range_m: Near plane of the field of view in the batch (4.3.2).
        max_range_m: Far plane of the field of view: the farthest a feature
            of this detector can be found (for a ``sphere`` view its radius).
        annotation_color_bgr: Colour of the ellipses in the annotated image
            (Figures 4.7-4.15).
    """

    model_config = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False)

    type: str = Field(
        description="The detector type (the registry key: color, face, co2, ...).",
    )
    name: str = Field(
        pattern=DETECTOR_NAME_PATTERN,
        description="The instance's name (FeatureBatch.detector, --detector NAME).",
    )
    feature_type: str = Field(
        pattern=TYPE_NAME_PATTERN,
        description="The feature type it publishes (face, heat, ...); Table 5.1's \"name of the "
        "detected feature\".",
    )
    frame_rate: Number | None = Field(
        default=None, gt=0.0,
        description="Runs at most this often, in Hz, by the samples' stamps; samples that come "
        "faster are skipped. None runs on every sample.",
    )
    probability_seen: Number = Field(
        default=0.7, gt=0.0, lt=1.0,
        description="P_seen of the sensor model (eq. 4.19).",
    )
    probability_unseen: Number = Field(
        default=0.4, gt=0.0, lt=1.0,
        description="P_unseen of the sensor model (eq. 4.20).",
    )
    min_range_m: Number = Field(
        default=0.5, ge=0.0,
        description="Near plane of the field of view in the batch (4.3.2).",
    )
    max_range_m: Number = Field(
        default=4.0, gt=0.0,
        description="Far plane of the field of view: the farthest a feature of this detector can"
        " be found (for a sphere view its radius).",
    )
    annotation_color_bgr: BGR = Field(
        default=(255, 255, 255),
        description="Colour of the ellipses in the annotated image (Figures 4.7-4.15).",
    )

    @model_validator(mode="after")
    def _shared_consistent(self) -> SensorSettings:
        if not self.probability_seen > self.probability_unseen:
            raise ValueError(
                f"probability_seen ({self.probability_seen}) must be greater than "
                f"probability_unseen ({self.probability_unseen}); otherwise a detection "
                "lowers a track's probability (eq. 4.19)"
            )
        if not self.min_range_m < self.max_range_m:
            raise ValueError(
                f"min_range_m ({self.min_range_m}) must be less than max_range_m "
                f"({self.max_range_m})"
            )
        if any(not 0 <= c <= 255 for c in self.annotation_color_bgr):
            raise ValueError(
                f"annotation_color_bgr must be three values 0-255, got {self.annotation_color_bgr}"
            )
        return self


class DetectorSettings(SensorSettings):
    """The settings every image detector shares (Table 5.1 and the FeatureBatch it sends).

    Attributes:
        use_scaling: Run on an image downscaled by ``scaling_factor`` (faster,
            misses small things); results are in full-resolution pixels.
        scaling_factor: The downscaling factor used with ``use_scaling``.
        max_camera_speed_m_s: Skip frames while a point 1 m in front of the
            camera moves faster than this (``CameraMotionDetector``, 5.2);
            None never skips.
        camera_still_time_s: ... and for this long after it last did.

    The rest (``name``, ``type``, ``feature_type``, ``frame_rate``, the
    probabilities, the ranges, the colour) are those of :class:`SensorSettings`.
    """

    use_scaling: Flag = Field(
        default=False,
        description="Run on an image downscaled by scaling_factor (faster, misses small things);"
        " results are in full-resolution pixels.",
    )
    scaling_factor: Number = Field(
        default=0.5, gt=0.0, le=1.0,
        description="The downscaling factor used with use_scaling.",
    )
    max_camera_speed_m_s: Number | None = Field(
        default=None, ge=0.0,
        description="Skip frames while a point 1 m in front of the camera moves faster than this"
        " (CameraMotionDetector, 5.2); None never skips.",
    )
    camera_still_time_s: Number = Field(
        default=0.5, ge=0.0,
        description="... and for this long after it last did.",
    )


class BlobSettings(BaseModel):
    """The mask → blobs step (4.2.1), in full-resolution pixels.

    Attributes:
        opening_px: Size of the opening element (removes areas thinner than this).
        closing_px: Size of the closing element (merges areas closer than this).
        min_area_px: Areas with fewer pixels are dropped.
    """

    model_config = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False)

    opening_px: Integer = Field(
        default=3, ge=0, le=101,
        description="Size of the opening element (removes areas thinner than this).",
    )
    closing_px: Integer = Field(
        default=5, ge=0, le=101,
        description="Size of the closing element (merges areas closer than this).",
    )
    min_area_px: Integer = Field(
        default=50, ge=1,
        description="Areas with fewer pixels are dropped.",
    )


class PlacementSettings(BaseModel):
    """How blobs become 3D features (5.2).

    Attributes:
        placement: ``depth`` (``TransformationWithDepth``, needs a depth
            image), ``raycast`` (``TransformationWithRaycasting`` over the
            frame's map), or ``auto`` (depth when the frame has one).
        depth_window_px: Size of the window whose median depth is used (odd).
        default_distance_m: Ray casting without a map, or where it fails,
            places features this far along their rays; None drops them.
    """

    model_config = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False)

    placement: Literal["depth", "raycast", "auto"] = Field(
        default="depth",
        description="depth (TransformationWithDepth, needs a depth image), raycast "
        "(TransformationWithRaycasting over the frame's map), or auto (depth when "
        "the frame has one).",
    )
    depth_window_px: Integer = Field(
        default=5, ge=1, le=51,
        description="Size of the window whose median depth is used (odd).",
    )
    default_distance_m: Number | None = Field(
        default=2.0, gt=0.0,
        description="Ray casting without a map, or where it fails, places features this far "
        "along their rays; None drops them.",
    )

    @model_validator(mode="after")
    def _odd_window(self) -> PlacementSettings:
        if self.depth_window_px % 2 == 0:
            raise ValueError(f"depth_window_px must be odd, got {self.depth_window_px}")
        return self


@dataclass(frozen=True)
class Detection:
    """What one detector run found: the batch and, for drawing, each feature's blob.

    ``blobs[i]`` is the image-space area (full-resolution pixels) of
    ``batch.features[i]``.
    """

    detector: str
    batch: FeatureBatch
    blobs: tuple[Blob, ...]
    color_bgr: BGR
    # The image the blobs were found in: "color", "depth" or "thermal"; None for
    # samples that are not images (a CO2 reading, an audio block): nothing to draw.
    image: str | None


#: The detector types by name (the config's ``detectors.<name>.type``), one registry
#: of :mod:`victimfusion.registry`; a class registers with :func:`register_detector`.
DETECTORS: Registry[SampleDetector] = Registry(
    "detector type", name_attr="type_name", settings_attr="settings_model"
)


def register_detector(cls: type[SampleDetector]) -> type[SampleDetector]:
    """Class decorator: register a detector under its ``type_name``."""
    return DETECTORS.register(cls)


def detector_types() -> dict[str, type[SampleDetector]]:
    """The registered detector types by name."""
    return DETECTORS.classes()


def detector_class(type_name: str) -> type[SampleDetector]:
    """The detector class registered as ``type_name``.

    Raises:
        KeyError: naming the known types.
    """
    return DETECTORS[type_name]


class SampleDetector(ABC):
    """Base of every detector, whatever its sensor: settings, frame-rate gating, the registry.

    A detector takes one *sample* of its sensor: an image
    :class:`~victimfusion.detectors.frame.Frame`, a
    :class:`~victimfusion.detectors.sample.ScalarSample` (a CO2 reading), an
    :class:`~victimfusion.detectors.sample.AudioBlock`, or anything with
    ``stamp``, ``sensor``, ``pose`` and ``has(kind)``. :meth:`needs` names the
    kinds of data it reads; the runtime hands it only samples that have them.
    A new sensor is one module: a settings model, a subclass that implements
    :meth:`process`, and ``@register_detector``.

    Subclasses set ``type_name`` and ``settings_model``.
    """

    type_name: ClassVar[str]
    settings_model: ClassVar[type[SensorSettings]]
    #: The kinds of data a sample must hold for this detector.
    inputs: ClassVar[tuple[str, ...]] = ()

    def __init__(self, settings: SensorSettings) -> None:
        if not isinstance(settings, self.settings_model):
            raise TypeError(
                f"{type(self).__name__} needs {self.settings_model.__name__}, "
                f"got {type(settings).__name__}"
            )
        self.settings = settings
        self._last_run: float | None = None

    @property
    def name(self) -> str:
        """The instance's name."""
        return self.settings.name

    def __repr__(self) -> str:
        return f"{type(self).__name__}(name={self.name!r})"

    def needs(self) -> tuple[str, ...]:
        """The kinds of data a sample must hold for this detector."""
        return self.inputs

    def missing_inputs(self, sample: Any) -> list[str]:
        """The kinds this detector needs that ``sample`` lacks (empty: it can run)."""
        return [k for k in self.needs() if not sample.has(k)]

    def reset(self) -> None:
        """Forget all state (the last run and what the algorithm keeps)."""
        self._last_run = None

    def _due(self, stamp: float) -> bool:
        """Table 5.1 ``frame_rate``: whether enough time passed since the last run."""
        rate = self.settings.frame_rate
        last = self._last_run
        if rate is None or last is None or stamp < last:
            return True
        period = 1.0 / rate
        # Allow 1% jitter so a 30 Hz camera gives exactly 10 runs/s at 10 Hz.
        return stamp - last >= 0.99 * period - 1e-9

    def detect(self, sample: Any) -> FeatureBatch | None:
        """Detect features in ``sample``.

        Returns:
            A FeatureBatch in ``map`` (empty features when nothing was found),
            or None when the sample was skipped (``frame_rate``, warming up, ...).

        Raises:
            DetectorError: the sample lacks data the detector needs or is unusable.
        """
        result = self.process(sample)
        return None if result is None else result.batch

    @abstractmethod
    def process(self, sample: Any) -> Detection | None:
        """Like :meth:`detect`, and also return what to draw (image detectors' blobs)."""

    def batch(self, sample: Any, fov: Any, features: Sequence[Feature]) -> FeatureBatch:
        """The FeatureBatch of one run: the sample's pose, ``fov`` and ``features``."""
        s = self.settings
        return FeatureBatch(
            stamp=float(sample.stamp),
            detector=s.name,
            feature_type=s.feature_type,
            sensor=SensorView(
                frame=sample.sensor,
                position=tuple(float(c) for c in sample.pose.position),
                orientation=tuple(float(c) for c in sample.pose.orientation),
                fov=fov,
            ),
            p_seen=s.probability_seen,
            p_unseen=s.probability_unseen,
            features=tuple(features),
        )


class Detector(SampleDetector):
    """Base of the image detectors: frame-rate and motion gating, scaling, placement, the batch.

    Subclasses set ``type_name``, ``settings_model`` and ``image`` (the image
    they search) and implement :meth:`find_blobs`.
    """

    settings_model: ClassVar[type[DetectorSettings]]
    settings: DetectorSettings
    #: The image the detector searches (and draws on).
    image: ClassVar[str] = "color"

    def __init__(self, settings: DetectorSettings) -> None:
        super().__init__(settings)
        s = settings
        self._gate = (
            CameraMotionGate(s.max_camera_speed_m_s, s.camera_still_time_s)
            if s.max_camera_speed_m_s is not None
            else None
        )

    # ------------------------------------------------------------------ inputs
    @property
    def placement(self) -> str:
        """``depth`` or ``raycast`` or ``auto`` (see :class:`PlacementSettings`)."""
        return getattr(self.settings, "placement", "depth")

    def needs(self) -> tuple[str, ...]:
        """The images a frame must hold for this detector."""
        needed = [self.image]
        if self.placement == "depth" and "depth" not in needed:
            needed.append("depth")
        return tuple(needed)

    # ----------------------------------------------------------------- running
    def reset(self) -> None:
        """Forget all state (last run, previous images, camera motion)."""
        super().reset()
        if self._gate is not None:
            self._gate.reset()

    def process(self, frame: Frame) -> Detection | None:
        """Like :meth:`detect`, and also return the image-space blobs for drawing."""
        missing = self.missing_inputs(frame)
        if missing:
            raise DetectorError(
                f"detector {self.name!r} ({self.type_name}) needs a {' and a '.join(missing)} "
                f"image; the frame of {frame.sensor!r} at stamp {frame.stamp} has "
                f"{', '.join(k for k in ('color', 'depth', 'thermal') if frame.has(k)) or 'none'}"
            )
        if self._gate is not None and self._gate.update(frame.stamp, frame.pose):
            self.on_camera_moving(frame)
            return None
        if not self._due(frame.stamp):
            return None
        self._last_run = frame.stamp
        blobs = self.find_blobs(frame)
        if blobs is None:
            return None
        features = self.place(frame, blobs)
        kept = [
            (b, f if not (extra := self.attributes(frame, b)) else f.model_copy(update=extra))
            for b, f in zip(blobs, features, strict=True)
            if f is not None
        ]
        s = self.settings
        batch = FeatureBatch(
            stamp=float(frame.stamp),
            detector=s.name,
            feature_type=s.feature_type,
            sensor=frame.sensor_view(s.min_range_m, s.max_range_m),
            p_seen=s.probability_seen,
            p_unseen=s.probability_unseen,
            features=tuple(f for _, f in kept),
        )
        return Detection(
            detector=s.name,
            batch=batch,
            blobs=tuple(b for b, _ in kept),
            color_bgr=s.annotation_color_bgr,
            image=self.image,
        )

    def on_camera_moving(self, frame: Frame) -> None:  # noqa: B027 - an optional hook
        """Called for frames skipped because the camera moves (the motion detector resets)."""

    def attributes(self, frame: Frame, blob: Blob) -> dict[str, float]:
        """Physical attributes of a placed blob (FeatureBatch's optional fields); none here.

        The heat detector gives the blob's temperature, the face detector the
        face's metric size.
        """
        return {}

    @abstractmethod
    def find_blobs(self, frame: Frame) -> list[Blob] | None:
        """The areas found in ``frame``, in full-resolution pixels (None: skip the frame)."""

    def place(self, frame: Frame, blobs: list[Blob]) -> list[Feature | None]:
        """Turn blobs into features in ``map`` (5.2); None for blobs that cannot be placed."""
        s = self.settings
        use_depth = self.placement == "depth" or (
            self.placement == "auto" and frame.depth is not None
        )
        if use_depth:
            assert frame.depth_m is not None
            window = getattr(s, "depth_window_px", 5)
            return place_with_depth(
                blobs, frame.camera, frame.optical_to_map, frame.depth_m, window
            )
        return place_with_rays(
            blobs,
            frame.camera,
            frame.optical_to_map,
            frame.raycaster,
            s.max_range_m,
            getattr(s, "default_distance_m", None),
        )

    # ----------------------------------------------------------------- scaling
    @property
    def scale(self) -> float:
        """The factor images are downscaled by (1.0 without ``use_scaling``)."""
        s = self.settings
        return s.scaling_factor if s.use_scaling else 1.0

    def downscale(
        self, image: np.ndarray, interpolation: int = cv2.INTER_AREA
    ) -> tuple[np.ndarray, float, float]:
        """``image`` resized by :attr:`scale` and the actual factors along u and v.

        Use ``cv2.INTER_NEAREST`` for depth images, so invalid readings and
        depth steps are not blurred into false values.
        """
        scale = self.scale
        if scale == 1.0:
            return image, 1.0, 1.0
        h, w = image.shape[:2]
        w_small, h_small = max(1, round(w * scale)), max(1, round(h * scale))
        small = cv2.resize(image, (w_small, h_small), interpolation=interpolation)
        return small, w_small / w, h_small / h

    @staticmethod
    def upscale_blobs(blobs: list[Blob], scale_u: float, scale_v: float) -> list[Blob]:
        """Blobs found in a downscaled image, in full-resolution pixels."""
        return rescale_blobs(blobs, scale_u, scale_v)

    def min_area_scaled(self, min_area_px: float, scale_u: float, scale_v: float) -> float:
        """A full-resolution minimum area in pixels of the downscaled image."""
        return max(1.0, math.floor(min_area_px * scale_u * scale_v))

    def mask_blobs(
        self, mask: np.ndarray, blob: BlobSettings, scale_u: float, scale_v: float
    ) -> list[Blob]:
        """Mask of a downscaled image → cleaned blobs in full-resolution pixels (4.2.1).

        The full-resolution ``opening_px``, ``closing_px`` and ``min_area_px``
        of ``blob`` are scaled to the mask's resolution first.
        """
        blobs = mask_to_blobs(
            mask,
            self.min_area_scaled(blob.min_area_px, scale_u, scale_v),
            opening_px=max(0, round(blob.opening_px * scale_u)),
            closing_px=max(0, round(blob.closing_px * scale_u)),
        )
        return self.upscale_blobs(blobs, scale_u, scale_v)
