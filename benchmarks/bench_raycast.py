"""Ray-casting throughput: 2D grid (single and batch) and 3D OctoMap, and the sensor budget.

Run: ``python3 benchmarks/bench_raycast.py`` (needs ``victimfusion[map3d]`` for the 3D part).

The budget (DESIGN.md "Performance targets", thesis 4.1.2 and 4.3):

* feature placement: the 120 Hz thermal camera (4.1.2) with a dozen heat
  blobs per frame = 1440 rays/s cast through the map;
* visibility (4.3): every FeatureBatch tests the tracks inside the sensor's
  field of view for occlusion. Assumption: 300 tracks in view per batch and
  240 batches/s (thermal 120 Hz × 1 detector + RGB-D 30 Hz × 4 detectors),
  i.e. 72 000 visibility rays/s; that is a deliberately pessimistic upper
  bound (a real arena has tens of tracks, most outside the view).
"""

from __future__ import annotations

import math
import time

import numpy as np

from victimfusion.errors import GeometryError
from victimfusion.geometry.grid import OccupancyGrid
from victimfusion.geometry.raycast import GridRayCaster

THERMAL_RAYS_PER_S = 120 * 12
TRACKS_PER_BATCH = 300
BATCHES_PER_S = 120 * 1 + 30 * 4


def arena_grid(size_m: float = 40.0, resolution: float = 0.05, seed: int = 0) -> OccupancyGrid:
    """A gmapping-like map: outer walls, 60 random wall segments, an unexplored margin."""
    n = int(size_m / resolution)
    rng = np.random.default_rng(seed)
    data = np.zeros((n, n), dtype=np.int8)
    data[:, :20] = data[:, -20:] = data[:20, :] = data[-20:, :] = -1
    data[20:-20, 20:24] = data[20:-20, -24:-20] = 100
    for _ in range(60):
        r, c = rng.integers(40, n - 40, size=2)
        length = int(rng.integers(20, 120))
        if rng.random() < 0.5:
            data[r : r + 3, c : c + length] = 100
        else:
            data[r : r + length, c : c + 3] = 100
    return OccupancyGrid(data, resolution, (-size_m / 2, -size_m / 2, 0.0))


def random_rays(n: int, seed: int = 1) -> np.ndarray:
    rng = np.random.default_rng(seed)
    yaw = rng.uniform(-math.pi, math.pi, n)
    pitch = rng.uniform(-0.15, 0.15, n)  # a thermal camera looks mostly level
    c = np.cos(pitch)
    return np.column_stack([np.cos(yaw) * c, np.sin(yaw) * c, np.sin(pitch)])


def rate(fn, n_rays: int, repeat: int = 3) -> float:
    best = math.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return n_rays / best


def main() -> None:
    start = np.array([0.3, 0.2, 0.5])
    grid = arena_grid()
    caster = GridRayCaster(grid, floor=0.0, ceiling=2.0, max_range=10.0)
    dirs = random_rays(THERMAL_RAYS_PER_S)
    hits = caster.cast_many(start, dirs)
    mean_len = float(hits.distances.mean())
    print(f"2D grid {grid.width}x{grid.height} cells at {grid.resolution} m, max_range 10 m, "
          f"mean ray length {mean_len:.2f} m ({mean_len / grid.resolution:.0f} cells)")

    single = rate(lambda: [caster.cast(start, d) for d in dirs[:300]], 300)
    print(f"  2D single cast():                  {single:12,.0f} rays/s")
    rng = np.random.default_rng(2)
    targets = start + rng.uniform(-8.0, 8.0, (TRACKS_PER_BATCH, 3)) * [1, 1, 0]
    rates = {}
    for backend in ("numpy", "numba"):
        try:
            bc = GridRayCaster(grid, floor=0.0, ceiling=2.0, max_range=10.0, backend=backend)
        except GeometryError as exc:
            print(f"  2D backend {backend} skipped: {exc}")
            continue
        bc.cast_many(start, dirs[:2])  # numba: compile or load the cache first
        batch = rate(lambda bc=bc: bc.cast_many(start, dirs), len(dirs))
        vis = rate(lambda bc=bc: bc.visible_many(start, targets), TRACKS_PER_BATCH)
        print(f"  2D batch cast_many(1440) [{backend}]: {batch:12,.0f} rays/s")
        print(f"  2D visible_many(300)     [{backend}]: {vis:12,.0f} rays/s")
        rates[f"2D {backend}"] = (batch, vis)
    try:
        from victimfusion.geometry.octomap3d import OctoMapRayCaster
    except Exception as exc:  # pragma: no cover - optional extra
        print(f"3D map skipped: {exc}")
    else:
        m3 = OctoMapRayCaster(resolution=0.05, max_range=10.0)
        # Scan the same arena in 3D: walls 1.2 m high, seen from the start at 1° steps.
        cells = np.argwhere(grid.data == 100)
        xy = grid.cell_to_world(cells[:, 1], cells[:, 0])[:, :2]
        near = np.linalg.norm(xy - start[:2], axis=1) < 10.0
        xy = xy[near][::2]
        zs = np.arange(0.02, 1.2, 0.05)
        cloud = np.column_stack([np.repeat(xy, len(zs), axis=0), np.tile(zs, len(xy))])
        t0 = time.perf_counter()
        m3.insert_point_cloud(cloud, start, max_range=10.0)
        build = time.perf_counter() - t0
        single3 = rate(lambda: [m3.cast(start, d) for d in dirs[:300]], 300)
        batch3 = rate(lambda: m3.cast_many(start, dirs), len(dirs))
        vis3 = rate(lambda: m3.visible_many(start, targets), TRACKS_PER_BATCH)
        print(f"3D OctoMap at 0.05 m, {m3.tree.size()} nodes from {len(cloud)} points "
              f"(insertPointCloud {build:.2f} s)")
        print(f"  3D single cast():                  {single3:12,.0f} rays/s")
        print(f"  3D batch cast_many(1440):          {batch3:12,.0f} rays/s")
        print(f"  3D visible_many(300):              {vis3:12,.0f} rays/s")
        rates["3D"] = (batch3, vis3)

    vis_rays = TRACKS_PER_BATCH * BATCHES_PER_S
    print(f"Budget: {THERMAL_RAYS_PER_S} placement rays/s (120 Hz x 12 blobs) + "
          f"{vis_rays:,} visibility rays/s ({TRACKS_PER_BATCH} tracks x {BATCHES_PER_S} batches/s)")
    for name, (cast_rate, vis_rate) in rates.items():
        place = THERMAL_RAYS_PER_S / cast_rate
        occl = vis_rays / vis_rate
        print(f"  {name:9s}: placement {place:6.1%} + visibility {occl:6.1%} = "
              f"{place + occl:6.1%} of one core; one 300-track batch "
              f"{TRACKS_PER_BATCH / vis_rate * 1e3:.2f} ms")


if __name__ == "__main__":
    main()
