"""``node world --console``: the console on a world model that is its own process (Zenoh)."""

from __future__ import annotations

import json
import re
import signal
import urllib.request

import pytest

pytest.importorskip("zenoh")
pytest.importorskip("fastapi")

from tests.bus.test_processes import _wait, graph  # noqa: E402


def _call(base: str, token: str, path: str, body: dict | None = None):
    req = urllib.request.Request(
        base + path, data=None if body is None else json.dumps(body).encode(),
        method="GET" if body is None else "POST",
        headers={"X-Token": token, "Content-Type": "application/json"})
    with urllib.request.urlopen(req, timeout=20) as r:
        return json.loads(r.read())


def test_the_world_node_serves_the_console_with_the_nodes_status_and_takes_a_decision(
    tmp_path
):
    out = tmp_path / "world"
    with graph(tmp_path) as g:
        world = g.start(0, "node", "world", "--console", "--port", "0", "--out", str(out),
                        log="world")
        found = _wait(lambda: re.search(r"console: (http://[^/]+)/\?token=(\S+)",
                                        g.log("world")), 60, "the console's URL")
        base, token = found.group(1), found.group(2)
        sim = g.start(1, "node", "simulator", "--scenario", "ideal", "--rate", "20",
                      "--wait-for", "world", log="simulator")

        def nodes():
            lines = {n["name"]: n for n in _call(base, token, "/api/state")["nodes"]}
            return lines if {"world", "simulator"} <= set(lines) else None

        lines = _wait(nodes, 60, "both status lines")
        assert lines["world"]["state"] == "alive" and lines["world"]["kind"] == "world"
        victim = _wait(lambda: next((o["id"] for o in _call(base, token, "/api/state")["objects"]
                                     if o["type"] == "victim"), None), 60, "a victim")
        reply = _call(base, token, "/api/verification", {"verification": {
            "action": "add", "type": "verified_victim", "object": victim}})
        assert reply["ok"] and reply["objects"][0]["type"] == "verified_victim", reply
        assert sim.wait(timeout=120) == 0, g.log("simulator")
        # the simulator has ended: its line says so (stopped), the world model goes on
        _wait(lambda: nodes()["simulator"]["state"] in ("stopped", "stale"), 30, "stopped")
        world.send_signal(signal.SIGINT)
        assert world.wait(timeout=60) == 0, g.log("world")
    objects = json.loads((out / "objects.json").read_text())["objects"]
    assert any(o["id"] == victim and o["type"] == "verified_victim" for o in objects)
    assert (out / "journal.sqlite").is_file()


def test_a_killed_world_node_resumes_from_its_journal_with_every_decision(tmp_path):
    out = tmp_path / "world"

    def console_of(g, name):
        found = _wait(lambda: re.search(r"console: (http://[^/]+)/\?token=(\S+)", g.log(name)),
                      60, "the console's URL")
        return found.group(1), found.group(2)

    with graph(tmp_path) as g:
        world = g.start(0, "node", "world", "--console", "--port", "0", "--out", str(out),
                        log="world")
        base, token = console_of(g, "world")
        sim = g.start(1, "node", "simulator", "--scenario", "ideal", "--rate", "20",
                      "--wait-for", "world", log="simulator")
        victim = _wait(lambda: next((o["id"] for o in _call(base, token, "/api/state")["objects"]
                                     if o["type"] == "victim"), None), 60, "a victim")
        reply = _call(base, token, "/api/verification", {"verification": {
            "action": "add", "type": "verified_victim", "object": victim}})
        assert reply["ok"], reply
        before = {o["id"]: o["type"] for o in _call(base, token, "/api/state")["objects"]}
        world.send_signal(signal.SIGKILL)  # right after the decision: no flush, no goodbye
        world.wait(timeout=30)
        sim.wait(timeout=120)

        again = g.start(0, "node", "world", "--resume", str(out), "--port", "0", log="again")
        base, token = console_of(g, "again")

        def resumed():
            objects = {o["id"]: o["type"] for o in _call(base, token, "/api/state")["objects"]}
            return objects if objects.get(victim) == "verified_victim" else None

        after = _wait(resumed, 60, "the decision back on its object")
        assert after == {**before, victim: "verified_victim"}, (before, after)
        again.send_signal(signal.SIGINT)
        assert again.wait(timeout=60) == 0, g.log("again")
    objects = json.loads((out / "objects.json").read_text())["objects"]
    assert any(o["id"] == victim and o["type"] == "verified_victim" for o in objects)


def test_resume_is_refused_for_a_folder_without_a_world_node_journal(tmp_path):
    from typer.testing import CliRunner

    from victimfusion.cli import app

    result = CliRunner().invoke(app, ["node", "world", "--resume", str(tmp_path)])
    assert result.exit_code == 2
    assert "journal" in result.output
