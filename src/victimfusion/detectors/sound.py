"""Sound detection: a human voice above the noise floor, and its bearing (thesis 7.1).

A conscious victim calls for help. The detector band-passes each audio block
to the voice band (``band_hz``, default 300-3400 Hz, the telephone band that
carries speech; a Butterworth filter from :func:`scipy.signal.butter` whose
state runs on from block to block) and compares the band energy with a
running **noise floor** (in dB: it falls at once to a quieter block and rises
with time constant ``noise_time_constant_s``, and holds still while a voice
is heard). A voice is reported when the band level is ``snr_db`` above the
floor and at least ``min_band_fraction`` of the block's energy lies in the
band (a door slam or a motor's broadband noise does not).

The field of view is a ``sphere`` of ``max_range_m``. Where the feature goes:

* **one microphone** (or microphones at one place): at the sensor's position
  with the range as its radius, like the CO2 detector;
* **two microphones** (the first two channels of the block): the time
  difference of arrival from GCC-PHAT (:func:`gcc_phat`, the cross-power
  spectrum whitened to its phase, weighted to the voice band) gives the angle
  to the array's axis, ``cos θ = -c·τ / d`` (far field; τ = t₁ - t₀, d the
  spacing, c ``speed_of_sound_m_s``). A pair of microphones cannot tell front
  from back: the bearing is taken on the side the sensor's x axis faces. The
  ray is cast through the occupancy map like a heat blob's (4.1.2,
  :func:`~victimfusion.detectors.placement.place_along_rays`); its hit places
  the feature, with radius ``distance · tan(bearing_sigma_deg)`` (at least
  ``min_radius_m``). Without a hit, ``default_distance_m`` along the ray, but
  only where the map says something can be: a ray that leaves the map first
  places nothing, one that enters unexplored cells first places the voice
  where they begin.
"""

from __future__ import annotations

import math
from typing import Any, Literal

import numpy as np
from pydantic import Field, model_validator

from ..errors import DetectorError, VictimFusionError
from ..messages import Feature, SphereFov
from ..settings.types import Integer, Number
from .base import Detection, SampleDetector, SensorSettings, register_detector
from .placement import place_along_rays

__all__ = ["SoundDetector", "SoundSettings", "array_bearing", "band_levels", "gcc_phat"]


class SoundSettings(SensorSettings):
    """Settings of the sound (voice) detector.

    Attributes:
        band_hz: The voice band [low, high] in Hz (default 300-3400).
        filter_order: Order of the Butterworth band-pass (default 4).
        snr_db: Band level above the noise floor that is reported (default 10 dB).
        min_band_fraction: Share of the block's energy that must lie in the band.
        noise_time_constant_s: Time constant of the noise floor's rise, seconds.
        warmup_s: Seconds that only learn the noise floor (no batch).
        sample_rate_hz: The stream's sample rate; a block of another rate is
            an error (None: any rate, the filter follows it).
        speed_of_sound_m_s: For the time difference of arrival (343 m/s at 20 °C).
        bearing_sigma_deg: Bearing uncertainty; gives the feature's radius.
        min_radius_m: The smallest radius of a feature on a bearing ray.
        default_distance_m: Distance along the ray where the cast finds no
            wall; None drops the feature.
        max_range_m: The range a voice is heard at: the sphere view's radius
            and the radius of a one-microphone feature (default 6 m).
    """

    type: Literal["sound"] = Field(
        default="sound",
        description="The detector type (the registry key: color, face, co2, ...).",
    )
    feature_type: str = Field(
        default="sound", pattern=r"^[a-z][a-z0-9_]*$",
        description="The feature type it publishes (face, heat, ...); Table 5.1's \"name of the "
        "detected feature\".",
    )
    min_range_m: Number = Field(
        default=0.0, ge=0.0,
        description="Near plane of the field of view in the batch (4.3.2).",
    )
    max_range_m: Number = Field(
        default=6.0, gt=0.0, le=100.0,
        description="The range a voice is heard at: the sphere view's radius and the radius of a"
        " one-microphone feature (default 6 m).",
    )
    probability_seen: Number = Field(
        default=0.65, gt=0.0, lt=1.0,
        description="P_seen of the sensor model (eq. 4.19).",
    )
    probability_unseen: Number = Field(
        default=0.45, gt=0.0, lt=1.0,
        description="P_unseen of the sensor model (eq. 4.20).",
    )
    band_hz: tuple[Number, Number] = Field(
        default=(300.0, 3400.0),
        description="The voice band [low, high] in Hz (default 300-3400).",
    )
    filter_order: Integer = Field(
        default=4, ge=1, le=10,
        description="Order of the Butterworth band-pass (default 4).",
    )
    snr_db: Number = Field(
        default=10.0, gt=0.0, le=100.0,
        description="Band level above the noise floor that is reported (default 10 dB).",
    )
    min_band_fraction: Number = Field(
        default=0.6, ge=0.0, le=1.0,
        description="Share of the block's energy that must lie in the band.",
    )
    noise_time_constant_s: Number = Field(
        default=10.0, gt=0.0, le=3600.0,
        description="Time constant of the noise floor's rise, seconds.",
    )
    warmup_s: Number = Field(
        default=1.0, ge=0.0, le=600.0,
        description="Seconds that only learn the noise floor (no batch).",
    )
    sample_rate_hz: Integer | None = Field(
        default=None, ge=1000, le=384000,
        description="The stream's sample rate; a block of another rate is an error (None: any "
        "rate, the filter follows it).",
    )
    speed_of_sound_m_s: Number = Field(
        default=343.0, ge=200.0, le=2000.0,
        description="For the time difference of arrival (343 m/s at 20 °C).",
    )
    bearing_sigma_deg: Number = Field(
        default=8.0, gt=0.0, lt=90.0,
        description="Bearing uncertainty; gives the feature's radius.",
    )
    min_radius_m: Number = Field(
        default=0.25, gt=0.0, le=10.0,
        description="The smallest radius of a feature on a bearing ray.",
    )
    default_distance_m: Number | None = Field(
        default=3.0, gt=0.0,
        description="Distance along the ray where the cast finds no wall; None drops the "
        "feature.",
    )
    annotation_color_bgr: tuple[Integer, Integer, Integer] = Field(
        default=(255, 200, 0),
        description="Colour of the ellipses in the annotated image (Figures 4.7-4.15).",
    )

    @model_validator(mode="after")
    def _band(self) -> SoundSettings:
        lo, hi = self.band_hz
        if not 0.0 < lo < hi:
            raise ValueError(f"band_hz = {list(self.band_hz)}: needs 0 < low < high (Hz)")
        if self.sample_rate_hz is not None and hi >= self.sample_rate_hz / 2:
            raise ValueError(
                f"band_hz high {hi} Hz must lie below the Nyquist frequency "
                f"{self.sample_rate_hz / 2} Hz of sample_rate_hz {self.sample_rate_hz}"
            )
        return self


def band_levels(
    x: np.ndarray, sos: np.ndarray, zi: np.ndarray | None
) -> tuple[float, float, np.ndarray]:
    """(band power, total power, filter state) of a float block (n, channels).

    Powers are mean squares over samples and channels; the mean of each
    channel is removed from the total (a DC offset is no sound).
    """
    from scipy import signal  # imported when first needed: it takes a second to load

    if zi is None:
        zi = np.zeros((sos.shape[0], 2, x.shape[1]))
    y, zf = signal.sosfilt(sos, x, axis=0, zi=zi)
    band = float(np.mean(y * y))
    centred = x - x.mean(axis=0)
    total = float(np.mean(centred * centred))
    return band, total, zf


def gcc_phat(
    x0: np.ndarray,
    x1: np.ndarray,
    sample_rate_hz: float,
    max_tau_s: float,
    band_hz: tuple[float, float] | None = None,
    interp: int = 16,
) -> float:
    """The delay τ = t₁ - t₀ (s) of ``x1`` behind ``x0`` by GCC-PHAT.

    The cross-power spectrum X₁·X₀* is divided by its magnitude (phase
    transform), optionally zeroed outside ``band_hz``, and transformed back
    at ``interp`` times the sample rate; the peak within ±``max_tau_s`` is
    the delay (positive: the sound reached microphone 1 later).
    """
    n = len(x0) + len(x1)
    f0 = np.fft.rfft(x0, n=n)
    f1 = np.fft.rfft(x1, n=n)
    r = f1 * np.conj(f0)
    r /= np.abs(r) + 1e-15
    if band_hz is not None:
        freqs = np.fft.rfftfreq(n, d=1.0 / sample_rate_hz)
        r[(freqs < band_hz[0]) | (freqs > band_hz[1])] = 0.0
    cc = np.fft.irfft(r, n=interp * n)
    max_shift = max(1, min(int(interp * sample_rate_hz * max_tau_s) + 1, interp * n // 2))
    window = np.concatenate((cc[-max_shift:], cc[: max_shift + 1]))
    shift = int(np.argmax(window)) - max_shift
    return shift / float(interp * sample_rate_hz)


def array_bearing(
    mic0: np.ndarray, mic1: np.ndarray, tau_s: float, speed_m_s: float
) -> np.ndarray:
    """The unit direction (sensor body frame) to a far source from a pair's delay τ = t₁ - t₀.

    ``cos θ = -c·τ / d`` to the axis u = (mic1 - mic0) / d; of the cone of
    such directions, the one in the plane of u and the body x axis, on the
    side x faces (a pair has no front/back).
    """
    axis = np.asarray(mic1, dtype=float) - np.asarray(mic0, dtype=float)
    d = float(np.linalg.norm(axis))
    u = axis / d
    cos_t = float(np.clip(-speed_m_s * tau_s / d, -1.0, 1.0))
    front = np.array([1.0, 0.0, 0.0]) - u[0] * u
    if np.linalg.norm(front) < 1e-6:  # the axis is the x axis: take z for "front"
        front = np.array([0.0, 0.0, 1.0]) - u[2] * u
    front /= np.linalg.norm(front)
    return cos_t * u + math.sqrt(max(0.0, 1.0 - cos_t * cos_t)) * front


def _within_map(
    placed: tuple[np.ndarray, float] | None,
    centre: np.ndarray,
    direction: np.ndarray,
    raycaster: Any,
    max_range_m: float,
) -> tuple[np.ndarray, float] | None:
    """A bearing placed only where the map says something can be.

    Where the cast found no wall, :func:`place_along_rays` puts the voice
    ``default_distance_m`` along the ray. If the ray leaves the map (its
    border) before that, nothing is known to be there: no feature (a voice
    bearing through an open side must not make a possible victim outside the
    site). If it enters unexplored cells before that, the voice is put where
    they begin (something can be there). Without a map, as placed.
    """
    if placed is None or raycaster is None:
        return placed
    try:
        hit = raycaster.cast(np.asarray(centre, float), np.asarray(direction, float), max_range_m)
    except VictimFusionError:
        return placed
    kind = getattr(hit, "kind", None)
    kind = str(getattr(kind, "value", None) or getattr(kind, "name", None) or kind).lower()
    if hit is None or kind not in ("border", "unknown"):
        return placed
    distance = float(hit.distance)
    if distance >= placed[1]:
        return placed
    if kind == "border":
        return None
    unit = np.asarray(direction, float) / float(np.linalg.norm(direction))
    return np.asarray(centre, float) + unit * distance, distance


@register_detector
class SoundDetector(SampleDetector):
    """A voice above the noise floor; with two microphones its bearing (see the module)."""

    type_name = "sound"
    settings_model = SoundSettings
    settings: SoundSettings
    inputs = ("audio",)

    def __init__(self, settings: SoundSettings) -> None:
        super().__init__(settings)
        self.reset()

    def reset(self) -> None:
        """Forget the noise floor, the filter state and the last run."""
        super().reset()
        self.noise_floor_db: float | None = None
        self._start: float | None = None
        self._last_stamp: float | None = None
        self._filter: tuple[int, int, np.ndarray] | None = None  # rate, channels, sos
        self._zi: np.ndarray | None = None
        #: The last bearing (unit vector in map) and delay, for inspection and tests.
        self.last_direction: np.ndarray | None = None
        self.last_tau_s: float | None = None

    def _sos(self, rate: int, channels: int, where: str) -> np.ndarray:
        s = self.settings
        if self._filter is None or self._filter[:2] != (rate, channels):
            lo, hi = s.band_hz
            if hi >= rate / 2:
                raise DetectorError(
                    f"{where}: sample rate {rate} Hz cannot carry the band {lo}-{hi} Hz (the "
                    f"Nyquist frequency is {rate / 2} Hz); accepted: a rate above {2 * hi} Hz"
                )
            from scipy import signal

            sos = signal.butter(s.filter_order, (lo, hi), btype="bandpass", fs=rate, output="sos")
            self._filter = (rate, channels, sos)
            self._zi = None
        return self._filter[2]

    def process(self, sample: Any) -> Detection | None:
        """One audio block → a batch (a voice feature or none), or None (skipped).

        Raises:
            DetectorError: no audio in the sample, a sample rate other than
                ``sample_rate_hz``, a rate too low for the band.
        """
        s = self.settings
        where = f"detector {self.name!r} (sound), block of {sample.sensor!r} at {sample.stamp}"
        if not sample.has("audio"):
            raise DetectorError(f"{where}: needs an audio block (AudioBlock); got none")
        rate = int(sample.sample_rate_hz)
        if s.sample_rate_hz is not None and rate != s.sample_rate_hz:
            raise DetectorError(
                f"{where}: sample rate {rate} Hz; this detector is set to sample_rate_hz "
                f"{s.sample_rate_hz} (set the stream's rate in the config, or sample_rate_hz: null)"
            )
        x = sample.samples
        sos = self._sos(rate, x.shape[1], where)
        t = float(sample.stamp)
        if self._last_stamp is not None and t < self._last_stamp:
            self.reset()
            sos = self._sos(rate, x.shape[1], where)
        dt = 0.0 if self._last_stamp is None else t - self._last_stamp
        self._last_stamp = t
        band, total, self._zi = band_levels(x, sos, self._zi)
        level_db = 10.0 * math.log10(band + 1e-20)
        fraction = band / total if total > 0.0 else 0.0
        if self.noise_floor_db is None:
            self.noise_floor_db, self._start = level_db, t
        assert self._start is not None
        warming = t - self._start < s.warmup_s
        voice = (
            not warming
            and level_db - self.noise_floor_db >= s.snr_db
            and fraction >= s.min_band_fraction
        )
        if not voice:  # the running noise floor: down at once, up slowly
            if level_db < self.noise_floor_db:
                self.noise_floor_db = level_db
            else:
                a = 1.0 - math.exp(-dt / s.noise_time_constant_s)
                self.noise_floor_db += a * (level_db - self.noise_floor_db)
        if warming or not self._due(t):
            return None
        self._last_run = t
        features = [self._place(sample, x, rate)] if voice else []
        batch = self.batch(
            sample, SphereFov(radius=s.max_range_m), [f for f in features if f is not None]
        )
        return Detection(
            detector=s.name, batch=batch, blobs=(), color_bgr=s.annotation_color_bgr, image=None
        )

    def _place(self, sample: Any, x: np.ndarray, rate: int) -> Feature | None:
        """The feature of a voice: on the bearing ray (two microphones) or at the sensor."""
        s = self.settings
        mics = np.asarray(sample.mic_positions, dtype=float)
        centre_body = mics.mean(axis=0)
        centre = sample.pose.apply(centre_body)
        spacing = float(np.linalg.norm(mics[1] - mics[0])) if len(mics) >= 2 else 0.0
        if spacing < 1e-3:
            return Feature(position=tuple(float(c) for c in centre), radius=s.max_range_m)
        max_tau = spacing / s.speed_of_sound_m_s
        tau = gcc_phat(x[:, 0], x[:, 1], rate, max_tau, s.band_hz)
        direction = sample.pose.apply_vector(
            array_bearing(mics[0], mics[1], tau, s.speed_of_sound_m_s)
        )
        self.last_tau_s, self.last_direction = tau, direction
        placed = place_along_rays(
            centre, direction, sample.raycaster, s.max_range_m, s.default_distance_m
        )[0]
        placed = _within_map(placed, centre, direction, sample.raycaster, s.max_range_m)
        if placed is None:
            return None
        point, distance = placed
        radius = max(s.min_radius_m, distance * math.tan(math.radians(s.bearing_sigma_deg)))
        return Feature(position=tuple(float(c) for c in point), radius=radius)
