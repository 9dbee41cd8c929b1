"""The 3D OctoMap caster (thesis 7.1) and the hole-in-the-wall case of Figure 4.5(a)."""

from __future__ import annotations

import sys

import numpy as np
import pytest

from victimfusion.errors import GeometryError
from victimfusion.geometry.camera import PinholeCamera
from victimfusion.geometry.grid import OccupancyGrid
from victimfusion.geometry.octomap3d import OctoMapRayCaster
from victimfusion.geometry.raycast import GridRayCaster, RayCaster
from victimfusion.geometry.transforms import BODY_TO_OPTICAL, OPTICAL_TO_BODY, Transform
from victimfusion.geometry.visibility import OcclusionTest, load_map
from victimfusion.messages import SensorView

# The scene of Figure 4.5(a): a wall 2 m ahead with a 0.4 m × 0.4 m hole at
# sensor height, a back wall 4 m ahead with a heating pad on it, seen through
# the hole. (Coordinates avoid voxel boundaries on purpose.)
SENSOR = np.array([0.0, 0.013, 0.512])
POSE = Transform(SENSOR, (0.0, 0.0, 0.0, 1.0))  # body frame, looking along +x
WALL_X, BACK_X = 2.01, 4.01
HEAT = np.array([BACK_X, 0.03, 0.53])


def in_hole(y, z):
    return (np.abs(y) < 0.2) & (np.abs(z - 0.5) < 0.2)


def render_depth(camera: PinholeCamera) -> np.ndarray:
    """The depth image (metres) a depth camera at POSE sees of the scene."""
    v, u = np.mgrid[0 : camera.height, 0 : camera.width]
    dirs = POSE.apply_vector(OPTICAL_TO_BODY.apply_vector(camera.pixel_to_ray(u, v).reshape(-1, 3)))
    depth = np.full(u.size, np.nan)
    for plane_x, holed in ((BACK_X, False), (WALL_X, True)):
        t = (plane_x - SENSOR[0]) / dirs[:, 0]  # optical z = body x here, so depth = t
        y, z = SENSOR[1] + t * dirs[:, 1], SENSOR[2] + t * dirs[:, 2]
        on = (np.abs(y) < 1.5) & (z > 0.0) & (z < 1.2)
        if holed:
            on &= ~in_hole(y, z)
        depth[on] = t[on]
    return depth.reshape(camera.height, camera.width)


@pytest.fixture(scope="module")
def map3d() -> OctoMapRayCaster:
    kinect = PinholeCamera.from_fov(160, 120, h_fov_deg=58.0, name="kinect")
    caster = OctoMapRayCaster(resolution=0.05)
    assert caster.insert_depth_image(kinect, render_depth(kinect), POSE) > 10000
    return caster


@pytest.fixture(scope="module")
def map2d() -> GridRayCaster:
    # The gmapping view of the same scene: both walls are full-height lines.
    data = np.zeros((80, 120), dtype=np.int8)  # origin (-1, -2), 0.05 m cells
    data[:, int((WALL_X + 1) / 0.05)] = 100
    data[:, int((BACK_X + 1) / 0.05)] = 100
    return GridRayCaster(OccupancyGrid(data, 0.05, (-1.0, -2.0, 0.0)), floor=0.0, ceiling=2.0)


def thermal_ray_to(target: np.ndarray) -> np.ndarray:
    """The world direction of the thermal pixel that sees ``target`` (eq. 4.6, 4.7)."""
    thermal = PinholeCamera.from_fov(160, 120, h_fov_deg=40.0, name="thermal")
    u, v, inside = thermal.project(BODY_TO_OPTICAL.apply(POSE.inverse().apply(target))[None])
    assert inside[0]
    u, v = np.rint(u[0]), np.rint(v[0])  # a detector reports whole pixels
    return POSE.apply_vector(OPTICAL_TO_BODY.apply_vector(thermal.pixel_to_ray(u, v)))


def test_figure_4_5a_heat_through_a_hole(map2d, map3d):
    direction = thermal_ray_to(HEAT)
    flat = map2d.cast(SENSOR, direction)
    deep = map3d.cast(SENSOR, direction)
    # The 2D grid puts the heat source on the wall with the hole (the thesis's failure) ...
    assert flat.kind == "obstacle"
    assert flat.point[0] == pytest.approx(WALL_X, abs=0.05)
    # ... the 3D map puts it behind the wall, at its true position (within a voxel and a pixel).
    assert deep.kind == "obstacle"
    assert np.linalg.norm(deep.point - HEAT) < 0.08
    # Visibility: the pad is visible through the hole in 3D only; the solid wall hides in both.
    behind_solid_part = np.array([BACK_X, 0.8, 0.5])
    assert map3d.visible_many(SENSOR, [HEAT, behind_solid_part]).tolist() == [True, False]
    assert map2d.visible_many(SENSOR, [HEAT, behind_solid_part]).tolist() == [False, False]


def test_same_interface_for_both_maps(map2d, map3d):
    sensor = SensorView(position=tuple(SENSOR), orientation=(0, 0, 0, 1), fov=None)
    for caster in (map2d, map3d):
        assert isinstance(caster, RayCaster)
        hits = caster.cast_many(SENSOR, [[1, 0.4, 0], [1, 0.3, -0.05]])
        assert hits.kinds.tolist() == ["obstacle", "obstacle"]
        np.testing.assert_allclose(hits.points[:, 0], WALL_X, atol=0.06)
        assert OcclusionTest(caster)(sensor, np.array([[1.0, 0.0, 0.5]])).tolist() == [True]


def test_3d_kinds_unknown_border_max_range_floor(map3d):
    assert map3d.cast(SENSOR, (0, 0, 1)).kind == "unknown"  # nothing was ever seen above
    assert map3d.cast(SENSOR, (1, 0.4, 0), max_range=1.0).kind == "max_range"
    outside = map3d.cast((-5.0, 0.0, 0.5), (1, 0, 0))
    assert (outside.kind, outside.distance) == ("border", 0.0)
    # An optional floor plane (here 0.3 m, a raised platform) works as in the 2D grid.
    floored = OctoMapRayCaster(map3d.tree, floor=0.3)
    hit = floored.cast(SENSOR, (1, 0.02, -0.15))
    assert hit.kind == "floor" and hit.point[2] == pytest.approx(0.3)
    assert map3d.cast(SENSOR, (1, 0.02, -0.15)).kind == "obstacle"  # without it: the wall
    with pytest.raises(GeometryError, match="zero length"):
        map3d.cast(SENSOR, (0, 0, 0))
    with pytest.raises(GeometryError, match="nan"):
        map3d.cast((np.nan, 0, 0), (1, 0, 0))


def test_bt_round_trip_and_load_map(tmp_path, map3d):
    path = tmp_path / "arena.bt"
    map3d.save(path)
    loaded = load_map(path, kind="octomap")
    assert isinstance(loaded, OctoMapRayCaster) and loaded.resolution == pytest.approx(0.05)
    direction = thermal_ray_to(HEAT)
    assert loaded.cast(SENSOR, direction).distance == pytest.approx(
        map3d.cast(SENSOR, direction).distance
    )
    with pytest.raises(GeometryError, match="missing.bt: OctoMap file does not exist"):
        load_map(tmp_path / "missing.bt", kind="octomap")
    (tmp_path / "junk.bt").write_bytes(b"not an octree")
    with pytest.raises(GeometryError, match="junk.bt: not a binary OctoMap"):
        load_map(tmp_path / "junk.bt", kind="octomap")


def test_without_octomap_the_error_says_what_to_install(monkeypatch):
    monkeypatch.setitem(sys.modules, "octomap", None)  # as if the package were not installed
    with pytest.raises(GeometryError, match=r"pip install victimfusion\[map3d\]"):
        OctoMapRayCaster()


def test_visibility_with_an_empty_map_and_from_outside_the_known_box():
    # Review regressions: an empty map hid everything; an observer outside the box of
    # known voxels saw through walls (and visibility was not symmetric).
    empty = OctoMapRayCaster(resolution=0.1)
    assert empty.visible_many([0, 0, 0.5], [[2, 0, 0.5]]).tolist() == [True]
    wall = OctoMapRayCaster(resolution=0.1)
    ys, zs = np.meshgrid(np.arange(-2, 2, 0.05), np.arange(0.0, 2.0, 0.05))
    wall.insert_point_cloud(
        np.column_stack([np.full(ys.size, 2.05), ys.ravel(), zs.ravel()]), [0, 0, 1.0]
    )
    a, b = [0.02, 0.01, 1.0], [2.3, 0.3, 1.0]  # b lies beyond the wall, outside the known box
    assert not wall.is_visible(a, b) and not wall.is_visible(b, a)
    hiding = OcclusionTest(wall, unknown_occludes=True)
    view = SensorView(position=(2.3, 0.3, 1.0), orientation=(0, 0, 0, 1), fov=None)
    assert hiding(view, np.array([[0.02, 0.01, 1.0]])).tolist() == [False]
    # the tolerance applies vertically, as in the 2D grid
    floor = OctoMapRayCaster(resolution=0.1, floor=0.0)
    assert floor.visible_many([0, 0, 0.5], [[3.0, 0, -0.03]], tolerance=0.1).tolist() == [True]
