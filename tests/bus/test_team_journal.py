"""A team-station decision survives SIGKILL + ``node team --resume`` (real processes, real
Zenoh on loopback): the station journals each decision before it answers."""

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
TOKEN = "station-token"
ENV = {**os.environ, "PYTHONPATH": str(SRC), "VICTIMFUSION_TOKEN": TOKEN}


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


def test_a_decision_by_object_id_is_journaled_as_its_place_and_replays_the_same(tmp_path):
    """An object id of the station means nothing to a restarted station: the journal holds
    the object's place (and the verification it replaced, as a delete first)."""
    import threading

    from victimfusion.bus.team import TeamNode
    from victimfusion.bus.transport import LocalBus
    from victimfusion.config import load_config

    cfg = load_config()
    tracks = {"stamp": 10.0, "tracks": [{
        "id": "face/1", "feature_type": "face", "position": [2.0, 1.0, 0.4], "radius": 0.1,
        "probability": 0.9, "n_features": 20, "n_visible": 22, "text": None}]}
    bus = LocalBus()
    team = TeamNode(bus, cfg, ["a"], out_dir=tmp_path, token=TOKEN)
    thread = threading.Thread(target=team.run)
    thread.start()
    try:
        bus.publish("a/world/tracks", json.dumps(tracks).encode())
        objects = wait_until(lambda: json.loads(team.objects)["objects"], 30, "the object")
        (obj,) = objects
        for kind in ("verified_victim", "false_victim"):  # the second replaces the first
            (reply,) = request_verification(bus, {"stamp": 11.0, "verification": {
                "action": "add", "type": kind, "object": obj["id"]}}, TOKEN)
            assert reply["ok"], reply
        before = sorted(t["id"] for t in json.loads(team.tracks)["tracks"])
    finally:
        team.stop.set()
        thread.join(timeout=30)
    assert "false_victim/1" in before and "verified_victim/1" not in before
    kinds = [(r["kind"], r["track_id"]) for r in verification_records(tmp_path)]
    assert kinds == [("verification_add", "verified_victim/1"),
                     ("verification_delete", "verified_victim/1"),
                     ("verification_add", "false_victim/1")]
    again = TeamNode(LocalBus(), cfg, ["a"], out_dir=tmp_path, token=TOKEN, resume=True)
    again.model.set_robot("a", tracks=tracks)
    again.model.refuse()
    assert sorted(t["id"] for t in again.model.tracks_document()["tracks"]) == before
    (merged,) = again.model.objects()
    assert merged.type == "false_victim" and "false_victim/1" in merged.tracks
    again.journal.finish(again.model, None)
