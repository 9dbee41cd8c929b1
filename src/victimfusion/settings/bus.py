"""The settings of the bus (``bus``): where the nodes meet (Zenoh), and ROS 2 beside it."""

from __future__ import annotations

from typing import Literal

from pydantic import Field

from .types import Flag, Integer, Number, SettingsModel

__all__ = ["BusConfig", "Ros2Config"]


class Ros2Config(SettingsModel):
    """ROS 2 on the bus's wire: rmw_zenoh's keys, CDR and tokens (``victimfusion live --ros2``).

    victimfusion joins a ROS 2 system that runs ``rmw_zenoh_cpp`` as node
    ``node``: it subscribes to the cameras' topics of ``sensors.cameras``, tf
    and the map, and publishes ``visualization_msgs/MarkerArray`` and the
    objects (``std_msgs/String``, objects.json). Its own Zenoh session; set
    ``connect`` to rmw_zenoh's router (``tcp/localhost:7447``) on a ROS 2 robot.
    """

    enabled: Flag = Field(
        default=False,
        description="Join a ROS 2 system over rmw_zenoh (victimfusion live --ros2 turns it on "
        "too).",
    )
    domain_id: Integer = Field(
        default=0, ge=0, le=232,
        description="ROS_DOMAIN_ID: the first chunk of every key (0 to 232).",
    )
    node: str = Field(
        default="victimfusion", pattern=r"^[A-Za-z_][A-Za-z0-9_]*$",
        description="The ROS 2 node name victimfusion appears as.",
    )
    namespace: str = Field(
        default="/",
        pattern=r"^/(?:[A-Za-z_][A-Za-z0-9_]*(?:/[A-Za-z_][A-Za-z0-9_]*)*)?$",
        description="The node's ROS 2 namespace (/ or /a/b).",
    )
    mode: Literal["peer", "client"] = Field(
        default="peer",
        description="Zenoh session mode: peer, or client (to rmw_zenoh's router).",
    )
    listen: list[str] = Field(
        default_factory=list,
        description="Zenoh endpoints this session listens on (tcp/127.0.0.1:7447).",
    )
    connect: list[str] = Field(
        default_factory=list,
        description="Zenoh endpoints it connects to (rmw_zenoh's router: tcp/localhost:7447).",
    )
    markers_topic: str = Field(
        default="/victimfusion/markers", pattern=r"^(/[A-Za-z0-9_]+)+$",
        description="Topic of the visualization_msgs/MarkerArray of the objects.",
    )
    objects_topic: str = Field(
        default="/victimfusion/objects", pattern=r"^(/[A-Za-z0-9_]+)+$",
        description="Topic of the objects (std_msgs/String holding objects.json).",
    )
    verification_topic: str = Field(
        default="/victimfusion/verification", pattern=r"^(?:(/[A-Za-z0-9_]+)+)?$",
        description="Topic of an operator's decision from a ROS 2 station (std_msgs/String, a "
        "Verification as JSON); its answer goes to verification_result_topic. \"\" turns "
        "verification over ROS 2 off.",
    )
    verification_result_topic: str = Field(
        default="/victimfusion/verification/result", pattern=r"^(/[A-Za-z0-9_]+)+$",
        description="Topic of the answer to each ROS 2 verification (std_msgs/String, JSON).",
    )


class BusConfig(SettingsModel):
    """Where the nodes of ``victimfusion live``/``node`` meet (Zenoh, thesis 1.2, 5).

    The defaults never leave the machine: peer mode on loopback with multicast
    scouting off. A robot on a network names its endpoints (or a router).
    """

    robot: str = Field(
        default="robot", pattern=r"^[A-Za-z0-9_-]+$",
        description="This robot's name: the first chunk of its topics (<robot>/sensors/...).",
    )
    mode: Literal["peer", "client"] = Field(
        default="peer",
        description="Zenoh session mode: peer, or client (to a router).",
    )
    listen: list[str] = Field(
        default_factory=list,
        description="Endpoints this process listens on (tcp/127.0.0.1:7447).",
    )
    connect: list[str] = Field(
        default_factory=list,
        description="Endpoints this process connects to.",
    )
    multicast_scouting: Flag = Field(
        default=False,
        description="Multicast scouting for peers (off: a node never leaves the machine unless "
        "endpoints say so).",
    )
    stale_after_s: Number = Field(
        default=2.0, gt=0.0, le=600.0,
        description="A node is stale after this long without a status line (s, > 0, at most "
        "600).",
    )
    drop_images_when_congested: Flag = Field(
        default=False,
        description="Let Zenoh drop images on a congested link (a camera on a slow radio); off: "
        "a full link slows the sender down, and the detector node's image_queue "
        "keeps the newest frames.",
    )
    image_queue: Integer = Field(
        default=8, ge=1, le=10000,
        description="Frames a detector node keeps waiting; the newest are kept (1 to 10000).",
    )
    feature_queue: Integer = Field(
        default=10000, ge=1, le=10_000_000,
        description="Messages the world model keeps waiting (features, verifications; drops are "
        "counted and reported, never silent; 1 to 1e7).",
    )
    frame_timeout_s: Number = Field(
        default=10.0, gt=0.0, le=3600.0,
        description="How long the world model waits for a frame's features before going on (s, >"
        " 0, at most 3600).",
    )
    ros2: Ros2Config = Field(
        default=Ros2Config(),
        description="ROS 2 (rmw_zenoh) beside the bus: sensors in, markers and objects out.",
    )
