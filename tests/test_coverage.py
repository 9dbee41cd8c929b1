"""The coverage map: where each feature type's sensors looked (fields of view and walls)."""

from __future__ import annotations

import numpy as np

from tests.helpers import batch
from victimfusion.coverage import coverage_map
from victimfusion.geometry.grid import OccupancyGrid
from victimfusion.geometry.raycast import GridRayCaster
from victimfusion.geometry.visibility import OcclusionTest


def test_cells_in_view_are_counted_cells_behind_a_wall_and_behind_the_sensor_are_not():
    data = np.zeros((40, 80), np.int8)  # 8 m x 4 m at 0.1 m
    data[:, 40] = 100  # a wall at x = 4 m
    grid = OccupancyGrid(data, 0.1)
    occlusion = OcclusionTest(GridRayCaster(grid, floor=-0.05, ceiling=2.5))
    stream = [
        batch(0.0, "face", [], sensor_position=(1.0, 2.0, 0.4)),
        batch(0.0, "hole", [], sensor_position=(1.0, 2.0, 0.4)),  # same view, another type
        batch(0.1, "face", [], sensor_position=(1.0, 2.0, 0.4)),  # thinned: < 0.5 s later
        batch(1.0, "face", [], sensor_position=(1.0, 2.0, 0.4)),
        {"stamp": 2.0, "verification": {"action": "delete", "id": "verified_victim/1"}},
    ]
    cov = coverage_map(stream, (0.0, 0.0, 8.0, 4.0), occlusion, cell=0.5, height=0.4)
    assert cov["shape"] == [8, 16]
    face = np.asarray(cov["looks"]["face"])
    hole = np.asarray(cov["looks"]["hole"])
    row = 4  # y = 2.25 m, straight ahead
    assert face[row, 4] == 2 and hole[row, 4] == 1  # x = 2.25 m: in view, two face looks
    assert face[row, 0] == 0  # x = 0.25 m: behind the sensor
    assert face[row, 10] == 0  # x = 5.25 m: in the frustum but behind the wall
    assert "heat" not in cov["looks"]
    without_map = np.asarray(
        coverage_map(stream, (0.0, 0.0, 8.0, 4.0), None, 0.5, 0.4)["looks"]["face"]
    )
    assert without_map[row, 10] == 2  # the field of view alone sees through the wall
