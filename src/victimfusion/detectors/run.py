"""Build detectors from a config mapping, load frames from files, run detectors (the CLI's core).

* :func:`build_detectors`: a ``detectors:`` config section (instance name →
  settings with a ``type``) → detector instances; problems raise
  :class:`~victimfusion.errors.ConfigError` naming the source, the key, the
  value and what is accepted.
* :func:`load_frames` / :func:`load_frame`: image files + camera calibration
  YAML + pose → :class:`~victimfusion.detectors.frame.Frame` objects (one per
  sensor); problems raise :class:`~victimfusion.errors.DetectorError` (images,
  pose) or :class:`~victimfusion.errors.GeometryError` (calibration file). A
  map for ray casting comes from :func:`victimfusion.geometry.visibility.load_map`.
* :func:`run_detectors`: every detector on every frame it has the images for →
  FeatureBatches and, on request, one annotated BGR image.
"""

from __future__ import annotations

import json
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

import cv2
import numpy as np
from pydantic import ValidationError

from ..errors import ConfigError, DetectorError
from ..geometry.camera import PinholeCamera
from ..geometry.transforms import Transform
from ..messages import FeatureBatch
from ..validation import describe_validation_error
from .annotate import base_image, draw_detections
from .base import (
    Detection,
    Detector,
    SampleDetector,
    SensorSettings,
    detector_class,
    detector_types,
)
from .frame import Frame, check_image

__all__ = [
    "DEFAULT_RGBD_H_FOV_DEG",
    "DEFAULT_THERMAL_H_FOV_DEG",
    "build_detector",
    "build_detectors",
    "detector_colours",
    "detector_settings",
    "load_frame",
    "load_frames",
    "load_image",
    "parse_pose",
    "run_detections",
    "run_detectors",
    "select_detectors",
    "unrunnable",
    "validate_detectors",
]

#: Horizontal opening angle assumed for an RGB-D image without a calibration file (Kinect).
DEFAULT_RGBD_H_FOV_DEG = 58.0
#: ... and for a thermal image (thermoIMAGER TIM 160 with its 48° lens).
DEFAULT_THERMAL_H_FOV_DEG = 48.0


# ---------------------------------------------------------------------------- config


def detector_settings(
    data: Mapping[str, Any], name: str | None = None, source: str = "<mapping>"
) -> SensorSettings:
    """Validate one detector's settings; ``name`` (e.g. the config key) fills in ``name``.

    Raises:
        ConfigError: ``source: detectors.NAME.KEY = VALUE: what is accepted``.
    """
    where = f"{source}: detectors.{name}" if name is not None else f"{source}: detector"
    if isinstance(data, SensorSettings):
        return data
    if not isinstance(data, Mapping):
        raise ConfigError(f"{where}: must be a mapping of settings, got {type(data).__name__}")
    data = dict(data)
    if name is not None:
        if "name" in data and data["name"] != name:
            raise ConfigError(
                f"{where}.name = {json.dumps(data['name'])}: differs from its key {name!r}; "
                "leave it out (the key is the name)"
            )
        data["name"] = name
    if "type" not in data:
        raise ConfigError(
            f"{where}.type: missing (required); known types: {', '.join(sorted(detector_types()))}"
        )
    try:
        cls = detector_class(str(data["type"]))
    except KeyError:
        raise ConfigError(
            f"{where}.type = {json.dumps(data['type'])}: unknown detector type; known: "
            f"{', '.join(sorted(detector_types()))}"
        ) from None
    try:
        return cls.settings_model.model_validate(data)
    except ValidationError as exc:
        raise ConfigError(
            f"{source}: "
            + describe_validation_error(
                exc, f"detectors.{data.get('name', '?')}", cls.settings_model
            )
        ) from None


def build_detector(settings: SensorSettings | Mapping[str, Any]) -> SampleDetector:
    """One detector instance from its settings (a model or a mapping with ``type`` and ``name``).

    Raises:
        ConfigError: invalid settings (see :func:`detector_settings`).
    """
    if not isinstance(settings, SensorSettings):
        settings = detector_settings(settings)
    try:
        return detector_class(settings.type)(settings)
    except DetectorError as exc:  # e.g. a model file that fails its checksum
        raise DetectorError(f"detectors.{settings.name}: {exc}") from None
    except ValueError as exc:  # e.g. a cascade file OpenCV cannot load
        raise ConfigError(f"detectors.{settings.name}: {exc}") from None


def build_detectors(
    config: Mapping[str, Mapping[str, Any]] | Sequence[Mapping[str, Any]] | None,
    source: str = "<mapping>",
) -> list[SampleDetector]:
    """Detector instances from a ``detectors:`` config section.

    Args:
        config: A mapping instance name → settings (each with ``type``; the
            key is the name, which merges well key by key), or a list of
            settings each with ``name`` and ``type``. ``None`` entries (deleted
            by a config merge) are skipped.
        source: The file the section came from, for error messages.

    Returns:
        The detectors in config order.

    Raises:
        ConfigError: an unknown type or key, a bad value, a duplicate name.
    """
    detectors: list[SampleDetector] = []
    for settings in validate_detectors(config, source):
        try:
            detectors.append(detector_class(settings.type)(settings))
        except DetectorError as exc:  # e.g. a model file that fails its checksum
            raise DetectorError(f"{source}: detectors.{settings.name}: {exc}") from None
        except ValueError as exc:  # e.g. a cascade file OpenCV cannot load
            raise ConfigError(f"{source}: detectors.{settings.name}: {exc}") from None
    return detectors


def validate_detectors(
    config: Mapping[str, Mapping[str, Any]] | Sequence[Mapping[str, Any]] | None,
    source: str = "<mapping>",
) -> list[SensorSettings]:
    """Validate a ``detectors:`` config section without building any detector.

    Returns:
        The validated settings in config order.

    Raises:
        ConfigError: as :func:`build_detectors`.
    """
    if config is None:
        return []
    items: list[tuple[str | None, Any]]
    if isinstance(config, Mapping):
        items = [(str(k), v) for k, v in config.items() if v is not None]
    elif isinstance(config, Sequence) and not isinstance(config, str | bytes):
        items = [(None, v) for v in config]
    else:
        raise ConfigError(
            f"{source}: detectors must be a mapping name -> settings, got {type(config).__name__}"
        )
    out: list[SensorSettings] = []
    seen: set[str] = set()
    for name, data in items:
        settings = detector_settings(data, name, source)
        if settings.name in seen:
            raise ConfigError(f"{source}: detectors: the name {settings.name!r} is used twice")
        seen.add(settings.name)
        out.append(settings)
    return out


def detector_colours(config: Any) -> dict[str, dict[str, Any]]:
    """A config's ``detectors`` section, each drawing in its feature type's colour (5.5.4)
    unless it sets ``annotation_color_bgr`` itself."""
    out = {}
    for name, settings in config.detectors.items():
        settings = dict(settings)
        ft = config.feature_types.get(settings.get("feature_type", settings.get("type")))
        if ft is not None and "annotation_color_bgr" not in settings:
            r, g, b = ft.color
            settings["annotation_color_bgr"] = [round(255 * b), round(255 * g), round(255 * r)]
        out[name] = settings
    return out


def select_detectors(detectors: Sequence[Detector], names: Iterable[str]) -> list[Detector]:
    """The detectors with the given names (``--detector NAME``), in the given order.

    Raises:
        ConfigError: a name no detector has, listing the known names.
    """
    by_name = {d.name: d for d in detectors}
    chosen = []
    for name in names:
        if name not in by_name:
            raise ConfigError(
                f"no detector named {name!r}; configured: {', '.join(by_name) or '(none)'}"
            )
        chosen.append(by_name[name])
    return chosen


# ----------------------------------------------------------------------------- files


def load_image(path: str | Path, kind: str) -> np.ndarray:
    """Read a ``color``, ``depth`` or ``thermal`` image file (PNG, TIFF, ... or ``.npy``).

    Colour images may be grey or have an alpha channel (converted to BGR).
    Depth: 16-bit PNG in millimetres, or float32 metres (TIFF, EXR, ``.npy``).
    Thermal: 16-bit PNG in raw units (eq. 4.4).

    Raises:
        DetectorError: the file is missing or undecodable, or holds an image
            of the wrong dtype/shape (naming the file, dtype, shape and what
            is accepted).
    """
    path = Path(path)
    if not path.is_file():
        raise DetectorError(f"{kind} image {path}: file not found")
    if path.suffix.lower() == ".npy":
        try:
            image = np.load(path, allow_pickle=False)
        except (OSError, ValueError) as exc:
            raise DetectorError(f"{kind} image {path}: cannot read .npy file: {exc}") from None
    else:
        image = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
        if image is None:
            raise DetectorError(
                f"{kind} image {path}: OpenCV cannot decode this file (PNG, JPEG, TIFF, EXR "
                "and .npy are accepted)"
            )
    if kind == "color" and image.dtype == np.uint8:
        if image.ndim == 2:
            image = cv2.cvtColor(image, cv2.COLOR_GRAY2BGR)
        elif image.ndim == 3 and image.shape[2] == 4:
            image = cv2.cvtColor(image, cv2.COLOR_BGRA2BGR)
    return check_image(kind, np.ascontiguousarray(image), str(path))


def parse_pose(text: str | Sequence[float] | None) -> Transform:
    """A camera body pose in ``map`` from ``"x,y,z,qx,qy,qz,qw"`` (or ``"x,y,z"``).

    Raises:
        DetectorError: not 3 or 7 finite numbers, or a zero quaternion.
    """
    if text is None:
        return Transform.identity()
    parts: Sequence[Any] = text.replace(" ", "").split(",") if isinstance(text, str) else text
    try:
        values = [float(p) for p in parts]
    except (TypeError, ValueError):
        values = []
    if len(values) not in (3, 7) or not all(np.isfinite(values)):
        raise DetectorError(
            f"pose {text!r}: expected x,y,z,qx,qy,qz,qw (7 numbers; the camera body frame "
            "in map, quaternion x, y, z, w) or x,y,z"
        )
    orientation = values[3:] if len(values) == 7 else [0.0, 0.0, 0.0, 1.0]
    if np.linalg.norm(orientation) < 1e-9:
        raise DetectorError(f"pose {text!r}: the quaternion qx,qy,qz,qw must not be zero")
    return Transform(np.array(values[:3]), np.array(orientation))


def _camera(camera: str | Path | PinholeCamera | None, image: np.ndarray, h_fov: float, name: str):
    if isinstance(camera, PinholeCamera):
        return camera
    if camera is not None:
        return PinholeCamera.from_yaml(camera)
    h, w = image.shape[:2]
    return PinholeCamera.from_fov(w, h, h_fov, name=name)


def load_frame(
    *,
    color: str | Path | np.ndarray | None = None,
    depth: str | Path | np.ndarray | None = None,
    thermal: str | Path | np.ndarray | None = None,
    camera: str | Path | PinholeCamera | None = None,
    pose: str | Transform | None = None,
    stamp: float = 0.0,
    sensor: str | None = None,
    raycaster: Any = None,
    h_fov_deg: float | None = None,
) -> Frame:
    """One frame from image files (or arrays), a camera calibration YAML and a pose.

    Args:
        color: Colour image (file or BGR array).
        depth: Depth image registered to the colour image.
        thermal: Thermal image.
        camera: ROS camera calibration YAML, or a PinholeCamera; None assumes an
            ideal camera with ``h_fov_deg`` (58° with colour/depth, 48° thermal-only).
        pose: ``"x,y,z,qx,qy,qz,qw"`` or a Transform: the camera body frame in ``map``.
        stamp: Seconds.
        sensor: Frame name for the batches; default the calibration's
            ``camera_name`` (or ``rgbd`` / ``thermal``).
        raycaster: The occupancy map's ray caster for ray-casting placement.
        h_fov_deg: Opening angle assumed without ``camera``.

    Raises:
        DetectorError: a missing/undecodable/wrong image, different image sizes,
            an image size that differs from the calibration's, a bad pose.
        GeometryError: an unreadable or invalid calibration file.
    """
    images: dict[str, np.ndarray] = {}
    sources: dict[str, str] = {}
    for kind, value in (("color", color), ("depth", depth), ("thermal", thermal)):
        if value is None:
            continue
        if isinstance(value, np.ndarray):
            images[kind] = value
            sources[kind] = f"{kind} array {value.shape}"
        else:
            images[kind] = load_image(value, kind)
            sources[kind] = f"{kind} {value}"
    if not images:
        raise DetectorError("a frame needs at least one image: color, depth or thermal")
    thermal_only = set(images) == {"thermal"}
    default_name = "thermal" if thermal_only else "rgbd"
    fov = h_fov_deg or (DEFAULT_THERMAL_H_FOV_DEG if thermal_only else DEFAULT_RGBD_H_FOV_DEG)
    cam = _camera(camera, next(iter(images.values())), fov, default_name)
    transform = pose if isinstance(pose, Transform) else parse_pose(pose)
    if sensor is None:
        sensor = cam.name if cam.name != "camera" else default_name
    try:
        return Frame(
            stamp=float(stamp), camera=cam, pose=transform, sensor=sensor,
            raycaster=raycaster, **images,
        )
    except DetectorError as exc:
        given = ", ".join(sources.values())
        calib = f", camera {camera}" if isinstance(camera, str | Path) else ""
        raise DetectorError(f"{exc} (inputs: {given}{calib})") from None


def load_frames(
    *,
    color: str | Path | None = None,
    depth: str | Path | None = None,
    thermal: str | Path | None = None,
    camera: str | Path | PinholeCamera | None = None,
    thermal_camera: str | Path | PinholeCamera | None = None,
    pose: str | Transform | None = None,
    thermal_pose: str | Transform | None = None,
    stamp: float = 0.0,
    raycaster: Any = None,
) -> list[Frame]:
    """The frames of one robot snapshot: an RGB-D frame (colour and/or depth) and a thermal one.

    What ``victimfusion detect --color --depth --thermal --camera
    --thermal-camera --pose`` needs. The thermal camera has its own
    calibration and, optionally, its own pose (default: ``pose``).

    Raises:
        DetectorError: no image at all, or any :func:`load_frame` error.
    """
    frames = []
    if color is not None or depth is not None:
        frames.append(
            load_frame(color=color, depth=depth, camera=camera, pose=pose, stamp=stamp,
                       raycaster=raycaster)
        )
    if thermal is not None:
        frames.append(
            load_frame(thermal=thermal, camera=thermal_camera,
                       pose=thermal_pose if thermal_pose is not None else pose,
                       stamp=stamp, raycaster=raycaster)
        )
    if not frames:
        raise DetectorError("no image given: pass a colour, depth and/or thermal image")
    return frames


# ----------------------------------------------------------------------------- running


def _as_frames(frames: Any) -> list[Any]:
    """One sample (a Frame, a ScalarSample, an AudioBlock, ...) or several, as a list."""
    single = isinstance(frames, Frame) or (hasattr(frames, "has") and hasattr(frames, "stamp"))
    return [frames] if single else list(frames)


def unrunnable(
    detectors: Iterable[Detector], frames: Frame | Iterable[Frame]
) -> dict[str, list[str]]:
    """Detectors that no frame has the images for: name → the images it needs.

    Use it to warn a CLI user who asked for ``--detector kinect_face`` but gave
    only a thermal image.
    """
    frames = _as_frames(frames)
    out = {}
    for detector in detectors:
        if all(detector.missing_inputs(f) for f in frames):
            out[detector.name] = list(detector.needs())
    return out


def _run_per_frame(
    detectors: Iterable[SampleDetector], frames: list[Any]
) -> list[list[Detection]]:
    detectors = list(detectors)
    per_frame = []
    for frame in frames:
        found = []
        for detector in detectors:
            if detector.missing_inputs(frame):
                continue
            result = detector.process(frame)
            if result is not None:
                found.append(result)
        per_frame.append(found)
    return per_frame


def run_detections(
    detectors: Iterable[SampleDetector], frames: Any
) -> list[Detection]:
    """Every detector on every sample it has the data for; skipped runs give nothing.

    ``frames`` is one sample or several: image Frames, CO2 readings, audio blocks.
    """
    return [d for found in _run_per_frame(detectors, _as_frames(frames)) for d in found]


def _tile(images: list[np.ndarray]) -> np.ndarray:
    """Images side by side, each scaled to the tallest one's height."""
    if len(images) == 1:
        return images[0]
    height = max(im.shape[0] for im in images)
    scaled = []
    for im in images:
        if im.shape[0] != height:
            width = round(im.shape[1] * height / im.shape[0])
            im = cv2.resize(im, (width, height), interpolation=cv2.INTER_NEAREST)
        scaled.append(im)
    return np.hstack(scaled)


def run_detectors(
    detectors: Iterable[Detector],
    frames: Frame | Iterable[Frame],
    annotate: bool = False,
) -> tuple[list[FeatureBatch], np.ndarray | None]:
    """Run detectors on one frame (or the frames of one snapshot).

    Each detector runs on every frame that holds the images it needs (a heat
    detector on the thermal frame, a face detector on the RGB-D frame);
    detectors skipped by ``frame_rate`` or a moving camera send no batch.

    Args:
        detectors: Detector instances (see :func:`build_detectors`).
        frames: A Frame or several.
        annotate: Also return a BGR image with every feature drawn as an
            ellipse in its detector's colour (Figures 4.7-4.15); several
            frames are drawn side by side.

    Returns:
        ``(batches, image)``: the FeatureBatches in detector order per frame
        (empty batches included: "looked and saw nothing"), and the annotated
        image or None.
    """
    frames = _as_frames(frames)
    per_frame = _run_per_frame(detectors, frames)
    batches = [d.batch for found in per_frame for d in found]
    if not annotate:
        return batches, None
    drawn = [
        draw_detections(base_image(f), found) for f, found in zip(frames, per_frame, strict=True)
    ]
    return batches, _tile(drawn)
