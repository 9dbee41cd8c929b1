"""The operator's verification types come from the config (``operator:``) at every door:
the console's state (its page reads them from there), the export, learn."""

from __future__ import annotations

import json

import pytest

from tests.helpers import batch
from victimfusion.config import config_from_mapping, profile_mapping
from victimfusion.console.export import victims_list
from victimfusion.console.state import ConsoleState
from victimfusion.errors import ConfigError
from victimfusion.learn import operator_labels
from victimfusion.runtime.loop import Input, run
from victimfusion.world import WorldModel

RENAMED = {"verified_victim": "confirmed", "false_victim": "rejected"}


def _renamed_config(operator=True):
    text = json.dumps(profile_mapping("thesis"))
    for old, new in RENAMED.items():
        text = text.replace(f'"{old}"', f'"{new}"')
    data = json.loads(text)
    if operator:
        data["operator"] = {"confirm": "confirmed", "reject": "rejected"}
    return config_from_mapping(data, "<renamed>")


def test_renamed_verification_types_reach_the_console_the_export_and_learn():
    config = _renamed_config()
    world, state = WorldModel(config), ConsoleState(config)
    items = [Input(f"s:{i}", message=batch(0.5 * i, "face", [((2.0, 0.0, 0.3), 0.1)]))
             for i in range(6)]
    items.append(Input("operator#1", message={"stamp": 3.0, "verification": {
        "action": "add", "type": "confirmed", "position": [2.0, 0.0, 0.3], "radius": 0.3}}))
    run(items, world, [state])
    snap = state.snapshot()
    assert snap["operator"] == {"confirm": "confirmed", "reject": "rejected"}
    (obj,) = snap["objects"]
    assert obj["type"] == "confirmed" and obj["verifications"] == ["confirmed/1"]
    records = [{"kind": "verification_add", "track_id": "confirmed/1", "stamp": 3.0,
                "origin": "operator#1", "wall_time": 0.0}]
    (row,) = victims_list(snap["objects"], records, config.operator.confirm)
    assert row["type"] == "confirmed" and row["verified_by"] == "operator (console)"
    assert victims_list(snap["objects"], records) == []  # the default name finds nothing
    assert operator_labels(config) == {"confirmed": "victim", "rejected": None}


def test_an_operator_type_that_is_no_verification_type_is_a_config_error():
    with pytest.raises(ConfigError, match=r"operator.confirm = 'verified_victim': not a "
                                          r"verification type of this config; verification "
                                          r"types: confirmed, rejected"):
        _renamed_config(operator=False)


def test_the_page_takes_the_decision_types_from_the_state():
    from importlib import resources

    js = resources.files("victimfusion.console").joinpath("static", "console.js").read_text()
    assert "verified_victim" not in js and "false_victim" not in js
    assert "S.state.operator" in js


def test_a_map_point_becomes_a_verification_as_the_run_takes_it_not_in_the_route():
    from victimfusion.config import load_config
    from victimfusion.runtime.merge import OperatorInbox

    state = ConsoleState(load_config())
    state.poses = {"kinect": (0.0, 0.0, 0.4, 0.0), "thermal": (0.0, 0.0, 0.6, 1.0)}
    inbox = OperatorInbox(resolve=state.operator_message)
    sent = {"stamp": 1.0, "verification": {"action": "add", "type": "verified_victim",
                                           "position": [1.0, 2.0]}}
    inbox.submit(sent)
    assert sent["verification"]["position"] == [1.0, 2.0]  # queued as the operator sent it
    taken = inbox.get(1.0)
    assert taken.message["verification"] == {
        "action": "add", "type": "verified_victim", "position": [1.0, 2.0, 0.5], "radius": 0.3}
    by_id = {"stamp": 1.0, "verification": {"action": "add", "type": "verified_victim",
                                            "object": "object/1"}}
    assert state.operator_message(by_id) == by_id
