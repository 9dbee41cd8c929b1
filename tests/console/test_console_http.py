"""The console's server in this process (real uvicorn on a free loopback port), plain HTTP."""

from __future__ import annotations

import csv
import http.client
import json
import threading
import urllib.error
import urllib.request

import cv2
import numpy as np
import pytest
from typer.testing import CliRunner

from tests.helpers import batch
from victimfusion.cli import app
from victimfusion.config import load_config
from victimfusion.console import ConsoleOptions, ConsoleSession
from victimfusion.console.state import object_priority
from victimfusion.report import marker_color
from victimfusion.runtime import Input, run
from victimfusion.runtime.events import Annotated
from victimfusion.runtime.journal import verification_records
from victimfusion.world import WorldModel

pytest.importorskip("fastapi")
pytest.importorskip("uvicorn")


def _inputs() -> list[Input]:
    """A face and a heat source seen for 10 s; the first face frame is annotated."""
    image = np.zeros((120, 160, 3), np.uint8)
    cv2.circle(image, (80, 60), 20, (0, 200, 255), -1)
    out = []
    for i in range(40):
        t = i * 0.25
        face = batch(t, "face", [((2.0, 0.0, 0.3), 0.1)])
        events = ()
        if i == 3:
            events = (Annotated(t, {"test_face": image}, {
                "test_face": [{"u": 80, "v": 60, "width_px": 40, "height_px": 40}]}),)
        out.append(Input(f"s:{2 * i + 1}", message=face, events=events))
        out.append(Input(f"s:{2 * i + 2}", message=batch(t, "heat", [((1.0, 2.0, 0.3), 0.1)])))
    return out


class Served:
    def __init__(self, tmp_path, public_read: bool = False) -> None:
        self.run_dir = tmp_path / "run"
        config = load_config()
        self.world = WorldModel(config)
        self.session = ConsoleSession(
            self.run_dir,
            config,
            ConsoleOptions(port=0, rate=None, public_read=public_read),
            meta={"source": {"kind": "test"}, "config": config.model_dump(mode="json")},
        )
        self.session.__enter__()
        self.base = self.session.url.split("/?")[0]
        self.token = self.session.token
        self.thread = threading.Thread(
            target=lambda: run(self.session.source(_inputs()), self.world, self.session.sinks())
        )
        self.thread.start()
        self.session.state.lock.acquire()
        self.session.state.lock.release()

    def wait_done(self) -> None:
        import time

        deadline = time.monotonic() + 20
        while not (self.session.merged and self.session.merged.source_done):
            assert time.monotonic() < deadline
            time.sleep(0.02)

    def request(self, method, path, body=None, headers=None, raw=False):
        data = body if body is None or isinstance(body, bytes) else json.dumps(body).encode()
        h = {"Content-Type": "application/json", **(headers or {})}
        req = urllib.request.Request(self.base + path, data=data, method=method, headers=h)
        try:
            with urllib.request.urlopen(req, timeout=20) as r:
                content = r.read()
                return r.status, (content if raw else json.loads(content)), r.headers
        except urllib.error.HTTPError as exc:
            content = exc.read()
            return exc.code, (content if raw else json.loads(content)), exc.headers

    def close(self) -> None:
        self.session.close()
        self.thread.join(20)
        self.session.__exit__(None, None, None)


@pytest.fixture
def served(tmp_path):
    s = Served(tmp_path)
    s.wait_done()
    yield s
    s.close()


def test_a_change_without_the_token_gets_401_and_changes_nothing(served):
    before = served.request("GET", "/api/state", headers={"X-Token": served.token})[1]
    change = {"verification": {"action": "add", "type": "verified_victim", "object": "object/1"}}
    for headers in ({}, {"X-Token": "wrong"}, {"Authorization": "Bearer nope"}):
        status, body, _ = served.request("POST", "/api/verification", change, headers)
        assert status == 401 and "token" in body["error"]
    assert served.request("POST", "/api/export", {}, {})[0] == 401
    assert served.request("GET", "/api/state")[0] == 401  # reads need it too
    assert served.request("GET", "/", raw=True)[0] == 401
    after = served.request("GET", "/api/state", headers={"X-Token": served.token})[1]
    assert after["objects"] == before["objects"] and after["log"] == []
    assert not any(t.feature_type.startswith("verified") for t in served.world.tracks())
    assert verification_records(served.run_dir) == []
    # with the token the same change is taken and answered with the new id
    status, body, _ = served.request(
        "POST", "/api/verification", change, {"Authorization": f"Bearer {served.token}"}
    )
    assert status == 200 and body["id"] == "verified_victim/1"
    assert body["objects"][0]["type"] == "verified_victim"


def test_the_page_url_sets_a_strict_http_only_cookie_that_authorises(served):
    conn = http.client.HTTPConnection(served.base.removeprefix("http://"), timeout=10)
    conn.request("GET", f"/?token={served.token}")
    r = conn.getresponse()
    assert r.status == 200 and b"victimfusion" in r.read()
    cookie = r.getheader("set-cookie")
    assert "HttpOnly" in cookie and "SameSite=strict" in cookie.replace("Strict", "strict")
    jar = cookie.split(";")[0]
    status, body, _ = served.request(
        "POST",
        "/api/verification",
        {"verification": {"action": "add", "type": "false_victim", "object": "object/2"}},
        {"Cookie": jar},
    )
    assert status == 200 and body["id"] == "false_victim/1"


def test_a_rejected_verification_answers_with_the_named_error(served):
    h = {"X-Token": served.token}
    status, body, _ = served.request(
        "POST",
        "/api/verification",
        {"verification": {"action": "add", "type": "verified_victim", "object": "object/99"}},
        h,
    )
    assert status == 422 and body["error"].startswith("MessageError: verification.object")
    status, body, _ = served.request(
        "POST", "/api/verification", {"verification": {"action": "delete", "id": "face/1"}}, h
    )
    assert status == 422 and "not the id of a verification track" in body["error"]
    status, _, _ = served.request(
        "POST",
        "/api/verification",
        b"x=1",
        {**h, "Content-Type": "application/x-www-form-urlencoded"},
    )
    assert status == 415
    state = served.request("GET", "/api/state", headers=h)[1]
    assert [e["ok"] for e in state["log"]] == [False, False]


def test_victim_here_takes_the_sensors_height_and_the_default_radius(served):
    h = {"X-Token": served.token}
    status, body, _ = served.request(
        "POST",
        "/api/verification",
        {"verification": {"action": "add", "type": "verified_victim", "position": [5.0, 5.0]}},
        h,
    )
    assert status == 200
    track = next(t for t in served.world.tracks() if t.id == body["id"])
    assert track.position == pytest.approx((5.0, 5.0, 0.3)) and track.radius == 0.3


def test_state_has_colours_sightings_crops_and_the_urgent_first_order(served):
    h = {"X-Token": served.token}
    state = served.request("GET", "/api/state", headers=h)[1]
    config = load_config()
    objects = state["objects"]
    assert [object_priority(o) for o in objects] == sorted(object_priority(o) for o in objects)
    for o in objects:
        base = config.object_types[o["type"]].color
        rgb = marker_color(base, o["probability"])  # eq. 5.1/5.2
        assert o["color"] == "#" + "".join(f"{round(c * 255):02x}" for c in rgb)
        assert o["first_seen"] == 0.0 and o["last_seen"] == 9.75
    face = next(o for o in objects if "face/1" in o["tracks"])
    assert face["crops"] == ["face/1"]
    status, jpeg, headers = served.request("GET", "/api/crop/face/1", headers=h, raw=True)
    assert status == 200 and headers["content-type"] == "image/jpeg"
    crop = cv2.imdecode(np.frombuffer(jpeg, np.uint8), cv2.IMREAD_COLOR)
    centre = crop[crop.shape[0] // 2, crop.shape[1] // 2]
    assert crop.shape[0] == crop.shape[1] >= 40 and centre[2] > 200  # the drawn feature
    assert served.request("GET", "/api/crop/heat/1", headers=h)[0] == 404
    assert len(state["coverage"]) > 50 and state["paths"]["kinect"] == [[0.0, 0.0]]
    assert state["status"]["progress"] is not None and state["status"]["accepted"] == 80
    detectors = state["status"]["detectors"]
    assert set(detectors) == {"test_face", "test_heat"}
    assert detectors["test_face"] == {
        "batches": 40,
        "skipped": 0,
        "last_stamp": 9.75,
        "rate_hz": pytest.approx(4.0),
    }


def test_public_read_lets_anyone_read_but_not_change(tmp_path):
    s = Served(tmp_path, public_read=True)
    try:
        s.wait_done()
        assert s.request("GET", "/api/state")[0] == 200
        status, _, _ = s.request(
            "POST",
            "/api/verification",
            {"verification": {"action": "add", "type": "verified_victim", "object": "object/1"}},
        )
        assert status == 401
    finally:
        s.close()


def test_export_button_and_cli_write_the_victims_list(served, tmp_path):
    h = {"X-Token": served.token}
    served.request(
        "POST",
        "/api/verification",
        {"verification": {"action": "add", "type": "verified_victim", "position": [5.0, 5.0]}},
        h,
    )
    status, body, _ = served.request("POST", "/api/export", {}, h)
    assert status == 200 and set(body["files"]) == {"victims.csv", "victims.json", "victims.png"}
    status, text, _ = served.request("GET", "/api/export/victims.csv", headers=h, raw=True)
    rows = list(csv.DictReader(text.decode().splitlines()))
    assert [r["type"] for r in rows] == ["verified_victim"]
    assert rows[0]["verified_by"] == "operator (console)" and rows[0]["verified_at"]
    assert (float(rows[0]["x"]), float(rows[0]["y"])) == (5.0, 5.0)

    served.close()
    out = tmp_path / "exported"
    result = CliRunner().invoke(app, ["export", str(served.run_dir), "--out", str(out)])
    assert result.exit_code == 0, result.output
    document = json.loads((out / "victims.json").read_text())
    assert document["type"] == "FeatureCollection"
    (feature,) = document["features"]
    assert feature["geometry"]["coordinates"][:2] == [5.0, 5.0]
    assert feature["properties"]["verified_by"] == "operator (console)"
    png = cv2.imread(str(out / "victims.png"))
    assert png is not None and png.shape[0] > 200
    assert (out / "victims.csv").read_text().startswith("id,type,x,y,z,probability,verified_by")


def test_export_of_a_folder_without_a_journal_is_a_named_error(tmp_path):
    result = CliRunner().invoke(app, ["export", str(tmp_path)])
    assert result.exit_code == 2
    assert "neither journal.sqlite nor objects.json" in result.output


def test_a_loopback_console_answers_only_to_its_own_host_names(tmp_path):
    s = Served(tmp_path, public_read=True)
    try:
        s.wait_done()
        assert s.request("GET", "/api/state", headers={"Host": "localhost"})[0] == 200
        conn = http.client.HTTPConnection(s.base.removeprefix("http://"), timeout=10)
        conn.request("GET", "/api/state", headers={"Host": "rebound.example:8080"})
        assert conn.getresponse().status == 400  # DNS rebinding
    finally:
        s.close()
