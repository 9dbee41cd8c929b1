"""The sound detector (thesis 7.1): voice vs noise, GCC-PHAT bearing, placement, bad input."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from victimfusion.detectors import AudioBlock, SoundDetector, build_detectors
from victimfusion.detectors.sound import array_bearing, gcc_phat
from victimfusion.errors import DetectorError
from victimfusion.geometry.grid import OccupancyGrid
from victimfusion.geometry.raycast import GridRayCaster
from victimfusion.geometry.transforms import Transform
from victimfusion.runtime.detect_stage import DetectorStage
from victimfusion.sim.life_signs import SPEED_OF_SOUND_M_S, VoiceSpec, voice_pressure

FS = 16000
BLOCK = 4000  # 0.25 s
MICS = np.array([[0.0, 0.15, 0.0], [0.0, -0.15, 0.0]])  # a pair across the robot (y left)
VOICE = VoiceSpec(level_dbfs=-20.0, call_every_s=1.0, call_length_s=1.0, first_call_s=0.0)


def sound(**settings) -> SoundDetector:
    [d] = build_detectors({"mic": {"type": "sound", "warmup_s": 1.0, **settings}})
    assert isinstance(d, SoundDetector)
    return d


def block(t0, x, pose=None, mics=MICS, raycaster=None, rate=FS):
    return AudioBlock(stamp=t0, samples=x, sample_rate_hz=rate, mic_positions=mics,
                      sensor="mic", pose=pose or Transform.identity(), raycaster=raycaster)


def noise(rng, n=BLOCK, ch=2, dbfs=-50.0):
    return rng.normal(0.0, 10 ** (dbfs / 20), (n, ch)).astype(np.float32)


def heard(source, t0, mics_map, rng, dbfs=-50.0):
    """A block at the mics from a voice at ``source`` (map), with noise."""
    t = t0 + np.arange(BLOCK) / FS
    out = noise(rng, ch=len(mics_map), dbfs=dbfs).astype(float)
    for i, m in enumerate(mics_map):
        r = float(np.linalg.norm(m - source))
        out[:, i] += voice_pressure(VOICE, t - r / SPEED_OF_SOUND_M_S) / r
    return out.astype(np.float32)


def warm(d, rng, pose=None, ch=2, t_end=2.0):
    t = 0.0
    while t < t_end:
        d.detect(block(t, noise(rng, ch=ch), pose=pose, mics=MICS[:ch]))
        t += 0.25
    return t


def test_a_voice_is_found_and_noise_of_the_same_loudness_is_not():
    rng = np.random.default_rng(0)
    d = sound()
    t = warm(d, rng)
    voice = heard(np.array([3.0, 0.0, 0.0]), 0.1, MICS, rng)
    loud_noise = noise(rng, dbfs=20 * math.log10(float(np.std(voice))))  # same RMS, broadband
    b_noise = d.detect(block(t, loud_noise))
    b_voice = d.detect(block(t + 0.25, voice))
    assert b_noise is not None and not b_noise.features
    assert b_voice is not None and len(b_voice.features) == 1
    assert b_voice.sensor.fov.kind == "sphere" and b_voice.sensor.fov.radius == 6.0
    quiet = d.detect(block(t + 0.5, noise(rng)))
    assert not quiet.features


def test_the_noise_floor_follows_a_louder_room():
    rng = np.random.default_rng(1)
    d = sound(noise_time_constant_s=2.0)
    t = warm(d, rng)
    floor0 = d.noise_floor_db
    hits = []
    for _ in range(80):  # 20 s of noise 15 dB louder: one onset at most, then learnt
        hits.append(bool(d.detect(block(t, noise(rng, dbfs=-35.0))).features))
        t += 0.25
    assert d.noise_floor_db > floor0 + 12.0
    assert not any(hits[12:])


@pytest.mark.parametrize("bearing_deg", [-60.0, -25.0, 0.0, 10.0, 45.0, 70.0])
def test_tdoa_bearing_within_a_few_degrees_at_known_geometry(bearing_deg):
    rng = np.random.default_rng(2)
    d = sound(default_distance_m=3.0)
    t = warm(d, rng)
    a = math.radians(bearing_deg)
    source = 4.0 * np.array([math.cos(a), math.sin(a), 0.0])  # map = body (identity pose)
    b = d.detect(block(t, heard(source, 0.1, MICS, rng)))
    assert len(b.features) == 1
    direction = d.last_direction
    got = math.degrees(math.atan2(direction[1], direction[0]))
    assert got == pytest.approx(bearing_deg, abs=3.0)
    f = b.features[0]  # no map: at default_distance_m along the ray
    assert np.linalg.norm(np.array(f.position)) == pytest.approx(3.0, abs=1e-6)
    assert f.radius == pytest.approx(max(0.25, 3.0 * math.tan(math.radians(8.0))))


@settings(max_examples=20, deadline=None)
@given(tau=st.floats(-0.0008, 0.0008))
def test_gcc_phat_finds_a_known_delay(tau):
    rng = np.random.default_rng(3)
    t = np.arange(BLOCK) / FS
    x0 = voice_pressure(VOICE, t) + rng.normal(0, 1e-3, BLOCK)
    x1 = voice_pressure(VOICE, t - tau) + rng.normal(0, 1e-3, BLOCK)
    got = gcc_phat(x0, x1, FS, 0.3 / SPEED_OF_SOUND_M_S, (300.0, 3400.0))
    assert got == pytest.approx(tau, abs=1.5 / FS)


def test_bearing_geometry_and_the_front_side():
    # delay 0: broadside, straight ahead (x); the sound reached mic 1 (right) first: right side
    assert array_bearing(MICS[0], MICS[1], 0.0, 343.0) == pytest.approx([1.0, 0.0, 0.0])
    right = array_bearing(MICS[0], MICS[1], -0.3 / 343.0, 343.0)
    assert right == pytest.approx([0.0, -1.0, 0.0], abs=1e-6)


def test_the_bearing_ray_is_cast_through_the_map_like_heat():
    # a wall 2 m ahead of a robot at (1, 1) facing +x; the voice behind it at 3 m
    cells = np.zeros((60, 60), dtype=np.int8)
    cells[:, 30] = 100  # a wall at x = 1.5 m .. 1.55 m
    grid = OccupancyGrid(cells, resolution=0.05)
    caster = GridRayCaster(grid, floor=0.0, ceiling=2.5)
    pose = Transform(np.array([0.5, 1.5, 0.4]), np.array([0.0, 0.0, 0.0, 1.0]))
    rng = np.random.default_rng(4)
    d = sound()
    t = warm(d, rng, pose=pose)
    mics_map = pose.apply(MICS)
    b = d.detect(block(t, heard(np.array([2.5, 1.5, 0.4]), 0.1, mics_map, rng), pose=pose,
                       raycaster=caster))
    [f] = b.features
    assert f.position[0] == pytest.approx(1.5, abs=0.06)  # on the wall, as heat would be
    assert f.position[1] == pytest.approx(1.5, abs=0.15)


def test_one_microphone_gives_a_sphere_feature_at_the_sensor():
    rng = np.random.default_rng(5)
    d = sound(max_range_m=5.0)
    pose = Transform(np.array([2.0, 1.0, 0.3]), np.array([0.0, 0.0, 0.0, 1.0]))
    t = warm(d, rng, pose=pose, ch=1)
    x = heard(np.array([4.0, 1.0, 0.3]), 0.1, pose.apply(MICS[:1]), rng)
    [f] = d.detect(block(t, x, pose=pose, mics=MICS[:1])).features
    assert f.position == (2.0, 1.15, 0.3) and f.radius == 5.0  # at the microphone


@pytest.mark.parametrize(
    ("samples", "rate", "message"),
    [
        (np.zeros((BLOCK, 2), dtype=np.uint8), FS, "dtype uint8 with shape (4000, 2) is not"),
        (np.zeros((BLOCK, 2, 1), dtype=np.int16), FS, "is not accepted"),
        (np.full((BLOCK, 2), np.nan, dtype=np.float32), FS, "NaN or infinity"),
        ([0.0, 1.0], FS, "expected a numpy array, got list"),
        (np.zeros((BLOCK, 2), dtype=np.int16), 100, "sample_rate_hz = 100"),
    ],
)
def test_bad_audio_is_a_named_error(samples, rate, message):
    with pytest.raises(DetectorError, match="audio block of 'mic' at stamp 0.0") as err:
        block(0.0, samples, rate=rate)
    assert message in str(err.value)


def test_a_wrong_sample_rate_is_reported_and_the_stage_goes_on():
    rng = np.random.default_rng(6)
    d = sound(sample_rate_hz=FS)
    stage = DetectorStage({"mic": [d]})
    warm(d, rng)
    out = stage.process("bag#9", block(5.0, noise(rng, n=2000), rate=8000))
    assert out[0].error and "sample rate 8000 Hz" in out[0].error
    assert "sample_rate_hz 16000" in out[0].error
    out = stage.process("bag#10", block(5.25, noise(rng)))
    assert out[-1].message is not None and out[-1].message.feature_type == "sound"
    low = sound()
    with pytest.raises(DetectorError, match="cannot carry the band 300.0-3400.0 Hz"):
        low.detect(block(0.0, noise(rng, n=1000), rate=4000))
    assert stage.counts["mic"]["errors"] == 1
