"""The exported map (victims.png) turns a map by its yaw, like the page."""

from __future__ import annotations

import math

import cv2
import numpy as np

from victimfusion.console.render import map_image_size, victims_map_png
from victimfusion.geometry.grid import OccupancyGrid


def _dark_extent(png: bytes) -> tuple[float, float]:
    image = cv2.imdecode(np.frombuffer(png, np.uint8), cv2.IMREAD_GRAYSCALE)
    rows, cols = np.nonzero((image > 30) & (image < 46))  # the wall's grey (0.15), not text
    spread = lambda v: float(np.percentile(v, 98) - np.percentile(v, 2))  # noqa: E731
    return spread(cols), spread(rows)


def test_a_long_wall_turned_by_ninety_degrees_stands_upright_in_the_export():
    data = np.zeros((10, 80), dtype=np.int8)
    data[4:6, :] = 100  # a wall along the map's x axis
    flat = victims_map_png(OccupancyGrid(data, 0.05, (0.0, 0.0, 0.0)), [])
    turned = victims_map_png(OccupancyGrid(data, 0.05, (0.0, 0.0, math.pi / 2)), [])
    w0, h0 = _dark_extent(flat)
    w1, h1 = _dark_extent(turned)
    assert w0 > 3 * h0  # lying along x ...
    assert h1 > 3 * w1  # ... and along y once turned
    assert map_image_size(OccupancyGrid(data, 0.05)) == (4.0, 0.5)
