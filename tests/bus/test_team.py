"""The team station's merge node: each robot its own world model, one object list."""

from __future__ import annotations

import json
import threading
import time

import pytest

from victimfusion.bus.nodes import SimulatorNode, WorldNode
from victimfusion.bus.team import TeamModel, TeamNode, merge_robot_tracks
from victimfusion.bus.transport import LocalBus
from victimfusion.config import load_config
from victimfusion.errors import ConfigError, MessageError
from victimfusion.sim.scenario import load_scenario


def _robot(cfg, name):
    return cfg.model_copy(update={"bus": cfg.bus.model_copy(update={"robot": name})})


def _track(tid, ftype, position, radius=0.1, n=10, probability=0.9, text=None):
    return {"id": tid, "feature_type": ftype, "position": list(position), "radius": radius,
            "probability": probability, "n_features": n, "n_visible": n + 2, "text": text}


def test_agreeing_tracks_of_two_robots_become_one_weighted_by_their_features():
    cfg = load_config()
    docs = {"a": {"tracks": [_track("face/1", "face", (1.0, 0.0, 0.5), n=30),
                             _track("qr/1", "qr", (2.0, 0.0, 0.5), text="one")]},
            "b": {"tracks": [_track("face/4", "face", (1.1, 0.0, 0.5), n=10, probability=0.6),
                             _track("qr/1", "qr", (2.0, 0.0, 0.5), text="two"),
                             _track("face/5", "face", (3.0, 0.0, 0.5))]}}
    tracks = {t.id: t for t in merge_robot_tracks(cfg, docs)}
    face = tracks["a/face/1"]
    assert face.members == ("a/face/1", "b/face/4")
    assert face.position[0] == pytest.approx(0.75 * 1.0 + 0.25 * 1.1)  # 30 : 10 features
    assert face.probability == 0.9 and face.n_features == 40 and face.n_visible == 32
    assert tracks["b/face/5"].members == ("b/face/5",)  # far from both: its own track
    # QR codes with different texts never merge, however close
    assert tracks["a/qr/1"].members == ("a/qr/1",) and tracks["b/qr/1"].members == ("b/qr/1",)


def test_two_tracks_of_one_robot_are_left_to_its_own_tracker():
    cfg = load_config()
    docs = {"a": {"tracks": [_track("face/1", "face", (1.0, 0.0, 0.5)),
                             _track("face/2", "face", (1.05, 0.0, 0.5))]}}
    assert len(merge_robot_tracks(cfg, docs)) == 2


def test_a_broken_document_is_a_named_message_error():
    model = TeamModel(load_config())
    with pytest.raises(MessageError, match="a/world/tracks"):
        model.set_robot("a", tracks={"nothing": []})
    with pytest.raises(ConfigError, match="--robots"):
        TeamNode(LocalBus(), load_config(), [])


def _team_run(seeds=(1, 2)):
    """Two simulated robots, each with its own world model, and the merge node (one process)."""
    cfg = load_config()
    bus = LocalBus()
    team = TeamNode(bus, cfg, ["a", "b"])
    worlds, threads = [], []
    for robot, seed in zip(("a", "b"), seeds, strict=True):
        rcfg = _robot(cfg, robot)
        world = WorldNode(bus, rcfg, until_end=True, name=f"world-{robot}", robots=[robot],
                          prefix=f"{robot}/world")
        sim = SimulatorNode(bus, rcfg, "ideal", rate=None, seed=seed, name=f"sim-{robot}")
        worlds.append(world)
        threads.append(threading.Thread(target=world.run))
        threads.append(threading.Thread(target=sim.run, args=(world.stop,),
                                        kwargs={"wait_for": [f"world-{robot}"]}))
    team_thread = threading.Thread(target=team.run)
    team_thread.start()
    for t in threads:
        t.start()
    for t in threads:
        t.join(timeout=120)
    return bus, team, team_thread, worlds


def _settled(team, worlds, timeout=20.0):
    want = sum(len(w.world.tracks()) for w in worlds)
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        got = sum(len(o["tracks"]) for o in json.loads(team.objects)["objects"])
        if got >= want and team.inbox.empty():
            return json.loads(team.objects)["objects"]
        time.sleep(0.05)
    raise AssertionError(f"the team never took all {want} tracks: {team.objects[:300]!r}")


def test_two_robots_world_models_merged_give_the_arenas_victims_once_each_stable_ids():
    bus, team, thread, worlds = _team_run()
    try:
        objects = _settled(team, worlds)
        scenario = load_scenario("ideal")
        for world in worlds:  # each robot found both arena objects on its own
            assert len(world.world.objects()) == len(scenario.objects)
        assert len(objects) == len(scenario.objects)
        for spec in scenario.objects:
            near = [o for o in objects if sum((a - b) ** 2 for a, b in
                                              zip(o["position"], spec.position, strict=True))
                    < 0.1 ** 2]
            assert len(near) == 1, (spec.name, objects)
            robots = {t.split("/")[0] for t in near[0]["tracks"]}
            assert robots == {"a", "b"}, near[0]  # one object of both robots' tracks
        victim = next(o for o in objects if o["type"] == "victim")
        # the station's operator verifies the merged victim: the answer has the id,
        # the object keeps its id and gets the verification track
        request = {"stamp": 80.0, "verification": {"action": "add", "type": "verified_victim",
                                                  "object": victim["id"]}, "token": team.token}
        (answer,) = bus.request("world/verification", json.dumps(request).encode())
        reply = json.loads(answer)
        assert reply["ok"] and reply["id"].startswith("verified_victim/"), reply
        after = {o["id"]: o for o in json.loads(team.objects)["objects"]}
        assert reply["id"] in after[victim["id"]]["tracks"]
        assert after[victim["id"]]["type"] == "verified_victim"  # the operator said so
        # ... and it stays at the station: no robot's world model has it
        assert all(not any(t.id.startswith("verified_victim/") for t in w.world.tracks())
                   for w in worlds)
        (bad,) = bus.request("world/verification", json.dumps(
            {"stamp": 1.0, "token": team.token}).encode())
        assert not json.loads(bad)["ok"]
        # the robots' world models publish again (a new cycle): the team's ids stay
        first = {o["id"]: o["tracks"] for o in after.values()}
        for world in worlds:
            world.outputs._publish(world.world)
        time.sleep(0.3)
        after = {o["id"]: o for o in _settled(team, worlds)}
        assert {i: o["tracks"] for i, o in after.items()} == first
        # a late subscriber gets the team's objects at once (latched)
        (latched,) = bus.request("world/objects")
        assert json.loads(latched)["objects"] == list(after.values())
    finally:
        team.stop.set()
        thread.join(timeout=10)
