"""The graph wired in one process (LocalBus): same objects as the replay; codec round trips."""

from __future__ import annotations

import threading

import numpy as np
import pytest

from victimfusion.bus import LocalBus, codec, key_matches
from victimfusion.bus.nodes import DetectorNode, SensorNode, WorldNode
from victimfusion.config import load_config
from victimfusion.geometry.grid import OccupancyGrid
from victimfusion.geometry.transforms import Transform


def _config(**bus):
    cfg = load_config()
    return cfg.model_copy(update={"bus": cfg.bus.model_copy(update=bus)})


def test_key_expressions_match_one_chunk_with_star_and_any_with_double_star():
    assert key_matches("robot/sensors/*/*", "robot/sensors/rgbd/color")
    assert not key_matches("robot/sensors/*/*", "robot/sensors/rgbd")
    assert key_matches("robot/**", "robot/sensors/rgbd/color")
    assert key_matches("nodes/*/status", "nodes/world/status")
    assert not key_matches("nodes/*/status", "nodes/a/b/status")


@pytest.mark.parametrize("kind,image", [
    ("color", np.arange(4 * 5 * 3, dtype=np.uint8).reshape(4, 5, 3)),
    ("depth", np.arange(20, dtype=np.uint16).reshape(4, 5) * 300),
    ("depth", np.linspace(0.1, 4.0, 20, dtype=np.float32).reshape(4, 5)),
    ("thermal", np.full((4, 5), 1370, dtype=np.uint16)),
])
def test_images_travel_as_ros2_cdr_and_come_back_equal(kind, image):
    payload = codec.encode_image(kind, image, 12.5, "rgbd")
    msg = codec.typestore().deserialize_cdr(payload, "sensor_msgs/msg/Image")
    assert (msg.width, msg.height, msg.header.frame_id) == (5, 4, "rgbd")
    assert msg.header.stamp.sec == 12 and msg.header.stamp.nanosec == 500_000_000
    back = codec.decode_image_msg(payload, kind, "here")
    assert back.dtype == image.dtype and np.array_equal(back, image)


def test_a_grid_and_a_pose_come_back_bit_for_bit():
    grid = OccupancyGrid(np.array([[0, 100], [-1, 50]], dtype=np.int8), 0.05, (-1.25, 2.0, 0.3))
    payload, att = codec.encode_grid(grid, 3.0, 7)
    seq, back = codec.decode_grid(payload, att)
    assert seq == 7 and back.origin == grid.origin and back.resolution == grid.resolution
    assert np.array_equal(back.data, grid.data)
    pose = Transform([0.1, 0.2, 0.3], [0.1, 0.2, 0.3, 0.9])
    values = codec.transform_values(pose)
    again = codec.exact_transform(values)
    assert codec.transform_values(again) == values


def test_bad_bytes_on_a_topic_are_a_message_error():
    from victimfusion.errors import MessageError

    with pytest.raises(MessageError, match="not a sensor_msgs/Image"):
        codec.decode_image_msg(b"\x00\x01junk", "color", "robot/sensors/rgbd/color")
    with pytest.raises(MessageError, match="world/map"):
        codec.decode_grid(b"junk", b"{}")


def test_the_graph_in_one_process_gives_the_objects_of_the_replay(bag, reference):
    # nothing is lost however slow the machine: a frame's features are waited for
    # (frame_timeout_s) and a busy node is not taken for a dead one (stale_after_s)
    cfg = _config(image_queue=1000, frame_timeout_s=600.0, stale_after_s=60.0)
    bus = LocalBus()
    world = WorldNode(bus, cfg, until_end=True)
    detectors = DetectorNode(bus, cfg)
    sensors = SensorNode(bus, cfg, bag, rate=None)
    stop = threading.Event()
    threads = [threading.Thread(target=detectors.run, args=(stop,)),
               threading.Thread(target=sensors.run, args=(stop,),
                                kwargs={"wait_for": ["detectors", "world"]})]
    for t in threads:
        t.start()
    try:
        stats = world.run()
    finally:
        stop.set()
        for t in threads:
            t.join(timeout=30)
    assert stats.skipped == 0 and stats.accepted > 0
    assert world.world.objects_document() == reference
    assert any(o["type"] == "victim" for o in reference["objects"])
    line = detectors.status.line()
    assert line["frames_in"] == line["frames_out"] == 80 and line["dropped"] == {}


def test_a_detector_node_started_late_asks_for_the_latched_map(bag):
    """The map arrives before a late detector node: it gets it by asking ``world/map``."""
    from victimfusion.bus.nodes import SensorNode

    cfg = _config()
    bus = LocalBus()
    sensors = SensorNode(bus, cfg, bag, rate=None)
    grid = OccupancyGrid(np.array([[0, 100], [-1, 65]], dtype=np.int8), 0.05, (0.0, 0.0, 0.0))
    sensors.publish_map(grid, 1.0)
    late = DetectorNode(bus, cfg)
    late._ask_for_map()
    assert 1 in late._maps and late._maps[1] is not None


def test_the_simulator_as_a_node_gives_the_objects_of_victimfusion_run():
    from victimfusion.bus.nodes import SimulatorNode
    from victimfusion.sim.runs import run_scenario
    from victimfusion.sim.scenario import load_scenario

    cfg = load_config()
    bus = LocalBus()
    world = WorldNode(bus, cfg, until_end=True)
    sim = SimulatorNode(bus, cfg, "ideal", rate=None)
    thread = threading.Thread(target=sim.run, args=(world.stop,),
                              kwargs={"wait_for": ["world"]})
    thread.start()
    try:
        stats = world.run()
    finally:
        world.stop.set()
        thread.join(timeout=60)
    reference = run_scenario(load_scenario("ideal"), cfg)
    assert stats.accepted == len(reference.sim.messages) and stats.skipped == 0
    assert world.world.objects_document() == reference.objects
    assert "frames_incomplete" not in world.status.counts


def test_a_full_world_model_queue_counts_and_reports_every_dropped_batch():
    cfg = _config(feature_queue=5)
    bus = LocalBus()
    reports: list[str] = []

    def report(line: str) -> None:  # stop once it has said it (a bound, not a fixed wait)
        reports.append(line)
        if "queue full" in line:
            world.stop.set()

    world = WorldNode(bus, cfg, report=report)
    for k in range(12):  # nobody takes them yet: 5 wait, 7 are dropped
        bus.publish("robot/features/face", b"{}", b'{"run": "r", "fseq": %d, "index": 0}' % k)
    assert world.status.dropped["batch"] == 7
    bound = threading.Timer(60, world.stop.set)
    bound.start()
    world.run()
    bound.cancel()
    assert any("queue full (5): 7 messages dropped" in line for line in reports)
