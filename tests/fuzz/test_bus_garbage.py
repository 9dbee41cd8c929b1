"""Garbage on the bus to a live world node (issue 26.1).

Each malformed message is counted in the node's status (``dropped.malformed``),
reported with its key and dropped; the world node keeps running and a good
frame afterwards still gives its object. A sequence gap of 10^12 frames is
jumped, not walked.
"""

from __future__ import annotations

import json
import random
import threading
import time
from contextlib import contextmanager, suppress

import pytest

from tests.fuzz.conftest import cases
from tests.fuzz.garbage import ROBOT, bus_case, good_frame
from tests.helpers import wait_until
from victimfusion import load_config
from victimfusion.bus.nodes import WorldNode
from victimfusion.bus.transport import LocalBus

# the issue's own cases: each once killed the world node's loop
ISSUE_CASES = [
    (f"{ROBOT}/features/face", b"{}", b"{}"),
    (f"{ROBOT}/features/face", b"{}", b"[]"),
    (f"{ROBOT}/features/face", b"{}", b'{"run": "r", "fseq": "x", "index": 0}'),
    (f"{ROBOT}/features/face", b"{}", b'{"run": "r", "fseq": 0}'),
    (f"{ROBOT}/features/face", b"{}", b'{"run": "r", "fseq": 0, "index": 0, "meta": {"run": '
                                     b'"r", "fseq": 0, "stamp": 0.0, "map_seq": 0}}'),
    (f"{ROBOT}/sensors/kinect/camera_info", b"", b'{"run": "r", "fseq": 0, "stamp": 0.0}'),
    (f"{ROBOT}/sensors/end", b'{"run": "r"}', None),
    (f"{ROBOT}/sensors/end", b'{"run": "r", "frames": null}', None),
    (f"{ROBOT}/detections/kinect", b'{"run": "r", "fseq": 0, "node": "d"}', None),
    (f"{ROBOT}/features/face", b"{}", None),
]


@contextmanager
def live_world(bus, **bus_settings):
    cfg = load_config()
    if bus_settings:
        cfg = cfg.model_copy(update={"bus": cfg.bus.model_copy(update=bus_settings)})
    reports: list[str] = []
    world = WorldNode(bus, cfg, report=reports.append)
    thread = threading.Thread(target=world.run, name="world-under-fuzz", daemon=True)
    thread.start()
    try:
        yield world, thread, reports
    finally:
        world.stop.set()
        thread.join(timeout=30)


def _objects(bus) -> list[dict]:
    answers = bus.request("world/objects", timeout_s=10.0)
    return json.loads(answers[0])["objects"] if answers else []


def _responsive(bus, within_s: float = 10.0) -> bool:
    t0 = time.monotonic()
    answers = bus.request("world/objects", timeout_s=within_s)
    return bool(answers) and time.monotonic() - t0 < within_s


def _send_good(bus, run: str, first: int, n: int, stamp0: float = 0.0) -> None:
    for fseq in range(first, first + n):
        for key, payload, att in good_frame(run, fseq, stamp0 + fseq - first, (2.0, 0.0, 0.5)):
            bus.publish(key, payload, att)


def test_garbage_to_a_live_world_node_is_counted_dropped_and_a_good_frame_still_counts(tally):
    """In one process (LocalBus: a publish runs the handler at once), so each case is
    checked on its own: the malformed counter must move by exactly one."""
    bus = LocalBus()
    rng = random.Random(26)
    messages = [(*c, "issue case") for c in ISSUE_CASES]
    messages += [bus_case(rng) for _ in range(cases(400))]
    with live_world(bus) as (world, thread, reports):
        for key, payload, att, what in messages:
            before = world.status.dropped["malformed"]
            try:
                bus.publish(key, payload, att)
            except Exception as exc:  # a handler that raised: a crash of the receive path
                tally.add("crashes", f"{key} {what}: {exc!r}")
                continue
            if world.status.dropped["malformed"] == before + 1:
                tally.add("rejected")
            else:
                tally.add("silent_acceptances", f"{key} {what}: {payload[:60]!r} {att!r:.80}")
        if not thread.is_alive():
            tally.add("crashes", "the world node's loop ended")
        if not _responsive(bus):
            tally.add("hangs", "world/objects not answered within 10 s after the garbage")
        _send_good(bus, "good", 0, 3)
        try:
            objects = wait_until(lambda: _objects(bus), timeout=30, what="the good object")
            assert objects[0]["type"] == "face"
        except AssertionError:
            tally.add("losses", "a good frame after the garbage gave no object")
        assert world.status.line()["last_error"]  # what was dropped last, with its key
        assert any(f"{ROBOT}/" in line for line in reports)
        assert len(reports) <= 20 + len(messages) // 1000 + 1  # the log is not flooded
    tally.check()


def test_a_verification_that_is_not_one_is_answered_with_an_error(tally):
    bus = LocalBus()
    rng = random.Random(7)
    bodies = [b"", b"[]", b"{}", b"null", b"[" * 100_000, b"\xff", b'{"stamp": "x"}',
              b'{"verification": {"action": "add"}}', b'{"stamp": 1, "verification": []}']
    bodies += [json.dumps({"stamp": rng.choice([None, "x", [], -1, 1e308, True]),
                           "verification": {"action": rng.choice(["add", "delete", "x", 1]),
                                            rng.choice(["type", "id", "object"]):
                                            rng.choice([None, 1, [], "", "object/999"])}}
                          ).encode() for _ in range(cases(20))]
    with live_world(bus) as (world, thread, _):
        with_token = []  # past the decision token, into the world model's own checks
        for body in bodies:
            try:
                parsed = json.loads(body)
            except (ValueError, RecursionError):
                continue
            if isinstance(parsed, dict):
                with_token.append(json.dumps({**parsed, "token": world.token}).encode())
        assert with_token
        for body in bodies + with_token:
            answers = bus.request("world/verification", body, timeout_s=10.0)
            if not answers:
                tally.add("hangs", f"no answer to {body[:60]!r}")
            elif json.loads(answers[0]).get("ok") is False:
                tally.add("rejected")
            else:
                tally.add("silent_acceptances", f"{body[:80]!r} -> {answers[0][:80]!r}")
        if not thread.is_alive():
            tally.add("crashes", "the world node's loop ended")
    tally.check()


def test_a_sequence_gap_of_a_trillion_frames_is_jumped_not_walked():
    bus = LocalBus()
    with live_world(bus, stale_after_s=0.5) as (world, thread, _):
        _send_good(bus, "gap", 0, 3)
        wait_until(lambda: world.status.counts["frames_out"] == 3, timeout=30,
                   what="the first three frames")
        far = 10**12
        _send_good(bus, "gap", far, 3, stamp0=3.0)
        # it is released once the gap is stale (stale_after_s), in one step
        wait_until(lambda: world.status.counts["frames_out"] == 6, timeout=30,
                   what="the frames after the gap")
        assert world.status.counts["frames_missing"] == far - 3
        assert _responsive(bus, 5.0) and thread.is_alive()


def test_garbage_on_loopback_zenoh_to_a_live_world_node(tally):
    """The same over real Zenoh (loopback): another session sends the garbage."""
    zenoh = pytest.importorskip("zenoh")  # noqa: F841
    from tests.bus.test_processes import _ep, _ports
    from victimfusion.bus.transport import ZenohBus
    from victimfusion.config import BusConfig

    port, other = _ports(2)
    world_bus = ZenohBus(BusConfig(listen=[_ep(port)]))
    peer = ZenohBus(BusConfig(listen=[_ep(other)], connect=[_ep(port)]))
    try:
        rng = random.Random(11)
        messages = list(ISSUE_CASES) + [bus_case(rng)[:3] for _ in range(cases(200))]
        with live_world(world_bus) as (world, thread, _):
            wait_until(lambda: peer.request("world/objects", timeout_s=2.0), timeout=60,
                       what="the world node heard over Zenoh")
            for key, payload, att in messages:
                peer.publish(key, payload, att)
            with suppress(AssertionError):  # counted below
                wait_until(lambda: world.status.dropped["malformed"] >= len(messages),
                           timeout=60, what="every malformed message counted")
            counted = world.status.dropped["malformed"]
            for _ in range(counted):
                tally.add("rejected")
            for _ in range(len(messages) - counted):
                tally.add("silent_acceptances", "a malformed message over Zenoh not counted")
            if not thread.is_alive():
                tally.add("crashes", "the world node's loop ended")
            _send_good(peer, "good", 0, 3)
            try:
                objects = wait_until(lambda: _objects(peer), timeout=60, what="the object")
                assert objects[0]["type"] == "face"
            except AssertionError:
                tally.add("losses", "a good frame after the garbage gave no object")
    finally:
        peer.close()
        world_bus.close()
    tally.check()


def test_a_detector_node_counts_and_drops_frame_descriptions_it_cannot_use(tally):
    """What a detector node needs to decode a frame (kinds, pose, camera) is checked too,
    so a bad description never reaches its detector thread."""
    from victimfusion.bus.nodes import DetectorNode

    bus = LocalBus()
    node = DetectorNode(bus, load_config())
    good = {"run": "r", "fseq": 0, "stamp": 1.0, "sensor": "rgbd", "map_seq": 0,
            "kinds": ["color"], "pose": [0, 0, 0, 0, 0, 0, 1],
            "camera": {"fx": 100.0, "fy": 100.0, "cx": 32.0, "cy": 24.0, "width": 64,
                       "height": 48, "name": "rgbd"}}
    rng = random.Random(5)
    bad_values = {"kinds": [[], ["x"], "color", ["color", "color"], None],
                  "pose": [[0] * 6, [0, 0, 0, 0, 0, 0, float("nan")], "x", None, [True] * 7],
                  "camera": [None, [], {"fx": 1.0}, {**good["camera"], "fx": 0.0},
                             {**good["camera"], "width": 0}, {**good["camera"], "height": -1},
                             {**good["camera"], "cx": "x"}, {**good["camera"], "width": 10**9}],
                  "fseq": ["x", -1, None, 1.5], "run": [None, [], ""],
                  "stamp": [float("inf"), "x", None]}
    for fseq in range(cases(200)):
        field = rng.choice(list(bad_values))
        meta = {**good, "fseq": fseq, field: rng.choice(bad_values[field])}
        before = node.status.dropped["malformed"]
        bus.publish("robot/sensors/rgbd/camera_info", b"", json.dumps(meta).encode())
        if node.status.dropped["malformed"] == before + 1 and not node.queue:
            tally.add("rejected")
        else:
            tally.add("silent_acceptances", f"{field} = {meta[field]!r:.60}")
    tally.check()
