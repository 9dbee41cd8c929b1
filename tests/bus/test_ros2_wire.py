"""ROS 2 on the same wire: a "ROS 2 robot" publishes as rmw_zenoh does, victimfusion takes it in.

The test process plays the synthetic ROS 2 bag as a robot running rmw_zenoh
would publish it (each topic on ``<domain>/<topic>/<dds type>/<hash>``, CDR,
the attachment, an MP token per publisher, AdvancedPublishers with a cache for
the latched topics); ``victimfusion live --ros2`` runs as its own process; its
MarkerArray and objects are read back from the wire and decoded by rosbags.
Not a live ROS 2 system (none runs here).
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

zenoh = pytest.importorskip("zenoh")
pytest.importorskip("xxhash")

from tests.helpers import free_port as _port  # noqa: E402
from tests.helpers import wait_until  # noqa: E402
from victimfusion.bus import rmw_zenoh as rz  # noqa: E402
from victimfusion.colors import marker_color  # noqa: E402
from victimfusion.config import load_config  # noqa: E402

SRC = Path(__file__).resolve().parents[2] / "src"
ENV = {**os.environ, "PYTHONPATH": str(SRC)}
DOMAIN = 7


def _session(listen: int, connect: int | None = None):
    cfg = zenoh.Config()
    cfg.insert_json5("mode", '"peer"')
    cfg.insert_json5("scouting/multicast/enabled", "false")
    cfg.insert_json5("listen/endpoints", json.dumps([f"tcp/127.0.0.1:{listen}"]))
    if connect is not None:
        cfg.insert_json5("connect/endpoints", json.dumps([f"tcp/127.0.0.1:{connect}"]))
    return zenoh.open(cfg)


_wait = wait_until


def _bag_messages(bag):
    from rosbags.highlevel import AnyReader

    with AnyReader([Path(bag)]) as reader:
        for conn, ns, raw in reader.messages():
            yield conn.topic, conn.msgtype, ns, bytes(raw)


def test_victimfusion_started_after_the_robots_static_tf_places_the_victim_and_latches_it(
        bag, tmp_path):
    """The robot publishes /tf_static and /map once, as at boot, before victimfusion starts:
    victimfusion gets them from the publishers' caches (its AdvancedSubscriber asks for the
    history), places the victim, and an echo started after that gets the latest objects."""
    from tests.runtime.bagdata import FACE_CENTRE

    mine, theirs = _port(), _port()
    config = tmp_path / "robot.yaml"
    config.write_text(
        "bus:\n  image_queue: 500\n  ros2:\n    enabled: true\n"
        f"    domain_id: {DOMAIN}\n    listen: [tcp/127.0.0.1:{theirs}]\n"
        f"    connect: [tcp/127.0.0.1:{mine}]\n")
    session = _session(mine)
    tokens: set[str] = set()  # alive now
    seen: set[str] = set()  # ever declared
    markers: list[tuple[object, rz.Attachment]] = []
    objects: list[dict] = []
    congestion: set = set()
    store = rz.typestore()

    def on_token(sample):
        key = str(sample.key_expr)
        if sample.kind == zenoh.SampleKind.PUT:
            tokens.add(key)
            seen.add(key)
        else:
            tokens.discard(key)

    def on_markers(sample):
        congestion.add(str(sample.congestion_control))
        att = rz.decode_attachment(sample.attachment.to_bytes())
        markers.append((store.deserialize_cdr(sample.payload.to_bytes(),
                                              "visualization_msgs/msg/MarkerArray"), att))

    def on_objects(sample):
        objects.append(json.loads(store.deserialize_cdr(sample.payload.to_bytes(),
                                                        "std_msgs/msg/String").data))

    subs = [
        session.liveliness().declare_subscriber(f"@ros2_lv/{DOMAIN}/**", on_token,
                                                history=True),
        session.declare_subscriber(rz.topic_key(DOMAIN, "/victimfusion/markers",
                                                "visualization_msgs/msg/MarkerArray"),
                                   on_markers),
        session.declare_subscriber(rz.topic_key(DOMAIN, "/victimfusion/objects",
                                                "std_msgs/msg/String"), on_objects),
    ]
    robot = rz.RosNode(session, DOMAIN, "camera_driver")
    latched = rz.Qos(durability="transient_local", depth=1)  # static_transform_publisher's
    pubs: dict[str, rz.RosPublisher] = {}
    for topic, msgtype, _ns, raw in _bag_messages(bag):  # at boot, before victimfusion
        if topic in ("/tf_static", "/map"):
            pubs[topic] = robot.publisher(topic, msgtype, latched)
            pubs[topic].publish_cdr(raw)
    assert set(pubs) == {"/tf_static", "/map"}
    t_start = time.time_ns()
    log = tmp_path / "live.log"
    proc = subprocess.Popen([sys.executable, "-m", "victimfusion", "live", "-c", str(config)],
                            env=ENV, cwd=tmp_path, stdout=log.open("w"),  # its runs/ there
                            stderr=subprocess.STDOUT)
    try:
        # discovery: victimfusion's node and its subscription to the colour images
        def subscribed():
            assert proc.poll() is None, log.read_text()
            for key in tokens:
                t = rz.parse_token(key)
                if t["kind"] == "MS" and t["topic"] == "/camera/color/image_raw":
                    return t
            return None

        sub = _wait(subscribed, 15, "victimfusion's MS token of /camera/color/image_raw")
        assert sub["type"] == "sensor_msgs::msg::dds_::Image_"
        assert sub["type_hash"] == rz.type_hash("sensor_msgs/msg/Image")
        assert any(rz.parse_token(k)["kind"] == "NN" and rz.parse_token(k)["node"] ==
                   "victimfusion" for k in tokens)
        t_first = None
        t0 = time.monotonic()
        for topic, msgtype, ns, raw in _bag_messages(bag):
            if topic in ("/tf_static", "/map"):
                continue  # published once, before victimfusion started
            t_first = ns if t_first is None else t_first
            delay = (ns - t_first) * 1e-9 / 2.0 - (time.monotonic() - t0)  # twice as fast
            if delay > 0:
                time.sleep(delay)
            if topic not in pubs:
                pubs[topic] = robot.publisher(topic, msgtype)
            pubs[topic].publish_cdr(raw)
        assert any(rz.parse_token(k)["kind"] == "MP" and rz.parse_token(k)["node"] ==
                   "camera_driver" for k in tokens)

        def victim_found():
            for doc in objects[::-1]:
                near = [o for o in doc["objects"] if o["type"] == "victim" and sum(
                    (a - b) ** 2 for a, b in zip(o["position"], FACE_CENTRE, strict=True))
                    < 0.04]
                if near:
                    return doc
            return None

        try:  # no frame is dropped (image_queue 500): a loaded machine catches up late
            _wait(victim_found, 60, "a victim in the objects")
        except AssertionError as exc:
            raise AssertionError(f"{exc}; live's log: {log.read_text()[-2000:]}") from None
        # `ros2 topic echo` started now, in its own session: the latest objects at once
        late = _session(_port(), mine)
        echo = rz.RosNode(late, DOMAIN, "echo")
        echoed: list[dict] = []
        try:
            echo.subscription("/victimfusion/objects", "std_msgs/msg/String",
                              lambda m, a, cdr: echoed.append(json.loads(m.data)),
                              rz.Qos(durability="transient_local", depth=1))
            _wait(lambda: echoed, 10, "the latched objects at the late echo")
            _wait(lambda: echoed[-1] == objects[-1], 10, "the latest objects")
        finally:
            echo.close()
            late.close()
        proc.send_signal(signal.SIGINT)
        assert proc.wait(timeout=20) == 0, log.read_text()
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        robot.close()
        for s in subs:
            s.undeclare()
        session.close()
    # the markers: thesis 5.5.4, read back from the wire and decoded by rosbags
    cfg = load_config()
    array, _ = next((m, a) for m, a in markers[::-1] if any(
        mk.ns.startswith("objects/") for mk in m.markers))
    assert array.markers[0].action == 3  # DELETEALL first
    spheres = array.markers[1:]
    assert all(m.type == 2 and m.header.frame_id == "map" for m in spheres)
    namespaces = {m.ns for m in spheres}
    assert namespaces <= ({f"tracks/{t}" for t in cfg.feature_types}
                          | {f"objects/{t}" for t in cfg.object_types})
    assert "objects/victim" in namespaces and "tracks/face" in namespaces
    last_doc = objects[-1]
    by_key = {(m.ns, m.id): m for m in spheres}
    for o in last_doc["objects"]:
        m = by_key[(f"objects/{o['type']}", int(o["id"].rpartition("/")[2]))]
        assert (m.pose.position.x, m.pose.position.y, m.pose.position.z) == pytest.approx(
            tuple(o["position"]))
        assert m.scale.x == pytest.approx(2 * o["radius"])
        want = marker_color(cfg.object_types[o["type"]].color, o["probability"])
        assert (m.color.r, m.color.g, m.color.b) == pytest.approx(want, abs=1e-6)  # eq. 5.1/5.2
    # rmw_zenoh's publisher: reliable keep_last is congestion control DROP (never stalls)
    assert congestion == {str(zenoh.CongestionControl.DROP)}
    # the attachment: sequence numbers count up, the gid is the one of the MP token
    atts = [a for _, a in markers]
    # the source timestamp is the system time at publish (not the bag's 2023 stamps)
    assert all(t_start <= a.stamp_ns <= time.time_ns() for a in atts)
    assert [a.sequence for a in atts] == list(range(atts[0].sequence,
                                                     atts[0].sequence + len(atts)))
    (mp,) = [k for k in seen if rz.parse_token(k)["kind"] == "MP"
             and rz.parse_token(k)["topic"] == "/victimfusion/markers"]
    assert rz.entity_gid(mp) == atts[0].gid
    assert not any(rz.parse_token(k)["node"] == "victimfusion" for k in tokens)  # gone at exit


def test_bytes_that_are_no_image_on_a_ros2_topic_are_counted_and_the_node_keeps_running():
    import threading

    from victimfusion.bus.ros2 import Ros2SensorNode, open_ros2
    from victimfusion.bus.transport import LocalBus

    mine, theirs = _port(), _port()
    cfg = load_config()
    rcfg = cfg.bus.ros2.model_copy(update={"domain_id": DOMAIN, "listen": [
        f"tcp/127.0.0.1:{theirs}"], "connect": [f"tcp/127.0.0.1:{mine}"]})
    session = _session(mine)
    ros = open_ros2(rcfg)
    stop = threading.Event()
    node = Ros2SensorNode(LocalBus(), cfg, ros)
    thread = threading.Thread(target=node.run, args=(stop,))
    thread.start()
    try:
        key = rz.topic_key(DOMAIN, "/camera/color/image_raw", "sensor_msgs/msg/Image")
        _wait(lambda: any("%camera%color%image_raw" in str(r.ok.key_expr) for r in
                          session.liveliness().get(f"@ros2_lv/{DOMAIN}/**", timeout=1.0)
                          if r.ok is not None), 10, "the subscription's token")
        for _ in range(3):
            session.put(key, b"\x00\x01 not an image")
        _wait(lambda: node.status.counts["errors"] >= 3, 10, "the errors counted")
        assert "not a sensor_msgs/msg/Image in CDR" in node.status.last_error
        assert thread.is_alive()
    finally:
        stop.set()
        thread.join(timeout=10)
        ros.close()
        session.close()


def _string(text: str):
    return rz.typestore().types["std_msgs/msg/String"](data=text)


def test_publishers_use_rmw_zenohs_congestion_control_and_the_system_time_at_publish():
    """DROP unless reliable + keep_all (BLOCK), as rmw_zenoh's publisher data; the attachment's
    source timestamp is the wall clock at publish."""
    mine, theirs = _port(), _port()
    robot, listener = _session(mine), _session(theirs, mine)
    node = rz.RosNode(robot, DOMAIN, "talker")
    cases = {"/keep_last": rz.Qos(), "/keep_all": rz.Qos(history="keep_all"),
             "/best_effort": rz.Qos("best_effort"),
             "/latched": rz.Qos(durability="transient_local", depth=1)}
    got: dict[str, list] = {t: [] for t in cases}
    subs = []
    try:
        for topic in cases:
            key = rz.topic_key(DOMAIN, topic, "std_msgs/msg/String")
            subs.append(listener.declare_subscriber(key, lambda s, t=topic: got[t].append(
                (str(s.congestion_control), rz.decode_attachment(s.attachment.to_bytes())))))
        pubs = {t: node.publisher(t, "std_msgs/msg/String", q) for t, q in cases.items()}
        before = time.time_ns()

        def all_arrived():
            for topic, pub in pubs.items():
                if not got[topic]:
                    pub.publish(_string(topic))  # until the subscription is routed
            return all(got.values())

        _wait(all_arrived, 10, "a sample on each topic")
        after = time.time_ns()
    finally:
        node.close()
        for s in subs:
            s.undeclare()
        listener.close()
        robot.close()
    block, drop = str(zenoh.CongestionControl.BLOCK), str(zenoh.CongestionControl.DROP)
    assert {t: v[0][0] for t, v in got.items()} == {
        "/keep_last": drop, "/keep_all": block, "/best_effort": drop, "/latched": drop}
    for samples in got.values():
        assert all(before <= att.stamp_ns <= after for _, att in samples)


def test_a_late_transient_local_subscription_gets_the_last_depth_samples_a_volatile_none():
    mine, theirs = _port(), _port()
    robot = _session(mine)
    talker = rz.RosNode(robot, DOMAIN, "talker")
    pub = talker.publisher("/state", "std_msgs/msg/String",
                           rz.Qos(durability="transient_local", depth=2))
    for text in ("one", "two", "three"):
        pub.publish(_string(text))
    late = _session(theirs, mine)  # joins after the three were published
    node = rz.RosNode(late, DOMAIN, "late")
    latched: list[str] = []
    volatile: list[str] = []
    try:
        node.subscription("/state", "std_msgs/msg/String",
                          lambda m, a, cdr: volatile.append(m.data), rz.Qos())
        node.subscription("/state", "std_msgs/msg/String",
                          lambda m, a, cdr: latched.append(m.data),
                          rz.Qos(durability="transient_local", depth=5))
        _wait(lambda: len(latched) >= 2, 10, "the publisher's cache")
        pub.publish(_string("four"))  # and then the live samples, once each
        _wait(lambda: "four" in latched and "four" in volatile, 10, "the next sample")
    finally:
        node.close()
        talker.close()
        late.close()
        robot.close()
    assert latched == ["two", "three", "four"]  # the cache holds the QoS depth (2)
    assert volatile == ["four"]


def test_a_latched_sample_of_a_publisher_that_joins_later_is_fetched_once():
    """victimfusion subscribed first; a robot's node starts later and publishes its static tf
    at once, before the subscription is routed to it: the late publisher is detected and
    its cache asked (rmw_zenoh's detect_late_publishers), the sample arrives once."""
    mine, theirs = _port(), _port()
    victimfusion = _session(mine)
    node = rz.RosNode(victimfusion, DOMAIN, "victimfusion")
    got: list[str] = []
    node.subscription("/tf_static_like", "std_msgs/msg/String",
                      lambda m, a, cdr: got.append(m.data),
                      rz.Qos(durability="transient_local", depth=100))
    robot = _session(theirs, mine)  # joins now and publishes right away
    talker = rz.RosNode(robot, DOMAIN, "robot_state_publisher")
    try:
        pub = talker.publisher("/tf_static_like", "std_msgs/msg/String",
                               rz.Qos(durability="transient_local", depth=1))
        pub.publish(_string("mounts"))
        _wait(lambda: got, 10, "the late publisher's sample")
        pub.publish(_string("mounts, again"))  # in sequence after it: any duplicate is before
        _wait(lambda: got[-1] == "mounts, again", 10, "the next sample")
    finally:
        talker.close()
        node.close()
        robot.close()
        victimfusion.close()
    assert got == ["mounts", "mounts, again"]
