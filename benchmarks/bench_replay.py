"""Replay throughput (frames per second) on the synthetic recordings, and where the time goes.

The recordings of ``tests/runtime/bagdata.py`` (4 s; 40 RGB-D frames of
640x480 and 40 thermal frames of 160x120 at 10 Hz; /tf at 20 Hz; a map) are
written once as a ROS 1 bag (raw rgb8 + 16UC1), a ROS 2 sqlite3 bag (raw
bgr8 + 32FC1) and a ROS 2 MCAP bag (jpeg + compressedDepth png), and each is
replayed through ``Pipeline.for_recording`` (the one loop) on one core
(``sched_setaffinity`` to one CPU, ``cv2.setNumThreads(1)``):

* **baseline**: no detectors: reading, deserialising, decoding, pairing and
  tf only (measured in the same run);
* **all default detectors** of the built-in config, each at its
  ``frame_rate`` (Table 5.1), with tracking and fusion in the world model.

Columns: frames/s (RGB-D + thermal frames per wall second), the RGB-D frame
rate that this is equivalent to, then seconds spent in: decoding (image,
CameraInfo, tf, map messages into arrays), each detector, tracking + fusion
(``WorldModel.handle`` and the final flush), and the rest (rosbags reading
and deserialising, pairing, tf lookups, the loop). The worst frame is the
largest detector time of one frame (all of its detectors), beside the mean.

Run:  python3 benchmarks/bench_replay.py [--repeat 3] [--formats ros1 sqlite3 mcap]
"""

from __future__ import annotations

import argparse
import os
import shutil
import statistics
import sys
import tempfile
import time
from pathlib import Path

import cv2
import yaml

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from tests.runtime.bagdata import write_recording  # noqa: E402

from victimfusion.config import load_config  # noqa: E402
from victimfusion.runtime.pipeline import Pipeline  # noqa: E402
from victimfusion.runtime.recording import Recording  # noqa: E402
from victimfusion.world import WorldModel  # noqa: E402


class TimedWorld(WorldModel):
    """The world model with the time of ``handle`` and ``flush`` added up."""

    seconds = 0.0

    def handle(self, message):
        t0 = time.perf_counter()
        try:
            return super().handle(message)
        finally:
            self.seconds += time.perf_counter() - t0

    def flush(self):
        t0 = time.perf_counter()
        try:
            return super().flush()
        finally:
            self.seconds += time.perf_counter() - t0


def replay_once(path: Path, config) -> dict:
    with Recording(path) as rec:
        pipeline = Pipeline.for_recording(rec, config)
        source, stage = pipeline.source, pipeline.detector_stage
        world = pipeline.world = TimedWorld(config, occlusion=source.occlusion)
        per_frame: list[float] = []

        def timed(items):  # the detector stage's time per frame
            for item in items:
                t0 = time.perf_counter()
                out = list(stage([item]))
                per_frame.append(time.perf_counter() - t0)
                yield from out

        pipeline.stages = [timed]
        t0 = time.perf_counter()
        stats = pipeline.run()
        total = time.perf_counter() - t0
    frames = {n: s.counts["frames"] for n, s in source.streams.items()}
    detectors = dict(stage.seconds)
    rest = total - source.decode_seconds - sum(detectors.values()) - world.seconds
    return {
        "total": total,
        "frames": frames,
        "decode": source.decode_seconds,
        "detectors": detectors,
        "world": world.seconds,
        "rest": rest,
        "per_frame": per_frame,
        "batches": stats.accepted,
        "objects": len(world.objects()),
    }


def best_of(path: Path, config, repeat: int) -> dict:
    runs = [replay_once(path, config) for _ in range(repeat)]
    return min(runs, key=lambda r: r["total"])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--repeat", type=int, default=2, help="replays per case (best kept)")
    parser.add_argument("--formats", nargs="+", default=["ros1", "sqlite3", "mcap"])
    args = parser.parse_args()
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})
    cv2.setNumThreads(1)
    tmp = Path(tempfile.mkdtemp(prefix="bench-replay-"))
    try:
        config = load_config()
        empty = tmp / "no-detectors.yaml"
        empty.write_text(yaml.safe_dump({"sensors": {"cameras": {
            "rgbd": {"detectors": []}, "thermal": {"detectors": []}}}}))
        baseline_config = load_config(empty)
        print(f"one core; best of {args.repeat}; {os.cpu_count()} CPUs on this machine\n")
        for storage in args.formats:
            path = tmp / ("run.bag" if storage == "ros1" else f"run_{storage}")
            write_recording(path, storage)
            base = best_of(path, baseline_config, args.repeat)
            full = best_of(path, config, args.repeat)
            n_base = sum(base["frames"].values())
            n = sum(full["frames"].values())
            rgbd = full["frames"]["rgbd"]
            print(f"== {storage} ({path.name}: {n} frames: {full['frames']})")
            print(f"  baseline (no detectors): {n_base / base['total']:7.1f} frames/s "
                  f"({base['total']:.2f} s; decode {base['decode']:.2f} s, "
                  f"rest {base['rest']:.2f} s)")
            print(f"  all default detectors:   {n / full['total']:7.1f} frames/s "
                  f"= {rgbd / full['total']:.1f} RGB-D frames/s with their thermal frames "
                  f"({full['total']:.2f} s; {full['batches']} batches, "
                  f"{full['objects']} objects)")
            print("  where the time goes (s, share of the total):")
            parts = [("decode", full["decode"])]
            parts += [(f"detector {k}", v) for k, v in full["detectors"].items()]
            parts += [("tracking + fusion", full["world"]),
                      ("rest (read, pair, tf, loop)", full["rest"])]
            for name, seconds in parts:
                print(f"    {name:34s} {seconds:6.3f}  {100 * seconds / full['total']:5.1f} %")
            per = [1000 * s for s in full["per_frame"]]
            print(f"  detectors per frame: mean {statistics.fmean(per):.1f} ms, "
                  f"worst {max(per):.1f} ms\n")
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
