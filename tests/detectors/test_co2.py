"""The CO2 detector (thesis 7.1): a rise above the running baseline, the rise rate, bad input."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from victimfusion.detectors import Co2Detector, ScalarSample, build_detectors
from victimfusion.errors import ConfigError, DetectorError
from victimfusion.geometry.transforms import Transform
from victimfusion.runtime.detect_stage import DetectorStage

POSE = Transform(np.array([1.0, 2.0, 0.4]), np.array([0.0, 0.0, 0.0, 1.0]))


def co2(**settings) -> Co2Detector:
    [d] = build_detectors({"co2_front": {"type": "co2", **settings}})
    assert isinstance(d, Co2Detector)
    return d


def sample(t: float, ppm: float) -> ScalarSample:
    return ScalarSample(stamp=t, value=ppm, sensor="co2_front", pose=POSE)


def feed(d: Co2Detector, series: list[tuple[float, float]]):
    return [d.detect(sample(t, v)) for t, v in series]


def test_a_step_above_the_baseline_is_found_at_the_sensor_with_the_range_as_radius():
    d = co2(max_range_m=2.5, threshold_ppm=250.0, warmup_s=10.0)
    ambient = [(t * 0.5, 420.0) for t in range(60)]  # 30 s of ambient air at 2 Hz
    out = feed(d, ambient)
    assert all(b is None for b in out[:20])  # the warm-up learns the baseline
    assert all(b is not None and not b.features for b in out[20:])  # looked, saw nothing
    assert d.baseline_ppm == pytest.approx(420.0)
    high = feed(d, [(30.0 + 0.5 * k, 420.0 + 300.0) for k in range(10)])
    assert all(len(b.features) == 1 for b in high)
    f = high[-1].features[0]
    assert f.position == (1.0, 2.0, 0.4) and f.radius == 2.5  # at the sensor (7.1)
    assert high[-1].sensor.fov.kind == "sphere" and high[-1].sensor.fov.radius == 2.5
    assert d.baseline_ppm == pytest.approx(420.0)  # the plume is not learnt as ambient


def test_below_the_threshold_nothing_unless_it_rises_fast():
    slow = co2(threshold_ppm=250.0, rise_rate_ppm_s=5.0, min_excess_ppm=80.0, warmup_s=5.0)
    feed(slow, [(0.5 * k, 500.0) for k in range(20)])
    # 150 ppm above the baseline, reached at 1 ppm/s: no alarm
    out = feed(slow, [(10.0 + 0.5 * k, 500.0 + min(150.0, 0.5 * k)) for k in range(400)])
    assert not any(b.features for b in out)
    fast = co2(threshold_ppm=250.0, rise_rate_ppm_s=5.0, min_excess_ppm=80.0, warmup_s=5.0)
    feed(fast, [(0.5 * k, 500.0) for k in range(20)])
    # the same 150 ppm at 10 ppm/s: the rise rate gives the alarm at >= 80 ppm excess
    out = feed(fast, [(10.0 + 0.5 * k, 500.0 + min(150.0, 5.0 * k)) for k in range(40)])
    first = next(i for i, b in enumerate(out) if b.features)
    assert 5.0 * first >= 80.0 and 5.0 * first < 150.0
    assert fast.rise_rate() >= 0.0


def test_the_baseline_follows_a_slow_ambient_drift_without_alarm():
    d = co2(baseline_time_constant_s=120.0, threshold_ppm=200.0, warmup_s=10.0)
    rng = np.random.default_rng(1)
    # +60 ppm per minute for 10 minutes (a room filling slowly), 10 ppm sensor noise
    series = [(t, 420.0 + 1.0 * t + rng.normal(0, 10)) for t in np.arange(0, 600, 0.5)]
    out = feed(d, series)
    assert not any(b is not None and b.features for b in out)
    assert d.baseline_ppm == pytest.approx(420.0 + 600.0 - 120.0, abs=40.0)  # lags by tau


@settings(max_examples=25, deadline=None)
@given(ambient=st.floats(300.0, 5000.0), rise=st.floats(300.0, 5000.0))
def test_any_ambient_level_and_a_large_enough_step_alarm(ambient, rise):
    d = co2(threshold_ppm=250.0, warmup_s=5.0)
    feed(d, [(0.5 * k, ambient) for k in range(20)])
    out = feed(d, [(10.0 + 0.5 * k, ambient + rise) for k in range(4)])
    assert all(b.features for b in out)


@pytest.mark.parametrize("value", [math.nan, math.inf, -5.0, 2e6, "420"])
def test_bad_readings_are_named_errors(value):
    with pytest.raises(DetectorError, match="co2 sample of 'co2_front' at stamp 1.0"):
        ScalarSample(stamp=1.0, value=value, sensor="co2_front")


def test_a_bad_reading_in_a_stream_is_reported_and_the_stage_goes_on():
    class Bad:  # a sample object made without ScalarSample's checks, holding NaN
        stamp, sensor, pose, value, raycaster = 3.0, "co2_front", POSE, math.nan, None

        def has(self, kind):
            return kind == "co2"

    d = co2(warmup_s=0.0)
    stage = DetectorStage({"co2_front": [d]})
    good = stage.process("bag#1", sample(1.0, 420.0))
    assert [i.message.feature_type for i in good if i.message is not None] == ["co2"]
    bad = stage.process("bag#2", Bad())
    assert len(bad) == 1 and bad[0].message is None
    assert "co2_front" in bad[0].error and "nan ppm" in bad[0].error
    later = stage.process("bag#3", sample(4.0, 900.0))
    assert later[-1].message.features  # the baseline survived the bad reading
    assert stage.counts["co2_front"] == {"runs": 2, "errors": 1}


def test_settings_are_validated():
    with pytest.raises(ConfigError, match="detectors.c.threshold_ppm"):
        build_detectors({"c": {"type": "co2", "threshold_ppm": -1}})
    with pytest.raises(ConfigError, match="detectors.c.radius"):
        build_detectors({"c": {"type": "co2", "radius": 2}})
