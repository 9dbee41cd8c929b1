"""Occlusion and the visibility test of 4.3 (the is_visible service of 5.1)."""

from __future__ import annotations

import numpy as np
import pytest

from victimfusion.errors import GeometryError
from victimfusion.geometry.grid import OccupancyGrid
from victimfusion.geometry.raycast import GridRayCaster
from victimfusion.geometry.visibility import OcclusionTest, load_map, visible_points
from victimfusion.messages import FrustumFov, SensorView

EYE = (0.0, 0.0, 0.5)


@pytest.fixture
def caster(room) -> GridRayCaster:
    return GridRayCaster(room, floor=0.0, ceiling=2.0)


def test_behind_the_wall_is_hidden_in_front_is_visible(caster):
    targets = np.array(
        [
            [5.0, 0.0, 0.5],  # behind the wall
            [2.0, 0.5, 0.5],  # in front
            [3.0, 0.0, 0.5],  # on the wall face (where 4.1.2 puts a feature)
            [3.05, 0.0, 0.5],  # half a cell into the wall: within the tolerance
            [3.15, 0.0, 0.5],  # deeper into the wall
            [5.0, 2.0, 0.5],  # past the end of the wall
            [2.0, 0.0, -0.3],  # below the floor
            [2.0, 0.0, 2.3],  # above the ceiling
            [0.0, 0.0, 0.5],  # the observer itself
        ]
    )
    assert caster.visible_many(EYE, targets).tolist() == [
        False,
        True,
        True,
        True,
        False,
        True,
        False,
        False,
        True,
    ]
    assert caster.is_visible(EYE, (2.0, 0.5, 0.5))
    assert not caster.is_visible(EYE, (5.0, 0.0, 0.5))


def test_unknown_space_does_not_occlude_unless_asked(caster):
    far = (8.5, 2.9, 0.5)  # in the unexplored band x >= 8, past the wall's end
    assert caster.is_visible(EYE, far)
    assert not caster.is_visible(EYE, far, unknown_occludes=True)
    assert caster.is_visible(EYE, (20.0, 8.0, 0.5))  # outside the map: the border does not occlude


def test_occlusion_test_and_field_of_view(caster):
    sensor = SensorView(
        position=EYE,
        orientation=(0.0, 0.0, 0.0, 1.0),
        fov=FrustumFov(h_fov_deg=90.0, v_fov_deg=60.0, min_range=0.3, max_range=10.0),
    )
    points = np.array([[2.0, 0.0, 0.5], [5.0, 0.0, 0.5], [-2.0, 0.0, 0.5], [5.0, 2.0, 0.5]])
    occlusion = OcclusionTest(caster)
    assert occlusion(sensor, points).tolist() == [True, False, True, True]
    assert visible_points(sensor, points).tolist() == [True, True, False, True]
    assert visible_points(sensor, points, occlusion).tolist() == [True, False, False, True]
    assert occlusion(sensor, np.zeros((0, 3))).shape == (0,)
    with pytest.raises(GeometryError, match=r"target 0 must be finite"):
        occlusion(sensor, np.array([[np.nan, 0.0, 0.0]]))


def test_load_map_grid(tmp_path, room):
    room.save(tmp_path / "room.yaml")
    loaded = load_map(tmp_path / "room.yaml", kind="grid", floor=0.0, ceiling=2.0)
    assert isinstance(loaded, GridRayCaster)
    assert loaded.cast(EYE, (1, 0, 0)).distance == pytest.approx(3.0)
    with pytest.raises(GeometryError, match="accepted: grid, octomap"):
        load_map(tmp_path / "room.yaml", kind="voxels")


def test_a_target_just_below_the_floor_stays_visible_at_a_grazing_angle():
    # Review regression: a track on the floor whose mean z is 1-2 cm below it was hidden.
    g = GridRayCaster(OccupancyGrid(np.zeros((100, 100), np.int8), 0.05), floor=0.0, ceiling=2.5)
    for dz in (0.0, -0.01, -0.02):
        assert g.is_visible([0.5, 2.5, 0.5], [4.5, 2.5, dz])
    assert not g.is_visible([0.5, 2.5, 0.5], [4.5, 2.5, -0.3])  # well below: not a place


@pytest.mark.parametrize("backend", ["numpy", "numba"])
def test_an_observer_outside_the_grid_does_not_see_through_walls(backend):
    pytest.importorskip("numba") if backend == "numba" else None
    data = np.zeros((20, 20), dtype=np.int8)  # 1 m x 1 m at 0.05 m
    data[:, 10] = 100  # a wall at x = 0.5 .. 0.55
    g = GridRayCaster(OccupancyGrid(data, 0.05), floor=0.0, ceiling=2.0, backend=backend)
    outside = [-0.3, 0.5, 0.5]
    assert g.visible_many(
        outside, [[0.8, 0.5, 0.5], [0.3, 0.5, 0.5], [-0.6, 0.5, 0.5]]
    ).tolist() == [
        False,  # behind the wall
        True,  # in front of it, inside the grid
        True,  # outside the grid too: no cell in between
    ]
