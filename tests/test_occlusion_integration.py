"""The world model with a map: a track hidden behind a wall is not counted as unseen (4.3, 5.1)."""

from __future__ import annotations

import numpy as np
import pytest

from tests.helpers import batch
from victimfusion import WorldModel, load_config
from victimfusion.geometry import OccupancyGrid


@pytest.fixture
def walled_config(tmp_path):
    # 6 m x 4 m of free space, 0.05 m cells, a wall across x = 3 m.
    data = np.zeros((80, 120), dtype=np.int8)
    data[:, 60:62] = 100
    OccupancyGrid(data, 0.05, origin=(-1.0, -2.0, 0.0)).save(tmp_path / "arena.yaml")
    cfg_file = tmp_path / "robot.yaml"
    cfg_file.write_text("map:\n  file: arena.yaml\n  floor: 0.0\n  ceiling: 2.0\n")
    return load_config(cfg_file)


def decay(wm: WorldModel, n: int = 6) -> dict[float, float]:
    for i in range(n):
        wm.handle(batch(10.0 + i, "face", [], fov={"kind": "frustum", "h_fov_deg": 58,
                                                  "v_fov_deg": 45, "min_range": 0.3,
                                                  "max_range": 6.0}))
    return {t.position[0]: t.probability for t in wm.tracks(include_tentative=True)}


def seed_tracks(wm: WorldModel) -> None:
    # one face in front of the wall (x = 1.5), one behind it (x = 4.0); both were seen
    # earlier from places the sensor view does not constrain (no fov in these batches)
    for x in (1.5, 4.0):
        wm.handle(batch(0.0, "face", [((x, 0.0, 0.3), 0.1)], fov=None))


def test_with_the_map_a_track_behind_the_wall_keeps_its_probability(walled_config):
    wm = WorldModel.from_config(walled_config)
    seed_tracks(wm)
    probs = decay(wm)
    assert probs[1.5] < 0.2  # visible, seen nothing: decays
    assert probs[4.0] == pytest.approx(0.7)  # hidden by the wall: unchanged


def test_without_the_map_both_decay():
    wm = WorldModel(load_config())
    seed_tracks(wm)
    probs = decay(wm)
    assert probs[1.5] < 0.2 and probs[4.0] < 0.2


def test_a_missing_map_file_is_a_clear_error(tmp_path):
    cfg_file = tmp_path / "robot.yaml"
    cfg_file.write_text("map:\n  file: nowhere.yaml\n")
    from victimfusion import VictimFusionError

    with pytest.raises(VictimFusionError, match="nowhere.yaml"):
        WorldModel.from_config(load_config(cfg_file))
    with pytest.raises(VictimFusionError, match="does not load files"):
        WorldModel(load_config(cfg_file))  # a map named but not loaded is never ignored
