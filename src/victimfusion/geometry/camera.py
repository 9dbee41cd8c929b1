"""A pinhole camera and depth-image helpers (thesis 4.1.1 eq. 4.1–4.2, 4.1.2 eq. 4.6).

Intrinsics follow ``sensor_msgs/CameraInfo``: focal lengths ``fx``, ``fy``
and principal point ``cx``, ``cy`` in pixels. Pixel coordinates (u, v) are
column and row with (0, 0) the centre of the top-left pixel, so the image
covers u in [−0.5, width − 0.5) and v in [−0.5, height − 0.5) (OpenCV/ROS).
Directions and points are in the camera's *optical* frame (z forward, x
right, y down); :data:`~victimfusion.geometry.transforms.OPTICAL_TO_BODY`
turns them into the REP-103 body frame the rest of victimfusion uses.

The thesis writes one ``focal_length`` for both axes; a calibrated camera has
two, and ``fx == fy`` reproduces the thesis.

Depth images are ``16UC1`` millimetres (eq. 4.1) or ``32FC1`` metres;
0 or NaN means "no reading".
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from ..errors import GeometryError
from ..messages import FrustumFov

__all__ = ["PinholeCamera", "depth_to_metres", "robust_depth"]


def _positive(value: object, name: str) -> float:
    try:
        number = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError) as exc:
        raise GeometryError(f"camera {name} must be a number, got {value!r}") from exc
    if not (math.isfinite(number) and number > 0.0):
        raise GeometryError(f"camera {name} must be finite and > 0, got {value!r}")
    return number


@dataclass(frozen=True)
class PinholeCamera:
    """An ideal pinhole camera (``sensor_msgs/CameraInfo`` intrinsics, no distortion).

    Args:
        fx: Focal length along u, in pixels.
        fy: Focal length along v, in pixels.
        cx: Principal point u, in pixels.
        cy: Principal point v, in pixels.
        width: Image width in pixels.
        height: Image height in pixels.
        name: The ``camera_name`` of the calibration file.

    Raises:
        GeometryError: When a focal length or the image size is not positive,
            or a value is not finite.
    """

    fx: float
    fy: float
    cx: float
    cy: float
    width: int
    height: int
    name: str = "camera"

    def __post_init__(self) -> None:
        object.__setattr__(self, "fx", _positive(self.fx, "fx"))
        object.__setattr__(self, "fy", _positive(self.fy, "fy"))
        for key in ("cx", "cy"):
            value = getattr(self, key)
            try:
                number = float(value)
            except (TypeError, ValueError) as exc:
                raise GeometryError(f"camera {key} must be a number, got {value!r}") from exc
            if not math.isfinite(number):
                raise GeometryError(f"camera {key} must be finite, got {value!r}")
            object.__setattr__(self, key, number)
        for key in ("width", "height"):
            value = getattr(self, key)
            if isinstance(value, bool) or not float(value).is_integer() or int(value) <= 0:
                raise GeometryError(f"camera {key} must be a positive integer, got {value!r}")
            object.__setattr__(self, key, int(value))

    # -- construction -----------------------------------------------------

    @classmethod
    def from_fov(
        cls, width: int, height: int, h_fov_deg: float = 58.0, name: str = "camera"
    ) -> PinholeCamera:
        """An ideal camera with square pixels and a centred principal point.

        The default 58° is the Kinect's horizontal opening angle (the
        DESIGN.md example view).

        Args:
            width: Image width in pixels.
            height: Image height in pixels.
            h_fov_deg: Full horizontal opening angle, in (0, 180) degrees.
        """
        if not 0.0 < float(h_fov_deg) < 180.0:
            raise GeometryError(f"h_fov_deg must be in (0, 180), got {h_fov_deg!r}")
        f = (float(width) / 2.0) / math.tan(math.radians(float(h_fov_deg)) / 2.0)
        cx, cy = (float(width) - 1.0) / 2.0, (float(height) - 1.0) / 2.0
        return cls(f, f, cx, cy, width, height, name)

    @classmethod
    def from_yaml(cls, path: str | Path) -> PinholeCamera:
        """Load a ROS ``camera_calibration`` YAML file (as written by ``cameracalibrator``).

        Reads ``image_width``, ``image_height``, ``camera_matrix`` (``rows``,
        ``cols``, ``data`` = the row-major 3×3 K) and the optional
        ``camera_name``. With a ``projection_matrix`` P, its intrinsics are used
        (those of the rectified image, as ROS ``image_geometry`` does);
        ``distortion_*`` and ``rectification_matrix`` are ignored: use
        rectified images.

        Raises:
            GeometryError: Naming the file and the key when the file is
                missing, not YAML, lacks a key, or holds a bad value.
        """
        path = Path(path)
        try:
            text = path.read_text(encoding="utf-8")
        except OSError as exc:
            raise GeometryError(f"{path}: cannot read camera calibration file: {exc}") from exc
        try:
            doc = yaml.safe_load(text)
        except yaml.YAMLError as exc:
            raise GeometryError(f"{path}: not valid YAML: {exc}") from exc
        if not isinstance(doc, dict):
            raise GeometryError(f"{path}: a camera calibration must be a YAML mapping")
        return cls._from_mapping(doc, str(path))

    @classmethod
    def from_camera_info(
        cls,
        k: object,
        width: int,
        height: int,
        p: object = None,
        name: str = "camera",
        where: str = "CameraInfo",
    ) -> PinholeCamera:
        """The camera of a ``sensor_msgs/CameraInfo`` message (its ``k``, ``p``, size).

        As :meth:`from_yaml`: with a projection matrix P, its intrinsics are
        used (those of the rectified image, as ROS ``image_geometry`` does).

        Args:
            k: The row-major 3x3 K (9 numbers).
            width: ``width`` of the message.
            height: ``height`` of the message.
            p: The row-major 3x4 P (12 numbers), or None; all zeros is ignored.
            name: The camera's name (its frame id).
            where: Where the message came from, for errors (``run.bag@12.3s /camera_info``).

        Raises:
            GeometryError: naming ``where``: an uncalibrated camera (K all zeros),
                a bad size or value.
        """
        k_list = [float(x) for x in np.asarray(k, dtype=float).reshape(-1)]
        if len(k_list) == 9 and not any(k_list):
            raise GeometryError(
                f"{where}: the camera is not calibrated (K is all zeros); calibrate it or "
                "give a calibration file (camera_file in the sensors config)"
            )
        doc: dict[str, Any] = {
            "image_width": width,
            "image_height": height,
            "camera_name": name,
            "camera_matrix": {"rows": 3, "cols": 3, "data": k_list},
        }
        if p is not None:
            p_list = [float(x) for x in np.asarray(p, dtype=float).reshape(-1)]
            if any(p_list):
                doc["projection_matrix"] = {"rows": 3, "cols": 4, "data": p_list}
        return cls._from_mapping(doc, where)

    @classmethod
    def _from_mapping(cls, doc: dict[str, Any], where: str) -> PinholeCamera:
        for key in ("image_width", "image_height", "camera_matrix"):
            if key not in doc:
                raise GeometryError(f"{where}: missing key {key!r} (ROS camera calibration YAML)")
        matrix = doc["camera_matrix"]
        if not isinstance(matrix, dict) or "data" not in matrix:
            raise GeometryError(
                f"{where}: key 'camera_matrix' must be a mapping with 'rows', 'cols' and 'data', "
                f"got {matrix!r}"
            )
        rows, cols = matrix.get("rows", 3), matrix.get("cols", 3)
        try:
            k = np.asarray(matrix["data"], dtype=float)
        except (TypeError, ValueError) as exc:
            raise GeometryError(f"{where}: key 'camera_matrix.data' must be numbers") from exc
        if (rows, cols) != (3, 3) or k.shape != (9,):
            raise GeometryError(
                f"{where}: key 'camera_matrix' must be 3x3 (9 numbers), got rows={rows!r}, "
                f"cols={cols!r}, {k.size} numbers"
            )
        # Rectified images follow the projection matrix P (as ROS image_geometry
        # does); K describes the raw, distorted image.
        projection = doc.get("projection_matrix")
        if isinstance(projection, dict) and projection.get("data") is not None:
            try:
                p = np.asarray(projection["data"], dtype=float)
            except (TypeError, ValueError) as exc:
                raise GeometryError(
                    f"{where}: key 'projection_matrix.data' must be numbers"
                ) from exc
            if p.shape != (12,):
                raise GeometryError(
                    f"{where}: key 'projection_matrix' must be 3x4 (12 numbers), got {p.size}"
                )
            if p[0] > 0 and p[5] > 0:
                k = np.array([p[0], 0.0, p[2], 0.0, p[5], p[6], 0.0, 0.0, 1.0])
        try:
            return cls(
                fx=k[0],
                fy=k[4],
                cx=k[2],
                cy=k[5],
                width=doc["image_width"],
                height=doc["image_height"],
                name=str(doc.get("camera_name", "camera")),
            )
        except GeometryError as exc:
            raise GeometryError(f"{where}: {exc}") from exc

    # -- geometry ---------------------------------------------------------

    @property
    def h_fov_deg(self) -> float:
        """Full horizontal opening angle in degrees."""
        return math.degrees(2.0 * math.atan(self.width / (2.0 * self.fx)))

    @property
    def v_fov_deg(self) -> float:
        """Full vertical opening angle in degrees."""
        return math.degrees(2.0 * math.atan(self.height / (2.0 * self.fy)))

    def pixel_to_ray(self, u: object, v: object, normalize: bool = False) -> np.ndarray:
        """Directions through pixels, in the optical frame (eq. 4.6).

        Args:
            u: Column(s), any shape (broadcast against ``v``).
            v: Row(s).
            normalize: Return unit vectors instead of the eq. 4.6 form with z = 1.

        Returns:
            An array of shape ``broadcast(u, v).shape + (3,)``:
            ``((u − cx)/fx, (v − cy)/fy, 1)``.
        """
        u_arr, v_arr = np.broadcast_arrays(np.asarray(u, dtype=float), np.asarray(v, dtype=float))
        ray = np.stack(
            [(u_arr - self.cx) / self.fx, (v_arr - self.cy) / self.fy, np.ones_like(u_arr)], axis=-1
        )
        if normalize:
            ray /= np.linalg.norm(ray, axis=-1, keepdims=True)
        return ray

    def pixel_to_point(self, u: object, v: object, depth_m: object) -> np.ndarray:
        """Points at pixels and depths, in the optical frame (eq. 4.2).

        ``depth_m`` is the distance along the optical axis (z) in metres, as a
        depth camera measures it (eq. 4.1 converts ``16UC1`` to metres). NaN
        depths give NaN points.

        Returns:
            An array of shape ``broadcast(u, v, depth_m).shape + (3,)``.
        """
        depth = np.asarray(depth_m, dtype=float)
        u_arr, v_arr, depth = np.broadcast_arrays(
            np.asarray(u, dtype=float), np.asarray(v, dtype=float), depth
        )
        return self.pixel_to_ray(u_arr, v_arr) * depth[..., None]

    def project(self, points_optical: object) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Project optical-frame points into the image (the inverse of eq. 4.2).

        Args:
            points_optical: An (n, 3) array (or (3,)) in the optical frame.

        Returns:
            ``(u, v, in_image)``: pixel coordinates (NaN for points not in front
            of the camera) and a mask of points in front of the camera whose
            pixel lies inside the image.
        """
        pts = np.asarray(points_optical, dtype=float)
        if pts.shape[-1:] != (3,):
            raise GeometryError(f"points_optical must have shape (n, 3), got {pts.shape}")
        x, y, z = pts[..., 0], pts[..., 1], pts[..., 2]
        front = z > 0.0
        with np.errstate(divide="ignore", invalid="ignore"):
            u = np.where(front, self.fx * x / z + self.cx, np.nan)
            v = np.where(front, self.fy * y / z + self.cy, np.nan)
            inside = (
                front & (u >= -0.5) & (u < self.width - 0.5) & (v >= -0.5) & (v < self.height - 0.5)
            )
        return u, v, inside

    def frustum(self, min_range: float, max_range: float) -> FrustumFov:
        """The camera's field of view as a :class:`~victimfusion.messages.FrustumFov`.

        The frustum is centred on the optical axis (the sensor's x axis in the
        body frame) with the camera's full opening angles; a principal point
        off the image centre is not represented.
        """
        return FrustumFov(
            h_fov_deg=self.h_fov_deg,
            v_fov_deg=self.v_fov_deg,
            min_range=float(min_range),
            max_range=float(max_range),
        )


def depth_to_metres(
    image: np.ndarray, min_range: float = 0.0, max_range: float = math.inf
) -> np.ndarray:
    """A depth image in metres, invalid readings as NaN (eq. 4.1).

    Args:
        image: ``16UC1`` (uint16 millimetres, eq. 4.1: depth = value / 1000)
            or ``32FC1`` (float32 metres).
        min_range: Readings nearer than this (metres) are invalid, e.g. 0.7
            for the Kinect (4.1.1).
        max_range: Readings farther than this (metres) are invalid, e.g. 6.0.

    Returns:
        A float32 array of the same shape; 0, NaN and out-of-range readings are NaN.

    Raises:
        GeometryError: For any other dtype.
    """
    image = np.asarray(image)
    if image.dtype == np.uint16:
        depth = image.astype(np.float32) / np.float32(1000.0)  # eq. 4.1
    elif image.dtype == np.float32:
        depth = image.copy()
    else:
        raise GeometryError(
            f"depth image dtype {image.dtype} is not supported; accepted: uint16 (16UC1, "
            f"millimetres) or float32 (32FC1, metres)"
        )
    with np.errstate(invalid="ignore"):
        invalid = ~np.isfinite(depth) | (depth <= 0.0) | (depth < min_range) | (depth > max_range)
    depth[invalid] = np.nan
    return depth


def robust_depth(depth_m: np.ndarray, u: object, v: object, window: int = 5) -> np.ndarray:
    """The median of the valid depths in a ``window``×``window`` patch around each pixel.

    A single depth pixel at a feature's centre is often missing (edges,
    reflections); the median of its neighbourhood is the usual fix.

    Args:
        depth_m: A depth image in metres with NaN for no reading
            (see :func:`depth_to_metres`).
        u: Column(s) of the feature centre(s); rounded to the nearest pixel.
        v: Row(s).
        window: Odd patch size in pixels.

    Returns:
        float64 depth(s) with the shape of ``broadcast(u, v)``; NaN where the
        patch holds no valid reading or the pixel lies outside the image.
    """
    if (
        isinstance(window, bool)
        or not isinstance(window, (int, np.integer))
        or window < 1
        or window % 2 == 0
    ):
        raise GeometryError(f"window must be a positive odd integer, got {window!r}")
    depth = np.asarray(depth_m, dtype=float)
    if depth.ndim != 2:
        raise GeometryError(f"depth_m must be a 2D image, got shape {depth.shape}")
    u_arr, v_arr = np.broadcast_arrays(np.asarray(u, dtype=float), np.asarray(v, dtype=float))
    shape = u_arr.shape
    uc = np.rint(u_arr.reshape(-1))
    vc = np.rint(v_arr.reshape(-1))
    height, width = depth.shape
    valid_centre = np.isfinite(uc) & np.isfinite(vc)
    uc = np.where(valid_centre, uc, -1e9).astype(np.int64)
    vc = np.where(valid_centre, vc, -1e9).astype(np.int64)
    valid_centre &= (uc >= 0) & (uc < width) & (vc >= 0) & (vc < height)
    half = window // 2
    offsets = np.arange(-half, half + 1)
    cols = uc[:, None, None] + offsets[None, None, :]
    rows = vc[:, None, None] + offsets[None, :, None]
    cols, rows = np.broadcast_arrays(cols, rows)
    inside = (cols >= 0) & (cols < width) & (rows >= 0) & (rows < height)
    patch = depth[np.clip(rows, 0, height - 1), np.clip(cols, 0, width - 1)]
    patch = np.where(inside & valid_centre[:, None, None], patch, np.nan)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # all-NaN patches → NaN
        result = np.nanmedian(patch.reshape(len(uc), -1), axis=1) if len(uc) else np.empty(0)
    return result.reshape(shape)
