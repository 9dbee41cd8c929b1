"""Milliseconds per frame of each detector on noisy RGB-D frames, against the camera's budget.

The robot's sensors set the pace (DESIGN.md): the RGB-D camera gives 640x480
at 30 Hz (33.3 ms per frame), the thermal camera 160x120 at 120 Hz (8.3 ms).

The RGB-D frames are what a Kinect-like camera would measure
(:mod:`victimfusion.sim.depth_noise`: dropouts at edges, shadow bands, dark
surfaces, speckle, quantisation; a new seed every frame) of five rendered
scenes (:mod:`victimfusion.sim.rgbd_scenes`): an office, a staircase, a
corridor, a living room (no holes in any) and a wall with three recesses,
each with a person swaying in front. The colour image is the astronaut photo
with QR codes and a red patch. The thermal frames have a person and a
radiator; heat is placed by ray casting through a map of the room.

Four tables:

1. Each detector alone, full resolution and ``use_scaling`` (0.5): median and
   worst ms over all frames, and features per frame.
2. The hole detector against the one before it (``hole_baseline.py``: missing
   depth counted as steps, a Python loop over areas), against its own
   previous vectorised version (``hole_vectorised_v1.py``, whose holes it
   must match) and against its own numpy path (no numba; the same holes)
   on the same frames: holes per frame in the scenes without holes,
   recesses found, ms.
3. The default configuration (``victimfusion/defaults/config.yaml``) run as
   the camera delivers frames, each detector at its ``frame_rate``: ms per
   frame (mean, worst), the worst frame on which every detector is due, and
   the share of frames over the budget; before (thesis hole detector, face
   with ``equalizeHist``, one ray cast per blob), the thesis profile now
   (Haar faces), the default profile now (YuNet faces) and the default
   profile with YuNet at other sizes and rates (``FACE_VARIANTS``).
4. Heat with a map: runs per second with 5 blobs, one cast per blob against
   one batched cast (numba's walk, and numpy's for an install without numba),
   measured after a warm-up pass, as a detector runs for hours.

Times are the CPU time of the benchmark's thread (``time.thread_time``), so
that other processes on a shared machine do not inflate them; with OpenCV on
one thread that is the time one core needs.

Run:  python3 benchmarks/bench_detectors.py [--frames N] [--threads T]
"""

from __future__ import annotations

import argparse
import functools
import statistics
import time
from dataclasses import replace as dc_replace
from pathlib import Path

import cv2
import numpy as np
import segno
import skimage.data

from victimfusion import load_config
from victimfusion.detectors import Frame, build_detector, build_detectors
from victimfusion.detectors.blobs import Blob
from victimfusion.detectors.hole import HoleDetector, HoleSettings
from victimfusion.geometry.camera import PinholeCamera
from victimfusion.geometry.grid import OccupancyGrid
from victimfusion.geometry.raycast import GridRayCaster
from victimfusion.geometry.thermal import celsius_to_raw
from victimfusion.geometry.transforms import Transform
from victimfusion.sim.depth_noise import KINECT, add_depth_noise, to_millimetres
from victimfusion.sim.rgbd_scenes import HOLE_FREE, Box, holed_wall, render, scene

try:  # run as a script from the repository root or from benchmarks/
    from hole_baseline import find_holes_loop
    from hole_vectorised_v1 import find_holes_v1
except ImportError:  # pragma: no cover
    import sys

    sys.path.insert(0, str(Path(__file__).parent))
    from hole_baseline import find_holes_loop
    from hole_vectorised_v1 import find_holes_v1

RGBD_HZ, THERMAL_HZ = 30.0, 120.0
CAMERA = PinholeCamera.from_fov(640, 480, 58.0, name="kinect")
SCENES = (*HOLE_FREE, "holed_wall")

DETECTORS = {
    "color": {"type": "color", "hue_min_deg": 340, "hue_max_deg": 20},
    "face": {"type": "face"},
    "face_yunet": {"type": "face", "method": "yunet"},
    "hole": {"type": "hole"},
    "motion": {"type": "motion"},
    "qr": {"type": "qr"},
}


def _qr(text: str, scale: int) -> np.ndarray:
    dark = np.array(list(segno.make_qr(text).matrix_iter(scale=scale, border=4)), dtype=bool)
    return np.where(dark, 0, 255).astype(np.uint8)


def colour_image() -> np.ndarray:
    colour = np.full((480, 640, 3), 110, np.uint8)
    colour[:, :512] = cv2.cvtColor(skimage.data.astronaut(), cv2.COLOR_RGB2BGR)[16:496]
    for i, (u, v, scale) in enumerate([(520, 20, 3), (540, 200, 2), (520, 350, 4)]):
        code = _qr(f"code {i}", scale)
        h, w = code.shape
        colour[v : v + h, u : u + w] = code[:, :, None]
    colour[280:340, 560:630] = (0, 0, 230)
    return colour


def rgbd_frames(n_per_scene: int) -> dict[str, list[Frame]]:
    """Noisy frames of each scene, a person swaying in front (1.4 m)."""
    colour = colour_image()
    out = {}
    k = 0
    for name in SCENES:
        base = holed_wall(CAMERA) if name == "holed_wall" else scene(name)
        frames = []
        for i in range(n_per_scene):
            x = -1.0 + 0.06 * (i % 2)
            person = Box((x, -0.5, 1.4), (x + 0.25, 0.6, 1.6), 100)
            ideal, surfaces = render(dc_replace(base, parts=(*base.parts, person)), CAMERA)
            # Dark surfaces of the scene itself (the monitor, the TV, the bin) give no depth.
            depth = add_depth_noise(ideal, CAMERA.fx, np.random.default_rng(k), KINECT, surfaces)
            frames.append(Frame(stamp=k / RGBD_HZ, camera=CAMERA, color=colour,
                                depth=to_millimetres(depth)))
            k += 1
        out[name] = frames
    return out


def thermal_setup() -> tuple[list[Frame], list[Frame], list[Frame]]:
    """Thermal frames with 5 warm blobs: a batched map, a one-ray-at-a-time map, and a
    batched map that walks with numpy (no numba)."""
    camera = PinholeCamera.from_fov(160, 120, 48.0, name="thermal")
    celsius = np.full((120, 160), 20.0)
    for u, v in ((30, 40), (60, 70), (90, 30), (120, 80), (145, 50)):
        celsius[v - 6 : v + 6, u - 6 : u + 6] = 34.0
    celsius[5:12, 5:20] = 90.0  # a radiator: too hot
    raw = celsius_to_raw(cv2.GaussianBlur(celsius, (5, 5), 1.0))
    data = np.zeros((200, 200), np.int8)
    data[:, 160] = 100  # a wall 3 m ahead
    grid = OccupancyGrid(data, 0.05, (-5.0, -5.0, 0.0))
    caster = GridRayCaster(grid, floor=0.0, ceiling=2.5)
    numpy_caster = GridRayCaster(grid, floor=0.0, ceiling=2.5, backend="numpy")
    pose = Transform([0.0, 0.0, 0.5])

    class OneRayAtATime:
        def cast(self, start, direction, max_range):
            return caster.cast(start, direction, max_range)

    def frames(rc) -> list[Frame]:
        return [Frame(stamp=i / THERMAL_HZ, camera=camera, pose=pose, thermal=raw, raycaster=rc)
                for i in range(60)]

    return frames(caster), frames(OneRayAtATime()), frames(numpy_caster)


class BaselineHoleDetector(HoleDetector):
    """The hole detector as it was (thesis 4.2.3 with missing depth as steps), for comparison."""

    def find_blobs(self, frame: Frame) -> list[Blob]:
        s = self.settings
        small, su, sv = self.downscale(frame.depth_m, cv2.INTER_NEAREST)
        holes = find_holes_loop(
            small, frame.camera.fx * su, frame.camera.fy * sv, s.gradient_threshold_m_per_px,
            s.min_depth_difference_m, s.hole_size_min_m, s.hole_size_max_m,
            min_area_px=self.min_area_scaled(s.min_area_px, su, sv),
            surround_width_px=max(1, round(6 * su)), pixel_scale=su)
        blobs = [dc_replace(h.blob, depth_m=h.surround_m) for h in holes]
        return self.upscale_blobs(blobs, su, sv)


class VectorisedV1HoleDetector(HoleDetector):
    """The vectorised hole detector before its speed-up (``hole_vectorised_v1.py``)."""

    def find_blobs(self, frame: Frame) -> list[Blob]:
        import victimfusion.detectors.hole as hole_module

        current = hole_module.find_holes
        hole_module.find_holes = find_holes_v1
        try:
            return super().find_blobs(frame)
        finally:
            hole_module.find_holes = current


class NumpyPathHoleDetector(HoleDetector):
    """Today's hole detector without numba: the per-area sums by numpy gathers and bincount."""

    def find_blobs(self, frame: Frame) -> list[Blob]:
        import victimfusion.detectors.hole as hole_module

        current = hole_module.find_holes
        hole_module.find_holes = functools.partial(current, backend="numpy")
        try:
            return super().find_blobs(frame)
        finally:
            hole_module.find_holes = current


def _timed(det, frame) -> tuple[float, object]:
    """CPU milliseconds of one run (this thread's: other load on the machine does not count)."""
    t0 = time.thread_time()
    result = det.process(frame)
    return (time.thread_time() - t0) * 1000.0, result


def per_detector(frames: dict[str, list[Frame]]) -> None:
    print("\n1. Each detector alone on every noisy 640x480 frame (ms median / worst; features "
          "per frame)")
    print(f"{'detector':10} {'full med':>9} {'full max':>9} {'half med':>9} {'half max':>9} "
          f"{'features':>9}")
    for name, base in DETECTORS.items():
        row = []
        n_features = []
        for scaled in (False, True):
            times = []
            for scene_frames in frames.values():
                det = build_detector({**base, "name": name, "use_scaling": scaled})
                det.process(scene_frames[0])  # warm-up, the motion detector's reference
                for frame in scene_frames[1:]:
                    ms, result = _timed(det, frame)
                    times.append(ms)
                    if not scaled and result is not None:
                        n_features.append(len(result.blobs))
            row += [statistics.median(times), max(times)]
        print(f"{name:10} {row[0]:9.2f} {row[1]:9.2f} {row[2]:9.2f} {row[3]:9.2f} "
              f"{statistics.mean(n_features):9.2f}")


def _invalid_components(frame: Frame) -> int:
    n, _ = cv2.connectedComponents((frame.depth == 0).view(np.uint8), connectivity=8)
    return n - 1


def holes(frames: dict[str, list[Frame]]) -> None:
    print("\n2. Hole detector: before (missing depth = step, loop over areas), the vectorised "
          "one before its speed-up (v1), now without numba (numpy path) and now, same frames")
    print(f"{'scene':12} {'dropout areas':>13} | {'before holes/frame':>18} {'ms med':>7} "
          f"{'ms max':>7} | {'v1 ms med':>9} {'ms max':>7} | {'numpy med':>9} {'ms max':>7} | "
          f"{'now holes/frame':>15} {'ms med':>7} {'ms max':>7}")
    for scaled in (False, True):
        settings = HoleSettings(name="hole", use_scaling=scaled)
        print(f"-- {'half' if scaled else 'full'} resolution")
        for name, scene_frames in frames.items():
            cells = []
            dets = (BaselineHoleDetector(settings), VectorisedV1HoleDetector(settings),
                    NumpyPathHoleDetector(settings), HoleDetector(settings))
            for det in dets:
                det.process(scene_frames[0])
                counts, times, found = [], [], []
                for frame in scene_frames:
                    ms, result = _timed(det, frame)
                    det.reset()
                    times.append(ms)
                    counts.append(len(result.blobs))
                    found.append(result.blobs)
                cells.append((statistics.mean(counts), statistics.median(times), max(times),
                              found))
            areas = statistics.mean(_invalid_components(f) for f in scene_frames)
            (bc, bm, bx, _), (vc, vm, vx, _), (_, nm, nx, n_found), (ac, am, ax, a_found) = cells
            assert vc == ac, f"{name}: v1 found {vc} holes per frame, now {ac}"
            assert n_found == a_found, f"{name}: the numpy and numba paths found other holes"
            note = " (3 recesses)" if name == "holed_wall" else ""
            print(f"{name:12} {areas:13.0f} | {bc:18.1f} {bm:7.2f} {bx:7.2f} | {vm:9.2f} "
                  f"{vx:7.2f} | {nm:9.2f} {nx:7.2f} | {ac:15.1f} {am:7.2f} {ax:7.2f}{note}")


#: Face settings tried in the default profile's schedule (table 3): label -> changes.
FACE_VARIANTS = {
    "default, yunet full size 30 Hz": {"use_scaling": False, "frame_rate": 30.0},
    "default, yunet full size 15 Hz": {"use_scaling": False, "frame_rate": 15.0},
    "default, yunet 0.75 15 Hz": {"frame_rate": 15.0},
    "default, yunet half 30 Hz": {"scaling_factor": 0.5, "frame_rate": 30.0},
}


def schedule(frames: dict[str, list[Frame]], before: bool,
             profile: str | None = None, face: dict | None = None) -> list[float]:
    """ms of each RGB-D frame with a profile's camera detectors at their rates."""
    config = load_config(profile=profile)
    specs = {k: ({**v, **face} if face and v.get("type") == "face" else v)
             for k, v in config.detectors.items() if k.startswith("kinect")}
    totals: list[float] = []
    all_due: list[float] = []
    for scene_frames in frames.values():  # each scene a recording of its own
        dets = build_detectors(specs)
        if before:
            for i, det in enumerate(dets):
                if det.type_name == "hole":  # as the config had it: full resolution
                    dets[i] = BaselineHoleDetector(det.settings.model_copy(
                        update={"use_scaling": False}))
                elif det.type_name == "face":
                    dets[i] = type(det)(det.settings.model_copy(
                        update={"equalize_histogram": True}))
        for frame in scene_frames:
            frame = Frame(stamp=frame.stamp, camera=frame.camera, color=frame.color,
                          depth=frame.depth)  # a fresh frame: no memo shared between runs
            total = 0.0
            ran = 0
            for det in dets:
                ms, result = _timed(det, frame)
                total += ms
                ran += result is not None or det.type_name == "motion"
            totals.append(total)
            if ran == len(dets):
                all_due.append(total)
    return totals + [-max(all_due) if all_due else 0.0]


def default_config_table(frames: dict[str, list[Frame]]) -> None:
    budget = 1000.0 / RGBD_HZ
    print(f"\n3. The default config's RGB-D detectors at their frame rates, {RGBD_HZ:.0f} Hz "
          f"frames (budget {budget:.1f} ms)")
    rows = [("before (thesis hole, eq)", True, "thesis", None),
            ("thesis profile now", False, "thesis", None),
            ("default profile now", False, "default", None)]
    rows += [(label, False, "default", face) for label, face in FACE_VARIANTS.items()]
    print(f"{'':32} {'mean ms':>8} {'worst ms':>9} {'worst, all due':>15} {'over budget':>12}")
    for label, before, profile, face in rows:
        values = schedule(frames, before, profile, face)
        worst_all_due = -values[-1]
        totals = values[:-1]
        over = 100.0 * sum(t > budget for t in totals) / len(totals)
        print(f"{label:32} {statistics.mean(totals):8.2f} {max(totals):9.2f} "
              f"{worst_all_due:15.2f} {over:11.0f}%")


def heat_table() -> None:
    batched, single, numpy_walk = thermal_setup()
    print("\n4. Heat with a map, 160x120, 5 blobs placed by ray casting")
    for label, frames in (("one cast per blob", single), ("batched, numpy walk", numpy_walk),
                          ("one batched cast", batched)):
        det = build_detector({"type": "heat", "name": "heat"})
        for frame in frames:  # warm: a robot's detector runs for hours, not for one frame
            det.reset()
            det.process(frame)
        times = []
        n = 0
        for frame in frames[1:] * 10:
            det.reset()
            ms, result = _timed(det, frame)
            times.append(ms)
            n = len(result.blobs)
        print(f"{label:20} {n} features  {statistics.median(times):6.3f} ms median, "
              f"{max(times):6.3f} worst  -> {1000.0 / statistics.median(times):6.0f} Hz "
              f"(camera: {THERMAL_HZ:.0f} Hz)")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=12, help="frames per scene")
    parser.add_argument("--threads", type=int, default=1, help="OpenCV threads (1 = one core)")
    args = parser.parse_args()
    cv2.setNumThreads(args.threads)
    frames = rgbd_frames(args.frames)
    print(f"OpenCV {cv2.__version__}, {args.threads} thread(s); {args.frames} Kinect-like "
          f"frames of each of {', '.join(SCENES)}")
    per_detector(frames)
    holes(frames)
    default_config_table(frames)
    heat_table()


if __name__ == "__main__":
    main()
