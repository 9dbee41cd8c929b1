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


def test_the_growing_grid_counts_what_the_fixed_grid_counts():
    from victimfusion.coverage import CoverageCounter
    from victimfusion.messages import parse_message

    stream = [batch(float(t), "face", [], sensor_position=(1.0, 2.0, 0.4)) for t in range(3)]
    fixed = coverage_map(stream, (0.0, 0.0, 8.0, 4.0), None, cell=0.5, height=0.4)
    live = CoverageCounter(cell=0.5, height=0.4)
    assert live.document()["shape"] == [0, 0] and live.document()["looks"] == {}
    for m in stream:
        live.observe(parse_message(m))
    doc = live.document()
    x0, y0 = doc["origin"]
    grown = np.asarray(doc["looks"]["face"])
    full = np.asarray(fixed["looks"]["face"])
    # the same cells (aligned to multiples of 0.5 m) with the same counts
    i0, j0 = int(round(y0 / 0.5)), int(round(x0 / 0.5))
    for i, j in zip(*np.nonzero(full), strict=True):
        assert grown[i - i0, j - j0] == full[i, j] == 3
    # and the cells beyond the fixed bounds (y < 0, y > 4 m) besides
    assert grown.sum() > full.sum() and y0 < 0.0


def test_result_files_write_coverage_live_beside_objects(tmp_path):
    import hashlib
    import json

    from victimfusion import WorldModel, load_config
    from victimfusion.runtime import Input, run
    from victimfusion.runtime.files import ResultFiles

    stream = [
        Input(f"line {k}", batch(float(k), "face", [((2.0, 0.0, 0.4), 0.07)]))
        for k in range(5)
    ]
    files = ResultFiles(tmp_path, checkpoint_every=1.0)
    run(stream, WorldModel(load_config()), [files])
    cov = json.loads((tmp_path / "coverage.json").read_text())
    manifest = json.loads((tmp_path / "manifest.json").read_text())
    digest = hashlib.sha256((tmp_path / "coverage.json").read_bytes()).hexdigest()
    assert manifest["sha256"]["coverage.json"] == digest
    x0, y0 = cov["origin"]
    res = cov["resolution"]
    face = np.asarray(cov["looks"]["face"])
    i, j = int((0.0 - y0) // res), int((2.0 - x0) // res)
    assert face[i, j] == 5  # the face's cell, looked at by every batch (1 s apart)
    assert x0 > 0.1  # the cells under the sensor (closer than min_range) were never looked at
    assert "heat" not in cov["looks"]
    (tmp_path / "no").mkdir()
    ResultFiles(tmp_path / "no", coverage=False).write(WorldModel(load_config()))
    assert not (tmp_path / "no" / "coverage.json").exists()
