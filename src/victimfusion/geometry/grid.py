"""A 2D occupancy grid with ``nav_msgs/OccupancyGrid`` semantics (thesis 4.1.2, Figure 4.4(a)).

Each cell holds the probability of occupancy in percent: 0 (free) to 100
(occupied), −1 for unexplored (the thesis: "low values mean an
obstacle-free area, high values mean an obstacle like a wall and −1 is an
unexplored area"). ``data[row, col]`` with row 0 the *lowest* y, as in ROS;
``origin`` is the map pose (x, y, yaw) of the outer corner of cell (0, 0).

Grids load from and save to the ROS ``map_server`` format: an image (PGM,
PNG, …) plus a YAML file with ``image``, ``resolution``, ``origin``,
``negate``, ``occupied_thresh``, ``free_thresh`` and optional ``mode``
(``trinary``, the default, ``scale`` or ``raw``), interpreted as
``map_server``'s ``image_loader`` does. Saving writes what ``map_saver``
writes (trinary: occupied black 0, free 254, unknown 205), or ``raw``
mode when the grid holds values other than 0, 100 and −1, so a saved grid
loads back unchanged.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from ..errors import GeometryError
from .transforms import Transform

__all__ = ["FREE", "OCCUPIED", "UNKNOWN", "OccupancyGrid"]

#: Cell values of ``nav_msgs/OccupancyGrid``.
FREE, OCCUPIED, UNKNOWN = 0, 100, -1

_REQUIRED_KEYS = ("image", "resolution", "origin", "negate", "occupied_thresh", "free_thresh")
_MODES = ("trinary", "scale", "raw")


@dataclass(frozen=True, eq=False)
class OccupancyGrid:
    """A 2D occupancy grid (``nav_msgs/OccupancyGrid``).

    Args:
        data: int8 array (height, width); 0–100 occupancy, −1 unknown; row 0
            is the lowest y.
        resolution: Cell edge length in metres.
        origin: Map pose (x, y, yaw in radians) of the outer corner of cell (0, 0).
        frame: The frame the grid is in (``map``).

    Raises:
        GeometryError: When ``data`` is not 2D, holds values outside −1…100,
            or ``resolution``/``origin`` are invalid.
    """

    data: np.ndarray
    resolution: float
    origin: tuple[float, float, float] = (0.0, 0.0, 0.0)
    frame: str = "map"

    def __post_init__(self) -> None:
        data = np.asarray(self.data)
        if data.ndim != 2 or data.size == 0:
            raise GeometryError(f"grid data must be a non-empty 2D array, got shape {data.shape}")
        if not np.issubdtype(data.dtype, np.integer):
            raise GeometryError(f"grid data must be integers (int8), got dtype {data.dtype}")
        bad = (data < -1) | (data > 100)
        if bad.any():
            row, col = np.argwhere(bad)[0]
            raise GeometryError(
                f"grid cell (row {row}, col {col}) is {int(data[row, col])}; accepted: 0-100 "
                f"occupancy or -1 unknown"
            )
        data = data.astype(np.int8)
        data.setflags(write=False)
        object.__setattr__(self, "data", data)
        resolution = float(self.resolution)
        if not (math.isfinite(resolution) and resolution > 0.0):
            raise GeometryError(f"grid resolution must be finite and > 0, got {self.resolution!r}")
        object.__setattr__(self, "resolution", resolution)
        origin = np.asarray(self.origin, dtype=float).reshape(-1)
        if origin.shape != (3,) or not np.all(np.isfinite(origin)):
            raise GeometryError(f"grid origin must be finite (x, y, yaw), got {self.origin!r}")
        object.__setattr__(self, "origin", tuple(float(c) for c in origin))

    # -- shape and frames -------------------------------------------------

    @property
    def height(self) -> int:
        """Number of rows (cells along y)."""
        return int(self.data.shape[0])

    @property
    def width(self) -> int:
        """Number of columns (cells along x)."""
        return int(self.data.shape[1])

    @property
    def origin_transform(self) -> Transform:
        """Maps grid-local coordinates (metres from the corner of cell (0, 0)) into the map."""
        x, y, yaw = self.origin
        half = yaw / 2.0
        return Transform([x, y, 0.0], [0.0, 0.0, math.sin(half), math.cos(half)])

    def world_to_cell(self, points: object) -> tuple[np.ndarray, np.ndarray]:
        """Column and row indices (int64) of the cells holding map points (n, 3) or (n, 2).

        Indices may lie outside the grid; see :meth:`contains`.
        """
        pts = np.asarray(points, dtype=float)
        pts = pts.reshape(-1, pts.shape[-1]) if pts.ndim else pts
        if pts.shape[-1] == 2:
            pts = np.column_stack([pts, np.zeros(len(pts))])
        local = self.origin_transform.inverse().apply(pts)
        col = np.floor(local[:, 0] / self.resolution).astype(np.int64)
        row = np.floor(local[:, 1] / self.resolution).astype(np.int64)
        return col, row

    def cell_to_world(self, col: object, row: object) -> np.ndarray:
        """Map (x, y, 0) of cell centres, shape (n, 3)."""
        col_arr, row_arr = np.broadcast_arrays(np.asarray(col, float), np.asarray(row, float))
        local = np.column_stack(
            [
                (col_arr.reshape(-1) + 0.5) * self.resolution,
                (row_arr.reshape(-1) + 0.5) * self.resolution,
                np.zeros(col_arr.size),
            ]
        )
        return self.origin_transform.apply(local)

    def contains(self, col: np.ndarray, row: np.ndarray) -> np.ndarray:
        """Whether cell indices lie inside the grid."""
        return (col >= 0) & (col < self.width) & (row >= 0) & (row < self.height)

    def value_at(self, points: object) -> np.ndarray:
        """Cell values at map points; cells outside the grid read as −1 (unknown)."""
        col, row = self.world_to_cell(points)
        inside = self.contains(col, row)
        out = np.full(len(col), UNKNOWN, dtype=np.int8)
        out[inside] = self.data[row[inside], col[inside]]
        return out

    # -- map_server I/O ---------------------------------------------------

    @classmethod
    def load(cls, yaml_path: str | Path) -> OccupancyGrid:
        """Load a ROS ``map_server`` map (YAML + image).

        The image path in the YAML is relative to the YAML file's folder.
        Colour images are averaged over their colour channels; in ``scale``
        mode a transparent pixel is unknown.

        Raises:
            GeometryError: Naming the file and the key when the YAML is
                missing, malformed, lacks a key or holds a bad value, or the
                image cannot be read.
        """
        yaml_path = Path(yaml_path)
        try:
            doc = yaml.safe_load(yaml_path.read_text(encoding="utf-8"))
        except OSError as exc:
            raise GeometryError(f"{yaml_path}: cannot read map YAML: {exc}") from exc
        except yaml.YAMLError as exc:
            raise GeometryError(f"{yaml_path}: not valid YAML: {exc}") from exc
        if not isinstance(doc, dict):
            raise GeometryError(f"{yaml_path}: a map_server map YAML must be a mapping")
        for key in _REQUIRED_KEYS:
            if key not in doc:
                raise GeometryError(
                    f"{yaml_path}: missing key {key!r}; a map_server YAML needs "
                    f"{', '.join(_REQUIRED_KEYS)} (and optional mode)"
                )
        resolution = _number(doc, "resolution", yaml_path)
        occ_th = _number(doc, "occupied_thresh", yaml_path)
        free_th = _number(doc, "free_thresh", yaml_path)
        if not (0.0 <= free_th <= occ_th <= 1.0):
            raise GeometryError(
                f"{yaml_path}: need 0 <= free_thresh <= occupied_thresh <= 1, got "
                f"free_thresh={free_th!r}, occupied_thresh={occ_th!r}"
            )
        origin = doc["origin"]
        if not (isinstance(origin, list) and len(origin) == 3):
            raise GeometryError(f"{yaml_path}: key 'origin' must be [x, y, yaw], got {origin!r}")
        negate = doc["negate"]
        if negate not in (0, 1, True, False):
            raise GeometryError(f"{yaml_path}: key 'negate' must be 0 or 1, got {negate!r}")
        mode = doc.get("mode", "trinary")
        if mode not in _MODES:
            raise GeometryError(
                f"{yaml_path}: key 'mode' is {mode!r}; accepted: {', '.join(_MODES)}"
            )
        image_name = doc["image"]
        if not isinstance(image_name, str) or not image_name:
            raise GeometryError(f"{yaml_path}: key 'image' must be a file name, got {image_name!r}")
        image_path = Path(image_name)
        if not image_path.is_absolute():
            image_path = yaml_path.parent / image_path
        import cv2  # imported here: the core (tracking) must not load OpenCV

        image = cv2.imread(str(image_path), cv2.IMREAD_UNCHANGED)
        if image is None:
            raise GeometryError(
                f"{yaml_path}: key 'image' names {str(image_path)!r}, which does not exist or "
                f"is not an image OpenCV can read"
            )
        if image.dtype != np.uint8:
            raise GeometryError(f"{image_path}: map images must be 8-bit, got {image.dtype}")
        data = _image_to_data(image, bool(negate), occ_th, free_th, mode)
        try:
            return cls(data, resolution, tuple(origin))
        except GeometryError as exc:
            raise GeometryError(f"{yaml_path}: {exc}") from exc

    def save(
        self, yaml_path: str | Path, image: str | None = None, mode: str | None = None
    ) -> Path:
        """Save as a ROS ``map_server`` map (what ``map_saver`` writes).

        Args:
            yaml_path: Where to write the YAML.
            image: Image file name next to the YAML; default: the YAML's
                name with ``.pgm``.
            mode: ``trinary`` (occupied ≥ 65 black, free ≤ 25 white 254,
                else unknown grey 205: map_saver's thresholds) or ``raw``
                (cell values as grey levels, −1 as 255; lossless). Default:
                ``trinary`` when every cell is 0, 100 or −1, else ``raw``.

        Returns:
            The path of the written image.

        Raises:
            GeometryError: When the mode is unknown or a file cannot be written.
        """
        yaml_path = Path(yaml_path)
        if mode is None:
            mode = "trinary" if np.isin(self.data, (FREE, OCCUPIED, UNKNOWN)).all() else "raw"
        if mode not in ("trinary", "raw"):
            raise GeometryError(f"save mode {mode!r} is not supported; accepted: trinary, raw")
        image_name = image or yaml_path.with_suffix(".pgm").name
        image_path = yaml_path.parent / image_name
        flipped = self.data[::-1]  # image row 0 is the highest y
        if mode == "trinary":
            pixels = np.full(flipped.shape, 205, dtype=np.uint8)
            pixels[(flipped >= 0) & (flipped <= 25)] = 254
            pixels[flipped >= 65] = 0
        else:
            pixels = flipped.astype(np.uint8)  # -1 -> 255, as map_server's raw mode reads it
        import cv2

        if not cv2.imwrite(str(image_path), pixels):
            raise GeometryError(f"{image_path}: OpenCV could not write the map image")
        doc: dict[str, Any] = {
            "image": image_name,
            "resolution": self.resolution,
            "origin": list(self.origin),
            "negate": 0,
            "occupied_thresh": 0.65,
            "free_thresh": 0.196,
        }
        if mode == "raw":
            doc["mode"] = "raw"
        try:
            yaml_path.write_text(yaml.safe_dump(doc, sort_keys=False), encoding="utf-8")
        except OSError as exc:
            raise GeometryError(f"{yaml_path}: cannot write map YAML: {exc}") from exc
        return image_path


def _number(doc: dict[str, Any], key: str, path: Path) -> float:
    value = doc[key]
    try:
        number = float(value)
    except (TypeError, ValueError) as exc:
        raise GeometryError(f"{path}: key {key!r} must be a number, got {value!r}") from exc
    if not math.isfinite(number):
        raise GeometryError(f"{path}: key {key!r} must be finite, got {value!r}")
    return number


def _image_to_data(
    image: np.ndarray, negate: bool, occ_th: float, free_th: float, mode: str
) -> np.ndarray:
    """Grid data (row 0 = lowest y) from a map image, as ``map_server``'s ``image_loader``."""
    alpha = None
    if image.ndim == 3:
        channels = image.shape[2]
        if channels in (2, 4):  # grey+alpha or BGRA
            alpha = image[:, :, -1]
            image = image[:, :, :-1]
        grey = image.astype(np.float64).mean(axis=2)
    else:
        grey = image.astype(np.float64)
    if mode == "raw":
        data = np.rint(grey).astype(np.int64)
        data = np.where(data > 100, UNKNOWN, data)  # 255 (-1 as int8) and other out-of-range
    else:
        if negate:
            grey = 255.0 - grey
        occ = (255.0 - grey) / 255.0
        data = np.full(grey.shape, UNKNOWN, dtype=np.int64)
        data[occ > occ_th] = OCCUPIED
        data[occ < free_th] = FREE
        if mode == "scale":
            between = (occ <= occ_th) & (occ >= free_th)
            if alpha is not None:
                between &= alpha == 255
            if occ_th > free_th:
                ratio = (occ - free_th) / (occ_th - free_th)
                data[between] = np.rint(1.0 + 98.0 * ratio[between]).astype(np.int64)
    return data[::-1].astype(np.int8)
