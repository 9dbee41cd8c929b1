"""rmw_zenoh's wire format, tested against ros2/rmw_zenoh's docs/design.md.

The hashes quoted here: ``std_msgs/msg/String`` from the design document's
examples (its key expressions and liveliness tokens); the others as ROS 2
Jazzy's generated type descriptions give them, quoted in public ROS 2 client
code (``ros2 topic info -v`` output quoted there shows the Image and the
OccupancyGrid ones). The gid: a token and gid
pair captured from a ROS 2 system, quoted in public client code.
"""

from __future__ import annotations

import struct

import pytest

pytest.importorskip("rosbags")
pytest.importorskip("xxhash")

from victimfusion.bus import rmw_zenoh as rz  # noqa: E402
from victimfusion.errors import ConfigError, MessageError  # noqa: E402

STRING_HASH = "RIHS01_df668c740482bbd48fb39d76a70dfd4bd59db1288021743503259e948f6b1a18"

QUOTED = {
    "std_msgs/msg/String": STRING_HASH,
    "sensor_msgs/msg/Image":
        "RIHS01_d31d41a9a4c4bc8eae9be757b0beed306564f7526c88ea6a4588fb9582527d47",
    "sensor_msgs/msg/CameraInfo":
        "RIHS01_b3dfd68ff46c9d56c80fd3bd4ed22c7a4ddce8c8348f2f59c299e73118e7e275",
    "tf2_msgs/msg/TFMessage":
        "RIHS01_e369d0f05a23ae52508854b66f6aa0437f3449d652e8cbf22d5abe85d020f087",
    "visualization_msgs/msg/MarkerArray":
        "RIHS01_86cb8800b6fb05b5eff1abd7a56f62a5641d3ae9a1c29e78e67e704f1d067dcf",
    "builtin_interfaces/msg/Time":
        "RIHS01_b106235e25a4c5ed35098aa0a61a3ee9c9b18d197f398b0e4206cea9acf9c197",
    "sensor_msgs/msg/CompressedImage":
        "RIHS01_15640771531571185e2efc8a100baf923961a4d15d5569652e6cb6691e8e371a",
    "nav_msgs/msg/OccupancyGrid":
        "RIHS01_8d348150c12913a31ee0ec170fbf25089e4745d17035792a1ba94d6f0bc0cfc7",
    "std_msgs/msg/Empty":  # no fields: rosidl's one uint8 member
        "RIHS01_20b625256f32d5dbc0d04fee44f43c41e51c70d3502f84b4a08e7a9c26a96312",
}


@pytest.mark.parametrize("msgtype", sorted(QUOTED))
def test_type_hashes_computed_from_the_definitions_equal_the_quoted_ones(msgtype):
    assert rz.type_hash(msgtype) == QUOTED[msgtype]


def test_the_type_description_lists_referenced_types_sorted_without_defaults():
    d = rz.type_description("sensor_msgs/msg/Image")
    assert d["type_description"]["type_name"] == "sensor_msgs/msg/Image"
    assert [t["type_name"] for t in d["referenced_type_descriptions"]] == [
        "builtin_interfaces/msg/Time", "std_msgs/msg/Header"]
    data = d["type_description"]["fields"][-1]
    assert data == {"name": "data", "type": {"type_id": 3 + 144, "capacity": 0,
                                             "string_capacity": 0, "nested_type_name": ""}}
    k = next(f for f in rz.type_description("sensor_msgs/msg/CameraInfo")["type_description"]
             ["fields"] if f["name"] == "k")
    assert k["type"] == {"type_id": 11 + 48, "capacity": 9, "string_capacity": 0,
                         "nested_type_name": ""}
    with pytest.raises(MessageError, match="nope/msg/Nothing"):
        rz.type_description("nope/msg/Nothing")


def test_key_expressions_are_those_of_the_design_document():
    assert rz.topic_key(0, "/chatter", "std_msgs/msg/String") == (
        f"0/chatter/std_msgs::msg::dds_::String_/{STRING_HASH}")
    assert rz.topic_key(0, "/robot1/chatter", "std_msgs/msg/String") == (
        f"0/robot1/chatter/std_msgs::msg::dds_::String_/{STRING_HASH}")
    assert rz.topic_key(7, "/camera/color/image_raw", "sensor_msgs/msg/Image") == (
        "7/camera/color/image_raw/sensor_msgs::msg::dds_::Image_/" + QUOTED[
            "sensor_msgs/msg/Image"])
    for bad in ("chatter", "/a//b", "/a/", "/a/*"):
        with pytest.raises(ConfigError, match="fully qualified"):
            rz.topic_key(0, bad, "std_msgs/msg/String")


def test_liveliness_tokens_are_those_of_the_design_document():
    zid = "8b20917502ee955ac4476e0266340d5c"
    assert rz.node_token(2, "aac3178e146ba6f1fc6e6a4085e77f21", 0, "/", "listener") == (
        "@ros2_lv/2/aac3178e146ba6f1fc6e6a4085e77f21/0/0/NN/%/%/listener")
    talker = rz.entity_token(2, zid, 0, 10, "MP", "/", "talker", "/chatter",
                             "std_msgs/msg/String", rz.Qos(depth=7))
    assert talker == (f"@ros2_lv/2/{zid}/0/10/MP/%/%/talker/%chatter/std_msgs::msg::dds_::"
                      f"String_/{STRING_HASH}/::,7:,:,:,,")
    listener = rz.entity_token(2, "aac3178e146ba6f1fc6e6a4085e77f21", 0, 10, "MS", "/",
                               "listener", "/chatter", "std_msgs/msg/String", rz.Qos())
    assert listener.endswith(f"/MS/%/%/listener/%chatter/std_msgs::msg::dds_::String_/"
                             f"{STRING_HASH}/::,10:,:,:,,")
    parsed = rz.parse_token(talker)
    assert (parsed["kind"], parsed["topic"], parsed["namespace"], parsed["node"]) == (
        "MP", "/chatter", "/", "talker")
    assert rz.parse_token("@ros2_lv/0/z/1/1/NN/%/%2Fns/n")["kind"] == "NN"
    with pytest.raises(MessageError):
        rz.parse_token("@ros2_lv/0/z/1/1/MP/%/%/n")  # a publisher without its topic
    assert rz.mangle("/robot1/camera") == "%robot1%camera" and rz.mangle("/") == "%"
    assert rz.Qos("best_effort", depth=5).keyexpr() == "2::,5:,:,:,,"


def test_the_gid_is_xxh3_128_of_the_token_key():
    token = ("@ros2_lv/77/1b98790c445491809533e78cc3304fd5/0/10/MP/%/%/cam2image/%lyrg%"
             "image_raw/sensor_msgs::msg::dds_::Image_/" + QUOTED["sensor_msgs/msg/Image"]
             + "/::2,10:,:,:,,/backends:cpu:")
    assert rz.entity_gid(token).hex() == "3d71c655915d7801d6885bcb18590281"


def test_the_attachment_is_seq_stamp_gid_length_and_gid_little_endian():
    gid = bytes(range(16))
    data = rz.encode_attachment(3, 1_700_000_000_123_456_789, gid)
    assert len(data) == 8 + 8 + 1 + 16
    assert data[:8] == (3).to_bytes(8, "little")
    assert data[8:16] == struct.pack("<q", 1_700_000_000_123_456_789)
    assert data[16] == 16 and data[17:] == gid
    assert rz.decode_attachment(data) == rz.Attachment(3, 1_700_000_000_123_456_789, gid)
    with pytest.raises(MessageError, match="33"):
        rz.decode_attachment(data[:-1])
    with pytest.raises(MessageError, match="gid length 15"):
        rz.decode_attachment(data[:16] + b"\x0f" + gid)


@pytest.mark.parametrize("msgtype", ["geometry_msgs/msg/PoseWithCovarianceStamped",
                                     "sensor_msgs/msg/PointCloud2", "std_msgs/msg/ColorRGBA",
                                     "visualization_msgs/msg/Marker"])
def test_type_hashes_equal_rosbags_own_for_more_types(msgtype):
    assert rz.type_hash(msgtype) == rz.typestore().hash_rihs01(msgtype)
