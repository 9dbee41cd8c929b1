"""The console's newer parts in a real browser (Debian's chromium driven by playwright).

* ``live --console``: the page on the bus graph's world model, a status line per node;
* a map turned by its yaw (map_server ``origin: [x, y, yaw]``): the map, the objects and a
  clicked "victim here" at the right map coordinates;
* ``replay --console --resume``: SIGKILL right after a verification, restart, nothing lost.
"""

from __future__ import annotations

import contextlib
import json
import math
import shutil
import sqlite3
from pathlib import Path

import numpy as np
import pytest
import yaml

from tests.helpers import batch, wait_until

SCREENSHOT_COPY = Path("/work/wt/issue-13-live-screenshot.png")


_wait = wait_until


def test_live_console_shows_a_status_line_per_node_and_takes_a_decision(
    start_console, browser, tmp_path
):
    out = tmp_path / "live"
    server = start_console("--console", "--scenario", "moving-robot", "--rate", "4", "--out",
                           str(out),
                           command="live")
    page = browser.new_page(viewport={"width": 1400, "height": 900})
    page.goto(server.url)
    for name in ("simulator", "world"):
        page.wait_for_selector(f'#detectors .node[data-node="{name}"][data-state="alive"]',
                               timeout=30_000)
    line = page.locator('#detectors .node[data-node="world"]').inner_text()
    assert line.startswith("world (world): alive") and "frames/s" in line and "dropped" in line
    page.wait_for_selector('li[data-type="victim"]', timeout=60_000)
    victim = page.locator('li[data-type="victim"]').first.get_attribute("data-object-id")
    page.locator(f'li[data-object-id="{victim}"]').get_by_role(
        "button", name="Confirm victim").click()
    page.wait_for_selector(f'li[data-object-id="{victim}"][data-type="verified_victim"]',
                           timeout=20_000)
    nodes = {n["name"]: n for n in server.state()["nodes"]}
    assert nodes["world"]["frames_out"] > 0 and nodes["simulator"]["kind"] == "detector"
    shot = tmp_path / "live.png"
    page.wait_for_timeout(300)
    page.screenshot(path=str(shot), full_page=True)
    with contextlib.suppress(OSError):  # a copy to look at outside the test's folder
        shutil.copyfile(shot, SCREENSHOT_COPY)
    page.close()
    assert server.stop() == 0
    objects = json.loads((out / "objects.json").read_text())["objects"]
    assert any(o["id"] == victim and o["type"] == "verified_victim" for o in objects)
    db = sqlite3.connect(out / "journal.sqlite")  # the decision is journaled
    assert db.execute("SELECT count(*) FROM inputs WHERE kind = 'verification_add'"
                      ).fetchone()[0] == 1


def _turned(origin, yaw, u, v):
    c, s = math.cos(yaw), math.sin(yaw)
    return origin[0] + c * u - s * v, origin[1] + s * u + c * v


def test_a_map_turned_by_its_yaw_is_drawn_turned_and_clicks_land_in_map_coordinates(
    start_console, browser, tmp_path
):
    from victimfusion.geometry.grid import OccupancyGrid

    origin, yaw = (1.0, 2.0), math.pi / 2
    data = np.zeros((20, 40), dtype=np.int8)  # 4 m along the map's x, 2 m along its y
    data[2:6, 30:34] = 100  # a block centred at (3.2, 0.4) in the map's own axes
    OccupancyGrid(data, 0.1, (*origin, yaw)).save(tmp_path / "map.yaml")
    cfg = tmp_path / "config.yaml"
    cfg.write_text(yaml.safe_dump({"map": {"file": str(tmp_path / "map.yaml")}}))
    stream = tmp_path / "run.jsonl"
    face_at = (0.5, 3.5, 0.3)  # in the turned map (x from -1 to 1, y from 2 to 6)
    look = dict(sensor_position=(0.5, 2.4, 0.3), orientation=(0, 0, math.sqrt(0.5),
                math.sqrt(0.5)), fov=None)
    with stream.open("w") as f:
        for i in range(8):
            f.write(json.dumps(batch(i * 0.5, "face", [(face_at, 0.1)], **look)) + "\n")
            f.write(json.dumps(batch(i * 0.5, "heat", [(face_at, 0.1)], **look)) + "\n")
    server = start_console(str(stream), "--config", str(cfg), "--rate", "0",
                           "--out", str(tmp_path / "run"))
    page = browser.new_page(viewport={"width": 1200, "height": 900})
    page.goto(server.url)
    page.wait_for_selector('li[data-type="victim"]', timeout=30_000)
    page.wait_for_function("window.vfMapCorners() !== null")
    page.wait_for_timeout(300)  # the map image is loaded and drawn
    corners = page.evaluate("window.vfMapCorners()")
    expected = [_turned(origin, yaw, u, v) for u, v in [(0, 0), (4, 0), (4, 2), (0, 2)]]
    assert np.allclose(corners, expected, atol=1e-9)
    # the wall block is where the yaw puts it, not where an unturned map would have it
    wall = _turned(origin, yaw, 3.2, 0.4)
    assert max(page.evaluate("([x, y]) => window.vfPixel(x, y)", list(wall))[:3]) < 60
    free = _turned(origin, yaw, 1.0, 1.5)
    assert min(page.evaluate("([x, y]) => window.vfPixel(x, y)", list(free))[:3]) > 200
    # the object is drawn at its map position, in its colour over the free map
    obj = next(o for o in server.state()["objects"] if o["type"] == "victim")
    assert obj["position"][:2] == pytest.approx(face_at[:2], abs=0.02)
    rgb = page.evaluate("([x, y]) => window.vfPixel(x, y)", obj["position"][:2])[:3]
    colour = [int(obj["color"][k:k + 2], 16) for k in (1, 3, 5)]
    blended = [0.6 * c + 0.4 * 255 for c in colour]  # fill alpha 0x99 over white
    assert np.allclose(rgb, blended, atol=25), (rgb, blended)
    # "victim here" at a clicked point lands at that point's map coordinates
    page.get_by_role("button", name="Victim here").click()
    target = _turned(origin, yaw, 0.8, 1.2)  # (-0.2, 2.8)
    x, y = page.evaluate("([x, y]) => window.vfToClient(x, y)", list(target))
    page.locator("#map").click(position={"x": x, "y": y})
    page.wait_for_function(
        "document.querySelector('#result').textContent.includes('verified_victim/1 added')")
    here = next(o for o in server.state()["objects"] if "verified_victim/1" in o["tracks"])
    assert here["position"][:2] == pytest.approx(target, abs=0.03)
    page.close()
    assert server.stop() == 0


def test_replay_resume_after_sigkill_keeps_the_decision_and_takes_no_frame_twice(
    start_console, browser, tmp_path
):
    from tests.runtime.bagdata import write_recording
    from tests.runtime.conftest import replay

    bag = tmp_path / "run.bag"
    write_recording(bag, "ros1")
    out = tmp_path / "replayed"
    server = start_console(str(bag), "--console", "--rate", "0.4", "--no-mcap", "--out",
                           str(out), command="replay")
    victim = _wait(lambda: next((o["id"] for o in server.state()["objects"]
                                 if o["type"] == "victim"), None))
    status, reply = server.request("POST", "/api/verification", {
        "action": "add", "type": "verified_victim", "object": victim})
    assert status == 200, reply
    assert not server.state()["source_done"], "the replay should still be going on"
    server.kill()  # right after the verification: no clean-up of any kind

    resumed = start_console("--resume", str(out), "--rate", "1000", "--no-mcap",
                            command="replay")
    # instant: the first state served already holds the decision (a snapshot follows every
    # decision and is loaded before the server starts), while the replay catches up
    first = resumed.state()
    assert any(o["id"] == victim and o["type"] == "verified_victim" for o in first["objects"])
    assert first["catching_up"] is not None or first["source_done"]
    page = browser.new_page(viewport={"width": 1400, "height": 900})
    page.goto(resumed.url)
    page.wait_for_selector(f'li[data-object-id="{victim}"][data-type="verified_victim"]',
                           timeout=30_000)
    _wait(lambda: resumed.state()["source_done"])
    assert resumed.state()["map"] is not None  # the recording's map, though skipped
    page.close()
    assert resumed.stop() == 0
    objects = json.loads((out / "objects.json").read_text())["objects"]
    assert any(o["id"] == victim and o["type"] == "verified_victim" for o in objects)
    # every frame's batches reached the world model once: the feature tracks are those
    # of one uninterrupted replay
    tracks = json.loads((out / "tracks.json").read_text())["tracks"]
    full = replay(bag).world.tracks_document()["tracks"]
    mine = [t for t in tracks if t["feature_type"] != "verified_victim"]
    assert [(t["id"], t["position"]) for t in mine] == [(t["id"], t["position"]) for t in full]
    assert (out / "features-resumed.jsonl").is_file()


def test_replay_console_shows_the_final_state_in_stream_time_with_a_scale_bar(
    start_console, browser, tmp_path
):
    # When the recording ends the page shows what objects.json will hold (the end of the
    # stream is fused before the console waits for the operator: the motion object too),
    # times since the recording's start with the time of day, rounded figures, a scale bar.
    import re

    from tests.runtime.bagdata import write_recording

    bag = tmp_path / "run.bag"
    write_recording(bag, "ros1")
    out = tmp_path / "replayed"
    server = start_console(str(bag), "--console", "--rate", "1000", "--no-mcap", "--out",
                           str(out), command="replay")
    page = browser.new_page(viewport={"width": 1400, "height": 900})
    page.goto(server.url)
    _wait(lambda: server.state()["source_done"], what="the end of the recording")
    shown = _wait(lambda: (s := server.state()) and s["source_done"] and s["objects"])
    page.wait_for_function(
        "() => document.getElementById('status').textContent.includes('stream ended')")
    status = page.locator("#status").text_content()
    assert "t = 3.9 s (" in status, status  # since the start, and the time of day
    assert re.search(r"\b3\.9/4\.0 s \(98 %\)", status), status
    assert "1700000" not in status
    bar = page.evaluate("() => window.vfScaleBar()")
    assert bar is not None and bar["metres"] in (0.5, 1, 2) and bar["px"] > 20
    page.close()
    assert server.stop() == 0
    final = json.loads((out / "objects.json").read_text())["objects"]
    assert sorted(o["id"] for o in shown) == sorted(o["id"] for o in final)
    assert "motion" in {o["type"] for o in final}
