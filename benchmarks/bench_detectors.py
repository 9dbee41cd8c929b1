"""Milliseconds per frame of each detector, on one core, against the sensors' frame budgets.

The robot's sensors set the pace (DESIGN.md): the RGB-D camera gives 640x480
at 30 Hz (33.3 ms per frame), the thermal camera 160x120 at 120 Hz (8.3 ms).
Every detector runs on a realistic synthetic frame (the astronaut photo with
QR codes and a red patch, a wall with a recess in the depth image, warm and
hot blobs in the thermal image), with and without ``use_scaling`` (0.5), and
the totals per sensor are compared with the budget. A detector that runs at
``frame_rate`` F on a sensor of rate R costs ms · F / R per sensor frame on
average; the last column is that average for the proposed default settings
(``PROPOSED``). Note that a slow detector still takes its full time on the
frames it runs on: averaging only holds if frames are queued or the
detector runs in its own thread.

Run:  python3 benchmarks/bench_detectors.py [--frames N] [--threads T]
"""

from __future__ import annotations

import argparse
import statistics
import time

import cv2
import numpy as np
import segno
import skimage.data

from victimfusion.detectors import Frame, build_detector
from victimfusion.geometry.camera import PinholeCamera
from victimfusion.geometry.thermal import celsius_to_raw

RGBD_HZ, THERMAL_HZ = 30.0, 120.0

#: The proposed default configuration: (use_scaling, frame_rate in Hz or None).
PROPOSED = {"face": (True, 3.0), "qr": (False, 10.0)}

DETECTORS = {
    "rgbd": {
        "color": {"type": "color", "hue_min_deg": 340, "hue_max_deg": 20},
        "face": {"type": "face"},
        "hole": {"type": "hole"},
        "motion": {"type": "motion"},
        "qr": {"type": "qr"},
    },
    "thermal": {"heat": {"type": "heat"}},
}


def _qr(text: str, scale: int) -> np.ndarray:
    dark = np.array(list(segno.make_qr(text).matrix_iter(scale=scale, border=4)), dtype=bool)
    return np.where(dark, 0, 255).astype(np.uint8)


def rgbd_frames(n: int) -> list[Frame]:
    """Frames of a scene with a face, QR codes, a red patch, a hole and a moving patch."""
    camera = PinholeCamera.from_fov(640, 480, 58.0, name="kinect")
    colour = np.full((480, 640, 3), 110, np.uint8)
    colour[:, :512] = cv2.cvtColor(skimage.data.astronaut(), cv2.COLOR_RGB2BGR)[16:496]
    for i, (u, v, scale) in enumerate([(520, 20, 3), (540, 200, 2), (520, 350, 4)]):
        code = _qr(f"code {i}", scale)
        h, w = code.shape
        colour[v : v + h, u : u + w] = code[:, :, None]
    colour[280:340, 560:630] = (0, 0, 230)
    rng = np.random.default_rng(0)
    wall = np.full((480, 640), 2.5) + rng.normal(0.0, 0.004, (480, 640))
    wall[200:260, 300:360] = 2.9  # a recess
    wall[40:200, 160:300] = 1.4  # the astronaut's head: a 0.23 m face
    frames = []
    for i in range(n):
        depth = wall.copy()
        depth[100:300, 60 + 20 * (i % 2) : 120 + 20 * (i % 2)] = 1.4  # a person swaying
        frames.append(Frame(stamp=i / RGBD_HZ, camera=camera, color=colour,
                            depth=np.round(depth * 1000).astype(np.uint16)))
    return frames


def thermal_frames(n: int) -> list[Frame]:
    camera = PinholeCamera.from_fov(160, 120, 48.0, name="thermal")
    celsius = np.full((120, 160), 20.0)
    celsius[40:80, 30:60] = 34.0  # a person
    celsius[20:30, 120:135] = 90.0  # a radiator
    celsius = cv2.GaussianBlur(celsius, (5, 5), 1.0)
    raw = celsius_to_raw(celsius)
    return [Frame(stamp=i / THERMAL_HZ, camera=camera, thermal=raw) for i in range(n)]


def time_detector(settings: dict, frames: list[Frame]) -> float:
    """Median milliseconds of one detector run over ``frames`` (after a warm-up run)."""
    det = build_detector(settings)
    det.detect(frames[0])  # warm-up; also the motion detector's first reference
    times = []
    for frame in frames[1:]:
        t0 = time.perf_counter()
        det.detect(frame)
        times.append((time.perf_counter() - t0) * 1000.0)
    return statistics.median(times)


def _features(settings: dict, frames: list[Frame]) -> int:
    """How many features the detector finds in the second frame (a sanity check)."""
    det = build_detector(settings)
    det.detect(frames[0])
    batch = det.detect(frames[1])
    return len(batch.features) if batch is not None else -1


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=40, help="frames per measurement")
    parser.add_argument("--threads", type=int, default=1, help="OpenCV threads (1 = one core)")
    args = parser.parse_args()
    cv2.setNumThreads(args.threads)
    sensors = {
        "rgbd": (rgbd_frames(args.frames), RGBD_HZ, "640x480"),
        "thermal": (thermal_frames(args.frames), THERMAL_HZ, "160x120"),
    }
    print(f"OpenCV {cv2.__version__}, {args.threads} thread(s), median of {args.frames - 1} frames")
    print(f"{'sensor':8} {'detector':8} {'features':>8} {'full ms':>8} {'scaled ms':>10}   "
          "proposed: setting -> average ms per sensor frame")
    for sensor, (frames, hz, size) in sensors.items():
        totals = [0.0, 0.0, 0.0]
        for name, base in DETECTORS[sensor].items():
            n_features = _features({**base, "name": name}, frames)
            full = time_detector({**base, "name": name}, frames)
            scaled = time_detector({**base, "name": name, "use_scaling": True}, frames)
            use_scaling, rate = PROPOSED.get(name, (False, None))
            cost = scaled if use_scaling else full
            amortised = cost * min(1.0, (rate or hz) / hz)
            totals[0] += full
            totals[1] += scaled
            totals[2] += amortised
            setting = f"{'scaled' if use_scaling else 'full'} @ {rate or hz:.0f} Hz"
            print(f"{sensor:8} {name:8} {n_features:8d} {full:8.2f} {scaled:10.2f}   "
                  f"{setting:>16} -> {amortised:6.2f}")
        budget = 1000.0 / hz
        print(f"{sensor:8} {'TOTAL':8} {'':8} {totals[0]:8.2f} {totals[1]:10.2f}   "
              f"{'':>16} -> {totals[2]:6.2f}   budget {budget:.1f} ms per {size} frame "
              f"at {hz:.0f} Hz ({100 * totals[0] / budget:.0f}% full, "
              f"{100 * totals[1] / budget:.0f}% scaled, {100 * totals[2] / budget:.0f}% proposed)")


if __name__ == "__main__":
    main()
