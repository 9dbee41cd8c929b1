"""A synthetic ROS 2 bag with CO2 and audio topics (thesis 7.1), written with rosbags."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from victimfusion.sim.bag import LATCHED_TOPICS, latched_qos
from victimfusion.sim.life_signs import SPEED_OF_SOUND_M_S, VoiceSpec, voice_pressure

T0 = 1_700_000_000.0
DURATION_S = 40.0
ROBOT = (1.0, 1.0, 0.0)  # base_link in map
MOUNT_Z = 0.4
MICS = ((0.0, 0.15, 0.0), (0.0, -0.15, 0.0))  # in mic_link, which faces left (+y of map)
SOURCE = (0.0, 3.0, 0.4)  # the calling victim in map
FS = 16000
BLOCK = 4000
PPM_LOW, PPM_HIGH, RISE_AT_S = 450.0, 950.0, 20.0
NAN_AT_S = 25.0
BAD_BLOCK_AT_S = 30.0
VOICE = VoiceSpec(level_dbfs=-20.0, call_every_s=2.0, call_length_s=1.5, first_call_s=10.0)
AUDIO_MSG = "uint8[] data\n"


def _store():
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    store = get_typestore(Stores.ROS2_HUMBLE)
    store.register(get_types_from_msg(AUDIO_MSG, "audio_common_msgs/msg/AudioData"))
    return store


def write_life_bag(path: Path, version: int = 9) -> None:
    """/tf, /tf_static, /co2 (Float32 ppm, no header), /co2_pa (FluidPressure) and /audio.

    ``version`` 9 embeds the message definitions; 8 does not (the reader must know
    audio_common_msgs/msg/AudioData itself).
    """
    from rosbags.rosbag2 import StoragePlugin, Writer

    store = _store()
    t = store.types

    def time(s):
        sec = int(math.floor(s))
        return t["builtin_interfaces/msg/Time"](sec=sec, nanosec=round((s - sec) * 1e9))

    def header(s, frame):
        return t["std_msgs/msg/Header"](stamp=time(s), frame_id=frame)

    def tf(s, items):
        out = []
        for parent, child, xyz, yaw in items:
            out.append(t["geometry_msgs/msg/TransformStamped"](
                header=header(s, parent), child_frame_id=child,
                transform=t["geometry_msgs/msg/Transform"](
                    translation=t["geometry_msgs/msg/Vector3"](x=xyz[0], y=xyz[1], z=xyz[2]),
                    rotation=t["geometry_msgs/msg/Quaternion"](
                        x=0.0, y=0.0, z=math.sin(yaw / 2), w=math.cos(yaw / 2)),
                )))
        return t["tf2_msgs/msg/TFMessage"](transforms=out)

    types = {
        "/tf": "tf2_msgs/msg/TFMessage", "/tf_static": "tf2_msgs/msg/TFMessage",
        "/co2": "std_msgs/msg/Float32", "/co2_pa": "sensor_msgs/msg/FluidPressure",
        "/audio": "audio_common_msgs/msg/AudioData",
    }
    events = []

    def at(s, topic, msg):
        events.append((round(s * 1e9), topic, msg))

    at(T0, "/tf_static", tf(T0, [("base_link", "co2_link", (0.0, 0.0, MOUNT_Z), 0.0),
                                 ("base_link", "mic_link", (0.0, 0.0, MOUNT_Z), math.pi / 2)]))
    for i in range(int(DURATION_S * 20) + 1):
        s = T0 + i / 20
        at(s, "/tf", tf(s, [("map", "base_link", ROBOT, 0.0)]))
    rng = np.random.default_rng(5)
    for i in range(int(DURATION_S * 2)):
        s = i / 2 + 0.01
        ppm = (PPM_HIGH if s >= RISE_AT_S else PPM_LOW) + rng.normal(0, 5)
        at(T0 + s, "/co2", t["std_msgs/msg/Float32"](data=math.nan if i == 2 * NAN_AT_S else ppm))
        at(T0 + s, "/co2_pa", t["sensor_msgs/msg/FluidPressure"](
            header=header(T0 + s, "co2_link"), fluid_pressure=ppm * 101325e-6, variance=0.0))
    centre = np.array([ROBOT[0], ROBOT[1], MOUNT_Z])
    mics_map = [centre + np.array([-m[1], m[0], m[2]]) for m in MICS]  # mic_link yaw +90°
    for i in range(int(DURATION_S * 4)):
        s = i / 4 + 0.02
        ts = s + np.arange(BLOCK) / FS
        x = rng.normal(0.0, 1e-3, (BLOCK, 2))
        for k, m in enumerate(mics_map):
            r = float(np.linalg.norm(m - np.array(SOURCE)))
            x[:, k] += voice_pressure(VOICE, ts - r / SPEED_OF_SOUND_M_S) / r
        data = (np.clip(x, -1, 1) * 32767).astype("<i2").tobytes()
        if abs(s - BAD_BLOCK_AT_S) < 0.1:
            data = data[:-1]  # an odd number of bytes: not whole frames
        at(T0 + s, "/audio", t["audio_common_msgs/msg/AudioData"](
            data=np.frombuffer(data, np.uint8)))
    events.sort(key=lambda e: e[0])
    with Writer(path, version=version, storage_plugin=StoragePlugin.SQLITE3) as writer:
        conns = {k: writer.add_connection(  # /tf_static latched, as ros2 bag records it
            k, v, typestore=store,
            offered_qos_profiles=latched_qos(LATCHED_TOPICS[k]) if k in LATCHED_TOPICS else ())
            for k, v in types.items()}
        for ns, topic, msg in events:
            writer.write(conns[topic], ns, store.serialize_cdr(msg, types[topic]))


CONFIG = """\
sensors:
  co2:
    co2_a: {topic: /co2, frame: co2_link, unit: ppm}
    co2_b: {topic: /co2_pa}
  audio:
    mics:
      topic: /audio
      frame: mic_link
      sample_rate_hz: 16000
      sample_format: s16le
      channels: 2
      mic_positions: [[0.0, 0.15, 0.0], [0.0, -0.15, 0.0]]
detectors:
  microphones: {sample_rate_hz: 16000}
"""
