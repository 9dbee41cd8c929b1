"""The operator console in a real browser (Debian's chromium driven by playwright).

A real server runs a short simulated mission (thesis 6.1, ``ideal``) paced at
eight times real time; the page is used as an operator would: objects appear
while the run goes on, a victim is confirmed and the confirmation undone, a
"victim here" is placed on the map, decisions survive a reload and a SIGKILL
of the server followed by ``--resume``.
"""

from __future__ import annotations

import contextlib
import shutil
from pathlib import Path

import pytest

SCREENSHOT_COPY = Path("/work/wt/issue-13-screenshot.png")


def _li(page, object_id: str):
    return page.locator(f'li[data-object-id="{object_id}"]')


def _wait_type(page, object_id: str, type_name: str) -> None:
    page.wait_for_selector(
        f'li[data-object-id="{object_id}"][data-type="{type_name}"]', timeout=20_000
    )


def test_operator_session_survives_reload_and_sigkill(start_console, browser, tmp_path):
    run_dir = tmp_path / "run"
    server = start_console("ideal", "--rate", "8", "--out", str(run_dir), "--snapshot-every", "200")
    page = browser.new_page(viewport={"width": 1400, "height": 900})
    page.goto(server.url)

    # Objects appear while the run goes on.
    page.wait_for_selector('li[data-type="victim"]', timeout=30_000)
    assert server.state()["source_done"] is False, "the run should still be going on"
    assert page.locator("#status").inner_text().startswith("running")
    victim = page.locator('li[data-type="victim"]').first.get_attribute("data-object-id")

    # Confirm: the type turns verified_victim; the page says what happened.
    _li(page, victim).get_by_role("button", name="Confirm victim").click()
    _wait_type(page, victim, "verified_victim")
    assert "verified_victim/1 added" in page.locator("#result").inner_text()
    # Undo: back to what the detectors say.
    _li(page, victim).get_by_role("button", name="Undo").click()
    _wait_type(page, victim, "victim")
    page.wait_for_function("document.querySelector('#result').textContent.includes('removed')")
    # Confirm for good.
    _li(page, victim).get_by_role("button", name="Confirm victim").click()
    _wait_type(page, victim, "verified_victim")

    # "Victim here": a verified victim at a place no detector found.
    page.get_by_role("button", name="Victim here").click()
    x, y = page.evaluate("window.vfToClient(-0.5, -1.5)")
    page.locator("#map").click(position={"x": x, "y": y})
    page.wait_for_function(
        "document.querySelector('#result').textContent.includes('verified_victim/3 added')"
    )
    here = next(o for o in server.state()["objects"] if "verified_victim/3" in o["tracks"])
    assert here["type"] == "verified_victim"
    assert here["position"][0] == pytest.approx(-0.5, abs=0.05)
    assert here["position"][1] == pytest.approx(-1.5, abs=0.05)
    _wait_type(page, here["id"], "verified_victim")

    # Reload: the decisions are the server's, so they are kept.
    page.reload()
    _wait_type(page, victim, "verified_victim")
    _wait_type(page, here["id"], "verified_victim")

    shot = tmp_path / "console.png"
    page.wait_for_timeout(500)
    page.screenshot(path=str(shot), full_page=True)
    assert shot.stat().st_size > 10_000
    with contextlib.suppress(OSError):  # a copy to look at outside the test's folder
        shutil.copyfile(shot, SCREENSHOT_COPY)

    # A QR code is no victim claim: "False victim" on it is refused by name (the fusion
    # rules would not put the decision on it), the page says so and nothing changes.
    qr = next(o["id"] for o in server.state()["objects"] if o["type"] == "qr_code")
    assert _li(page, qr).get_by_role("button", name="False victim").is_disabled()
    assert "not a victim claim" in _li(page, qr).inner_text()
    status, body = server.request(
        "POST",
        "/api/verification",
        {"verification": {"action": "add", "type": "false_victim", "object": qr}},
    )
    assert status == 422 and "a qr_code object cannot hold a false_victim" in body["error"]
    assert not any(o["type"] == "false_victim" for o in server.state()["objects"])

    # SIGKILL right after a verification, then --resume: nothing is lost. The operator
    # changes their mind on the placed victim: false_victim replaces verified_victim/3.
    status, body = server.request(
        "POST",
        "/api/verification",
        {"verification": {"action": "add", "type": "false_victim", "object": here["id"]}},
    )
    assert status == 200, body
    rejected = body["objects"][0]["id"]  # the object that holds false_victim/1
    holder = next(o for o in server.state()["objects"] if "false_victim/1" in o["tracks"])
    assert holder["position"][:2] == pytest.approx(here["position"][:2], abs=1e-6)
    assert not any("verified_victim/3" in o["tracks"] for o in server.state()["objects"])
    assert body["id"] == "false_victim/1" and body["objects"][0]["type"] == "false_victim"
    server.kill()
    page.close()
    from victimfusion.runtime.journal import latest_snapshot

    assert latest_snapshot(run_dir) is not None  # the resume starts from a snapshot

    resumed = start_console("--resume", str(run_dir), "--rate", "8")
    page = browser.new_page(viewport={"width": 1400, "height": 900})
    page.goto(resumed.url)
    _wait_type(page, victim, "verified_victim")
    _wait_type(page, rejected, "false_victim")
    # The resumed run goes on where it stopped and ends with the decisions kept.
    state = resumed.state()
    types = {o["id"]: o["type"] for o in state["objects"]}
    assert types[victim] == "verified_victim" and types[rejected] == "false_victim"
    page.close()
    assert resumed.stop() == 0, "".join(resumed.stderr)[-3000:]
    assert (run_dir / "objects.json").is_file()


def test_evidence_crops_show_and_a_page_without_the_token_is_refused(browser, tmp_path):
    from tests.console.test_console_http import Served

    served = Served(tmp_path)
    try:
        served.wait_done()
        page = browser.new_page()
        response = page.goto(served.base + "/")
        assert response.status == 401 and "token needed" in page.content()
        page.goto(served.session.url)
        img = page.wait_for_selector('li img[alt="evidence face/1"]', timeout=20_000)
        page.wait_for_function("img => img.complete && img.naturalWidth > 0", arg=img)
        assert page.evaluate("img => img.naturalWidth", img) >= 40
        assert "?token=" not in page.url  # kept out of the address bar and history
        page.reload()  # the cookie is enough from now on
        page.wait_for_selector('li img[alt="evidence face/1"]', timeout=20_000)
        page.close()
    finally:
        served.close()
