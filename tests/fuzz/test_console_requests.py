"""The console's HTTP API as an adversary would use it (issue 26.3): a real server.

A change needs the token from a header or the cookie, the exact media type
``application/json``, a body with the known keys only, and the console's own
page as its origin; the server stamps decisions with the stream's time. Every
malformed request is a 4xx, never a 500, and the server keeps answering.
"""

from __future__ import annotations

import http.client
import http.server
import json
import random
import threading

import pytest

from tests.console.conftest import CHROMIUM, CHROMIUM_ARGS
from tests.fuzz.conftest import cases

pytest.importorskip("fastapi")
pytest.importorskip("uvicorn")

from tests.console.test_console_http import Served  # noqa: E402

VALID = {"verification": {"action": "add", "type": "verified_victim", "object": "object/1"}}


@pytest.fixture
def served(tmp_path):
    s = Served(tmp_path)
    s.wait_done()
    yield s
    s.close()


def _conn(served) -> http.client.HTTPConnection:
    host, port = served.base.removeprefix("http://").rsplit(":", 1)
    return http.client.HTTPConnection(host, int(port), timeout=30)


def _send(served, method: str, path: str, body: bytes | None = None,
          headers: dict | None = None, conn: http.client.HTTPConnection | None = None
          ) -> tuple[int, bytes]:
    c = conn or _conn(served)
    try:
        c.request(method, path, body=body, headers=headers or {})
        r = c.getresponse()
        return r.status, r.read()
    finally:
        if conn is None:
            c.close()


def _auth(served, **more: str) -> dict[str, str]:
    return {"X-Token": served.token, "Content-Type": "application/json", **more}


def _verifications(served) -> list[str]:
    with served.session.state.lock:
        return [t for o in served.session.state.object_dicts() for t in o["verifications"]]


def _stamp(served) -> float:
    return float(served.session.state.stamp or 0.0)


def test_the_json_check_is_the_exact_media_type(served):
    body = json.dumps(VALID).encode()
    for ct in ("text/plain; charset=application/json", "text/plain", "application/json5",
               "application/jsonx", "multipart/form-data; boundary=application/json",
               "application/json; charset=latin-1", ""):
        status, _ = _send(served, "POST", "/api/verification", body,
                          {"X-Token": served.token, "Content-Type": ct})
        assert status == 415, ct
    assert _verifications(served) == []
    status, _ = _send(served, "POST", "/api/verification", body,
                      _auth(served, **{"Content-Type": "application/json; charset=utf-8"}))
    assert status == 200


def test_a_cross_origin_post_with_the_cookie_is_refused(served):
    """What a page on another port of 127.0.0.1 sends (a browser's own headers)."""
    port = served.base.rsplit(":", 1)[1]
    cookie = {"Cookie": f"vf_token={served.token}"}
    other = f"http://127.0.0.1:{int(port) + 1}"
    for headers in ({"Origin": other, "Sec-Fetch-Site": "same-site", "Sec-Fetch-Mode": "no-cors"},
                    {"Origin": other}, {"Sec-Fetch-Site": "cross-site"}, {"Origin": "null"}):
        status, body = _send(served, "POST", "/api/verification", json.dumps(VALID).encode(),
                             {**cookie, **headers, "Content-Type": "application/json"})
        assert status == 403 and b"another web page" in body, headers
        status, _ = _send(served, "GET", "/api/state", None, {**cookie, **headers})
        assert status == 403, headers
    assert _verifications(served) == []
    own = {"Origin": served.base, "Sec-Fetch-Site": "same-origin"}
    status, _ = _send(served, "POST", "/api/verification", json.dumps(VALID).encode(),
                      {**cookie, **own, "Content-Type": "application/json"})
    assert status == 200 and _verifications(served)


def test_a_change_with_the_token_in_the_query_string_is_401(served):
    status, _ = _send(served, "POST", f"/api/verification?token={served.token}",
                      json.dumps(VALID).encode(), {"Content-Type": "application/json"})
    assert status == 401 and _verifications(served) == []
    status, _ = _send(served, "POST", f"/api/export?token={served.token}", b"{}",
                      {"Content-Type": "application/json"})
    assert status == 401
    assert _send(served, "GET", f"/api/state?token={served.token}")[0] == 200  # a read may


def test_unknown_keys_and_an_object_with_a_position_elsewhere_are_422(served):
    action = VALID["verification"]
    for body in ({**VALID, "stmap": 1.0}, {**VALID, "features": []},
                 {**VALID, "stamp": 1.0}, {"verification": {**action, "stamp": 1.0}},
                 {"action": "add", "type": "verified_victim", "object": "object/1", "x": 1},
                 {"verification": {**action, "position": [12.0, 0.0, 0.3]}}):
        status, reply = _send(served, "POST", "/api/verification", json.dumps(body).encode(),
                              _auth(served))
        assert status == 422, (body, reply)
    many = {f"k{i}": 0 for i in range(400_000)}
    status, _ = _send(served, "POST", "/api/verification",
                      json.dumps({**VALID, **many}).encode(), _auth(served))
    assert status == 413
    assert _verifications(served) == []
    with served.session.state.lock:
        face = next(o for o in served.session.state.object_dicts() if o["id"] == "object/1")
    near = {"verification": {**action, "position": face["position"]}}
    status, reply = _send(served, "POST", "/api/verification", json.dumps(near).encode(),
                          _auth(served))
    assert status == 200, reply


def test_the_server_stamps_decisions_with_the_streams_time(served):
    before = _stamp(served)
    ahead = {"stamp": before + 3000.0, **VALID}
    status, _ = _send(served, "POST", "/api/verification", json.dumps(ahead).encode(),
                      _auth(served))
    assert status == 422
    status, reply = _send(served, "POST", "/api/verification", json.dumps(VALID).encode(),
                          _auth(served))
    assert status == 200 and json.loads(reply)["stamp"] == pytest.approx(before)
    assert served.world.stamp == pytest.approx(before)  # the world's clock did not move


def test_malformed_requests_are_4xx_never_500(served):
    conn = _conn(served)
    try:
        for method, path, body, headers in [
            ("GET", "/static/%00.js", None, {}),
            ("GET", "/static/" + "a" * 300 + ".js", None, {}),
            ("GET", "/static/" + "a" * 5000 + ".js", None, {}),
            ("GET", "/api/crop/" + "x" * 5000, None, {"X-Token": served.token}),
            ("GET", "/api/export/%00", None, {"X-Token": served.token}),
            ("GET", "/static/..%2fserver.py", None, {}),
            ("POST", "/api/verification", b"[" * 100_000 + b"]" * 100_000, _auth(served)),
            ("POST", "/api/verification", b"[" * 30_000 + b"]" * 30_000, _auth(served)),
            ("POST", "/api/verification", b"\xff\xfe", _auth(served)),
            ("POST", "/api/verification", b'{"verification": NaN}', _auth(served)),
            ("POST", "/api/verification", b"{}", _auth(served, **{"Content-Length": "x"})),
        ]:
            status, _ = _send(served, method, path, body, headers, conn=None)
            assert 400 <= status < 500, (method, path[:40], status)
    finally:
        conn.close()
    assert _send(served, "GET", "/api/state", None, {"X-Token": served.token})[0] == 200


def _random_request(rng: random.Random, served) -> tuple[str, str, bytes | None, dict]:
    """A request that is wrong in at least one way (so a 2xx to a change is an acceptance)."""
    port = served.base.rsplit(":", 1)[1]
    junk = "".join(rng.choice("abc%/._-~\\'\"<>0") for _ in range(rng.randrange(1, 60)))
    if rng.random() < 0.3:
        path = rng.choice(["/static/", "/api/crop/", "/api/export/", "/api/", "/"]) + junk
        path = path if path not in ("/", "/api/") else path + "x"
        return "GET", path, None, rng.choice([{}, {"X-Token": served.token}])
    action = dict(VALID["verification"])
    body: object = {"verification": action}
    faults = rng.sample(["token", "query", "origin", "media", "key", "stamp", "type",
                         "shape", "bytes", "far"], k=rng.randint(1, 3))
    headers = _auth(served)
    path = "/api/verification"
    if "token" in faults:
        headers["X-Token"] = rng.choice(["", "x", served.token[:-1], served.token + "x"])
    if "query" in faults:
        del headers["X-Token"]
        path += f"?token={served.token}"
    if "origin" in faults:
        headers["Origin"] = rng.choice([f"http://127.0.0.1:{int(port) + 1}", "null",
                                        "http://evil.example"])
        headers["Sec-Fetch-Site"] = rng.choice(["same-site", "cross-site"])
    if "media" in faults:
        headers["Content-Type"] = rng.choice(["text/plain; charset=application/json",
                                              "text/plain", "application/x-www-form-urlencoded",
                                              "application/json; charset=utf-16"])
    if "key" in faults:
        body = {**body, rng.choice(["stmap", "features", "x", ""]): rng.choice([0, [], {}])}
    if "stamp" in faults:
        body = {**body, "stamp": rng.choice([1e12, -5.0, 3000.0, "x"])}
    if "type" in faults:
        action[rng.choice(["action", "type", "object"])] = rng.choice(
            [None, 1, [], {}, "x" * 300, -1.0, True])
    if "far" in faults:
        action["position"] = [rng.uniform(20, 1e6), 0.0, 0.0]
    raw = json.dumps(body).encode()
    if "shape" in faults:
        raw = rng.choice([b"[]", b"null", b'"x"', b"1", b"[" * 5000, b"{", json.dumps(
            [body]).encode()])
    if "bytes" in faults:
        raw = bytes(rng.randrange(256) for _ in range(rng.randrange(1, 200)))
    return "POST", path, raw, headers


def test_fuzzed_requests_are_4xx_and_change_nothing(served, tally):
    rng = random.Random(263)
    conn = _conn(served)
    try:
        for _ in range(cases(150)):
            method, path, body, headers = _random_request(rng, served)
            case = f"{method} {path[:60]} {headers} {body[:80] if body else body!r}"
            try:
                conn.request(method, path, body=body, headers=headers)
                r = conn.getresponse()
                r.read()
            except TimeoutError:
                tally.add("hangs", case)
                conn.close()
                conn = _conn(served)
                continue
            except (http.client.HTTPException, OSError):
                conn.close()  # the server closed a bad request's connection: fine
                conn = _conn(served)
                tally.add("rejected")
                continue
            if r.getheader("connection", "").lower() == "close":
                conn.close()
                conn = _conn(served)
            if r.status >= 500:
                tally.add("crashes", f"{r.status} {case}")
            elif 200 <= r.status < 300:
                tally.add("silent_acceptances", f"{r.status} {case}")
            else:
                tally.add("rejected")
    finally:
        conn.close()
    if _verifications(served):
        tally.add("silent_acceptances", f"decisions made: {_verifications(served)}")
    if _send(served, "GET", "/api/state", None, {"X-Token": served.token})[0] != 200:
        tally.add("hangs", "the console stopped answering")
    tally.check()


# ----------------------------------------------------------------------------- a real browser

ATTACK = """<!DOCTYPE html><title>attack</title><script>
fetch("%(target)s/api/verification", {method: "POST", mode: "no-cors", credentials: "include",
  headers: {"Content-Type": "text/plain; charset=application/json"},
  body: JSON.stringify(%(body)s)}).then(() => { document.title = "sent"; },
  () => { document.title = "failed"; });
</script>"""


@pytest.fixture
def attacker_page(served):
    """A page on another port of 127.0.0.1 that posts to the console (no-cors)."""
    page = (ATTACK % {"target": served.base, "body": json.dumps(VALID)}).encode()

    class Handler(http.server.BaseHTTPRequestHandler):
        def do_GET(self) -> None:  # noqa: N802 - the http.server name
            self.send_response(200)
            self.send_header("Content-Type", "text/html")
            self.send_header("Content-Length", str(len(page)))
            self.end_headers()
            self.wfile.write(page)

        def log_message(self, *args: object) -> None:
            pass

    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), Handler)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    yield f"http://127.0.0.1:{server.server_address[1]}/"
    server.shutdown()
    server.server_close()


def test_a_no_cors_post_from_another_port_in_chromium_is_refused(served, attacker_page):
    if CHROMIUM is None:
        pytest.skip("no /usr/bin/chromium (apt-get install chromium; .ci/run installs it)")
    sync_api = pytest.importorskip("playwright.sync_api")
    with sync_api.sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS)
        try:
            page = browser.new_page()
            page.goto(served.session.url)  # the operator's page: sets the token's cookie
            assert any(c["name"] == "vf_token" for c in page.context.cookies())
            with page.expect_response(lambda r: "/api/verification" in r.url,
                                      timeout=30_000) as answer:
                page.goto(attacker_page)
            response = answer.value
            assert response.status == 403
            page.wait_for_function("document.title === 'sent'", timeout=30_000)
        finally:
            browser.close()
    # what the server saw: Chromium's own Sec-Fetch-Site for another port, with the cookie
    refusal = served.session.app.state.refusals[-1]
    assert refusal["path"] == "/api/verification" and refusal["token_sent"] is True
    assert "'same-site'" in refusal["reason"]
    assert _verifications(served) == []
