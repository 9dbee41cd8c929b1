"""Face detection (Haar cascade or YuNet), filtered by the face's height in metres (thesis 4.2.2).

``method: haar`` is the thesis' detector: OpenCV's ``CascadeClassifier``
[VJ01, LM02] runs a search window over the grey colour image at several
scales. ``method: yunet`` is OpenCV's small CNN face detector
(``cv2.FaceDetectorYN``, :mod:`.yunet`, the model bundled and checked by its
SHA-256): on the same images (``benchmarks/bench_face.py``) it finds more
faces at every size, turned, rotated, dark and half covered, with fewer
false ones, at a similar cost. Both give a face box, and the same metric
height filter applies to both. The OpenCV tutorial the thesis follows
equalises the histogram first (``equalize_histogram: true``); measured on the
same faces (``benchmarks/bench_face.py``) that finds fewer small and dark
faces, more false ones, and makes the cascade slower on low-texture scenes
(equalising amplifies their noise into texture the cascade must reject), so
it is off by default. Each face's height
in metres follows from its height in pixels and its distance from the depth
image (metres = pixels · depth / f_y); faces outside the instance's height
range are discarded. Two instances with different ranges tell persons from
baby dolls (4.2.2: "an easy way to distinguish between persons and baby
dolls").

The cascades are those shipped with ``opencv-python-headless`` below 5
(``cv2.data.haarcascades``); ``cascade`` is one of their file names or a path.
"""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path
from typing import Literal

import cv2
import numpy as np
from pydantic import Field, field_validator, model_validator

from ..method_settings import foreign_settings
from ..settings.types import Flag, Integer, Number
from .base import Detector, DetectorSettings, PlacementSettings, register_detector
from .blobs import Blob
from .frame import Frame
from .placement import region_depth
from .yunet import YUNET_MODEL, YUNET_SHA256, YuNet

__all__ = ["FaceDetector", "FaceSettings", "available_cascades", "cascade_path"]


def available_cascades() -> list[str]:
    """The Haar cascade files shipped with OpenCV."""
    return sorted(p.name for p in Path(cv2.data.haarcascades).glob("*.xml"))


def cascade_path(cascade: str) -> Path:
    """The file of a cascade given by a shipped file name or a path.

    Raises:
        ValueError: naming the shipped cascades when it is neither.
    """
    path = Path(cascade).expanduser()
    if path.is_file():
        return path
    shipped = Path(cv2.data.haarcascades) / cascade
    if shipped.is_file():
        return shipped
    raise ValueError(
        f"cascade {cascade!r} is neither a file nor one of OpenCV's cascades: "
        f"{', '.join(available_cascades())}"
    )


class FaceSettings(DetectorSettings, PlacementSettings):
    """Settings of the face detector (4.2.2).

    Attributes:
        method: ``haar`` (the thesis' cascade) or ``yunet`` (OpenCV's CNN
            face detector with the bundled model).
        cascade: (haar) A Haar cascade: a file name in ``cv2.data.haarcascades`` or a path.
        scale_factor: (haar) How much the search window grows per scale (> 1; smaller
            finds more faces, slower).
        min_neighbors: (haar) Overlapping detections a face needs (higher: fewer false faces).
        min_size_px: Smallest face searched for (haar) or kept (yunet), in
            full-resolution pixels.
        max_size_px: Largest face searched for or kept, or None for any.
        equalize_histogram: (haar) Equalise the grey image first (the OpenCV tutorial's
            step, the thesis' behaviour). Off by default: it lost on recall,
            false faces and time in ``benchmarks/bench_face.py``; it helps only
            faces of very low contrast.
        score_threshold: (yunet) Lowest face score kept (0-1).
        nms_threshold: (yunet) Overlap (IoU) above which the weaker of two faces is dropped.
        yunet_model: (yunet) An ONNX model file; None: the bundled one.
        yunet_sha256: (yunet) The SHA-256 the model file must have; None: not
            checked. The bundled model is always checked.
        face_height_min_m: Faces shorter than this (in metres) are discarded; None: no limit.
        face_height_max_m: Faces taller than this are discarded; None: no limit.
    """

    type: Literal["face"] = Field(
        default="face",
        description="The detector type (the registry key: color, face, co2, ...).",
    )
    feature_type: str = Field(
        default="face", pattern=r"^[a-z][a-z0-9_]*$",
        description="The feature type it publishes (face, heat, ...); Table 5.1's \"name of the "
        "detected feature\".",
    )
    method: Literal["haar", "yunet"] = Field(
        default="haar",
        description="haar (the thesis' cascade) or yunet (OpenCV's CNN face detector with the "
        "bundled model).",
    )
    cascade: str = Field(
        default="haarcascade_frontalface_default.xml",
        description="(haar) A Haar cascade: a file name in cv2.data.haarcascades or a path.",
    )
    scale_factor: Number = Field(
        default=1.1, gt=1.0, le=2.0,
        description="(haar) How much the search window grows per scale (> 1; smaller finds more "
        "faces, slower).",
    )
    min_neighbors: Integer = Field(
        default=4, ge=0,
        description="(haar) Overlapping detections a face needs (higher: fewer false faces).",
    )
    min_size_px: Integer = Field(
        default=24, ge=1,
        description="Smallest face searched for (haar) or kept (yunet), in full-resolution "
        "pixels.",
    )
    max_size_px: Integer | None = Field(
        default=None, ge=1,
        description="Largest face searched for or kept, or None for any.",
    )
    equalize_histogram: Flag = Field(
        default=False,
        description="(haar) Equalise the grey image first (the OpenCV tutorial's step, the "
        "thesis' behaviour). Off by default: it lost on recall, false faces and time"
        " in benchmarks/bench_face.py; it helps only faces of very low contrast.",
    )
    score_threshold: Number = Field(
        default=0.6, gt=0.0, lt=1.0,
        description="(yunet) Lowest face score kept (0-1).",
    )
    nms_threshold: Number = Field(
        default=0.3, gt=0.0, le=1.0,
        description="(yunet) Overlap (IoU) above which the weaker of two faces is dropped.",
    )
    yunet_model: str | None = Field(
        default=None,
        description="(yunet) An ONNX model file; None: the bundled one.",
    )
    yunet_sha256: str | None = Field(
        default=None, pattern=r"^[0-9a-fA-F]{64}$",
        description="(yunet) The SHA-256 the model file must have; None: not checked. The "
        "bundled model is always checked.",
    )
    face_height_min_m: Number | None = Field(
        default=0.12, gt=0.0,
        description="Faces shorter than this (in metres) are discarded; None: no limit.",
    )
    face_height_max_m: Number | None = Field(
        default=0.40, gt=0.0,
        description="Faces taller than this are discarded; None: no limit.",
    )
    annotation_color_bgr: tuple[Integer, Integer, Integer] = Field(
        default=(0, 255, 0),
        description="Colour of the ellipses in the annotated image (Figures 4.7-4.15) (green, "
        "Figure 4.9).",
    )

    @field_validator("cascade")
    @classmethod
    def _cascade_exists(cls, value: str) -> str:
        cascade_path(value)
        return value

    @field_validator("yunet_model")
    @classmethod
    def _model_exists(cls, value: str | None) -> str | None:
        if value is not None and not Path(value).expanduser().is_file():
            raise ValueError(f"yunet_model {value!r} is not a file")
        return value

    @model_validator(mode="after")
    def _one_method(self) -> FaceSettings:
        foreign = foreign_settings("face", self.method, set(self.model_fields_set))
        if foreign:
            keys, methods = list(foreign), sorted(set(foreign.values()))
            what = (f"{keys[0]} is a setting" if len(keys) == 1
                    else f"{', '.join(keys)} are settings")
            raise ValueError(
                f"{what} of method {' and '.join(repr(m) for m in methods)}, not of "
                f"{self.method!r} (it would have no effect): remove "
                f"{'it' if len(keys) == 1 else 'them'}, or set method: {methods[0]}"
            )
        return self

    @model_validator(mode="after")
    def _ranges(self) -> FaceSettings:
        lo, hi = self.face_height_min_m, self.face_height_max_m
        if lo is not None and hi is not None and lo > hi:
            raise ValueError(f"face_height_min_m ({lo}) must not exceed face_height_max_m ({hi})")
        if self.max_size_px is not None and self.max_size_px < self.min_size_px:
            raise ValueError(
                f"max_size_px ({self.max_size_px}) must not be below min_size_px "
                f"({self.min_size_px})"
            )
        if self.placement != "depth" and (lo is not None or hi is not None):
            # Without a depth image the distance is a guess and the height meaningless.
            raise ValueError(
                "face_height_min_m/face_height_max_m need placement: depth (the face's "
                "height in metres comes from the depth image); set them to null otherwise"
            )
        return self


@register_detector
class FaceDetector(Detector):
    """Finds faces in the colour image, keeps those of a metric height range (4.2.2)."""

    type_name = "face"
    settings_model = FaceSettings
    image = "color"

    def __init__(self, settings: FaceSettings) -> None:
        super().__init__(settings)
        self._yunet: YuNet | None = None
        if settings.method == "yunet":
            if settings.yunet_model is None:
                model, sha256 = YUNET_MODEL, YUNET_SHA256
            else:
                model, sha256 = Path(settings.yunet_model).expanduser(), settings.yunet_sha256
            self._model_file = str(model)
            self._yunet = YuNet(model, sha256, settings.score_threshold, settings.nms_threshold)
            return
        path = cascade_path(settings.cascade)
        self._cascade_file = str(path)
        try:
            self._classifier = cv2.CascadeClassifier(str(path))
        except (cv2.error, SystemError):  # a file that is not a cascade at all
            raise ValueError(
                f"cascade {str(path)!r} is not a Haar cascade OpenCV can load"
            ) from None
        if self._classifier.empty():
            raise ValueError(f"cascade {str(path)!r} could not be loaded by OpenCV")

    def find_faces_px(self, bgr: np.ndarray, scale: float = 1.0) -> list[Blob]:
        """The faces in a BGR image, in its pixels, not filtered by height.

        Args:
            bgr: The (possibly downscaled) colour image.
            scale: Its size relative to the full-resolution image, which
                ``min_size_px``/``max_size_px`` refer to.
        """
        s: FaceSettings = self.settings  # type: ignore[assignment]
        if self._yunet is not None:
            lo = s.min_size_px * scale
            hi = s.max_size_px * scale if s.max_size_px is not None else math.inf
            return [b for b, _ in self._yunet.faces_px(bgr) if lo <= b.height_px <= hi]
        grey = cv2.cvtColor(bgr, cv2.COLOR_BGR2GRAY)
        if s.equalize_histogram:
            grey = cv2.equalizeHist(grey)
        min_px = max(1, round(s.min_size_px * scale))
        max_px = round(s.max_size_px * scale) if s.max_size_px is not None else 0
        faces = self._classifier.detectMultiScale(
            grey,
            scaleFactor=s.scale_factor,
            minNeighbors=s.min_neighbors,
            minSize=(min_px, min_px),
            maxSize=(max_px, max_px) if max_px else (0, 0),
        )
        return [
            Blob(
                u=float(x + w / 2.0 - 0.5), v=float(y + h / 2.0 - 0.5),
                width_px=float(w), height_px=float(h), area_px=float(w * h),
            )
            for (x, y, w, h) in faces
        ]

    def face_height_m(self, frame: Frame, blob: Blob) -> tuple[float, float]:
        """(distance along the optical axis, face height) in metres; NaN without depth."""
        if frame.depth_m is None:
            return math.nan, math.nan
        depth = region_depth(frame.depth_m, blob, fraction=0.5)
        return depth, blob.height_px * depth / frame.camera.fy

    def attributes(self, frame: Frame, blob: Blob) -> dict[str, float]:
        """``size_m``: the face's height in metres (box height x depth / fy), with depth."""
        depth = blob.depth_m
        if depth is None:
            depth, height = self.face_height_m(frame, blob)
        else:
            height = blob.height_px * depth / frame.camera.fy
        if not (math.isfinite(height) and 1e-6 < height < 1e4):
            return {}
        return {"size_m": round(float(height), 4)}

    def find_blobs(self, frame: Frame) -> list[Blob]:
        s: FaceSettings = self.settings  # type: ignore[assignment]
        assert frame.color is not None
        # Instances that differ only in their height range (persons, dolls) share one run.
        if self._yunet is not None:
            key: tuple = (
                "face", "yunet", self._model_file, self.scale, s.score_threshold,
                s.nms_threshold, s.min_size_px, s.max_size_px,
            )
        else:
            key = (
                "face", self._cascade_file, self.scale, s.scale_factor, s.min_neighbors,
                s.min_size_px, s.max_size_px, s.equalize_histogram,
            )
        blobs = frame.memo.get(key)
        if blobs is None:
            small, su, sv = self.downscale(frame.color)
            blobs = frame.memo[key] = self.upscale_blobs(self.find_faces_px(small, su), su, sv)
        if s.placement != "depth":
            return blobs
        kept = []
        for blob in blobs:
            depth, height = self.face_height_m(frame, blob)
            if not math.isfinite(height):
                continue
            if s.face_height_min_m is not None and height < s.face_height_min_m:
                continue
            if s.face_height_max_m is not None and height > s.face_height_max_m:
                continue
            kept.append(replace(blob, depth_m=depth))
        return kept

    def why_none(self, frame: Frame) -> str | None:
        """Why this frame gave no face although the image has some (for ``detect``'s user):
        faces rejected by the metric height filter, with their heights; None otherwise."""
        s: FaceSettings = self.settings  # type: ignore[assignment]
        if s.placement != "depth" or frame.color is None or frame.depth is None:
            return None
        small, su, sv = self.downscale(frame.color)
        heights = []
        for blob in self.upscale_blobs(self.find_faces_px(small, su), su, sv):
            _, height = self.face_height_m(frame, blob)
            heights.append(height)
        if not heights:
            return None
        shown = ", ".join("no depth" if not math.isfinite(h) else f"{h:.2f} m" for h in heights)
        return (f"{len(heights)} face(s) in the image, none {s.face_height_min_m}-"
                f"{s.face_height_max_m} m high (face_height_min_m/max_m) at the depth image's "
                f"distance: {shown}; is the depth image the colour image's, in millimetres "
                "(16UC1) or metres (32FC1)?")
