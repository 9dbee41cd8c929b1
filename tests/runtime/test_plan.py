"""Which topic of a recording feeds which input (the ``sensors:`` config)."""

from __future__ import annotations

from victimfusion.config import load_config
from victimfusion.runtime.recording import TopicInfo, plan_topics

IMAGE = "sensor_msgs/msg/Image"


def test_the_first_candidate_the_recording_has_wins_and_wrong_or_empty_topics_are_passed_over():
    topics = [
        TopicInfo("/camera/color/image_raw", "sensor_msgs/msg/CameraInfo", 10, 10.0),  # wrong type
        TopicInfo("/camera/color/image_raw/compressed", "sensor_msgs/msg/CompressedImage", 0,
                  None),  # no messages
        TopicInfo("/camera/rgb/image_color", IMAGE, 10, 10.0),
        TopicInfo("/camera/rgb/image_raw", IMAGE, 10, 10.0),  # a later candidate
        TopicInfo("/camera/depth_registered/image_raw", IMAGE, 10, 10.0),
        TopicInfo("/tf", "tf2_msgs/msg/TFMessage", 50, 50.0),
        TopicInfo("/odom", "nav_msgs/msg/Odometry", 50, 50.0),
    ]
    plan = plan_topics(load_config(), topics)
    assert plan.cameras["rgbd"].images == {
        "color": "/camera/rgb/image_color", "depth": "/camera/depth_registered/image_raw"}
    assert plan.cameras["rgbd"].camera_info is None
    assert set(plan.active) == {"rgbd"}  # no thermal topic
    feeds = plan.feeds()
    assert feeds["/tf"] == "tf" and "/odom" not in feeds and "/camera/rgb/image_raw" not in feeds
    assert any("/camera/color/image_raw (sensor_msgs/msg/CameraInfo)" in p for p in plan.problems)
    assert any("has no messages" in p for p in plan.problems)
