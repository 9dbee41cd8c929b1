"""Cost per sample of the detectors that are not cameras (thesis 7.1): CO2 and sound.

A CO2 sensor gives a reading a second or two; a microphone array a block of
audio every 0.25 s (16 kHz, 4000 samples per channel). The budget of a
detector is the time between two samples: 500 ms for CO2 at 2 Hz, 250 ms for
sound blocks of 0.25 s. Rows:

* ``co2``: one reading (baseline EMA, rise-rate fit over the window).
* ``sound, 1 mic``: a voice block, band-pass + noise floor, feature at the sensor.
* ``sound, 2 mics (no map)``: + GCC-PHAT bearing, feature at the default distance.
* ``sound, 2 mics + map``: + the bearing ray cast through a 20 m x 20 m grid.
* baseline ``heat (160x120)``: the thesis' heat detector on one thermal frame
  with a map (the cheapest camera detector; the thermal camera runs at
  120 Hz), measured in the same run.

Times are CPU time of this thread (``time.thread_time``), mean and worst
over the samples, so other processes on a shared machine inflate them less.

Run:  python3 benchmarks/bench_life_detectors.py [--samples N]
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

from victimfusion.detectors import AudioBlock, Frame, ScalarSample, build_detector
from victimfusion.geometry.camera import PinholeCamera
from victimfusion.geometry.grid import OccupancyGrid
from victimfusion.geometry.raycast import GridRayCaster
from victimfusion.geometry.thermal import celsius_to_raw
from victimfusion.geometry.transforms import Transform
from victimfusion.sim.life_signs import SPEED_OF_SOUND_M_S, VoiceSpec, voice_pressure

FS = 16000
BLOCK = 4000
MICS = np.array([[0.0, 0.15, 0.0], [0.0, -0.15, 0.0]])


def _time(fn, samples) -> tuple[float, float]:
    times = []
    for s in samples:
        t0 = time.thread_time()
        fn(s)
        times.append((time.thread_time() - t0) * 1e3)
    return statistics.fmean(times), max(times)


def _caster() -> GridRayCaster:
    cells = np.zeros((400, 400), dtype=np.int8)
    cells[:, 250] = 100  # a wall 2.5 m ahead of the sensor at (10, 10)
    cells[0, :] = cells[-1, :] = cells[:, 0] = cells[:, -1] = 100
    return GridRayCaster(OccupancyGrid(cells, 0.05), floor=0.0, ceiling=2.5)


def _audio(n: int, channels: int, rng) -> list[np.ndarray]:
    voice = VoiceSpec(call_every_s=1.0, call_length_s=1.0, first_call_s=0.0)
    source = np.array([12.0, 11.0, 0.4])
    mics = np.array([10.0, 10.0, 0.4]) + MICS[:channels]
    out = []
    for k in range(n):
        t = k * 0.25 + np.arange(BLOCK) / FS
        x = rng.normal(0.0, 1e-3, (BLOCK, channels))
        for i, m in enumerate(mics):
            r = float(np.linalg.norm(m - source))
            x[:, i] += voice_pressure(voice, t - r / SPEED_OF_SOUND_M_S) / r
        out.append((x * 32767).astype(np.int16))
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=400, help="samples per row")
    args = parser.parse_args()
    n = args.samples
    rng = np.random.default_rng(0)
    pose = Transform(np.array([10.0, 10.0, 0.4]), np.array([0.0, 0.0, 0.0, 1.0]))
    caster = _caster()
    rows = []

    co2 = build_detector({"type": "co2", "name": "co2", "warmup_s": 0.0})
    readings = [ScalarSample(stamp=0.5 * k, value=450.0 + (600.0 if k > n // 2 else 0.0)
                             + rng.normal(0, 5), pose=pose) for k in range(n)]
    rows.append(("co2 (one reading)", 500.0, *_time(co2.detect, readings)))

    for label, channels, raycaster in (
        ("sound, 1 mic (block 0.25 s)", 1, None),
        ("sound, 2 mics, no map", 2, None),
        ("sound, 2 mics + map ray cast", 2, caster),
    ):
        det = build_detector({"type": "sound", "name": "mic", "warmup_s": 0.0})
        blocks = [AudioBlock(stamp=0.25 * k, samples=x, sample_rate_hz=FS,
                             mic_positions=MICS[:channels], pose=pose, raycaster=raycaster)
                  for k, x in enumerate(_audio(n, channels, rng))]
        det.detect(blocks[0])
        found = sum(bool(det.detect(b).features) for b in blocks[1:])
        det.reset()
        rows.append((f"{label} [{found}/{n - 1} voiced]", 250.0, *_time(det.detect, blocks)))

    heat = build_detector({"type": "heat", "name": "heat"})
    cam = PinholeCamera.from_fov(160, 120, 48.0, name="thermal")
    frames = []
    for k in range(n):
        img = np.full((120, 160), celsius_to_raw(20.0), np.uint16)
        img[50:70, 70 + k % 10:90 + k % 10] = celsius_to_raw(36.0)
        frames.append(Frame(stamp=k / 120, camera=cam, pose=pose, thermal=img, sensor="thermal",
                            raycaster=caster))
    rows.append(("baseline: heat, 160x120 + map", 1000.0 / 120, *_time(heat.detect, frames)))

    print(f"Detector cost per sample, {n} samples per row (CPU ms of this thread)")
    print(f"{'detector':48s} {'budget':>9s} {'mean':>8s} {'worst':>8s} {'share':>7s}")
    for label, budget, mean, worst in rows:
        print(f"{label:48s} {budget:7.1f}ms {mean:7.3f}ms {worst:7.3f}ms "
              f"{100 * mean / budget:6.2f}%")


if __name__ == "__main__":
    main()
