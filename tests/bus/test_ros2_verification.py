"""Verification over ROS 2: an operator on a ROS 2 station decides with a std_msgs/String.

``victimfusion live --ros2`` runs as its own process on loopback; the test is the
ROS 2 station (an rmw_zenoh node of its own): it publishes Verifications on
``/victimfusion/verification`` with the run's decision token, reads the answers on
``/victimfusion/verification/result`` and the objects on ``/victimfusion/objects``;
the journal in the run folder has each accepted decision, as with the console; a
decision without the token is refused and never journaled.
"""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import threading

import pytest

zenoh = pytest.importorskip("zenoh")
pytest.importorskip("xxhash")
pytest.importorskip("rosbags")

from tests.bus.test_ros2_wire import DOMAIN, ENV, _port, _session  # noqa: E402
from tests.helpers import wait_until  # noqa: E402
from victimfusion.bus import rmw_zenoh as rz  # noqa: E402
from victimfusion.runtime.journal import verification_records  # noqa: E402

STRING = "std_msgs/msg/String"


def _console_objects(log_text: str) -> list[dict] | None:
    """The objects the operator console's page shows (its URL and token from live's log)."""
    import re
    import urllib.request

    found = re.search(r"console: (http://[^/]+)/\?token=(\S+)", log_text)
    if found is None:
        return None
    req = urllib.request.Request(found.group(1) + "/api/state",
                                 headers={"X-Token": found.group(2)})
    with urllib.request.urlopen(req, timeout=10) as r:
        return json.loads(r.read())["objects"]


@pytest.mark.parametrize("console", [False, True], ids=["journal", "console"])
def test_a_ros2_station_adds_and_deletes_a_victim_through_the_loop_and_the_journal(
        tmp_path, console):
    if console:
        pytest.importorskip("fastapi")
    mine, theirs = _port(), _port()
    config = tmp_path / "robot.yaml"
    config.write_text(
        "bus:\n  ros2:\n    enabled: true\n"
        f"    domain_id: {DOMAIN}\n    listen: [tcp/127.0.0.1:{theirs}]\n"
        f"    connect: [tcp/127.0.0.1:{mine}]\n")
    run_dir = tmp_path / "run"
    session = _session(mine)
    station = rz.RosNode(session, DOMAIN, "operator_station")
    answers: list[dict] = []
    objects: list[dict] = []
    lock = threading.Lock()

    def keep(into):
        def callback(msg, attachment, cdr):
            with lock:
                into.append(json.loads(msg.data))
        return callback

    station.subscription("/victimfusion/verification/result", STRING, keep(answers))
    station.subscription("/victimfusion/objects", STRING, keep(objects),
                         rz.Qos(durability="transient_local", depth=1))
    request = station.publisher("/victimfusion/verification", STRING)
    T = rz.typestore().types
    log = tmp_path / "live.log"
    env = {**ENV, "VICTIMFUSION_TOKEN": "ros2-station-secret"}
    proc = subprocess.Popen([sys.executable, "-m", "victimfusion", "live", "-c", str(config),
                             "--out", str(run_dir),
                             *(["--console", "--port", "0"] if console else [])],
                            env=env, stdout=log.open("w"), stderr=subprocess.STDOUT)
    token = "ros2-station-secret"  # the run's decision token (with --console: the console's)

    def send(body, with_token: bool = True) -> None:
        if isinstance(body, dict) and with_token:
            body = {**body, "token": token}
        request.publish(T[STRING](data=body if isinstance(body, str) else json.dumps(body)))

    def answer(request_id):
        with lock:
            return next((a for a in answers if a.get("request_id") == request_id), None)

    def wait(predicate, what):
        try:
            return wait_until(predicate, 15, what)
        except AssertionError as exc:
            raise AssertionError(f"{exc}; live's log: {log.read_text()[-2000:]}") from None

    try:
        def listening():  # victimfusion's MS token of the verification topic
            assert proc.poll() is None, log.read_text()
            return any(r.ok is not None and "%victimfusion%verification/" in str(r.ok.key_expr)
                       and "/MS/" in str(r.ok.key_expr) for r in session.liveliness().get(
                           f"@ros2_lv/{DOMAIN}/**", timeout=1.0))

        wait(listening, "victimfusion's subscription to the verification topic")
        if console:
            import re

            token = wait(lambda: re.search(r"console: http://[^/]+/\?token=(\S+)",
                                           log.read_text()), "the console's URL").group(1)
        # without the run's token, or with another: refused at the door, never journaled
        send({"request_id": "anon", "verification": {
            "action": "add", "type": "verified_victim", "position": [0.0, 0.0, 0.0],
            "radius": 0.3}}, with_token=False)
        anon = wait(lambda: answer("anon"), "the answer to the decision without the token")
        assert anon["ok"] is False and "no token" in anon["error"], anon
        send({"request_id": "wrong", "token": "guess", "verification": {
            "action": "delete", "id": "verified_victim/1"}}, with_token=False)
        wrong = wait(lambda: answer("wrong"), "the answer to the wrong token")
        assert wrong["ok"] is False and "wrong token" in wrong["error"], wrong
        add = {"request_id": "add-1", "stamp": 5.0, "verification": {
            "action": "add", "type": "verified_victim", "position": [1.0, 2.0, 0.5],
            "radius": 0.3}}
        send(add)
        ok = wait(lambda: answer("add-1"), "the answer to the add")
        assert ok["ok"] is True and ok["kind"] == "verification_add", ok
        track = ok["id"]
        assert track.startswith("verified_victim/")
        assert [o["type"] for o in ok["objects"]] == ["verified_victim"]  # every door's reply

        def on_objects(present: bool):
            with lock:
                last = objects[-1] if objects else None
            held = last is not None and any(track in o["tracks"] for o in last["objects"])
            return last if held == present else None

        doc = wait(lambda: on_objects(True), "the verified victim on the objects topic")
        (victim,) = [o for o in doc["objects"] if track in o["tracks"]]
        assert victim["type"] == "verified_victim"  # the object the verification makes
        assert victim["position"] == pytest.approx([1.0, 2.0, 0.5])
        if console:  # the console's page shows the ROS 2 station's decision: the same loop
            wait(lambda: any(track in o.get("tracks", []) for o in
                             _console_objects(log.read_text()) or []), "it on the page")
        # bad input: answered by name, the node goes on
        send("not json at all")
        send({"request_id": "bad-1", "verification": {"action": "delete"}})
        bad = wait(lambda: answer("bad-1"), "the answer to the bad delete")
        assert bad["ok"] is False and "needs the id" in bad["error"], bad
        with lock:
            assert any(a["ok"] is False and "not a JSON object" in a["error"] for a in answers)
        send({"request_id": "del-1", "verification": {"action": "delete", "id": track}})
        deleted = wait(lambda: answer("del-1"), "the answer to the delete")
        assert deleted["ok"] is True and deleted["kind"] == "verification_delete", deleted
        wait(lambda: on_objects(False), "the objects without the verification")
        assert proc.poll() is None
        proc.send_signal(signal.SIGINT)
        assert proc.wait(timeout=20) == 0, log.read_text()
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        station.close()
        session.close()
    records = verification_records(run_dir)  # journaled as the console's are
    assert [(r["kind"], r["track_id"]) for r in records] == [
        ("verification_add", track), ("verification_delete", track)]
    assert all(r["origin"].startswith("operator#") for r in records)
