"""Face detector settings compared on the same images: recall, false faces, ms per frame.

Faces are the 100 face crops of ``skimage.data.lfw_subset()`` (Labeled Faces
in the Wild, 25x25 px) and the astronaut's face, pasted at known places onto a
640x480 textured background (brick), at face heights of 20-200 px and, at 80
px, rotated in the image plane (10-30°), turned out of the plane (20°, 40°,
60°: the crop wrapped on a cylinder, the usual head model of head-pose work,
and the cylinder turned about its vertical axis, so the far half of the face
narrows and its near half widens; no nose or ear stands out of it, so this is
kinder than a real turned head), darker, brighter, with low contrast, and half
covered (lower half: a mask or rubble; left half). A face counts as found when
a detection's centre lies in its box and the detection is 0.5-2x its height.
False faces are the detections in face-free scenes (the coffee cup, rocket,
coins, brick, grass, gravel, a microscope slide, the Hubble deep field, a page
of text, the horse, the moon, the clock, the cat, the 100 non-face crops of
the LFW subset tiled, and the four rendered RGB-D scenes), each resized to
640x480. The ms per frame are the detector's (grey conversion, optional
histogram equalisation, the cascade) on those 640x480 frames, one core: median
and worst.

The DNN alternative is OpenCV's YuNet (``cv2.FaceDetectorYN``, ``method:
yunet``, the model bundled with victimfusion), on the same images at the
detector's input size: 640x480 (full) or 320x240 (``use_scaling``). Its ms
include the downscale.

Then recall over distance with the metric height filter on (the default
profile's person and doll instances and variants): the faces pasted at the
pixel height a face of 0.18 m (an adult's face as the detectors frame it) or
0.10 m (a baby doll's) has at that distance with the 640x480 Kinect's focal
length (metres = pixels * depth / f_y, 4.2.2), on a depth image at that
distance. A face counts only when its instance keeps it.

Run:  python3 benchmarks/bench_face.py [--faces N] [--only yunet]
"""

from __future__ import annotations

import argparse
import statistics
import time

import cv2
import numpy as np
import skimage.data

from victimfusion.detectors import Frame, build_detector
from victimfusion.geometry.camera import PinholeCamera
from victimfusion.sim.rgbd_scenes import HOLE_FREE, render, scene

W, H = 640, 480

#: Settings compared: name -> face detector settings (besides type and name).
CONFIGS = {
    "haar thesis (full, 1.1, eq)": {"scale_factor": 1.1, "equalize_histogram": True},
    "haar full, 1.2, eq": {"scale_factor": 1.2, "equalize_histogram": True},
    "haar full, 1.2": {"scale_factor": 1.2},
    "haar half, 1.2, eq (old)": {"use_scaling": True, "scale_factor": 1.2,
                                 "equalize_histogram": True},
    "haar half, 1.2 (thesis prof)": {"use_scaling": True, "scale_factor": 1.2},
    "yunet full 640x480": {"method": "yunet"},
    "yunet 0.75 480x360": {"method": "yunet", "use_scaling": True, "scaling_factor": 0.75},
    "yunet half 320x240": {"method": "yunet", "use_scaling": True},
    "yunet half, score 0.5": {"method": "yunet", "use_scaling": True, "score_threshold": 0.5},
}

#: Recall over distance: name -> settings, with the instance's height range.
DISTANCE_CONFIGS = {
    "haar half, min 24 (thesis prof)": {"use_scaling": True, "scale_factor": 1.2,
                                        "min_size_px": 24},
    "haar full, min 24": {"scale_factor": 1.2, "min_size_px": 24},
    "yunet full, min 24": {"method": "yunet", "min_size_px": 24},
    "yunet half, min 24": {"method": "yunet", "use_scaling": True, "min_size_px": 24},
    "yunet half, min 16": {"method": "yunet", "use_scaling": True, "min_size_px": 16},
    "yunet full, min 16": {"method": "yunet", "min_size_px": 16},
    "yunet 0.75, min 16 (default)": {"method": "yunet", "use_scaling": True,
                                     "scaling_factor": 0.75, "min_size_px": 16},
}
#: The default config's instances: (face height in metres, face_height_min_m, _max_m).
INSTANCES = {"person": (0.18, 0.15, 0.35), "doll": (0.10, 0.06, 0.15)}
DISTANCES = (1.0, 1.3, 1.6, 2.0, 2.5, 3.0, 3.5, 4.0)


def _bgr(image: np.ndarray) -> np.ndarray:
    if image.ndim == 2:
        image = np.repeat(image[:, :, None], 3, axis=2)
    if image.shape[2] == 4:
        image = image[:, :, :3]
    if image.dtype != np.uint8:
        image = image.astype(np.float64)
        image = (255 * (image - image.min()) / max(np.ptp(image), 1e-9)).astype(np.uint8)
    return cv2.cvtColor(np.ascontiguousarray(image), cv2.COLOR_RGB2BGR)


def faces(n: int) -> list[np.ndarray]:
    """Grey face crops: the first ``n`` LFW faces and the astronaut's face."""
    lfw = skimage.data.lfw_subset()[:n]
    crops = [(255 * f).astype(np.uint8) for f in lfw]
    grey = cv2.cvtColor(skimage.data.astronaut(), cv2.COLOR_RGB2GRAY)
    crops.append(grey[62:162, 170:270])  # her face, about as tight as the LFW crops
    return crops


def background() -> np.ndarray:
    return cv2.resize(skimage.data.brick(), (W, H), interpolation=cv2.INTER_AREA)


def _transform(face: np.ndarray, size: int, condition: str) -> np.ndarray:
    f = cv2.resize(face, (size, size), interpolation=cv2.INTER_CUBIC if size > 25
                   else cv2.INTER_AREA).astype(np.float32)
    if condition.startswith("rotated"):
        angle = float(condition.split()[1].rstrip("°"))
        m = cv2.getRotationMatrix2D((size / 2 - 0.5, size / 2 - 0.5), angle, 1.0)
        f = cv2.warpAffine(f, m, (size, size), borderMode=cv2.BORDER_REFLECT)
    elif condition.startswith("turned"):
        f = _turned(f, np.radians(float(condition.split()[1].rstrip("°"))))
    elif condition == "dark":
        f = 255.0 * (f / 255.0) ** 2.5
    elif condition == "bright":
        f = 255.0 * (f / 255.0) ** 0.4
    elif condition == "low contrast":
        f = 128.0 + 0.3 * (f - 128.0)
    elif condition == "lower half covered":
        f[size // 2:] = 90.0
    elif condition == "left half covered":
        f[:, : size // 2] = 90.0
    return np.clip(f, 0, 255).astype(np.uint8)


#: The arc of a head (cylinder) that a face crop covers, each side of its centre:
#: a face ~0.14 m wide on a head of ~0.09 m radius spans about +-50 degrees.
FACE_ARC = np.radians(50.0)


def _turned(face: np.ndarray, angle: float) -> np.ndarray:
    """``face`` on a cylinder turned by ``angle`` about the vertical, seen from far away.

    The crop is the frontal (orthographic) view of the cylinder: its column x
    shows the surface at arc angle asin(x / R), with R such that the crop's
    edges are at +-FACE_ARC. Turned, the column x shows the arc angle
    asin(x / R) + angle; beyond the face's arc is the side of the head (the
    crop's median grey).
    """
    size = face.shape[1]
    radius = (size / 2.0) / np.sin(FACE_ARC)
    x = np.arange(size, dtype=np.float64) - (size - 1) / 2.0
    arc = np.arcsin(np.clip(x / radius, -1.0, 1.0)) + angle
    on_face = np.abs(arc) <= FACE_ARC
    source = radius * np.sin(arc) + (size - 1) / 2.0
    map_x = np.repeat(np.where(on_face, source, -1.0)[None, :], face.shape[0], 0)
    map_y = np.repeat(np.arange(face.shape[0], dtype=np.float64)[:, None], size, 1)
    return cv2.remap(face, map_x.astype(np.float32), map_y.astype(np.float32),
                     cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT,
                     borderValue=float(np.median(face)))


def canvases(crops: list[np.ndarray], size: int, condition: str):
    """640x480 BGR images with the faces in a grid, and each image's face boxes."""
    cell = int(size * 1.8) + 8
    cols, rows = max(1, W // cell), max(1, H // cell)
    per = cols * rows
    bg = background()
    for start in range(0, len(crops), per):
        img = bg.copy()
        boxes = []
        for k, face in enumerate(crops[start:start + per]):
            r, c = divmod(k, cols)
            x = c * cell + (cell - size) // 2
            y = r * cell + (cell - size) // 2
            if x + size > W or y + size > H:
                continue
            img[y:y + size, x:x + size] = _transform(face, size, condition)
            boxes.append((x, y, size))
        yield cv2.cvtColor(img, cv2.COLOR_GRAY2BGR), boxes


def face_free_scenes() -> list[tuple[str, np.ndarray]]:
    d = skimage.data
    out = []
    for name in ("coffee", "rocket", "coins", "brick", "grass", "gravel", "immunohistochemistry",
                 "hubble_deep_field", "page", "text", "horse", "moon", "clock", "chelsea"):
        out.append((name, cv2.resize(_bgr(getattr(d, name)()), (W, H))))
    tiles = (255 * d.lfw_subset()[100:]).astype(np.uint8)  # the non-face crops
    grid = np.vstack([np.hstack([cv2.resize(t, (64, 64)) for t in tiles[i:i + 10]])
                      for i in range(0, 100, 10)])
    out.append(("lfw non-faces", cv2.resize(_bgr(grid), (W, H))))
    camera = PinholeCamera.from_fov(W, H, 58.0)
    for name in HOLE_FREE:
        out.append((name, render(scene(name), camera)[1]))
    return out


def _found(detections, boxes) -> int:
    hit = 0
    used = set()
    for x, y, s in boxes:
        for j, b in enumerate(detections):
            if j in used:
                continue
            if x <= b.u <= x + s and y <= b.v <= y + s and 0.5 * s <= b.height_px <= 2.0 * s:
                used.add(j)
                hit += 1
                break
    return hit


def _detector(settings: dict, lo: float | None = None, hi: float | None = None):
    return build_detector({"type": "face", "name": "face", "face_height_min_m": lo,
                           "face_height_max_m": hi, **settings})


def find(det, bgr: np.ndarray):
    small, su, sv = det.downscale(bgr)
    return det.upscale_blobs(det.find_faces_px(small, su), su, sv)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--faces", type=int, default=100, help="LFW faces used (max 100)")
    parser.add_argument("--only", default="", help="only the settings whose name contains this")
    args = parser.parse_args()
    for table in (CONFIGS, DISTANCE_CONFIGS):
        for name in [n for n in table if args.only not in n]:
            del table[name]
    cv2.setNumThreads(1)
    crops = faces(args.faces)
    sizes = (20, 30, 45, 70, 100, 150, 200)
    conditions = ("rotated 10°", "rotated 20°", "rotated 30°", "rotated 45°", "turned 20°",
                  "turned 40°", "turned 60°",
                  "dark", "bright", "low contrast", "lower half covered", "left half covered")
    scenes = face_free_scenes()
    print(f"OpenCV {cv2.__version__}, one thread; {len(crops)} faces "
          f"({len(crops) - 1} LFW + the astronaut), {len(scenes)} face-free 640x480 scenes")
    header = (f"{'setting':28} " + " ".join(f"{s:>5}" for s in sizes) + " | "
              + " ".join(f"{c.split()[0][:4] + c.split()[-1][:3]:>7}" for c in conditions)
              + " | false  ms med  ms max")
    print("recall (%) by face height in px, then at 80 px by condition; false faces in all "
          "face-free scenes; ms per 640x480 frame")
    print(header)
    for name, cfg in CONFIGS.items():
        det = _detector(cfg)
        recall = []
        for size in sizes:
            hit = total = 0
            for img, boxes in canvases(crops, size, "upright"):
                hit += _found(find(det, img), boxes)
                total += len(boxes)
            recall.append(100.0 * hit / total)
        cond = []
        for c in conditions:
            hit = total = 0
            for img, boxes in canvases(crops, 80, c):
                hit += _found(find(det, img), boxes)
                total += len(boxes)
            cond.append(100.0 * hit / total)
        false = 0
        times = []
        for _, img in scenes:
            find(det, img)  # warm-up
            t0 = time.thread_time()  # CPU time: other load on the machine does not count
            false += len(find(det, img))
            times.append((time.thread_time() - t0) * 1000.0)
        print(f"{name:28} " + " ".join(f"{r:5.0f}" for r in recall) + " | "
              + " ".join(f"{r:7.0f}" for r in cond)
              + f" | {false:5d} {statistics.median(times):7.1f} {max(times):7.1f}")
    eq_ms = []
    grey = [cv2.cvtColor(img, cv2.COLOR_BGR2GRAY) for _, img in scenes]
    for g in grey:
        t0 = time.thread_time()
        for _ in range(20):
            cv2.equalizeHist(g)
        eq_ms.append((time.thread_time() - t0) * 50.0)
    print(f"equalizeHist alone: {statistics.median(eq_ms):.2f} ms per 640x480 grey frame")
    distance_recall(crops)


def distance_recall(crops: list[np.ndarray]) -> None:
    """Recall of the height-filtered instances over distance (the default config's ranges)."""
    camera = PinholeCamera.from_fov(W, H, 58.0, name="kinect")
    print(f"\nrecall (%) over distance with the height filter, f_y = {camera.fy:.0f} px; "
          "face px at each distance in brackets")
    for inst, (height_m, lo, hi) in INSTANCES.items():
        px = [height_m * camera.fy / d for d in DISTANCES]
        print(f"{inst} ({height_m} m face, kept {lo}-{hi} m)".ljust(34)
              + " ".join(f"{d:4.1f}m({p:3.0f})" for d, p in zip(DISTANCES, px, strict=True)))
        for name, cfg in DISTANCE_CONFIGS.items():
            det = _detector(cfg, lo, hi)
            row = []
            for d, size in zip(DISTANCES, px, strict=True):
                hit = total = 0
                for img, boxes in canvases(crops, round(size), "upright"):
                    depth = np.full((H, W), round(d * 1000), np.uint16)
                    frame = Frame(stamp=0.0, camera=camera, color=img, depth=depth)
                    hit += _found(det.find_blobs(frame), boxes)
                    total += len(boxes)
                row.append(100.0 * hit / max(total, 1))
            print(f"  {name:32}" + " ".join(f"{r:9.0f}" for r in row))


if __name__ == "__main__":
    main()
