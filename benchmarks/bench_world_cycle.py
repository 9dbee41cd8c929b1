"""A world model's fusion cycle as a user gets it: fuse + classify + object ids.

Two figures of the runtime boundary (issue: reads are pure, fusion runs in
``handle()`` at the configured interval):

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

Run:  python3 benchmarks/bench_world_cycle.py [--sizes 100 1000 2000] [--cycles 20]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from dataclasses import replace
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import yaml  # noqa: E402

import bench_fusion  # noqa: E402
import bench_tracking  # noqa: E402
from victimfusion.config import config_from_mapping, default_config_text  # noqa: E402
from victimfusion.fusion.search import fuse  # noqa: E402
from victimfusion.world import WorldModel  # noqa: E402


def world_with_tracks(n_tracks: int, seed: int = 0) -> WorldModel:
    """A world model holding ``n_tracks`` confirmed tracks of realistic scenes."""
    data = yaml.safe_load(default_config_text())
    data["fusion"]["interval"] = "never"
    wm = WorldModel(config_from_mapping(data, "<bench: interval never>"))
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
    return wm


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


def cycle_figures(n_tracks: int, cycles: int, view_radius: float) -> None:
    """Cycles of a robot that looks at ``view_radius`` m around a point moving 1 m per cycle
    (the tracks there lose probability, so their clusters are fused again), and the worst
    case: every track changed (no cluster can be reused)."""
    wm = world_with_tracks(n_tracks)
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
    print(f"{n_tracks:5d} tracks {n_obj:4d} objects | moving view ({view_radius:.0f} m, "
          f"{statistics.mean(changed):.1f} clusters fused again) {ms(whole)} ms | "
          f"every track changed {ms(full)} ms")
    print(f"{'':27s}every track changed: " + " | ".join(f"{k} {ms(v)}" for k, v in
                                                          parts.items()))
    ratio = statistics.mean(parts["ids (quadratic)"]) / statistics.mean(parts["ids"])
    print(f"{'':27s}ids: {ratio:.0f}x faster than the quadratic assignment (same objects)")


def throughput_figures(n_targets: int, seconds: float) -> None:
    n_frames = int(seconds * bench_tracking.RATE_HZ)
    stream = bench_tracking.make_stream(n_targets, n_frames, seed=1)
    dicts = bench_tracking.batch_dicts(stream)
    rates = {}
    for label, interval in (("fusion off", "never"), ("fusion 1 Hz (default)", 1.0)):
        data = yaml.safe_load(default_config_text())
        data["fusion"]["interval"] = interval
        wm = WorldModel(config_from_mapping(data, f"<bench: interval {interval}>"))
        t0 = time.perf_counter()
        for d in dicts:
            wm.handle(d)
        elapsed = time.perf_counter() - t0
        rates[label] = stream.n_detections / elapsed
        print(f"{n_targets:6d} targets, {seconds:.0f} s of stream | {label:22s} "
              f"{rates[label]:10.0f} detections/s ({wm.n_fusions} fusion cycles, "
              f"{len(wm.tracks())} tracks)")
    print(f"{'':40s}fusion on keeps {rates['fusion 1 Hz (default)'] / rates['fusion off']:.0%}"
          " of the throughput")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[100, 1000, 2000])
    parser.add_argument("--cycles", type=int, default=20)
    parser.add_argument("--stream-seconds", type=float, default=10.0)
    parser.add_argument("--view-radius", type=float, default=4.0,
                        help="metres the sensor sees around the robot (default 4, a Kinect)")
    args = parser.parse_args()
    print("Fusion cycle through the public API (mean / worst of the cycles, ms)")
    for n in args.sizes:
        cycle_figures(n, args.cycles, args.view_radius)
    print("\nTracking throughput with fusion (bench_tracking.py's stream, one feature type)")
    throughput_figures(1000, args.stream_seconds)


if __name__ == "__main__":
    main()
