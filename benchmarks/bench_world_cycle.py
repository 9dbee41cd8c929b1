"""A world model's fusion cycle as a user gets it: fuse + classify + object ids.

Every figure is measured for the default profile (what users get, the
headline) and for the thesis profile beside it, in the same run, with the
ratio default / thesis (``--profiles``).

0. **A robot that keeps looking (the headline).** N confirmed tracks of
   ``bench_fusion.py``'s realistic scenes; each 1 s cycle the robot, moving
   across the arena, sees a sphere holding about 5 % of them
   (``--seen-share``): every detector type sends one batch with noisy
   features (sigma 0.02 m) of the tracks it sees (each found with p 0.8)
   plus a clutter feature, then ``flush()`` and ``objects()``. CPU time of
   the whole cycle (the batches' ``handle()`` included), mean and worst.
1. **Cycle time at N realistic tracks.** A :class:`WorldModel` (``fusion.interval:
   never``) is given N confirmed tracks through ``handle()`` (the realistic
   scenes of ``bench_fusion.py``: victims, heated holes, holes, QR sheets and
   single tracks, one scene per 25 m²); then each cycle is one batch of a
   sensor that sees 4 m around a robot moving 1 m per cycle (the tracks there
   change, and their clusters are fused again; the rest are reused exactly),
   and ``flush()``, timed whole (mean / worst). Beside it the worst case, a
   cycle in which every track changed (no reuse), with its parts: the search
   (``fuse``), the objects and their classification, the id assignment.
   Baseline in the same run: the earlier quadratic id assignment (previous
   objects × new objects overlap scan), on the same objects.
2. **Tracking throughput with the default 1 Hz fusion on** (``bench_tracking.py``'s
   stream: N static targets seen at 30 Hz with clutter) against fusion off.

Run:  python3 benchmarks/bench_world_cycle.py [--sizes 1000 5000] [--cycles 20]
"""

from __future__ import annotations

import argparse
import math
import statistics
import sys
import time
from dataclasses import replace
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import numpy as np  # noqa: E402

import bench_fusion  # noqa: E402
import bench_tracking  # noqa: E402
from victimfusion.config import config_from_mapping, profile_mapping  # noqa: E402
from victimfusion.fusion.search import fuse  # noqa: E402
from victimfusion.world import WorldModel  # noqa: E402

VERIFICATION = ("verified_victim", "false_victim")
DETECTOR_TYPES = ("face", "heat", "hole", "motion", "qr")


def world_with_tracks(n_tracks: int, profile: str, seed: int = 0) -> WorldModel:
    """A world model of ``profile`` holding ``n_tracks`` confirmed tracks of realistic scenes."""
    wm, _ = world_and_scene(n_tracks, profile, seed)
    return wm


def world_and_scene(n_tracks: int, profile: str, seed: int = 0):
    data = profile_mapping(profile)
    data["fusion"]["interval"] = "never"
    wm = WorldModel(config_from_mapping(data, f"<bench: profile {profile}, interval never>"))
    scene = bench_fusion.make_scene(n_tracks, dense=False, seed=seed)
    names = wm._rules.type_names
    by_type: dict[str, list] = {}
    for t in scene:
        by_type.setdefault(names[t.type_index], []).append(t)
    verification = {"verified_victim", "false_victim"}
    stamp = 0.0
    for name, tracks in by_type.items():
        if name in verification:
            for t in tracks:
                wm.handle({"stamp": stamp, "verification": {
                    "action": "add", "type": name, "position": list(t.position),
                    "radius": t.radius}})
            continue
        features = [
            {"position": list(t.position), "radius": t.radius,
             "text": f"code-{t.key}" if name == "qr" else None}
            for t in tracks
        ]
        for _ in range(3):  # min_features: 3 detections confirm a track
            stamp += 0.01
            wm.handle({"stamp": stamp, "detector": "bench", "feature_type": name,
                       "sensor": {"frame": "bench", "position": [0.0, 0.0, 0.0],
                                  "orientation": [0.0, 0.0, 0.0, 1.0], "fov": None},
                       "p_seen": 0.7, "p_unseen": 0.4, "features": features})
    wm.flush()
    return wm, scene


def robot_cycles(n_tracks: int, profile: str, cycles: int, seen_share: float) -> list[float]:
    """CPU seconds of each cycle of a robot that sees ``seen_share`` of the tracks (doc, 0.)."""
    wm, scene = world_and_scene(n_tracks, profile)
    names = bench_fusion.FusionRules.from_config(
        bench_fusion.load_config(profile="thesis")).type_names
    rng = np.random.default_rng(1)
    pos = np.array([t.position for t in scene])
    side = float(pos[:, 0].max())
    radius = math.sqrt(seen_share * side * side / math.pi)  # a disc of seen_share of the area
    times = []
    for k in range(cycles):
        centre = np.array([side * (0.1 + 0.8 * k / max(cycles - 1, 1)), side / 2.0, 0.5])
        seen: dict[str, list] = {}
        for t in scene:
            name = names[t.type_index]
            if name not in VERIFICATION and np.linalg.norm(np.array(t.position) - centre) < radius:
                seen.setdefault(name, []).append(t)
        batches = []
        stamp = wm.stamp + 1.0
        for name in DETECTOR_TYPES:
            found = [t for t in seen.get(name, []) if rng.random() < 0.8]
            features = [{"position": (np.array(t.position) + rng.normal(0.0, 0.02, 3)).tolist(),
                         "radius": t.radius, "text": f"code-{t.key}" if name == "qr" else None}
                        for t in found]
            clutter = centre + rng.uniform(-radius / 2, radius / 2, 3)
            features.append({"position": clutter.tolist(), "radius": 0.1,
                             "text": "clutter" if name == "qr" else None})
            batches.append({"stamp": stamp, "detector": "bench", "feature_type": name,
                            "sensor": {"frame": "bench", "position": centre.tolist(),
                                       "orientation": [0.0, 0.0, 0.0, 1.0],
                                       "fov": {"kind": "sphere", "radius": radius}},
                            "p_seen": 0.7, "p_unseen": 0.4, "features": features})
        t0 = time.process_time()
        for b in batches:
            wm.handle(b)
        wm.flush()
        wm.objects()
        times.append(time.process_time() - t0)
    return times


def robot_figures(sizes: list[int], profiles: list[str], cycles: int, seen_share: float) -> None:
    print(f"0. A robot that keeps looking: {seen_share:.0%} of the tracks seen again per 1 s "
          f"cycle, {cycles} cycles; CPU ms of handle() of the cycle's batches + flush() + "
          "objects(), mean / worst")
    for n in sizes:
        means = {}
        cells = []
        for profile in profiles:
            times = robot_cycles(n, profile, cycles, seen_share)
            means[profile] = statistics.mean(times)
            cells.append(f"{profile} {1e3 * means[profile]:7.1f} / {1e3 * max(times):7.1f}")
        ratio = ""
        if len(profiles) > 1:
            base = profiles[-1]
            ratio = " | " + ", ".join(f"{p} / {base} {means[p] / means[base]:.2f}x"
                                      for p in profiles[:-1])
        print(f"{n:6d} tracks | " + " | ".join(cells) + ratio, flush=True)


def quadratic_ids(previous, objects):
    """The earlier id assignment: every previous object against every new one."""
    prev = [(o.id, set(o.tracks)) for o in previous]
    overlaps = []
    for i, obj in enumerate(objects):
        mine = set(obj.tracks)
        for j, (_, theirs) in enumerate(prev):
            n = len(mine & theirs)
            if n:
                overlaps.append((-n, j, i))
    overlaps.sort()
    ids, taken = {}, set()
    for _, j, i in overlaps:
        if i not in ids and j not in taken:
            ids[i] = prev[j][0]
            taken.add(j)
    return [replace(o, id=ids.get(i, "new")) for i, o in enumerate(objects)]


def cycle_figures(n_tracks: int, profile: str, cycles: int, view_radius: float) -> None:
    """Cycles of a robot that looks at ``view_radius`` m around a point moving 1 m per cycle
    (the tracks there lose probability, so their clusters are fused again), and the worst
    case: every track changed (no cluster can be reused)."""
    wm = world_with_tracks(n_tracks, profile)
    n_obj = len(wm.objects())
    side = max(max(abs(c) for c in t.position[:2]) for t in wm.tracks())
    whole, changed = [], []
    parts = {"fuse": [], "objects+classify": [], "ids": [], "ids (quadratic)": []}
    for k in range(cycles):
        stamp = wm.stamp + 1.0
        centre = [side * (0.1 + 0.8 * k / max(cycles - 1, 1)), side / 2.0, 0.5]
        wm.handle({"stamp": stamp, "detector": "bench", "feature_type": "face",
                   "sensor": {"frame": "bench", "position": centre,
                              "orientation": [0.0, 0.0, 0.0, 1.0],
                              "fov": {"kind": "sphere", "radius": view_radius}},
                   "p_seen": 0.7, "p_unseen": 0.4, "features": []})
        misses = wm._fusion_cache.misses
        t0 = time.perf_counter()
        wm.flush()
        whole.append(time.perf_counter() - t0)
        changed.append(wm._fusion_cache.misses - misses)
        # the parts of a full cycle (no reuse), on the same state
        previous = wm.objects()
        t0 = time.perf_counter()
        chosen = fuse(wm._rules, wm.fusion_tracks())
        t1 = time.perf_counter()
        objects = [wm._make_object(h) for h in chosen]
        t2 = time.perf_counter()
        wm._assign_ids(objects)
        t3 = time.perf_counter()
        quadratic_ids(previous, objects)
        t4 = time.perf_counter()
        for key, value in zip(parts, (t1 - t0, t2 - t1, t3 - t2, t4 - t3), strict=True):
            parts[key].append(value)
    full = [sum(v) for v in zip(parts["fuse"], parts["objects+classify"], parts["ids"],
                                strict=True)]
    ms = lambda xs: f"{1e3 * statistics.mean(xs):6.1f} / {1e3 * max(xs):6.1f}"  # noqa: E731
    print(f"{profile:8s}{n_tracks:5d} tracks {n_obj:4d} objects | "
          f"moving view ({view_radius:.0f} m, "
          f"{statistics.mean(changed):.1f} clusters fused again) {ms(whole)} ms | "
          f"every track changed {ms(full)} ms")
    print(f"{'':27s}every track changed: " + " | ".join(f"{k} {ms(v)}" for k, v in
                                                          parts.items()))
    ratio = statistics.mean(parts["ids (quadratic)"]) / statistics.mean(parts["ids"])
    print(f"{'':27s}ids: {ratio:.0f}x faster than the quadratic assignment (same objects)")


def throughput_figures(n_targets: int, seconds: float, profile: str) -> None:
    n_frames = int(seconds * bench_tracking.RATE_HZ)
    stream = bench_tracking.make_stream(n_targets, n_frames, seed=1)
    dicts = bench_tracking.batch_dicts(stream)
    rates = {}
    for label, interval in (("fusion off", "never"), ("fusion 1 Hz (default)", 1.0)):
        data = profile_mapping(profile)
        data["fusion"]["interval"] = interval
        wm = WorldModel(config_from_mapping(data, f"<bench: {profile}, interval {interval}>"))
        t0 = time.perf_counter()
        for d in dicts:
            wm.handle(d)
        elapsed = time.perf_counter() - t0
        rates[label] = stream.n_detections / elapsed
        print(f"{profile:8s}{n_targets:6d} targets, {seconds:.0f} s of stream | {label:22s} "
              f"{rates[label]:10.0f} detections/s ({wm.n_fusions} fusion cycles, "
              f"{len(wm.tracks())} tracks)")
    print(f"{'':40s}fusion on keeps {rates['fusion 1 Hz (default)'] / rates['fusion off']:.0%}"
          " of the throughput")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[1000, 5000])
    parser.add_argument("--profiles", nargs="+", default=["default", "thesis"],
                        help="bundled profiles, the last one the baseline of the ratios")
    parser.add_argument("--seen-share", type=float, default=0.05,
                        help="share of the tracks the robot sees again per cycle (0.)")
    parser.add_argument("--parts", action="store_true",
                        help="also 1. (a 4 m view, every track changed, its parts) and 2.")
    parser.add_argument("--cycles", type=int, default=20)
    parser.add_argument("--stream-seconds", type=float, default=10.0)
    parser.add_argument("--view-radius", type=float, default=4.0,
                        help="metres the sensor sees around the robot (default 4, a Kinect)")
    args = parser.parse_args()
    robot_figures(args.sizes, args.profiles, args.cycles, args.seen_share)
    if not args.parts:
        return
    print("\n1. Fusion cycle through the public API (mean / worst of the cycles, ms)")
    for n in args.sizes:
        for profile in args.profiles:
            cycle_figures(n, profile, args.cycles, args.view_radius)
    print("\n2. Tracking throughput with fusion (bench_tracking.py's stream, one feature type)")
    for profile in args.profiles:
        throughput_figures(1000, args.stream_seconds, profile)


if __name__ == "__main__":
    main()
