"""The graph as separate processes on real Zenoh (loopback, free ports, multicast off).

Every process is started as a user would (``python -m victimfusion node ...``)
and always killed in a ``finally``.
"""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
from contextlib import contextmanager
from pathlib import Path

import pytest

zenoh = pytest.importorskip("zenoh")

from tests.helpers import wait_until  # noqa: E402
from victimfusion.bus.status import StatusBoard  # noqa: E402
from victimfusion.bus.transport import ZenohBus  # noqa: E402
from victimfusion.config import BusConfig  # noqa: E402

SRC = Path(__file__).resolve().parents[2] / "src"
TOKEN = "test-decision-token"  # the world node's (VICTIMFUSION_TOKEN)
ENV = {**os.environ, "PYTHONPATH": str(SRC), "VICTIMFUSION_TOKEN": TOKEN}


def _ports(n: int) -> list[int]:
    socks = [socket.socket() for _ in range(n)]
    for s in socks:
        s.bind(("127.0.0.1", 0))
    ports = [s.getsockname()[1] for s in socks]
    for s in socks:
        s.close()
    return ports


def _ep(port: int) -> str:
    return f"tcp/127.0.0.1:{port}"


class Graph:
    """Processes on one loopback mesh: each listens on its own port, connects to the others."""

    def __init__(self, tmp: Path, config: str = "") -> None:
        self.config = tmp / "robot.yaml"
        self.config.write_text(config or "bus: {}\n")
        self.ports = _ports(6)
        self.procs: dict[str, subprocess.Popen] = {}
        self.logs: dict[str, Path] = {}
        self.tmp = tmp

    def start(self, slot: int, *args: str, log: str) -> subprocess.Popen:
        connect = [a for i, p in enumerate(self.ports) if i != slot
                   for a in ("--connect", _ep(p))]
        path = self.tmp / f"{log}.log"
        self.logs[log] = path
        proc = subprocess.Popen(
            [sys.executable, "-m", "victimfusion", *args, "-c", str(self.config),
             "--listen", _ep(self.ports[slot]), *connect],
            env=ENV, stdout=path.open("w"), stderr=subprocess.STDOUT)
        self.procs[log] = proc
        return proc

    def cli(self, *args: str) -> subprocess.CompletedProcess:
        connect = [a for p in self.ports[:4] for a in ("--connect", _ep(p))]
        return subprocess.run([sys.executable, "-m", "victimfusion", *args, "-c",
                               str(self.config), *connect],
                              env=ENV, capture_output=True, text=True, timeout=60)

    def log(self, name: str) -> str:
        return self.logs[name].read_text()

    def observer(self, slot: int = 5) -> ZenohBus:
        """A session of the test itself (a late subscriber, the status board)."""
        return ZenohBus(BusConfig(listen=[_ep(self.ports[slot])],
                                  connect=[_ep(p) for p in self.ports[:4]]))

    def kill_all(self) -> None:
        for proc in self.procs.values():
            if proc.poll() is None:
                proc.kill()
            proc.wait(timeout=10)


@contextmanager
def graph(tmp: Path, config: str = ""):
    g = Graph(tmp, config)
    try:
        yield g
    finally:
        g.kill_all()


_wait = wait_until


# Nothing is lost however slow the machine: the world model waits for a frame's features
# (frame_timeout_s) and does not take a busy detector node for a dead one (stale_after_s).
# With the defaults (10 s, 2 s) a detector node 10 s behind on a loaded machine has its
# frames released without their features ("155 of 208 messages").
PATIENT = "bus:\n  image_queue: 500\n  frame_timeout_s: 600\n  stale_after_s: 60\n"


def test_three_processes_give_the_objects_of_the_in_process_replay(bag, reference, tmp_path):
    out = tmp_path / "world"
    with graph(tmp_path, PATIENT) as g:
        world = g.start(0, "node", "world", "--until-end", "--out", str(out), log="world")
        g.start(1, "node", "detectors", log="detectors")
        sensors = g.start(2, "node", "sensors", "--recording", str(bag), "--rate", "2",
                          "--wait-for", "detectors", "--wait-for", "world", log="sensors")
        assert sensors.wait(timeout=120) == 0, g.log("sensors")
        assert world.wait(timeout=60) == 0, g.log("world")
    assert "208 messages, 0 skipped" in g.log("world")  # the default profile: faces at 30 Hz
    assert json.loads((out / "objects.json").read_text()) == reference


def test_a_killed_detector_process_stops_only_its_features_and_nothing_is_lost(
        bag, tmp_path):
    config = "bus:\n  image_queue: 500\n  stale_after_s: 1.0\n"
    out = tmp_path / "world"
    with graph(tmp_path, config) as g:
        world = g.start(0, "node", "world", "--out", str(out), log="world")
        g.start(1, "node", "detectors", log="detectors")
        obs = g.observer()
        try:
            board = StatusBoard(obs, stale_after_s=1.0)
            seen_objects: list[bytes] = []
            obs.subscribe("world/objects", lambda k, p, a: seen_objects.append(p))
            _wait(lambda: board.live("world") and board.live("detectors"), 30, "the nodes")
            # an operator's verification before anything was detected: answered with its id
            request = {"stamp": 1_700_000_000.5, "verification": {
                "action": "add", "type": "verified_victim", "position": [2.0, 1.4, 0.5],
                "radius": 0.3}, "token": TOKEN}
            (answer,) = obs.request("world/verification", json.dumps(request).encode())
            reply = json.loads(answer)
            assert reply["ok"] and reply["id"].startswith("verified_victim/"), reply
            (bad,) = obs.request("world/verification", json.dumps(
                {"stamp": 1.0, "token": TOKEN}).encode())
            assert not json.loads(bad)["ok"] and "verification" in json.loads(bad)["error"]
            # slow enough that frames are still coming when the restarted detector node
            # is up (a Python start-up takes seconds on a loaded machine)
            sensors = g.start(2, "node", "sensors", "--recording", str(bag), "--rate", "0.35",
                              "--wait-for", "detectors", "--wait-for", "world", log="sensors")

            def world_line():
                return board.snapshot().get("world", {})

            _wait(lambda: world_line().get("counts", {}).get("batches_in", 0) > 5, 60,
                  "the first features")
            g.procs["detectors"].send_signal(signal.SIGKILL)
            g.procs["detectors"].wait(timeout=10)
            _wait(lambda: "detectors" in world_line().get("stale_nodes", []), 30,
                  "the world model to mark the detectors stale")
            assert world.poll() is None  # the world model keeps running
            before = world_line()["counts"]["batches_in"]
            g.start(3, "node", "detectors", log="detectors-2")
            assert sensors.wait(timeout=120) == 0, g.log("sensors")
            # the recording may be over before a restarted Python is up (a loaded machine):
            # a second play, once the restarted node is heard, always reaches it
            _wait(lambda: board.live("detectors"), 60, "the restarted detectors")
            sensors = g.start(2, "node", "sensors", "--recording", str(bag), "--rate", "2",
                              "--wait-for", "detectors", "--wait-for", "world",
                              log="sensors-2")
            _wait(lambda: world_line().get("counts", {}).get("batches_in", 0) > before, 60,
                  "features from the restarted detectors")
            assert sensors.wait(timeout=120) == 0, g.log("sensors-2")
            _wait(lambda: world_line().get("waiting_frames", 1) == 0, 30, "the last frames")
            counts = world_line()["counts"]
            assert counts.get("frames_skipped_stale", 0) > 0  # the gap, in the status
            # a late subscriber gets the current objects at once (world/objects is latched)
            late = g.observer(4)
            try:
                (current,) = late.request("world/objects", timeout_s=5.0)
            finally:
                late.close()
            assert seen_objects and json.loads(current) == json.loads(seen_objects[-1])
            assert any(o["type"] == "victim" for o in json.loads(current)["objects"])
        finally:
            obs.close()
        world.send_signal(signal.SIGTERM)  # stops cleanly: objects flushed and written
        assert world.wait(timeout=30) == 0, g.log("world")
    objects = json.loads((out / "objects.json").read_text())["objects"]
    tracks = json.loads((out / "tracks.json").read_text())
    assert any(o["type"] == "victim" for o in objects)
    assert any(t["id"] == reply["id"] for t in tracks["tracks"])  # the verification is kept
    assert "stale" in g.log("world")


def test_detector_stop_and_start_switch_a_detector_of_a_running_node(tmp_path):
    with graph(tmp_path) as g:
        g.start(1, "node", "detectors", log="detectors")
        obs = g.observer()
        try:
            board = StatusBoard(obs)
            _wait(lambda: board.live("detectors"), 30, "the detector node")
            result = g.cli("detector", "stop", "thermal_heat")
            assert result.returncode == 0, result.stderr
            assert "detectors: thermal_heat stopped" in result.stderr + result.stdout
            _wait(lambda: board.snapshot()["detectors"]["disabled"] == ["thermal_heat"], 10,
                  "the status to show it")
            result = g.cli("detector", "start", "thermal_heat")
            assert result.returncode == 0 and "started" in result.stderr + result.stdout
            _wait(lambda: board.snapshot()["detectors"]["disabled"] == [], 10, "it back")
            unknown = g.cli("detector", "stop", "no_such_detector")
            assert unknown.returncode == 2 and "no running detector node" in unknown.stderr
            listed = g.cli("nodes", "--json")
            assert listed.returncode == 0 and json.loads(listed.stdout)["detectors"]["kind"] \
                == "detector"
        finally:
            obs.close()


def test_a_flood_of_frames_is_bounded_and_every_drop_is_counted(bag, tmp_path):
    out = tmp_path / "world"
    with graph(tmp_path, "bus:\n  image_queue: 2\n") as g:
        world = g.start(0, "node", "world", "--until-end", "--out", str(out), log="world")
        g.start(1, "node", "detectors", log="detectors")
        obs = g.observer()
        try:
            board = StatusBoard(obs)
            # the recording at 10x its speed: 200 frames/s at the detectors
            sensors = g.start(2, "node", "sensors", "--recording", str(bag), "--rate", "10",
                              "--wait-for", "detectors", "--wait-for", "world", log="sensors")
            assert sensors.wait(timeout=120) == 0, g.log("sensors")
            assert world.wait(timeout=60) == 0, g.log("world")  # it never waits forever
            line = _wait(lambda: board.snapshot().get("detectors", {}).get("frames_in") == 80
                         and board.snapshot()["detectors"], 10, "the detectors' status")
            _wait(lambda: board.snapshot()["detectors"]["frames_in"]
                  == board.snapshot()["detectors"]["frames_out"]
                  + board.snapshot()["detectors"]["dropped"].get("images", 0), 30,
                  "the detectors to finish")
            line = board.snapshot()["detectors"]
        finally:
            obs.close()
    assert line["dropped"]["images"] > 0  # the newest frames were kept, the rest counted
    assert line["queue_max"] <= 2  # bounded
    assert json.loads((out / "objects.json").read_text())["objects"] is not None


def test_two_robots_into_one_world_model_give_each_victim_once(bag, tmp_path):
    from tests.runtime.bagdata import FACE_CENTRE

    out = tmp_path / "world"
    with graph(tmp_path, PATIENT) as g:
        world = g.start(0, "node", "world", "--robots", "alpha,bravo", "--until-end",
                        "--out", str(out), log="world")
        for slot, robot in ((1, "alpha"), (2, "bravo")):
            g.start(slot, "node", f"detectors-{robot}", "--robot", robot, log=f"det-{robot}")
        sensors = [
            g.start(slot, "node", f"sensors-{robot}", "--robot", robot, "--recording",
                    str(bag), "--rate", "2", "--wait-for", f"detectors-{robot}",
                    "--wait-for", "world", log=f"sensors-{robot}")
            for slot, robot in ((3, "alpha"), (4, "bravo"))]
        for proc in sensors:
            assert proc.wait(timeout=180) == 0
        assert world.wait(timeout=60) == 0, g.log("world")
    assert "416 messages, 0 skipped" in g.log("world")  # both robots' 208 batches
    objects = json.loads((out / "objects.json").read_text())["objects"]
    near_face = [o for o in objects if sum((a - b) ** 2 for a, b in
                                           zip(o["position"], FACE_CENTRE, strict=True)) < 0.04]
    assert [o["type"] for o in near_face] == ["victim"]  # seen by both, one victim
    tracks = json.loads((out / "tracks.json").read_text())["tracks"]
    assert len({t["id"] for t in tracks}) == len(tracks)


def test_the_simulator_on_zenoh_gives_the_objects_of_victimfusion_run(tmp_path):
    from victimfusion.config import load_config
    from victimfusion.sim.runs import run_scenario
    from victimfusion.sim.scenario import load_scenario

    out = tmp_path / "world"
    with graph(tmp_path) as g:
        world = g.start(0, "node", "world", "--until-end", "--out", str(out), log="world")
        sim = g.start(1, "node", "simulator", "--scenario", "ideal", "--rate", "60",
                      "--wait-for", "world", log="simulator")
        assert sim.wait(timeout=120) == 0, g.log("simulator")
        assert world.wait(timeout=60) == 0, g.log("world")
    reference = run_scenario(load_scenario("ideal"), load_config())
    assert json.loads((out / "objects.json").read_text()) == reference.objects


def test_two_robots_world_models_and_a_merge_node_give_each_victim_once(tmp_path):
    import threading

    from victimfusion.bus.nodes import SimulatorNode
    from victimfusion.config import load_config
    from victimfusion.sim.scenario import load_scenario

    out = tmp_path / "team"
    scenario = load_scenario("ideal")
    with graph(tmp_path) as g:
        team = g.start(0, "node", "team", "--robots", "a,b", "--out", str(out), log="team")
        worlds = [g.start(1 + k, "node", f"world-{robot}", "--robot", robot, "--prefix",
                          f"{robot}/world", "--until-end", log=f"world-{robot}")
                  for k, robot in enumerate(("a", "b"))]
        obs = g.observer()  # the two robots' simulators run in this process
        try:
            cfg = load_config()
            stop = threading.Event()
            threads = []
            for k, robot in enumerate(("a", "b")):
                rcfg = cfg.model_copy(update={"bus": cfg.bus.model_copy(
                    update={"robot": robot})})
                sim = SimulatorNode(obs, rcfg, "ideal", rate=60, seed=k + 1,
                                    name=f"simulator-{robot}")
                threads.append(threading.Thread(target=sim.run, args=(stop,), kwargs={
                    "wait_for": [f"world-{robot}", "team"]}))
            for t in threads:
                t.start()
            for proc, name in zip(worlds, ["world-a", "world-b"], strict=True):
                assert proc.wait(timeout=120) == 0, g.log(name)

            def merged():
                path = out / "objects.json"
                objects = json.loads(path.read_text())["objects"] if path.exists() else []
                robots = [{t.split("/")[0] for t in o["tracks"]} for o in objects]
                return objects if len(objects) == len(scenario.objects) and all(
                    r == {"a", "b"} for r in robots) else None

            objects = _wait(merged, 20, "the team's objects of both robots")
            (latched,) = obs.request("world/objects")  # a late subscriber: at once
            assert json.loads(latched)["objects"] == objects
        finally:
            stop.set()
            for t in threads:
                t.join(timeout=10)
            obs.close()
        team.send_signal(signal.SIGTERM)
        assert team.wait(timeout=20) == 0, g.log("team")
    for spec in scenario.objects:
        near = [o for o in objects if sum((a - b) ** 2 for a, b in
                                          zip(o["position"], spec.position, strict=True)) < 0.01]
        assert len(near) == 1, (spec.name, objects)
