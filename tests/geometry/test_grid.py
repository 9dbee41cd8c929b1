"""Occupancy grids and the map_server format (nav_msgs/OccupancyGrid semantics)."""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest
import yaml

from victimfusion.errors import GeometryError
from victimfusion.geometry.grid import OccupancyGrid

MAP_YAML = {
    "image": "map.pgm",
    "resolution": 0.05,
    "origin": [-2.0, -1.0, 0.0],
    "negate": 0,
    "occupied_thresh": 0.65,
    "free_thresh": 0.196,
}


def write_map(tmp_path, pixels, **overrides):
    cv2.imwrite(str(tmp_path / "map.pgm"), pixels)
    doc = {**MAP_YAML, **overrides}
    (tmp_path / "map.yaml").write_text(yaml.safe_dump(doc))
    return tmp_path / "map.yaml"


def test_load_map_saver_image_row_zero_is_lowest_y(tmp_path):
    pixels = np.full((4, 5), 254, dtype=np.uint8)  # free
    pixels[0, 0] = 0  # top-left: occupied, highest y
    pixels[3, 4] = 205  # bottom-right: unknown, lowest y
    grid = OccupancyGrid.load(write_map(tmp_path, pixels))
    assert grid.data.shape == (4, 5)
    assert grid.data[3, 0] == 100 and grid.data[0, 4] == -1
    assert (grid.data == 0).sum() == 18
    assert grid.resolution == 0.05 and grid.origin == (-2.0, -1.0, 0.0)
    # The occupied cell's centre in map coordinates.
    np.testing.assert_allclose(grid.cell_to_world(0, 3), [[-1.975, -0.825, 0.0]])
    assert grid.value_at([[-1.975, -0.825, 0.0], [50.0, 0.0, 0.0]]).tolist() == [100, -1]


def test_negate_and_scale_modes_follow_map_server(tmp_path):
    pixels = np.array([[0, 128, 255]], dtype=np.uint8)
    negated = OccupancyGrid.load(write_map(tmp_path, pixels, negate=1))
    assert negated.data.tolist() == [[0, -1, 100]]
    scaled = OccupancyGrid.load(write_map(tmp_path, pixels, mode="scale"))
    # occ = (255 - 128) / 255 = 0.498 -> 1 + 98 * (0.498 - 0.196) / (0.65 - 0.196) = 66
    assert scaled.data.tolist() == [[100, 66, 0]]


@pytest.mark.parametrize("values", [[0, 100, -1], [0, 37, 100, -1, 64]], ids=["trinary", "raw"])
def test_map_server_round_trip(tmp_path, values):
    rng = np.random.default_rng(3)
    data = rng.choice(np.array(values, dtype=np.int8), size=(23, 31))
    grid = OccupancyGrid(data, 0.1, (1.5, -2.25, math.pi / 2))
    image = grid.save(tmp_path / "saved.yaml")
    assert image.name == "saved.pgm" and image.is_file()
    loaded = OccupancyGrid.load(tmp_path / "saved.yaml")
    np.testing.assert_array_equal(loaded.data, grid.data)
    assert (loaded.resolution, loaded.origin) == (grid.resolution, grid.origin)


def test_png_with_colour_channels_is_averaged(tmp_path):
    pixels = np.zeros((2, 2, 3), dtype=np.uint8)
    pixels[0] = 254
    cv2.imwrite(str(tmp_path / "map.png"), pixels)
    (tmp_path / "m.yaml").write_text(yaml.safe_dump({**MAP_YAML, "image": "map.png"}))
    assert OccupancyGrid.load(tmp_path / "m.yaml").data.tolist() == [[100, 100], [0, 0]]


@pytest.mark.parametrize("key", ["image", "resolution", "origin", "negate", "occupied_thresh"])
def test_missing_key_names_file_and_key(tmp_path, key):
    path = write_map(tmp_path, np.zeros((2, 2), np.uint8))
    doc = yaml.safe_load(path.read_text())
    del doc[key]
    path.write_text(yaml.safe_dump(doc))
    with pytest.raises(GeometryError, match=rf"map\.yaml: missing key '{key}'"):
        OccupancyGrid.load(path)


def test_missing_image_names_yaml_and_image(tmp_path):
    path = tmp_path / "map.yaml"
    path.write_text(yaml.safe_dump({**MAP_YAML, "image": "gone.pgm"}))
    with pytest.raises(GeometryError, match=r"map\.yaml: key 'image' names .*gone\.pgm"):
        OccupancyGrid.load(path)


def test_bad_values_are_named(tmp_path):
    path = write_map(tmp_path, np.zeros((2, 2), np.uint8), mode="fancy")
    with pytest.raises(GeometryError, match="'mode' is 'fancy'; accepted: trinary, scale, raw"):
        OccupancyGrid.load(path)
    path = write_map(tmp_path, np.zeros((2, 2), np.uint8), resolution="fine")
    with pytest.raises(GeometryError, match="'resolution' must be a number, got 'fine'"):
        OccupancyGrid.load(path)
    with pytest.raises(GeometryError, match="no_such.yaml"):
        OccupancyGrid.load(tmp_path / "no_such.yaml")
    with pytest.raises(GeometryError, match=r"is 101"):
        OccupancyGrid(np.array([[101]]), 0.1)
