"""Class 4 of unseen sites: a trapped victim (body heat and a life sign, face hidden) is always
reported in a victim class, and no voice bearing makes a possible victim outside the site."""

from __future__ import annotations

import math

import pytest

from victimfusion.cli.sim import _victim_line
from victimfusion.config import load_config
from victimfusion.sim.runs import run_scenario
from victimfusion.sim.scenario import scenario_from_mapping

from .scenes import open_side_caller, trapped_victim

VICTIM_CLASS = ("victim", "possible_victim")


def _run(mapping):
    return run_scenario(scenario_from_mapping(mapping, source=f"<{mapping['name']}>"),
                        config=load_config())


@pytest.fixture(scope="module")
def silent_trapped():
    return _run(trapped_victim(calls=False))


@pytest.fixture(scope="module")
def open_side():
    return _run(open_side_caller())


def _near(run, xy, reach=0.6):
    return [o for o in run.objects["objects"] if math.dist(o["position"][:2], xy) < reach]


def test_body_heat_and_co2_at_one_place_is_a_possible_victim_at_least(silent_trapped):
    near = _near(silent_trapped, (3.0, 0.4))
    assert near and {o["type"] for o in near} <= set(VICTIM_CLASS), near
    (obj,) = near
    kinds = {t.split("/")[0] for t in obj["tracks"]}
    assert kinds == {"heat", "co2"}  # seen only as heat, smelled, never a face
    assert silent_trapped.evaluation["victims"]["found_victims"] == 1


def test_a_calling_trapped_victim_is_in_a_victim_class():
    run = _run(trapped_victim(calls=True))
    near = _near(run, (3.0, 0.4))
    assert near and all(o["type"] in VICTIM_CLASS for o in near)
    assert run.evaluation["victims"]["false_victims"] == 0


def test_no_possible_victim_outside_the_site(open_side):
    x0, y0, x1, y1 = 0.0, 0.0, 6.0, 5.0
    for o in open_side.objects["objects"]:
        x, y = o["position"][:2]
        assert x0 <= x <= x1 and y0 <= y <= y1, o
    v = open_side.evaluation["victims"]
    assert v["false_victims"] == 0 and v["found_victims"] == 1


def test_the_summary_line_shows_possible_victims_beside_victims(silent_trapped):
    v = silent_trapped.evaluation["victims"]
    assert v["possible_victims"] == 1 and v["false_possible_victims"] == 0
    line = _victim_line(silent_trapped.evaluation)
    assert "1 possible victims beside the victims (0 at no victim)" in line
