"""Ray casting through the 2D grid (thesis 4.1.2, Figure 4.4(b), eq. 4.8; Section 5.1)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from victimfusion.errors import GeometryError
from victimfusion.geometry.grid import OccupancyGrid
from victimfusion.geometry.raycast import GridRayCaster

from .conftest import make_room

S = np.array([0.0, 0.0, 0.5])  # sensor 0.5 m above the floor, 3 m in front of the wall


@pytest.fixture
def caster(room) -> GridRayCaster:
    return GridRayCaster(room, floor=0.0, ceiling=2.0)


@pytest.mark.parametrize(
    ("start", "direction", "max_range", "kind", "point"),
    [
        # Straight at the wall 3 m away.
        (S, (1, 0, 0), None, "obstacle", (3.0, 0.0, 0.5)),
        # Downward: z = 0.5 - 0.5 x reaches the floor at x = 1, before the wall.
        (S, (1, 0, -0.5), None, "floor", (1.0, 0.0, 0.0)),
        # Upward: z = 0.5 + x reaches the 2 m ceiling at x = 1.5.
        (S, (1, 0, 1), None, "ceiling", (1.5, 0.0, 2.0)),
        # Past the wall's end (|y| > 1) into the unexplored band x >= 8.
        ((0.0, 2.0, 0.5), (1, 0, 0), None, "unknown", (8.0, 2.0, 0.5)),
        # Backwards out of the map at x = -1, and sideways out at y = 3.
        (S, (-1, 0, 0), None, "border", (-1.0, 0.0, 0.5)),
        (S, (0, 2, 0), None, "border", (0.0, 3.0, 0.5)),
        (S, (1, 0, 0), 1.5, "max_range", (1.5, 0.0, 0.5)),
        # Diagonal at the wall's face: x = 3 at y = 3 · 0.25 = 0.75 (inside y in [-1, 1)).
        (S, (1, 0.25, 0), None, "obstacle", (3.0, 0.75, 0.5)),
    ],
)
def test_analytic_hits(caster, start, direction, max_range, kind, point):
    hit = caster.cast(start, direction, max_range)
    assert hit.kind == kind
    np.testing.assert_allclose(hit.point, point, atol=1e-9)
    # eq. 4.8: point = start + unit(dir) * distance
    assert hit.distance == pytest.approx(np.linalg.norm(np.subtract(point, start)))
    batch = caster.cast_many(start, direction, max_range)
    assert batch.kinds[0] == kind
    np.testing.assert_allclose(batch.points[0], point, atol=1e-9)


def test_vertical_rays_hit_floor_and_ceiling(caster):
    assert caster.cast(S, (0, 0, -3)).kind == "floor"
    hit = caster.cast(S, (0, 0, 1))
    assert hit.kind == "ceiling" and hit.distance == pytest.approx(1.5)


def test_rotated_grid_origin_gives_the_same_hits(room, caster):
    rotated = OccupancyGrid(room.data, room.resolution, (4.0, 1.0, math.radians(90.0)))
    rot_caster = GridRayCaster(rotated, floor=0.0, ceiling=2.0)
    moved = rotated.origin_transform.compose(room.origin_transform.inverse())
    for d in [(1, 0, 0), (1, 0.25, -0.1), (0.3, -1, 0.2), (-1, -0.2, 0)]:
        a = caster.cast(S, d)
        b = rot_caster.cast(moved.apply(S), moved.apply_vector(np.asarray(d, float)))
        assert a.kind == b.kind and a.distance == pytest.approx(b.distance, abs=1e-9)


@pytest.mark.parametrize(
    ("start", "direction", "message"),
    [
        (S, (0, 0, 0), r"ray direction 0 has zero length: \[0.0, 0.0, 0.0\]"),
        ((0.0, math.nan, 0.5), (1, 0, 0), r"ray start 0 must be finite, got \[0.0, nan, 0.5\]"),
        (S, (1, math.inf, 0), "ray direction 0 must be finite"),
        ((0.0, 0.0, -0.2), (1, 0, 0), r"height z=-0.2 is outside the floor..ceiling"),
    ],
)
def test_bad_rays_are_geometry_errors(caster, start, direction, message):
    with pytest.raises(GeometryError, match=message):
        caster.cast(start, direction)
    with pytest.raises(GeometryError, match=message):
        caster.cast_many([start, S], [direction, (1, 0, 0)])


def test_bad_caster_settings(room):
    with pytest.raises(GeometryError, match="floor < ceiling"):
        GridRayCaster(room, floor=1.0, ceiling=1.0)
    with pytest.raises(GeometryError, match="max_range of ray 0 must be > 0"):
        GridRayCaster(room).cast(S, (1, 0, 0), max_range=0.0)


coord = st.floats(-0.95, 8.95, allow_nan=False)
ycoord = st.floats(-2.95, 2.95, allow_nan=False)
height = st.floats(0.0, 2.0, allow_nan=False)
component = st.floats(-1.0, 1.0, allow_nan=False)
direction = st.tuples(component, component, component).filter(
    lambda d: math.sqrt(sum(c * c for c in d)) > 1e-3
)


@settings(max_examples=150, deadline=None)
@given(
    st.lists(st.tuples(st.tuples(coord, ycoord, height), direction), min_size=1, max_size=20),
    st.floats(0.05, 20.0),
)
def test_batch_cast_equals_single_cast(rays, max_range):
    room = make_room()
    caster = GridRayCaster(room, floor=0.0, ceiling=2.0, backend="numpy")
    starts = np.array([r[0] for r in rays])
    dirs = np.array([r[1] for r in rays])
    batch = caster.cast_many(starts, dirs, max_range)
    for i in range(len(rays)):
        single = caster.cast(starts[i], dirs[i], max_range)
        assert batch.kinds[i] == single.kind
        assert batch.distances[i] == pytest.approx(single.distance, abs=1e-12)
        assert single.distance <= max_range + 1e-12
        # The hit point never lies inside an obstacle's interior beyond the face.
        if single.kind == "obstacle":
            col, row = room.world_to_cell(single.point + dirs[i] / np.linalg.norm(dirs[i]) * 1e-6)
            assert room.data[row[0], col[0]] == 100


def test_numba_backend_matches_numpy(room):
    pytest.importorskip("numba")
    rng = np.random.default_rng(7)
    starts = np.column_stack(
        [rng.uniform(-0.9, 8.9, 2000), rng.uniform(-2.9, 2.9, 2000), rng.uniform(0, 2, 2000)]
    )
    dirs = rng.normal(size=(2000, 3))
    fast = GridRayCaster(room, floor=0.0, ceiling=2.0, backend="numba")
    slow = GridRayCaster(room, floor=0.0, ceiling=2.0, backend="numpy")
    assert fast.backend == "numba" and slow.backend == "numpy"
    a, b = fast.cast_many(starts, dirs, 6.0), slow.cast_many(starts, dirs, 6.0)
    np.testing.assert_array_equal(a.codes, b.codes)
    np.testing.assert_array_equal(a.distances, b.distances)
    assert len(set(a.kinds)) == 6  # every kind of hit occurs
    targets = starts[::-1]
    np.testing.assert_array_equal(
        fast.visible_many(starts[0], targets), slow.visible_many(starts[0], targets)
    )


def test_unknown_backend_is_named(room):
    with pytest.raises(GeometryError, match="backend 'gpu' is not known"):
        GridRayCaster(room, backend="gpu")
