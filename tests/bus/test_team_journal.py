"""A team-station decision survives SIGKILL + ``node team --resume`` (real processes, real
Zenoh on loopback): the station journals each decision before it answers."""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
from pathlib import Path

import pytest

zenoh = pytest.importorskip("zenoh")

from tests.helpers import wait_until  # noqa: E402
from victimfusion.bus.authority import request_verification  # noqa: E402
from victimfusion.bus.transport import ZenohBus  # noqa: E402
from victimfusion.config import BusConfig  # noqa: E402
from victimfusion.runtime.journal import verification_records  # noqa: E402

SRC = Path(__file__).resolve().parents[2] / "src"
TOKEN = "station-token"
ENV = {**os.environ, "PYTHONPATH": str(SRC), "VICTIMFUSION_TOKEN": TOKEN}


def _port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _team(endpoint: str, log: Path, *args: str) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-m", "victimfusion", "node", "team", "--robots", "a,b",
         "--listen", endpoint, *args], env=ENV, stdout=log.open("w"), stderr=subprocess.STDOUT)


def _tracks(peer: ZenohBus) -> list[str]:
    answers = peer.request("world/tracks", timeout_s=1.0)
    return [t["id"] for a in answers for t in json.loads(a).get("tracks", [])]


def test_a_station_decision_survives_sigkill_and_resume(tmp_path):
    run_dir = tmp_path / "station"
    endpoint = f"tcp/127.0.0.1:{_port()}"
    peer = ZenohBus(BusConfig(listen=[f"tcp/127.0.0.1:{_port()}"], connect=[endpoint]))
    procs = []
    try:
        first = _team(endpoint, tmp_path / "team.log", "--out", str(run_dir))
        procs.append(first)
        wait_until(lambda: peer.request("world/objects", timeout_s=1.0), 60, "the station")
        decision = {"stamp": 5.0, "verification": {
            "action": "add", "type": "verified_victim", "position": [2.0, 1.0, 0.3],
            "radius": 0.3}}
        (reply,) = request_verification(peer, decision, TOKEN, timeout_s=20)
        assert reply["ok"] and reply["id"] == "verified_victim/1", reply
        assert first.poll() is None  # acknowledged, still running: the kill lands after it
        first.send_signal(signal.SIGKILL)
        assert first.wait(timeout=10) == -9
        (record,) = verification_records(run_dir)
        assert record["track_id"] == "verified_victim/1"

        second = _team(endpoint, tmp_path / "team-2.log", "--resume", str(run_dir))
        procs.append(second)
        got = wait_until(lambda: _tracks(peer), 60, "the resumed station's tracks")
        assert got == ["verified_victim/1"], (tmp_path / "team-2.log").read_text()
        # a new decision after the resume goes on from there
        other = {"stamp": 6.0, "verification": {
            "action": "add", "type": "false_victim", "position": [4.0, 0.0, 0.3],
            "radius": 0.3}}
        (reply2,) = request_verification(peer, other, TOKEN, timeout_s=20)
        assert reply2["ok"] and reply2["id"] == "false_victim/1", reply2
        second.send_signal(signal.SIGTERM)
        assert second.wait(timeout=30) == 0, (tmp_path / "team-2.log").read_text()
        assert [r["track_id"] for r in verification_records(run_dir)] == [
            "verified_victim/1", "false_victim/1"]
        tracks = json.loads((run_dir / "tracks.json").read_text())["tracks"]
        assert sorted(t["id"] for t in tracks) == ["false_victim/1", "verified_victim/1"]
    finally:
        for p in procs:
            if p.poll() is None:
                p.kill()
            p.wait(timeout=10)
        peer.close()
