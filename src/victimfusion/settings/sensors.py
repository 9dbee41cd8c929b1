"""The settings of a recording's sensors and of the map (``sensors``, ``map``).

Which topics of a recording feed the detectors (``victimfusion replay``, 5.3,
5.4), and the map the occlusion test casts rays through (4.3, 5.1, 7.1).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Annotated, Any, Literal

from pydantic import Field, model_validator

from .types import Flag, Integer, Number, SettingsModel

__all__ = [
    "AudioSensorConfig",
    "CameraConfig",
    "Co2SensorConfig",
    "MapConfig",
    "SensorsConfig",
    "Topic",
]


class MapConfig(SettingsModel):
    """The map that the occlusion test casts rays through (4.3, 5.1, 7.1).

    With a map, a track that a wall hides from the sensor is not counted as
    unseen. ``file`` is a ROS ``map_server`` YAML (``kind: grid``) or a binary
    OctoMap ``.bt`` file (``kind: octomap``); a relative path is relative to
    the config file.
    """

    file: str | None = Field(
        default=None,
        description="The map: a ROS map_server YAML (kind grid) or a binary OctoMap .bt file "
        "(kind octomap); a relative path is relative to the config file; null: no "
        "map (nothing occludes).",
    )
    kind: Literal["grid", "octomap"] = Field(
        default="grid",
        description="The map's format: grid (a 2-D occupancy grid) or octomap (3-D).",
    )
    floor: Number | None = Field(
        default=None,
        description="Height (m, in map) of the floor plane of 2-D ray casting through a grid; "
        "null: the map's default.",
    )
    ceiling: Number | None = Field(
        default=None,
        description="Height (m, in map) of the ceiling plane of 2-D ray casting through a grid; "
        "null: the map's default.",
    )
    unknown_occludes: Flag = Field(
        default=False,
        description="Whether unknown cells hide what lies behind them (false: only occupied "
        "cells do).",
    )


Topic = Annotated[str, Field(pattern=r"^/[A-Za-z0-9_~/{}\-]*$")]


def _topic_lists(data: Any, keys: tuple[str, ...]) -> Any:
    """One topic name or a list of candidates (the first one the recording has is used)."""
    if not isinstance(data, Mapping):
        return data
    data = dict(data)
    for key in keys:
        value = data.get(key)
        if key in data and value is None:
            data[key] = []
        elif isinstance(value, str):
            data[key] = [value]
    return data


class CameraConfig(SettingsModel):
    """One camera (a sensor head) of a recording: its topics and frame (``victimfusion replay``).

    Every image topic is a list of candidate names; the first one the
    recording holds is used, so one default serves the RealSense ROS 2
    wrapper and the ROS 1 Kinect drivers alike. Images of one camera are
    registered to each other (same size) and paired by stamp within
    ``slop_s`` (as ``message_filters.ApproximateTimeSynchronizer``).
    """

    color: list[Topic] = Field(
        default_factory=list,
        description="Candidate topics of the colour image (sensor_msgs/Image or "
        "CompressedImage); the first one the recording has is used.",
    )
    depth: list[Topic] = Field(
        default_factory=list,
        description="Candidate topics of the depth image, registered to the colour image.",
    )
    thermal: list[Topic] = Field(
        default_factory=list,
        description="Candidate topics of the thermal image.",
    )
    camera_info: list[Topic] = Field(
        default_factory=list,
        description="Candidate topics of the CameraInfo (the intrinsics).",
    )
    camera_file: str | None = Field(
        default=None,
        description="A ROS camera-calibration YAML used when the recording has no CameraInfo "
        "(relative to the config file); null: none.",
    )
    frame: str | None = Field(
        default=None, min_length=1,
        description="The camera's tf frame; null: the images' header.frame_id.",
    )
    optical: Flag | None = Field(
        default=None,
        description="Whether that frame is an optical frame (z forward, REP-103); null: when its"
        " name contains \"optical\".",
    )
    slop_s: Number = Field(
        default=0.05, ge=0.0, le=10.0,
        description="Images of this camera are paired by stamp within this many seconds (s, 0 to"
        " 10), as message_filters.ApproximateTimeSynchronizer.",
    )
    detectors: list[str] | None = Field(
        default=None,
        description="The detectors run on this camera's frames, by name; null: every configured "
        "detector whose images the camera has.",
    )

    @model_validator(mode="before")
    @classmethod
    def _lists(cls, data: Any) -> Any:
        return _topic_lists(data, ("color", "depth", "thermal", "camera_info"))

    @model_validator(mode="after")
    def _has_an_image(self) -> CameraConfig:
        if not (self.color or self.depth or self.thermal):
            raise ValueError("a camera needs at least one image topic: color, depth or thermal")
        return self

    def topics(self) -> dict[str, list[str]]:
        """The candidate topics by input: ``color``, ``depth``, ``thermal``, ``camera_info``."""
        return {
            "color": list(self.color),
            "depth": list(self.depth),
            "thermal": list(self.thermal),
            "camera_info": list(self.camera_info),
        }


class Co2SensorConfig(SettingsModel):
    """A CO2 sensor of a recording (``victimfusion replay``, thesis 7.1).

    Accepted messages (README, "Replay"): ``std_msgs/msg/Float32`` (``data``
    in ``unit``: ppm or percent by volume; it has no header, so ``frame`` is
    needed and the stamp is the log time) and ``sensor_msgs/msg/FluidPressure``
    (``fluid_pressure`` read as the CO2 partial pressure in Pa: ppm =
    fluid_pressure / ambient_pressure_pa · 10⁶; stamp and frame from its header).
    """

    topic: list[Topic] = Field(
        min_length=1,
        description="Candidate topics of the readings (std_msgs/Float32 or "
        "sensor_msgs/FluidPressure); the first the recording has is used (at least "
        "one).",
    )
    frame: str | None = Field(
        default=None, min_length=1,
        description="The sensor's tf frame; null: the message's header.frame_id (FluidPressure; "
        "a Float32 has no header, so it needs one).",
    )
    unit: Literal["ppm", "percent"] = Field(
        default="ppm",
        description="Unit of a Float32 reading: ppm or percent (by volume).",
    )
    ambient_pressure_pa: Number = Field(
        default=101325.0, gt=1000.0, le=1.0e7,
        description="Ambient pressure (Pa, above 1000, at most 1e7) a FluidPressure reading is "
        "divided by: ppm = fluid_pressure / ambient_pressure_pa * 1e6.",
    )
    detectors: list[str] | None = Field(
        default=None,
        description="The detectors run on this sensor's readings, by name; null: every co2 "
        "detector.",
    )

    @model_validator(mode="before")
    @classmethod
    def _lists(cls, data: Any) -> Any:
        return _topic_lists(data, ("topic",))


class AudioSensorConfig(SettingsModel):
    """A microphone (array) of a recording (``audio_common_msgs/msg/AudioData``: ``uint8[] data``).

    The message carries only bytes: the stream's sample rate, sample format
    and channels (interleaved) are given here, and ``frame`` (its tf frame;
    the message has no header, the stamp is the log time of the block's
    message). ``mic_positions`` are the microphones in that frame, metres,
    one per channel (needed for two or more channels: the bearing, 7.1).
    """

    topic: list[Topic] = Field(
        min_length=1,
        description="Candidate topics of the audio blocks (audio_common_msgs/AudioData); the "
        "first the recording has is used (at least one).",
    )
    frame: str = Field(
        min_length=1,
        description="The microphones' tf frame (the message has no header; the stamp is the "
        "block's log time).",
    )
    sample_rate_hz: Integer = Field(
        ge=1000, le=384000,
        description="The stream's sample rate (Hz, 1000 to 384000).",
    )
    sample_format: Literal["s16le", "s32le", "f32le"] = Field(
        default="s16le",
        description="The samples' format: s16le, s32le or f32le (little-endian).",
    )
    channels: Integer = Field(
        default=1, ge=1, le=8,
        description="Interleaved channels, one per microphone (1 to 8).",
    )
    mic_positions: list[tuple[Number, Number, Number]] | None = Field(
        default=None,
        description="The microphones in the sensor's frame, [x, y, z] metres each, one per "
        "channel, within 10 m (needed for two or more channels: the bearing, 7.1).",
    )
    detectors: list[str] | None = Field(
        default=None,
        description="The detectors run on this sensor's blocks, by name; null: every sound "
        "detector.",
    )

    @model_validator(mode="before")
    @classmethod
    def _lists(cls, data: Any) -> Any:
        return _topic_lists(data, ("topic",))

    @model_validator(mode="after")
    def _mics(self) -> AudioSensorConfig:
        mics = self.mic_positions
        if mics is None and self.channels > 1:
            raise ValueError(
                f"mic_positions: needed for {self.channels} channels (one [x, y, z] per "
                "channel, metres in the sensor's frame)"
            )
        if mics is not None and len(mics) != self.channels:
            raise ValueError(
                f"mic_positions has {len(mics)} entries for {self.channels} channels; one per "
                "channel"
            )
        if mics is not None and any(abs(c) > 10.0 for m in mics for c in m):
            raise ValueError("mic_positions: within 10 m of the sensor's frame")
        return self


class SensorsConfig(SettingsModel):
    """Which topics of a recording feed the detectors (``victimfusion replay``, 5.3, 5.4).

    ``cameras`` maps a camera's name (written to ``FeatureBatch.sensor.frame``)
    to its topics. A frame's camera pose is looked up in tf at the image stamp
    (``map_frame`` -> the camera frame); a frame whose transform is not known
    yet waits up to ``tf_wait_s`` of stream time and is then dropped and
    counted, never extrapolated.
    """

    cameras: dict[str, CameraConfig | None] = Field(
        default_factory=dict,
        description="The cameras of a recording by name (written to FeatureBatch.sensor.frame); "
        "null removes a default camera.",
    )
    co2: dict[str, Co2SensorConfig | None] = Field(
        default_factory=dict,
        description="The CO2 sensors of a recording by name (7.1); null removes one.",
    )
    audio: dict[str, AudioSensorConfig | None] = Field(
        default_factory=dict,
        description="The microphones of a recording by name (7.1); null removes one.",
    )
    map_frame: str = Field(
        default="map", min_length=1,
        description="The tf frame features are placed in (the map's frame).",
    )
    tf_topics: list[Topic] = Field(
        default_factory=lambda: ["/tf"],
        description="Candidate topics of moving transforms (tf2_msgs/TFMessage).",
    )
    tf_static_topics: list[Topic] = Field(
        default_factory=lambda: ["/tf_static"],
        description="Candidate topics of static transforms.",
    )
    map_topics: list[Topic] = Field(
        default_factory=lambda: ["/map"],
        description="Candidate topics of the occupancy grid (nav_msgs/OccupancyGrid) for ray "
        "casting.",
    )
    tf_wait_s: Number = Field(
        default=0.5, ge=0.0, le=60.0,
        description="Stream seconds a frame whose transform is not known yet waits before it is "
        "dropped and counted, never extrapolated (s, 0 to 60).",
    )
    tf_cache_s: Number = Field(
        default=10.0, gt=0.0,
        description="Stream seconds moving transforms are kept (s, > 0; tf2's default is 10).",
    )

    @model_validator(mode="before")
    @classmethod
    def _lists(cls, data: Any) -> Any:
        return _topic_lists(data, ("tf_topics", "tf_static_topics", "map_topics"))

    @property
    def active_cameras(self) -> dict[str, CameraConfig]:
        """The cameras not removed by a merge (``rgbd: null``)."""
        return {k: v for k, v in self.cameras.items() if v is not None}
