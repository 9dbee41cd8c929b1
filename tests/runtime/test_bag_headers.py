"""The bags the project writes latch what a robot latches, for `rosbag play` / `ros2 bag play`.

ROS 1: every connection header has the publisher's ``callerid`` and a ``latching`` flag
(1 for /tf_static and /map), as ``rosbag record`` writes them; Debian's ``rosbag play``
re-publishes a latching connection latched. ROS 2: /tf_static and /map are recorded as
offered transient_local, which ``ros2 bag play`` offers again (the sensor-level
simulator's bag too: tests/sim/test_sensor_level.py).
"""

from __future__ import annotations

import pytest

pytest.importorskip("rosbags")

from tests.runtime.bagdata import write_recording  # noqa: E402

LATCHED = {"/tf_static", "/map"}


def _connections(path):
    from rosbags.highlevel import AnyReader

    with AnyReader([path]) as reader:
        return list(reader.connections)


def test_a_ros1_bag_names_each_publisher_and_latches_tf_static_and_the_map(tmp_path):
    path = tmp_path / "run.bag"
    write_recording(path, "ros1", duration_s=0.2)
    conns = _connections(path)
    assert {c.topic for c in conns} >= LATCHED
    for c in conns:
        assert c.ext.callerid and c.ext.callerid.startswith("/"), c
        assert c.ext.latching == int(c.topic in LATCHED), c
    raw = path.read_bytes()  # the header fields themselves, as rosbag reads them
    assert b"latching=1" in raw and b"callerid=/robot_state_publisher" in raw


@pytest.mark.parametrize("storage", ["sqlite3", "mcap"])
def test_a_ros2_bag_offers_tf_static_and_the_map_transient_local(tmp_path, storage):
    from rosbags.interfaces import QosDurability, QosReliability

    path = tmp_path / "run"
    write_recording(path, storage, duration_s=0.2)
    for c in _connections(path):
        profiles = c.ext.offered_qos_profiles
        if c.topic in LATCHED:
            (qos,) = profiles
            assert qos.durability == QosDurability.TRANSIENT_LOCAL
            assert qos.reliability == QosReliability.RELIABLE
            assert qos.depth == (1 if c.topic == "/map" else 100)
        else:
            assert profiles == []

