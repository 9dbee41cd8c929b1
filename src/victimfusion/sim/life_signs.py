"""Simulated life signs a camera cannot see: a CO2 plume and a calling voice (thesis 7.1).

The feature-level simulator (5.6) draws camera features from detection
probabilities; CO2 and sound are simulated one level lower, as the samples
their sensors would deliver, and go through the real detectors
(:class:`~victimfusion.detectors.co2.Co2Detector`,
:class:`~victimfusion.detectors.sound.SoundDetector`):

* **CO2 plume** (:func:`plume_ppm`): a breathing victim is a point source;
  the steady state of diffusion from a point source falls as 1/r, and
  ventilation removes CO2 on the way, so the excess at distance r is
  ``excess_ppm · r₀ / max(r, r₀) · exp(-(r - r₀) / decay_length_m)`` with
  r₀ = 0.5 m, building up as ``1 - exp(-t / rise_time_s)``. The sensor reads
  the ambient level (``ambient_ppm``, drifting by ``drift_ppm_per_min``)
  plus the excess plus Gaussian noise (``noise_ppm``). Walls are ignored
  (gas flows around them and through rubble).
* **Voice** (:func:`voice_pressure`): while the victim calls (bursts of
  ``call_length_s`` every ``call_every_s``), a harmonic vowel (fundamental
  in ``f0_hz``, harmonics up to 3.4 kHz shaped by the formants of an open
  vowel over a 6 dB per octave fall) modulated by syllables at 4 Hz; silent
  otherwise. It is a function of time, so each microphone of an array hears
  it with its own geometric delay r_i / c (exactly, without resampling) and
  1/r spreading loss; every microphone adds its own white noise
  (``noise_dbfs``). Walls are ignored here too (sound passes through rubble
  and openings, damped; use a lower ``level_dbfs``).

The scenario's fields are in :class:`LifeSignsSpec` (on a simulated object
type) and :class:`LifeSensorSpec` (on a robot), all bounded and validated.
"""

from __future__ import annotations

import math
from typing import Any, Literal

import numpy as np
from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    ValidationError,
    ValidationInfo,
    field_validator,
    model_validator,
)

from ..settings.types import Integer, Number

__all__ = [
    "Co2SourceSpec",
    "LifeSensorSpec",
    "LifeSignsSpec",
    "VoiceSpec",
    "plume_ppm",
    "voice_pressure",
]

#: Reference distance of the plume and the voice level, metres.
R0_M = 0.5
SPEED_OF_SOUND_M_S = 343.0


class _Spec(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False)


class Co2SourceSpec(_Spec):
    """A breathing victim's CO2: the excess at 0.5 m in steady state, how far it carries."""

    excess_ppm: Number = Field(default=2000.0, gt=0.0, le=50000.0)
    decay_length_m: Number = Field(default=1.5, gt=0.0, le=50.0)
    rise_time_s: Number = Field(default=30.0, ge=0.0, le=36000.0)


class VoiceSpec(_Spec):
    """A victim calling for help: burst timing, pitch and loudness (dBFS at 1 m)."""

    level_dbfs: Number = Field(default=-20.0, ge=-120.0, le=0.0)
    call_every_s: Number = Field(default=3.0, gt=0.0, le=600.0)
    call_length_s: Number = Field(default=1.5, gt=0.0, le=600.0)
    f0_hz: tuple[Number, Number] = (140.0, 260.0)
    first_call_s: Number = Field(default=0.5, ge=0.0, le=36000.0)

    @model_validator(mode="after")
    def _pitch(self) -> VoiceSpec:
        lo, hi = self.f0_hz
        if not 50.0 <= lo <= hi <= 1000.0:
            raise ValueError(f"f0_hz = {list(self.f0_hz)}: needs 50 <= low <= high <= 1000 Hz")
        if self.call_length_s > self.call_every_s:
            raise ValueError("call_length_s must not exceed call_every_s")
        return self


class LifeSignsSpec(_Spec):
    """What a simulated object gives off besides what cameras see (thesis 7.1)."""

    co2: Co2SourceSpec | None = None
    voice: VoiceSpec | None = None
    #: Height of the mouth above the object's position, metres.
    mouth_height: Number = Field(default=0.0, ge=-2.0, le=2.0)


class LifeSensorSpec(_Spec):
    """A CO2 sensor or a microphone (array) on a robot, and the detector that reads it.

    ``detector`` holds the detector's settings (``co2`` / ``sound`` and their
    parameters, see :mod:`victimfusion.detectors.co2` and ``.sound``); its
    ``feature_type`` (default ``co2`` / ``sound``) must be in the config.
    Microphone positions ``mics`` are in the robot's body frame relative to
    ``mount`` (x forward, y left); the default is a pair 0.3 m apart across
    the robot, whose bearing is taken on the forward side.
    """

    name: str = Field(min_length=1, max_length=64, pattern=r"^[A-Za-z0-9_\-]+$")
    kind: Literal["co2", "microphone"]
    rate_hz: Number = Field(default=2.0, gt=0.0, le=50.0)
    height: Number = Field(default=0.4, ge=-10.0, le=10.0)
    mount: tuple[Number, Number] = (0.0, 0.0)
    yaw_deg: Number = Field(default=0.0, ge=-360.0, le=360.0)
    detector: dict[str, Any] = Field(default_factory=dict)
    # CO2
    ambient_ppm: Number = Field(default=420.0, ge=0.0, le=10000.0)
    drift_ppm_per_min: Number = Field(default=1.0, ge=-1000.0, le=1000.0)
    noise_ppm: Number = Field(default=8.0, ge=0.0, le=5000.0)
    # microphones
    sample_rate_hz: Integer = Field(default=16000, ge=8000, le=96000)
    block_s: Number = Field(default=0.25, ge=0.02, le=2.0)
    mics: tuple[tuple[Number, Number, Number], ...] = ((0.0, 0.15, 0.0), (0.0, -0.15, 0.0))
    noise_dbfs: Number = Field(default=-60.0, ge=-140.0, le=0.0)

    @model_validator(mode="after")
    def _mics(self) -> LifeSensorSpec:
        if not 1 <= len(self.mics) <= 8:
            raise ValueError(f"mics: 1 to 8 microphones, got {len(self.mics)}")
        if any(abs(c) > 2.0 for m in self.mics for c in m):
            raise ValueError("mics: positions within 2 m of the mount")
        if self.rate_hz * self.block_s > 1.0 + 1e-9 and self.kind == "microphone":
            raise ValueError(
                f"rate_hz {self.rate_hz} x block_s {self.block_s} > 1: blocks would overlap"
            )
        for key in ("type", "name"):
            if key in self.detector:
                raise ValueError(f"detector.{key}: set by the sensor (kind and name); leave it out")
        return self

    @field_validator("detector")
    @classmethod
    def _check_detector(cls, value: dict[str, Any], info: ValidationInfo) -> dict[str, Any]:
        """The detector's settings, validated by its type's settings model (strict types)."""
        from ..detectors.base import DETECTORS
        from ..validation import describe_validation_error

        kind = info.data.get("kind")
        if kind is None or "type" in value or "name" in value:
            return value  # the kind's own error, or the one of _mics
        detector_type = "co2" if kind == "co2" else "sound"
        model = DETECTORS.settings_model(detector_type)
        try:
            model.model_validate({**value, "type": detector_type, "name": "sensor"})
        except ValidationError as exc:
            raise ValueError(describe_validation_error(exc, "", model)) from None
        return value

    @property
    def detector_type(self) -> str:
        """``co2`` or ``sound``: the detector type this sensor feeds."""
        return "co2" if self.kind == "co2" else "sound"


def plume_ppm(distance_m: np.ndarray | float, source: Co2SourceSpec, t_s: float) -> np.ndarray:
    """The CO2 excess (ppm) of one breathing source at ``distance_m`` after ``t_s`` seconds."""
    r = np.maximum(np.asarray(distance_m, dtype=float), R0_M)
    rise = source.rise_time_s
    build = 1.0 if rise == 0.0 else 1.0 - math.exp(-max(t_s, 0.0) / rise)
    return source.excess_ppm * R0_M / r * np.exp(-(r - R0_M) / source.decay_length_m) * build


#: Formants of an open vowel ("ah"): centre and bandwidth, Hz.
FORMANTS_HZ = ((700.0, 130.0), (1220.0, 150.0), (2600.0, 250.0))


def _vowel_gain(f_hz: float) -> float:
    """The vowel's spectral envelope at ``f_hz``: formant resonances over a -6 dB/octave tilt."""
    g = 0.02
    for centre, width in FORMANTS_HZ:
        g += 1.0 / (1.0 + ((f_hz - centre) / (0.5 * width)) ** 2)
    return g * min(1.0, 300.0 / f_hz)  # the glottal source falls at 6 dB per octave


def _calls(voice: VoiceSpec, t0: float, t1: float) -> list[tuple[float, float, int]]:
    """(start, end, index) of the calls overlapping [t0, t1)."""
    out = []
    first = (t0 - voice.first_call_s - voice.call_length_s) / voice.call_every_s
    k = max(0, int(math.floor(first)))
    while True:
        start = voice.first_call_s + k * voice.call_every_s
        if start >= t1:
            break
        end = start + voice.call_length_s
        if end > t0:
            out.append((start, end, k))
        k += 1
    return out


def voice_pressure(voice: VoiceSpec, t: np.ndarray, seed: int = 0) -> np.ndarray:
    """The voice at 1 m at times ``t`` (seconds, any order), full scale 1.

    Each call ``k`` has its own fundamental (drawn from ``f0_hz`` with a
    generator seeded by ``seed`` and ``k``), harmonics with 1/n amplitudes up
    to 3.4 kHz and a syllable envelope ``sin²(π·4 Hz·t)`` inside a Hann
    window over the call. The result is scaled to ``level_dbfs`` RMS.
    """
    t = np.asarray(t, dtype=float)
    out = np.zeros_like(t)
    if not len(t):
        return out
    amp = 10.0 ** (voice.level_dbfs / 20.0) * math.sqrt(2.0)
    for start, end, k in _calls(voice, float(t.min()), float(t.max()) + 1e-9):
        inside = (t >= start) & (t < end)
        if not inside.any():
            continue
        rng = np.random.default_rng([seed, k])
        f0 = float(rng.uniform(*voice.f0_hz))
        tc = t[inside] - start
        n_harm = max(1, int(3400.0 // f0))
        phases = rng.uniform(0.0, 2 * math.pi, n_harm)
        wave = np.zeros_like(tc)
        norm = 0.0
        for n in range(1, n_harm + 1):
            a = _vowel_gain(n * f0)
            wave += a * np.sin(2 * math.pi * n * f0 * tc + phases[n - 1])
            norm += 0.5 * a * a
        envelope = np.sin(math.pi * tc / (end - start)) ** 2 * (
            0.3 + 0.7 * np.sin(math.pi * 4.0 * tc) ** 2
        )
        out[inside] = amp * wave / math.sqrt(norm) * envelope
    return out


def mic_block(
    sensor: LifeSensorSpec,
    mic_positions_map: np.ndarray,
    sources: list[tuple[np.ndarray, VoiceSpec, Integer]],
    t0: Number,
    rng: np.random.Generator,
) -> np.ndarray:
    """One block (n, channels) of float32 audio: each source delayed and spread to each mic.

    Args:
        sensor: The microphone spec (rate, block length, noise).
        mic_positions_map: (channels, 3) microphone positions in ``map``.
        sources: (mouth position in map, voice, seed) of every calling object.
        t0: Stamp of the block's first sample.
        rng: Noise generator.
    """
    n = int(round(sensor.block_s * sensor.sample_rate_hz))
    t = t0 + np.arange(n) / float(sensor.sample_rate_hz)
    noise = 10.0 ** (sensor.noise_dbfs / 20.0)
    out = rng.normal(0.0, noise, (n, len(mic_positions_map)))
    for mouth, voice, seed in sources:
        for i, mic in enumerate(mic_positions_map):
            r = max(float(np.linalg.norm(mic - mouth)), 0.1)
            out[:, i] += voice_pressure(voice, t - r / SPEED_OF_SOUND_M_S, seed) / r
    return np.clip(out, -1.0, 1.0).astype(np.float32)
