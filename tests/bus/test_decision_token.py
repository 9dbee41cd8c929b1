"""Decisions over the bus need the run's token (real Zenoh on loopback, multicast off)."""

from __future__ import annotations

import json
import threading

import pytest

zenoh = pytest.importorskip("zenoh")

from tests.helpers import free_port as _port  # noqa: E402
from tests.helpers import wait_until  # noqa: E402
from victimfusion.bus.authority import decision_token, request_verification  # noqa: E402
from victimfusion.bus.nodes import WorldNode  # noqa: E402
from victimfusion.bus.team import TeamNode  # noqa: E402
from victimfusion.bus.transport import LocalBus, ZenohBus  # noqa: E402
from victimfusion.config import BusConfig, load_config  # noqa: E402
from victimfusion.runtime.journal import Journal, verification_records  # noqa: E402
from victimfusion.runtime.loop import Input  # noqa: E402

TOKEN = "s3cret-decision-token"
ADD = {"stamp": 1.0, "verification": {"action": "add", "type": "verified_victim",
                                      "position": [2.0, 1.0, 0.3], "radius": 0.3}}


@pytest.fixture
def world_on_zenoh(tmp_path):
    port = _port()
    endpoint = f"tcp/127.0.0.1:{port}"
    bus = ZenohBus(BusConfig(listen=[endpoint]))
    reports: list[str] = []
    journal = Journal(tmp_path)
    world = WorldNode(bus, load_config(), [journal], report=reports.append, token=TOKEN)
    thread = threading.Thread(target=world.run)
    thread.start()
    wait_until(lambda: journal._db is not None, 30, "the loop's start")
    peer = ZenohBus(BusConfig(listen=[f"tcp/127.0.0.1:{_port()}"], connect=[endpoint]))
    try:
        # the peer reaches the world node (its objects are served)
        wait_until(lambda: peer.request("world/objects", timeout_s=1.0), 30, "the world node")
        yield world, peer, reports, tmp_path
    finally:
        world.stop.set()
        thread.join(timeout=30)
        peer.close()
        bus.close()


def test_a_peer_without_the_token_cannot_confirm_and_with_it_can(world_on_zenoh):
    world, peer, reports, run_dir = world_on_zenoh
    (none,) = [json.loads(a) for a in peer.request("world/verification",
                                                   json.dumps(ADD).encode(), timeout_s=10)]
    assert not none["ok"] and "refused: no token" in none["error"]
    (wrong,) = request_verification(peer, ADD, "not-the-token", timeout_s=10)
    assert not wrong["ok"] and "refused: wrong token" in wrong["error"]
    (garbage,) = [json.loads(a) for a in peer.request("world/verification", b"[1]",
                                                      timeout_s=10)]
    assert not garbage["ok"] and "refused" in garbage["error"]
    assert world.status.counts["verifications_refused"] == 3
    assert sum("refused" in line for line in reports) == 3
    assert not any(t.id.startswith("verified_victim/") for t in world.world.tracks())
    assert verification_records(run_dir) == []  # nothing refused reached the journal

    (ok,) = request_verification(peer, ADD, TOKEN, timeout_s=10)
    assert ok["ok"] and ok["id"] == "verified_victim/1", ok
    assert [t.id for t in world.world.tracks()] == ["verified_victim/1"]
    (record,) = verification_records(run_dir)
    assert record["track_id"] == "verified_victim/1"
    db_text = (run_dir / "journal.sqlite").read_bytes()
    assert TOKEN.encode() not in db_text  # the token is never journaled


def test_the_token_comes_from_the_environment_or_is_made(monkeypatch):
    monkeypatch.delenv("VICTIMFUSION_TOKEN", raising=False)
    made, new = decision_token()
    assert new and len(made) >= 20 and decision_token()[0] != made
    monkeypatch.setenv("VICTIMFUSION_TOKEN", "from-env")
    assert decision_token() == ("from-env", False)
    assert decision_token("given") == ("given", False)


def test_the_team_station_refuses_a_decision_without_the_token():
    bus = LocalBus()
    team = TeamNode(bus, load_config(), ["a"], token=TOKEN)
    thread = threading.Thread(target=team.run)
    thread.start()
    try:
        (refused,) = [json.loads(a) for a in bus.request("world/verification",
                                                         json.dumps(ADD).encode())]
        assert not refused["ok"] and "refused: no token" in refused["error"]
        assert team.status.counts["verifications_refused"] == 1
        (ok,) = request_verification(bus, ADD, TOKEN)
        assert ok["ok"] and ok["id"] == "verified_victim/1", ok
    finally:
        team.stop.set()
        thread.join(timeout=30)


def test_the_bus_answers_a_decision_as_the_console_does(world_on_zenoh):
    world, peer, _, _ = world_on_zenoh
    (ok,) = request_verification(peer, ADD, TOKEN, timeout_s=10)
    assert set(ok) == {"ok", "kind", "id", "stamp", "objects"}
    assert ok["kind"] == "verification_add" and ok["stamp"] == 1.0
    (obj,) = ok["objects"]
    assert obj["type"] == "verified_victim" and ok["id"] in obj["tracks"]


def test_a_bus_decision_takes_the_streams_time_not_the_peers(world_on_zenoh):
    # a peer's stamp 3000 s ahead would jump the world's clock (fusion frozen until the
    # stream caught up); the world node stamps a decision with the stream's time
    world, peer, _, _ = world_on_zenoh
    from tests.helpers import batch

    world.submit(Input("test", message=batch(10.0, "face", [((2.0, 1.0, 0.3), 0.1)])))
    wait_until(lambda: world.world.stamp == 10.0, 30, "the batch")
    (ok,) = request_verification(peer, {**ADD, "stamp": 3010.0}, TOKEN, timeout_s=10)
    assert ok["ok"] and ok["stamp"] == 10.0, ok
    assert world.world.stamp == 10.0
