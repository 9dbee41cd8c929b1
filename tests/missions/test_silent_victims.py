"""Class 1 of unseen sites: a silent, still victim stays a victim however long it is watched."""

from __future__ import annotations

import pytest

from victimfusion.config import load_config
from victimfusion.geometry.visibility import OcclusionTest
from victimfusion.sim import simulate
from victimfusion.sim.scenario import scenario_from_mapping
from victimfusion.sim.simulator import make_caster
from victimfusion.world import WorldModel

from .scenes import silent_victim


@pytest.fixture(scope="module")
def watched():
    """The class of the victim's object at every fusion cycle of a 40 s watch."""
    scenario = scenario_from_mapping(silent_victim(40.0), source="<silent victim>")
    config = load_config()
    sim = simulate(scenario, config=config)
    wm = WorldModel(config, occlusion=OcclusionTest(make_caster(scenario, sim.grid)))
    classes = []
    for message in sim.messages:
        update = wm.handle(message)
        if update is not None and update.objects is not None:
            near = [o for o in update.objects if abs(o.position[0] - 3.0) < 0.5]
            classes.append({o.type for o in near})
    return classes, wm.objects_document()["objects"], wm


def test_an_unconscious_victim_is_never_demoted(watched):
    classes, objects, _ = watched
    first = next(i for i, c in enumerate(classes) if "victim" in c)
    assert all("victim" in c for c in classes[first:]), "demoted after being reported"
    (victim,) = [o for o in objects if o["type"] == "victim"]
    assert {t.split("/")[0] for t in victim["tracks"]} == {"face", "heat"}
    assert victim["scores"]["victim"] > 0.5


def test_the_robot_looked_for_every_sign_it_did_not_find(watched):
    # the test means something only if motion, voice, CO2 and hole were looked for
    classes, objects, wm = watched
    (victim,) = [o for o in objects if o["type"] == "victim"]
    evidence = wm.object_evidence(victim["tracks"])
    for sign in ("motion", "hole", "sound", "co2"):
        looks, seen = evidence[sign]
        assert looks >= 20 and seen == 0, (sign, evidence)
    assert len(classes) >= 35 and not any(o["type"] in ("face", "heat_source") for o in objects)
