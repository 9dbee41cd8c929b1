"""CO2 detection: a concentration above the running ambient baseline (thesis 7.1).

A person breathes out about 4 % CO2; in a closed void under rubble the
concentration near a victim rises well above the ambient 400-1000 ppm. The
detector keeps a running ambient **baseline** (an exponential moving average
of the readings with time constant ``baseline_time_constant_s``; readings
below the baseline pull it down ten times faster, and while the detector
reports CO2 the baseline holds still, so a victim's plume is not learnt as
the new ambient) and reports CO2 when

* the excess over the baseline reaches ``threshold_ppm``, or
* the concentration rises at least ``rise_rate_ppm_s`` (the slope of a
  least-squares line over the last ``rise_window_s`` seconds) while the
  excess is at least ``min_excess_ppm`` (an early alarm as the robot drives
  into a plume).

A CO2 sensor has no direction: its field of view is a ``sphere`` of its
effective range (``max_range_m``) and the feature sits at the sensor's
position with that range as its radius, as the thesis suggests for sensors
without direction (7.1). The first ``warmup_s`` seconds only learn the
baseline (the runs are skipped: no batch).
"""

from __future__ import annotations

import math
from collections import deque
from typing import Any, Literal

import numpy as np
from pydantic import Field

from ..errors import DetectorError
from ..messages import Feature, SphereFov
from ..settings.types import Integer, Number
from .base import Detection, SampleDetector, SensorSettings, register_detector

__all__ = ["Co2Detector", "Co2Settings"]


class Co2Settings(SensorSettings):
    """Settings of the CO2 detector.

    Attributes:
        max_range_m: The sensor's effective range: the radius of its sphere
            view and of its features (default 2.5 m).
        baseline_time_constant_s: Time constant of the ambient baseline's
            moving average, seconds (default 300).
        threshold_ppm: Excess over the baseline that is reported (default 250).
        rise_rate_ppm_s: A rise at least this fast (ppm/s) is reported early ...
        min_excess_ppm: ... once the excess reaches this (default 80).
        rise_window_s: Seconds of readings the rise rate is fitted over (default 10).
        warmup_s: Seconds that only learn the baseline (default 10).
    """

    type: Literal["co2"] = Field(
        default="co2",
        description="The detector type (the registry key: color, face, co2, ...).",
    )
    feature_type: str = Field(
        default="co2", pattern=r"^[a-z][a-z0-9_]*$",
        description="The feature type it publishes (face, heat, ...); Table 5.1's \"name of the "
        "detected feature\".",
    )
    min_range_m: Number = Field(
        default=0.0, ge=0.0,
        description="Near plane of the field of view in the batch (4.3.2).",
    )
    max_range_m: Number = Field(
        default=2.5, gt=0.0, le=50.0,
        description="The sensor's effective range: the radius of its sphere view and of its "
        "features (default 2.5 m).",
    )
    probability_seen: Number = Field(
        default=0.65, gt=0.0, lt=1.0,
        description="P_seen of the sensor model (eq. 4.19).",
    )
    probability_unseen: Number = Field(
        default=0.45, gt=0.0, lt=1.0,
        description="P_unseen of the sensor model (eq. 4.20).",
    )
    baseline_time_constant_s: Number = Field(
        default=300.0, gt=0.0, le=86400.0,
        description="Time constant of the ambient baseline's moving average, seconds (default "
        "300).",
    )
    threshold_ppm: Number = Field(
        default=250.0, gt=0.0, le=100000.0,
        description="Excess over the baseline that is reported (default 250).",
    )
    rise_rate_ppm_s: Number = Field(
        default=5.0, gt=0.0, le=10000.0,
        description="A rise at least this fast (ppm/s) is reported early ...",
    )
    min_excess_ppm: Number = Field(
        default=80.0, ge=0.0, le=100000.0,
        description="... once the excess reaches this (default 80).",
    )
    rise_window_s: Number = Field(
        default=10.0, gt=0.0, le=600.0,
        description="Seconds of readings the rise rate is fitted over (default 10).",
    )
    warmup_s: Number = Field(
        default=10.0, ge=0.0, le=3600.0,
        description="Seconds that only learn the baseline (default 10).",
    )
    annotation_color_bgr: tuple[Integer, Integer, Integer] = Field(
        default=(160, 160, 160),
        description="Colour of the ellipses in the annotated image (Figures 4.7-4.15).",
    )


@register_detector
class Co2Detector(SampleDetector):
    """CO2 above the running ambient baseline, or rising fast (see the module)."""

    type_name = "co2"
    settings_model = Co2Settings
    settings: Co2Settings
    inputs = ("co2",)

    def __init__(self, settings: Co2Settings) -> None:
        super().__init__(settings)
        self.reset()

    def reset(self) -> None:
        """Forget the baseline, the history and the last run."""
        super().reset()
        self.baseline_ppm: float | None = None
        self._start: float | None = None
        self._last_stamp: float | None = None
        self._history: deque[tuple[float, float]] = deque()
        self._reporting = False

    def rise_rate(self) -> float:
        """The slope (ppm/s) of a least-squares line over the recent readings (0 with < 3)."""
        if len(self._history) < 3:
            return 0.0
        t, c = np.array(self._history, dtype=float).T
        t = t - t.mean()
        denom = float(t @ t)
        return float(t @ (c - c.mean()) / denom) if denom > 0.0 else 0.0

    def process(self, sample: Any) -> Detection | None:
        """One reading → a batch with one feature at the sensor (or none), or None (skipped).

        Raises:
            DetectorError: the sample holds no ``co2`` reading, or a NaN one.
        """
        if not sample.has("co2"):
            raise DetectorError(
                f"detector {self.name!r} (co2) needs a co2 reading (ScalarSample kind 'co2'); "
                f"the sample of {sample.sensor!r} at stamp {sample.stamp} has none"
            )
        s = self.settings
        t, ppm = float(sample.stamp), float(sample.value)
        if not (math.isfinite(t) and math.isfinite(ppm)):
            raise DetectorError(
                f"detector {self.name!r} (co2): reading {ppm} ppm at stamp {t} of "
                f"{sample.sensor!r} is not a finite number; accepted: finite ppm and stamp"
            )
        if self._last_stamp is not None and t < self._last_stamp:
            self.reset()  # the stream went back in time (a new recording)
        dt = 0.0 if self._last_stamp is None else t - self._last_stamp
        self._last_stamp = t
        self._history.append((t, ppm))
        while self._history and self._history[0][0] < t - s.rise_window_s:
            self._history.popleft()
        if self.baseline_ppm is None:
            self.baseline_ppm, self._start = ppm, t
        assert self._start is not None
        excess = ppm - self.baseline_ppm
        rate = self.rise_rate()
        warming = t - self._start < s.warmup_s
        found = not warming and (
            excess >= s.threshold_ppm or (rate >= s.rise_rate_ppm_s and excess >= s.min_excess_ppm)
        )
        if not found:
            # Running ambient baseline: an EMA with dt-dependent weight; below it, 10x faster.
            tau = s.baseline_time_constant_s / (10.0 if excess < 0.0 else 1.0)
            if warming:
                tau = min(tau, max(s.warmup_s, 1e-3) / 3.0)
            self.baseline_ppm += (1.0 - math.exp(-dt / tau)) * (ppm - self.baseline_ppm)
        self._reporting = found
        if warming or not self._due(t):
            return None
        self._last_run = t
        position = tuple(float(c) for c in sample.pose.position)
        features = [Feature(position=position, radius=s.max_range_m)] if found else []
        batch = self.batch(sample, SphereFov(radius=s.max_range_m), features)
        return Detection(
            detector=s.name, batch=batch, blobs=(), color_bgr=s.annotation_color_bgr, image=None
        )
