"""A decision sent over the bus to ``node world`` without a console survives SIGKILL +
``node world --resume`` (real processes, real Zenoh on loopback): the world node journals
every accepted input, a decision before its reply, as the console's runs do."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest

zenoh = pytest.importorskip("zenoh")

from tests.helpers import free_port as _port  # noqa: E402
from tests.helpers import wait_until  # noqa: E402
from victimfusion.bus.authority import request_verification  # noqa: E402
from victimfusion.bus.transport import ZenohBus  # noqa: E402
from victimfusion.config import BusConfig  # noqa: E402
from victimfusion.runtime.journal import verification_records  # noqa: E402

SRC = Path(__file__).resolve().parents[2] / "src"
TOKEN = "world-node-token"
ENV = {**os.environ, "PYTHONPATH": str(SRC), "VICTIMFUSION_TOKEN": TOKEN}


def _world(endpoint: str, log: Path, cwd: Path, *args: str) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-m", "victimfusion", "node", "world", "--listen", endpoint,
         *args], env=ENV, cwd=cwd, stdout=log.open("w"),
        stderr=subprocess.STDOUT)


def _served(peer: ZenohBus, what: str) -> list[dict]:
    answers = peer.request(f"world/{what}", timeout_s=1.0)
    return [t for a in answers for t in json.loads(a).get(what, [])]


def test_a_bus_decision_to_a_world_node_survives_sigkill_and_resume(tmp_path):
    run_dir = tmp_path / "world"
    endpoint = f"tcp/127.0.0.1:{_port()}"
    peer = ZenohBus(BusConfig(listen=[f"tcp/127.0.0.1:{_port()}"], connect=[endpoint]))
    procs = []
    try:
        first = _world(endpoint, tmp_path / "world.log", tmp_path, "--out", str(run_dir))
        procs.append(first)
        wait_until(lambda: peer.request("world/objects", timeout_s=1.0), 60, "the world node")
        decision = {"stamp": 5.0, "verification": {
            "action": "add", "type": "verified_victim", "position": [2.0, 1.0, 0.3],
            "radius": 0.3}}
        (reply,) = request_verification(peer, decision, TOKEN, timeout_s=20)
        assert reply["ok"] and reply["id"] == "verified_victim/1", reply
        assert first.poll() is None  # acknowledged, still running: the kill lands after it
        first.send_signal(signal.SIGKILL)
        assert first.wait(timeout=10) == -9
        (record,) = verification_records(run_dir)  # committed before the reply
        assert record["track_id"] == "verified_victim/1"

        second = _world(endpoint, tmp_path / "world-2.log", tmp_path, "--resume", str(run_dir))
        procs.append(second)
        tracks = wait_until(lambda: _served(peer, "tracks"), 60, "the resumed world's tracks")
        assert [t["id"] for t in tracks] == ["verified_victim/1"], (
            (tmp_path / "world-2.log").read_text())
        (obj,) = _served(peer, "objects")
        assert obj["type"] == "verified_victim" and "verified_victim/1" in obj["tracks"]
        # a new decision after the resume goes on from there, into the same journal
        other = {"stamp": 6.0, "verification": {
            "action": "add", "type": "false_victim", "position": [4.0, 0.0, 0.3],
            "radius": 0.3}}
        (reply2,) = request_verification(peer, other, TOKEN, timeout_s=20)
        assert reply2["ok"] and reply2["id"] == "false_victim/1", reply2
        second.send_signal(signal.SIGTERM)
        assert second.wait(timeout=30) == 0, (tmp_path / "world-2.log").read_text()
        assert [r["track_id"] for r in verification_records(run_dir)] == [
            "verified_victim/1", "false_victim/1"]
        tracks = json.loads((run_dir / "tracks.json").read_text())["tracks"]
        assert sorted(t["id"] for t in tracks) == ["false_victim/1", "verified_victim/1"]
        assert not (tmp_path / "runs").exists()  # no console started, nothing elsewhere
    finally:
        for p in procs:
            if p.poll() is None:
                p.kill()
            p.wait(timeout=10)
        peer.close()
