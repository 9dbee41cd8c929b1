"""CO2 and audio topics of a recording -> detector samples with a pose from tf (thesis 7.1).

* :func:`co2_ppm`: a ``std_msgs/msg/Float32`` (``data`` in ppm or percent,
  :class:`~victimfusion.config.Co2SensorConfig` ``unit``) or a
  ``sensor_msgs/msg/FluidPressure`` (``fluid_pressure`` as the CO2 partial
  pressure in Pa: ppm = p / ``ambient_pressure_pa`` · 10⁶; ``variance`` is not
  used) as a concentration in ppm.
* :func:`audio_block`: an ``audio_common_msgs/msg/AudioData`` (``uint8[]
  data``: interleaved samples in the configured ``sample_format`` and
  ``channels``) as an (n, channels) array.
* :class:`SampleStream`: readings of one sensor wait for the sensor's pose in
  tf (``map_frame`` -> ``frame`` at the stamp) up to ``tf_wait_s`` of stream
  time, then become :class:`~victimfusion.detectors.sample.ScalarSample` /
  :class:`~victimfusion.detectors.sample.AudioBlock` objects or are dropped,
  never extrapolated (as camera frames, :mod:`.sensors`).
* :func:`register_life_types`: ``audio_common_msgs/msg/AudioData`` is not one
  of rosbags' built-in types; it is registered from its ``.msg`` definition
  (:data:`AUDIO_DATA_MSG`) with ``get_types_from_msg``, so bags without
  embedded definitions (rosbag2 sqlite3) can be read.
"""

from __future__ import annotations

import math
from collections import Counter, deque
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..config import AudioSensorConfig, Co2SensorConfig
from ..detectors.sample import AudioBlock, ScalarSample
from ..errors import DetectorError, GeometryError, RecordingError
from ..geometry.transforms import TransformBuffer
from .sensors import Dropped, Made

__all__ = [
    "AUDIO_DATA_MSG",
    "AUDIO_TYPES",
    "CO2_TYPES",
    "SampleStream",
    "audio_block",
    "co2_ppm",
    "register_life_types",
]

#: The .msg definition of audio_common_msgs/msg/AudioData (ROS 1 and ROS 2 alike).
AUDIO_DATA_MSG = "uint8[] data\n"
CO2_TYPES = ("std_msgs/msg/Float32", "sensor_msgs/msg/FluidPressure")
AUDIO_TYPES = ("audio_common_msgs/msg/AudioData",)
_FORMATS = {"s16le": np.dtype("<i2"), "s32le": np.dtype("<i4"), "f32le": np.dtype("<f4")}


def register_life_types(typestore: Any) -> None:
    """Register ``audio_common_msgs/msg/AudioData`` in a rosbags typestore (if it lacks it)."""
    from rosbags.typesys import get_types_from_msg

    if "audio_common_msgs/msg/AudioData" not in typestore.fielddefs:
        typestore.register(get_types_from_msg(AUDIO_DATA_MSG, "audio_common_msgs/msg/AudioData"))


def co2_ppm(msg: Any, msgtype: str, cfg: Co2SensorConfig, where: str) -> float:
    """The CO2 concentration in ppm of one message (see the module for the mapping).

    Raises:
        RecordingError: an unaccepted message type, or a value that is not a
            finite number (NaN from a sensor that is warming up).
    """
    if msgtype == "std_msgs/msg/Float32":
        raw = float(msg.data)
        ppm = raw * (1e4 if cfg.unit == "percent" else 1.0)
        what = f"Float32 data {raw} {cfg.unit}"
    elif msgtype == "sensor_msgs/msg/FluidPressure":
        raw = float(msg.fluid_pressure)
        ppm = raw / cfg.ambient_pressure_pa * 1e6
        what = f"FluidPressure fluid_pressure {raw} Pa"
    else:
        raise RecordingError(
            f"{where}: a {msgtype} is not a CO2 reading; accepted: {', '.join(CO2_TYPES)}"
        )
    if not math.isfinite(ppm):
        raise RecordingError(
            f"{where}: {what} is not a finite number; accepted: a finite CO2 reading"
        )
    return ppm


def audio_block(msg: Any, cfg: AudioSensorConfig, where: str) -> np.ndarray:
    """The samples (n, channels) of one AudioData message, as the configured format says.

    Raises:
        RecordingError: no ``data`` field, or a byte count that is not a
            whole number of frames (channels × sample size).
    """
    data = getattr(msg, "data", None)
    if data is None:
        raise RecordingError(f"{where}: no data field; accepted: audio_common_msgs/msg/AudioData")
    raw = np.asarray(data, dtype=np.uint8).tobytes()
    dtype = _FORMATS[cfg.sample_format]
    frame_bytes = dtype.itemsize * cfg.channels
    if not raw or len(raw) % frame_bytes:
        raise RecordingError(
            f"{where}: {len(raw)} bytes are not a whole number of {cfg.channels}-channel "
            f"{cfg.sample_format} frames ({frame_bytes} bytes each); check sample_format and "
            "channels in sensors.audio"
        )
    samples = np.frombuffer(raw, dtype=dtype).reshape(-1, cfg.channels)
    return samples.astype(dtype.newbyteorder("="))


@dataclass
class _Reading:
    stamp: float
    value: Any
    frame_id: str
    where: str


@dataclass
class SampleStream:
    """One CO2 sensor or microphone: readings in, samples with a pose from tf out.

    Args:
        name: The sensor's name (``FeatureBatch.sensor.frame``; the detectors' key).
        kind: ``co2`` or ``audio``.
        tf: The transform buffer of the recording.
        map_frame: The world frame.
        tf_wait_s: Stream seconds a reading waits for its transform.
        frame: The sensor's tf frame; None: each message's header frame.
        sample_rate_hz: Audio only: the stream's sample rate.
        mic_positions: Audio only: (channels, 3) in the sensor's frame.
        raycaster: Called with no arguments, returns the current map's ray caster.
    """

    name: str
    kind: str
    tf: TransformBuffer
    map_frame: str = "map"
    tf_wait_s: float = 0.5
    frame: str | None = None
    sample_rate_hz: int | None = None
    mic_positions: Any = None
    raycaster: Any = lambda: None
    counts: Counter[str] = field(default_factory=Counter)

    def __post_init__(self) -> None:
        self._pending: deque[_Reading] = deque()

    def add(self, stamp: float, value: Any, frame_id: str, where: str) -> None:
        """One decoded reading (ppm) or block (samples) of this sensor."""
        self._pending.append(_Reading(stamp, value, frame_id, where))

    def poll(self, now: float, final: bool = False) -> list[Made | Dropped]:
        """The samples (as :class:`Made`) and the dropped readings that are due, in order."""
        out: list[Made | Dropped] = []
        while self._pending:
            r = self._pending[0]
            late = final or now > r.stamp + self.tf_wait_s
            frame_name = self.frame or r.frame_id
            try:
                pose = self.tf.lookup(self.map_frame, frame_name, r.stamp)
            except GeometryError as exc:
                if not late:
                    break
                self._pending.popleft()
                self.counts["no_transform"] += 1
                out.append(Dropped(
                    r.where, "no_transform",
                    f"no transform {self.map_frame} -> {frame_name} at stamp {r.stamp:.3f} "
                    f"(waited {self.tf_wait_s} s of stream time, never extrapolated): {exc}",
                ))
                continue
            self._pending.popleft()
            try:
                if self.kind == "co2":
                    sample: Any = ScalarSample(stamp=r.stamp, value=r.value, sensor=self.name,
                                               pose=pose, raycaster=self.raycaster())
                else:
                    assert self.sample_rate_hz is not None
                    sample = AudioBlock(stamp=r.stamp, samples=r.value,
                                        sample_rate_hz=self.sample_rate_hz,
                                        mic_positions=self.mic_positions, sensor=self.name,
                                        pose=pose, raycaster=self.raycaster())
            except DetectorError as exc:
                self.counts["bad_sample"] += 1
                out.append(Dropped(r.where, "bad_sample", str(exc)))
                continue
            self.counts["samples"] += 1
            out.append(Made(r.where, sample))  # type: ignore[arg-type]
        return out
