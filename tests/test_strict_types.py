"""Strict types in configs and scenarios: a wrong-typed value is a named error naming its key.

Every number and boolean of both bundled profiles (their detectors included)
and of every built-in scenario is replaced, one at a time, by a value of a
wrong type: a boolean or a string for a number (``color.0: true``,
``position: ['1', ...]``, ``duration: true``), a number or a string for a
boolean (``use_scaling: 0.0``). Each must be refused with the module's named
error (ConfigError, ScenarioError), and the message must name the key.
"""

from __future__ import annotations

import copy
import re
from typing import Any

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from victimfusion.config import config_from_mapping, profile_mapping
from victimfusion.errors import ConfigError, ScenarioError
from victimfusion.sim.scenario import (
    builtin_path,
    load_scenario,
    scenario_from_mapping,
)

SCENARIOS = ("ideal", "hidden-victim", "long-distance", "moving-robot", "walking-victim")


def leaves(node: Any, path: tuple = ()) -> list[tuple[tuple, Any]]:
    """(path, value) of every number and boolean in a JSON-like tree."""
    if isinstance(node, dict):
        return [x for k, v in node.items() for x in leaves(v, (*path, k))]
    if isinstance(node, list | tuple):
        return [x for i, v in enumerate(node) for x in leaves(v, (*path, i))]
    if isinstance(node, bool | int | float):
        return [(path, node)]
    return []


def set_at(tree: Any, path: tuple, value: Any) -> Any:
    out = copy.deepcopy(tree)
    node = out
    for part in path[:-1]:
        node = node[part]
    node[path[-1]] = value
    return out


def wrong_values(value: Any) -> st.SearchStrategy:
    """Values of another type than ``value``'s."""
    if isinstance(value, bool):
        return st.one_of(st.sampled_from([0, 1, 0.0, 1.0]), st.sampled_from(["true", "yes", "1"]))
    return st.one_of(
        st.booleans(),
        st.sampled_from([str(value), "1", "0.5", "1e-3"]),
    )


def names_key(message: str, path: tuple) -> bool:
    """The message names ``path`` (a discriminated union's tag may sit between its parts)."""
    parts = [re.escape(str(p)) for p in path]
    return re.search(r"(?:\.|: )(?:[a-z_]+\.)?".join(parts) + r" = ", message) is not None


#: Booleans a number key accepts by design: ``fusion.interval: false`` means never.
ALSO_BOOLEAN = {("fusion", "interval")}


def profile_data(name: str) -> dict:
    data = profile_mapping(name)
    config_from_mapping(data)  # the profile itself loads
    return data


CONFIG_LEAVES = {
    name: leaves({k: v for k, v in profile_data(name).items() if k != "profile"})
    for name in ("thesis", "default")
}


def scenario_data(name: str) -> dict:
    scenario = load_scenario(name)
    return scenario.model_dump(mode="json", exclude={"source", "base_dir"}, exclude_none=True)


def test_the_walk_covers_many_keys():
    assert len(CONFIG_LEAVES["thesis"]) > 150
    assert any(p[-1] == "use_scaling" for p, _ in CONFIG_LEAVES["thesis"])
    assert any(p[:2] == ("object_types", "face") and p[-2] == "color"
               for p, _ in CONFIG_LEAVES["thesis"])


@pytest.mark.parametrize("profile", ["thesis", "default"])
@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=st.data())
def test_config_refuses_every_wrong_typed_value(profile, data):
    path, value = data.draw(st.sampled_from(CONFIG_LEAVES[profile]), label="key")
    bad = data.draw(wrong_values(value), label="value")
    if path in ALSO_BOOLEAN and bad is False:
        return
    mapping = set_at(profile_data(profile), path, bad)
    with pytest.raises(ConfigError) as info:
        config_from_mapping(mapping, "robot.yaml")
    message = str(info.value)
    assert message.startswith("robot.yaml: ")
    assert names_key(message, path), message


@pytest.mark.parametrize(
    ("path", "value"),
    [
        (("object_types", "face", "color", 0), True),
        (("detectors", "kinect_face_person", "use_scaling"), 0.0),
        (("feature_types", "face", "min_features"), 3.0),
        (("fusion", "penalty_no_feature"), "0.5"),
    ],
)
def test_the_reported_cases(path, value):
    mapping = set_at(profile_data("thesis"), path, value)
    with pytest.raises(ConfigError, match=re.escape(".".join(map(str, path)))):
        config_from_mapping(mapping)


def test_yaml_1_2_exponents_are_numbers(tmp_path):
    from victimfusion.config import load_config

    path = tmp_path / "c.yaml"
    path.write_text("messages: {max_stamp_jump: 1e3}\n")
    assert load_config(path).messages.max_stamp_jump == 1000.0
    path.write_text("messages: {max_stamp_jump: '1e3'}\n")  # quoted: a string
    with pytest.raises(ConfigError, match="max_stamp_jump"):
        load_config(path)


SCENARIO_LEAVES = {name: leaves(scenario_data(name)) for name in SCENARIOS}


@pytest.mark.parametrize("name", SCENARIOS)
@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=st.data())
def test_scenario_refuses_every_wrong_typed_value(name, data):
    path, value = data.draw(st.sampled_from(SCENARIO_LEAVES[name]), label="key")
    bad = data.draw(wrong_values(value), label="value")
    mapping = set_at(scenario_data(name), path, bad)
    with pytest.raises(ScenarioError) as info:
        scenario_from_mapping(mapping, "arena.yaml", builtin_path(name).parent)
    assert names_key(str(info.value), path), str(info.value)


@pytest.mark.parametrize(
    ("path", "value"),
    [
        (("duration",), True),
        (("map", "walls", 0, "end", 0), "1"),
        (("objects", 0, "position", 0), "1"),
        (("object_types", "victim_in_hole", "features", 0, "probability"), True),
        (("object_types", "victim_in_hole", "features", 0, "sigma", 1), "0.01"),
        (("robots", 0, "sensors", 0, "p_seen"), False),
    ],
)
def test_the_reported_scenario_cases(path, value):
    data = scenario_data("ideal")
    data.setdefault("duration", 10.0)
    mapping = set_at(data, path, value)
    with pytest.raises(ScenarioError, match=re.escape(".".join(map(str, path)))):
        scenario_from_mapping(mapping, "arena.yaml", builtin_path("ideal").parent)
