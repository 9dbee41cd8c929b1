"""The harder simulator (Table 6.15 view angles, distance, bias) and the arena generator."""

from __future__ import annotations

import copy
import math

import numpy as np
import pytest
from typer.testing import CliRunner

from victimfusion.cli import app
from victimfusion.sim import load_scenario, scenario_from_mapping, simulate
from victimfusion.sim.generate import HOLE_ANGLE, generate_mapping, generate_scenario
from victimfusion.sim.simulator import TrueFeature, detection_probability

from .test_scenario import MINIMAL


def _feature(**kw) -> TrueFeature:
    base = dict(
        id="o0/f0", sim_type="hole", feature_type="hole", position=(0.0, 0.0, 0.5),
        radius=0.1, probability=0.8, sigma=(0.0, 0.0, 0.0), radius_sigma=0.0, text=None,
        object_index=0,
    )  # fmt: skip
    base.update(kw)
    return TrueFeature(**base)


def test_detection_falls_off_with_the_view_angle_as_in_table_6_15():
    rates = tuple(sorted(HOLE_ANGLE.items()))
    f = _feature(facing_deg=0.0, angle_rates=rates)  # the surface faces +x
    frontal = detection_probability(f, np.array([2.0, 0.0, 0.5]))
    at_45 = detection_probability(f, np.array([2.0, 2.0, 0.5]))
    at_60 = detection_probability(f, np.array([2.0, 2.0 / math.sqrt(3.0), 0.5]))
    behind = detection_probability(f, np.array([-2.0, 0.0, 0.5]))
    assert frontal == pytest.approx(0.8)
    assert at_60 == pytest.approx(0.8 * 0.72)  # 0.63 / 0.88 of Table 6.15's hole row
    assert at_45 == pytest.approx(0.8 * 0.01)
    assert behind == 0.0
    # Without a facing the angle does not matter; range rates interpolate and hold.
    g = _feature(range_rates=((2.0, 1.0), (4.0, 0.5)))
    assert detection_probability(g, np.array([3.0, 0.0, 0.5])) == pytest.approx(0.8 * 0.75)
    assert detection_probability(g, np.array([9.0, 0.0, 0.5])) == pytest.approx(0.8 * 0.5)
    assert detection_probability(_feature(), np.array([9.0, 0.0, 0.5])) == 0.8


def test_a_sensor_bias_shifts_every_feature():
    data = copy.deepcopy(MINIMAL)
    data["robots"][0]["sensors"][0]["bias"] = [0.05, -0.02, 0.01]
    shifted = simulate(scenario_from_mapping(data), seed=3)
    plain = simulate(scenario_from_mapping(MINIMAL), seed=3)
    a = [f["position"] for m in shifted.messages for f in m["features"]]
    b = [f["position"] for m in plain.messages for f in m["features"]]
    assert len(a) == len(b) > 0
    assert np.allclose(np.subtract(a, b), [0.05, -0.02, 0.01])


def test_the_same_seed_gives_the_same_arena_and_others_differ():
    assert generate_mapping(5) == generate_mapping(5)
    layouts = {str(generate_mapping(s)["objects"]) for s in range(1, 8)}
    assert len(layouts) == 7


@pytest.mark.parametrize("seed", [1, 2, 3, 17, 42])
def test_generated_arenas_are_valid_and_their_objects_lie_on_walls_inside(seed):
    data = generate_mapping(seed)
    scenario = generate_scenario(seed)
    x0, y0, x1, y1 = data["map"]["bounds"]
    assert scenario.objects and len(data["map"]["walls"]) >= 6  # 4 outer, 2 per door
    for obj in data["objects"]:
        x, y, z = obj["position"]
        assert x0 < x < x1 and y0 < y < y1 and 0.0 < z < 1.5
        walls_x = {w["start"][0] for w in data["map"]["walls"] if w["start"][0] == w["end"][0]}
        walls_y = {w["start"][1] for w in data["map"]["walls"] if w["start"][1] == w["end"][1]}
        near = min(min(abs(x - wx) for wx in walls_x), min(abs(y - wy) for wy in walls_y))
        assert near == pytest.approx(0.12, abs=1e-6), obj["name"]
    kinds = {o["type"] for o in data["objects"]}
    assert kinds <= set(data["object_types"])


def test_many_arenas_hold_victims_decoys_and_every_kind_of_thing():
    kinds, decoys = set(), set()
    for seed in range(1, 30):
        data = generate_mapping(seed)
        kinds |= {o["type"] for o in data["objects"]}
        decoys |= {d["name"] for d in data["false_features"]["persistent"]}
    assert kinds == {
        "adult", "doll", "victim_in_hole", "moving_victim", "cold_doll", "heated_hole", "hole",
        "qr_sheet",
    }  # fmt: skip
    assert decoys == {
        "wood grain", "poster", "radiator", "heat reflection", "dark corner", "curtain", "fan",
    }  # fmt: skip


def test_sim_generate_writes_a_scenario_that_runs(tmp_path):
    path = tmp_path / "arena.yaml"
    result = CliRunner().invoke(app, ["sim", "generate", "--seed", "4", "--out", str(path)])
    assert result.exit_code == 0, result.output
    scenario = load_scenario(path)
    assert scenario.name == "arena-4" and scenario == generate_scenario(4).model_copy(
        update={"source": scenario.source, "base_dir": scenario.base_dir}
    )
    printed = CliRunner().invoke(app, ["sim", "generate", "--seed", "4"])
    assert printed.exit_code == 0 and printed.output == path.read_text("utf-8")
