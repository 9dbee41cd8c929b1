"""Scenario files (thesis 5.6): validation with errors that name the file and key."""

from __future__ import annotations

import copy
import math

import numpy as np
import pytest
import yaml

from victimfusion.config import load_config
from victimfusion.errors import ScenarioError
from victimfusion.geometry.grid import OccupancyGrid
from victimfusion.sim import BUILTIN_SCENARIOS, load_scenario, simulate
from victimfusion.sim.scenario import builtin_path

MINIMAL = {
    "name": "arena",
    "map": {"bounds": [0, 0, 4, 4], "walls": [{"start": [3, 0], "end": [3, 4]}]},
    "feature_types": {"face": {"type": "face"}},
    "object_types": {
        "doll": {
            "type": "face",
            "features": [{"feature": "face", "probability": 1.0, "radius": 0.07}],
        }
    },
    "objects": [{"type": "doll", "position": [2.5, 2.0, 0.5]}],
    "robots": [
        {
            "position": [0.5, 2.0],
            "waypoints": [
                {"position": [1.0, 2.0], "speed": 0.5, "dwell": 2.0},
                {"position": [1.5, 2.0], "speed": 0.5},
            ],
            "sensors": [
                {
                    "name": "kinect",
                    "rate_hz": 5,
                    "view_distance": 4,
                    "view_angle_deg": 58,
                    "detectors": ["face"],
                }
            ],
        }
    ],
}


def write(tmp_path, data, name="arena.yaml"):
    path = tmp_path / name
    path.write_text(yaml.safe_dump(data), encoding="utf-8")
    return path


@pytest.mark.parametrize("name", list(BUILTIN_SCENARIOS))
def test_builtin_scenarios_load_and_cite_their_tables(name):
    scenario = load_scenario(name)
    assert scenario.name == name
    text = builtin_path(name).read_text("utf-8")
    assert "Table 6." in text  # the detector statistics are cited


def test_minimal_scenario_loads(tmp_path):
    scenario = load_scenario(write(tmp_path, MINIMAL))
    assert scenario.robots[0].waypoints[1].position == (1.5, 2.0)
    assert scenario.source == "arena.yaml"


@pytest.mark.parametrize(
    ("path", "value", "expected"),
    [
        (
            ("robots", 0, "waypoints", 1, "speed"),
            -1,
            "arena.yaml: robots.0.waypoints.1.speed = -1: Input should be greater than or equal "
            "to 0.001",
        ),
        (
            ("robots", 0, "sensors", 0, "view_angle_deg"),
            200,
            "robots.0.sensors.0.view_angle_deg = 200",
        ),
        (
            ("object_types", "doll", "features", 0, "probability"),
            1.5,
            "object_types.doll.features.0.probability = 1.5",
        ),
        (("objects", 0, "type"), "dool", "objects.0.type = 'dool': unknown"),
        (
            ("object_types", "doll", "features", 0, "feature"),
            "fase",
            "object_types.doll.features.0.feature = 'fase': unknown",
        ),
        (("map", "bounds"), [0, 0, -1, 4], "max > min"),
        (
            ("robots", 0, "sensors", 0, "height"),
            3.0,
            "robots.0.sensors.0.height = 3.0: must lie between map.floor",
        ),
    ],
)
def test_errors_name_the_file_and_the_key(tmp_path, path, value, expected):
    data = copy.deepcopy(MINIMAL)
    node = data
    for key in path[:-1]:
        node = node[key]
    node[path[-1]] = value
    with pytest.raises(ScenarioError) as info:
        load_scenario(write(tmp_path, data))
    assert expected in str(info.value)
    assert str(info.value).startswith("arena.yaml:")


def test_unknown_keys_and_missing_keys_are_named(tmp_path):
    data = copy.deepcopy(MINIMAL)
    data["robots"][0]["sensors"][0]["fps"] = 30
    del data["robots"][0]["sensors"][0]["rate_hz"]
    with pytest.raises(ScenarioError) as info:
        load_scenario(write(tmp_path, data))
    assert "robots.0.sensors.0.fps: unknown key" in str(info.value)
    assert "robots.0.sensors.0.rate_hz: missing" in str(info.value)


def test_a_standing_robot_needs_a_duration(tmp_path):
    data = copy.deepcopy(MINIMAL)
    del data["robots"][0]["waypoints"]
    with pytest.raises(ScenarioError, match="duration is required"):
        load_scenario(write(tmp_path, data))
    data["duration"] = 3.0
    assert load_scenario(write(tmp_path, data)).duration == 3.0


def test_unknown_name_bad_yaml_and_config_mismatch(tmp_path):
    with pytest.raises(ScenarioError, match="built-in scenarios: ideal"):
        load_scenario("no-such-scenario")
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: [unclosed", encoding="utf-8")
    with pytest.raises(ScenarioError, match="bad.yaml: invalid YAML"):
        load_scenario(bad)
    data = copy.deepcopy(MINIMAL)
    data["feature_types"]["face"]["type"] = "smell"
    scenario = load_scenario(write(tmp_path, data))
    with pytest.raises(ScenarioError, match=r"feature_types.face.type = 'smell': not a feature"):
        simulate(scenario, config=load_config())


def test_map_from_a_map_server_file(tmp_path):
    data = np.zeros((40, 40), dtype=np.int8)
    data[:, 30] = 100  # a wall at x = 3.0 .. 3.1
    (tmp_path / "maps").mkdir()
    OccupancyGrid(data, 0.1).save(tmp_path / "maps" / "arena_map.yaml")
    scenario_data = copy.deepcopy(MINIMAL)
    scenario_data["map"] = {"file": "maps/arena_map.yaml"}
    scenario = load_scenario(write(tmp_path, scenario_data))
    result = simulate(scenario, seed=1)
    assert result.grid.width == 40 and result.grid.data[5, 30] == 100
    scenario_data["map"] = {"file": "maps/missing.yaml"}
    with pytest.raises(ScenarioError, match="map.file = 'maps/missing.yaml'"):
        simulate(load_scenario(write(tmp_path, scenario_data)))


def test_a_turn_on_the_spot_is_kept_and_a_path_of_no_time_needs_a_duration(tmp_path):
    from victimfusion.sim.world import RobotPath

    data = copy.deepcopy(MINIMAL)
    data["duration"] = 5.0
    data["robots"][0]["waypoints"] = [{"position": data["robots"][0]["position"], "yaw_deg": 90}]
    scenario = load_scenario(write(tmp_path, data))
    assert RobotPath(scenario.robots[0]).pose(2.0)[2] == pytest.approx(math.pi / 2)
    del data["duration"]
    with pytest.raises(ScenarioError, match="duration is required"):
        load_scenario(write(tmp_path, data))
