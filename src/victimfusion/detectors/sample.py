"""Samples of sensors that are not cameras: a scalar reading, an audio block (thesis 7.1).

A detector takes one *sample* of its sensor. Every sample has a ``stamp``
(seconds), the ``sensor``'s frame name (the ``FeatureBatch.sensor.frame``),
the sensor's ``pose`` in ``map`` (REP-103 body frame, x forward), an optional
``raycaster`` over the occupancy map and ``has(kind)`` naming the data it holds,
as the image :class:`~victimfusion.detectors.frame.Frame` does (``color``,
``depth``, ``thermal``):

* :class:`ScalarSample`: one reading of a scalar sensor; ``kind`` names the
  quantity (``co2`` in ppm for the CO2 detector).
* :class:`AudioBlock`: a block of audio from one microphone or an array
  (``audio``), float samples in [-1, 1], with the sample rate and the
  microphones' positions in the sensor's body frame.

Both check their data when made and raise
:class:`~victimfusion.errors.DetectorError` naming the sensor, the stamp, the
value and what is accepted, so a replay reports the sample and goes on.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..errors import DetectorError
from ..geometry.transforms import Transform

__all__ = ["AUDIO_DTYPES", "AudioBlock", "ScalarSample", "audio_to_float"]

#: Audio sample types an AudioBlock accepts, and the full scale of each.
AUDIO_DTYPES = {
    np.dtype(np.int16): 32768.0,
    np.dtype(np.int32): 2147483648.0,
    np.dtype(np.float32): 1.0,
    np.dtype(np.float64): 1.0,
}

#: Bounds of the sample rates an AudioBlock accepts, in Hz.
MIN_SAMPLE_RATE_HZ = 1000
MAX_SAMPLE_RATE_HZ = 384000


def _check_stamp(stamp: Any, what: str) -> float:
    if (
        isinstance(stamp, bool)
        or not isinstance(stamp, numbers.Real)
        or not math.isfinite(float(stamp))
    ):
        raise DetectorError(f"{what}: stamp must be a finite number of seconds, got {stamp!r}")
    return float(stamp)


def _check_pose(pose: Any, what: str) -> None:
    if not isinstance(pose, Transform):
        raise DetectorError(
            f"{what}: pose must be a Transform (the sensor's body frame in map), "
            f"got {type(pose).__name__}"
        )


@dataclass(frozen=True, eq=False)
class ScalarSample:
    """One reading of a scalar sensor (a CO2 concentration) at one stamp and place.

    Args:
        stamp: Time of the reading, seconds.
        value: The reading in ``unit`` (finite; for ``co2`` 0 ≤ ppm ≤ 1 000 000).
        kind: The quantity (``co2``); detectors ask ``has("co2")``.
        sensor: The sensor's frame name.
        pose: The sensor's pose in ``map``.
        unit: The unit of ``value`` (``ppm`` for CO2).
        raycaster: The occupancy map's ray caster, or None.

    Raises:
        DetectorError: a stamp or value that is not a finite number, a CO2
            value outside 0..1e6 ppm, a pose that is not a Transform.
    """

    stamp: float
    value: float
    kind: str = "co2"
    sensor: str = "co2"
    pose: Transform = field(default_factory=Transform.identity)
    unit: str = "ppm"
    raycaster: Any = None
    memo: dict[Any, Any] = field(default_factory=dict, repr=False, compare=False)

    def __post_init__(self) -> None:
        what = f"{self.kind} sample of {self.sensor!r}"
        _check_stamp(self.stamp, what)
        what = f"{what} at stamp {self.stamp}"
        _check_pose(self.pose, what)
        v = self.value
        if isinstance(v, bool) or not isinstance(v, numbers.Real) or not math.isfinite(float(v)):
            raise DetectorError(
                f"{what}: value {v!r} {self.unit} is not a finite number; accepted: a finite "
                f"reading in {self.unit}"
            )
        if self.kind == "co2" and not 0.0 <= float(v) <= 1e6:
            raise DetectorError(
                f"{what}: {float(v)} ppm is outside 0..1000000 ppm (a volume fraction); check "
                "the topic's unit (ppm, or a partial pressure in Pa with format partial_pressure)"
            )

    def has(self, kind: str) -> bool:
        """Whether the sample holds ``kind`` (its own quantity)."""
        return kind == self.kind


def audio_to_float(samples: Any, what: str = "audio block") -> np.ndarray:
    """Audio samples (n,) or (n, channels) of int16/int32/float as float32 in [-1, 1].

    Raises:
        DetectorError: not a numpy array, an accepted dtype, 1 or 2 dimensions,
            or non-finite float samples.
    """
    accepted = "int16, int32, float32 or float64 samples with shape (n,) or (n, channels)"
    if not isinstance(samples, np.ndarray):
        raise DetectorError(f"{what}: expected a numpy array, got {type(samples).__name__}; "
                            f"accepted: {accepted}")
    scale = AUDIO_DTYPES.get(samples.dtype)
    if scale is None or samples.ndim not in (1, 2) or samples.size == 0:
        raise DetectorError(
            f"{what}: dtype {samples.dtype} with shape {samples.shape} is not accepted; "
            f"accepted: {accepted}"
        )
    x = samples.reshape(len(samples), -1).astype(np.float32)
    if scale != 1.0:
        x /= np.float32(scale)
    elif not np.isfinite(x).all():
        raise DetectorError(f"{what}: float samples hold NaN or infinity; accepted: {accepted}")
    return x


@dataclass(frozen=True, eq=False)
class AudioBlock:
    """A block of audio from one microphone or a microphone array.

    Args:
        stamp: Time of the block's first sample, seconds.
        samples: (n,) or (n, channels) int16/int32/float samples (float in
            [-1, 1]); stored as float32 (n, channels).
        sample_rate_hz: Samples per second per channel (1 000..384 000).
        mic_positions: (channels, 3) positions of the microphones in the
            sensor's body frame, metres; default all at the origin.
        sensor: The sensor's frame name.
        pose: The sensor's (array centre's) pose in ``map``.
        raycaster: The occupancy map's ray caster, or None.

    Raises:
        DetectorError: a bad stamp, dtype, shape, sample rate or microphone table.
    """

    stamp: float
    samples: np.ndarray
    sample_rate_hz: int
    mic_positions: np.ndarray | None = None
    sensor: str = "microphone"
    pose: Transform = field(default_factory=Transform.identity)
    raycaster: Any = None
    memo: dict[Any, Any] = field(default_factory=dict, repr=False, compare=False)

    def __post_init__(self) -> None:
        what = f"audio block of {self.sensor!r}"
        _check_stamp(self.stamp, what)
        what = f"{what} at stamp {self.stamp}"
        _check_pose(self.pose, what)
        rate = self.sample_rate_hz
        if (
            isinstance(rate, bool)
            or not isinstance(rate, numbers.Integral)
            or not MIN_SAMPLE_RATE_HZ <= int(rate) <= MAX_SAMPLE_RATE_HZ
        ):
            raise DetectorError(
                f"{what}: sample_rate_hz = {rate!r}; accepted: an integer "
                f"{MIN_SAMPLE_RATE_HZ}..{MAX_SAMPLE_RATE_HZ}"
            )
        x = audio_to_float(self.samples, what)
        object.__setattr__(self, "samples", x)
        n_ch = x.shape[1]
        mics = self.mic_positions
        if mics is None:
            mics = np.zeros((n_ch, 3))
        mics = np.asarray(mics, dtype=float)
        if mics.shape != (n_ch, 3) or not np.isfinite(mics).all():
            raise DetectorError(
                f"{what}: mic_positions has shape {mics.shape} for {n_ch} channel(s); accepted: "
                f"({n_ch}, 3) finite positions in metres in the sensor's body frame"
            )
        object.__setattr__(self, "mic_positions", mics)

    @property
    def channels(self) -> int:
        """The number of channels (microphones)."""
        return int(self.samples.shape[1])

    @property
    def duration_s(self) -> float:
        """The block's length in seconds."""
        return len(self.samples) / float(self.sample_rate_hz)

    def has(self, kind: str) -> bool:
        """Whether the block holds ``kind``: ``audio``."""
        return kind == "audio"
