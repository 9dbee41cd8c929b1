"""Cost of the MCAP sink (run.mcap, thesis 5.5.4): per fusion cycle and as a share of a run.

1. **Per fusion cycle** at 100 and 1000 objects (2.5 tracks per object, all
   object and feature types of the default config): one cycle publishes the
   markers of every track and object (one SceneUpdate per type, eq. 5.1/5.2
   colours, labels) and the /tracks and /objects JSON tables. Baseline in the
   same run: ResultFiles writing tracks.json + objects.json of the same
   state (the sink every run already has). Mean and worst of the cycles,
   once with every probability changed (every entity rebuilt) and once with
   the same state again (entities reused).
2. **Share of ``victimfusion run``** (moving-robot, the default scenario):
   the wall-clock time spent inside the MCAP sink (a timing wrapper around
   it) as a share of the world-model loop and of the whole command
   (simulation + loop + run folder), after a warm-up run; the same run
   without the sink is printed as the baseline.
3. **Per batch**: the tf of one FeatureBatch (map -> sensor) against
   ``WorldModel.handle`` of that batch, on the same stream.

Run:  python3 benchmarks/bench_mcap.py [--sizes 100 1000] [--repeat 3]
      python3 benchmarks/bench_mcap.py --quick      (smoke run, a few seconds)
"""

from __future__ import annotations

import argparse
import random
import statistics
import tempfile
import time
from dataclasses import replace
from pathlib import Path

from victimfusion.config import load_config
from victimfusion.messages import ObjectSnapshot, TrackSnapshot
from victimfusion.runtime import ResultFiles, Sink
from victimfusion.runtime.mcap_out import McapWriter
from victimfusion.sim.runs import run_scenario, write_run
from victimfusion.sim.scenario import load_scenario
from victimfusion.world import WorldModel


def _state(n_objects: int, seed: int = 1) -> tuple[list[TrackSnapshot], list[ObjectSnapshot]]:
    """``n_objects`` objects of random types, each of 1-4 tracks, spread over the area."""
    config = load_config()
    rng = random.Random(seed)
    feature_types = [n for n, t in config.feature_types.items() if not t.verification]
    object_types = list(config.object_types)
    side = (25.0 * n_objects) ** 0.5
    tracks: list[TrackSnapshot] = []
    objects: list[ObjectSnapshot] = []
    counters = dict.fromkeys(feature_types, 0)
    for i in range(n_objects):
        x, y = rng.uniform(0, side), rng.uniform(0, side)
        ids = []
        for _ in range(rng.choice((1, 2, 3, 4))):
            ft = rng.choice(feature_types)
            counters[ft] += 1
            track = TrackSnapshot(
                id=f"{ft}/{counters[ft]}",
                feature_type=ft,
                position=(x + rng.gauss(0, 0.05), y + rng.gauss(0, 0.05), 0.4),
                radius=0.1,
                probability=rng.uniform(0.3, 1.0),
                n_features=10,
                n_visible=12,
                text="QR-1" if ft == "qr" else None,
            )
            tracks.append(track)
            ids.append(track.id)
        kind = rng.choice(object_types)
        objects.append(
            ObjectSnapshot(
                id=f"object/{i + 1}",
                type=kind,
                position=(x, y, 0.4),
                radius=0.2,
                probability=rng.uniform(0.3, 1.0),
                scores={t: 0.1 for t in object_types},
                tracks=tuple(ids),
            )
        )
    return tracks, objects


class _Frozen(WorldModel):
    """A world model whose documents are a fixed state (for the ResultFiles baseline)."""

    def __init__(self, tracks, objects) -> None:
        super().__init__(load_config())
        self._t, self._o = tracks, objects
        self.stamp = 1.0

    def tracks_document(self):
        return {"stamp": self.stamp, "tracks": [t.to_dict() for t in self._t]}

    def objects_document(self):
        return {"stamp": self.stamp, "objects": [o.to_dict() for o in self._o]}


def per_cycle(sizes: list[int], cycles: int, folder: Path) -> None:
    print("1. MCAP sink per fusion cycle (markers + objects table), baseline: ResultFiles.write")
    print("   'all changed': every probability changed; 'unchanged': the same state again")
    print(
        f"{'objects':>8} {'tracks':>7} {'all changed':>12} {'worst':>8} {'unchanged':>10}"
        f" {'worst':>8} {'KiB/cycle':>10} {'files mean':>11} {'worst':>8}"
    )
    for n in sizes:
        tracks, objects = _state(n)
        world = WorldModel(load_config())
        path = folder / f"cycle-{n}.mcap"
        sink = McapWriter(path)
        sink.start(world)
        times, same = [], []
        for k in range(cycles):
            # every track and object changed (its probability): every entity is rebuilt
            tracks = [replace(t, probability=0.3 + (k % 7) * 0.1) for t in tracks]
            objects = [replace(o, probability=0.3 + (k % 7) * 0.1) for o in objects]
            t0 = time.perf_counter()
            sink.publish_cycle(float(k), tracks, objects)
            times.append(time.perf_counter() - t0)
        for k in range(cycles):  # nothing changed since the last cycle
            t0 = time.perf_counter()
            sink.publish_cycle(float(cycles + k), tracks, objects)
            same.append(time.perf_counter() - t0)
        sink.close()
        size = path.stat().st_size / (2 * cycles) / 1024
        files = ResultFiles(folder / f"files-{n}")
        frozen = _Frozen(tracks, objects)
        files.start(frozen)
        base = []
        for _ in range(cycles):
            t0 = time.perf_counter()
            files.write(frozen)
            base.append(time.perf_counter() - t0)
        print(
            f"{n:>8} {len(tracks):>7} {statistics.mean(times) * 1e3:>10.2f}ms"
            f" {max(times) * 1e3:>6.2f}ms {statistics.mean(same) * 1e3:>8.2f}ms"
            f" {max(same) * 1e3:>6.2f}ms {size:>10.1f}"
            f" {statistics.mean(base) * 1e3:>9.2f}ms {max(base) * 1e3:>6.2f}ms"
        )


def per_batch(messages: list[dict], scenario_name: str, folder: Path) -> None:
    world = WorldModel(load_config())
    sink = McapWriter(folder / "tf.mcap")
    sink.start(world)
    tf_times, handle_times = [], []
    for message in messages:
        t0 = time.perf_counter()
        world.handle(message)
        t1 = time.perf_counter()
        s = message["sensor"]
        sink.publish_tf([(message["stamp"], "map", s["frame"], (s["position"], s["orientation"]))])
        t2 = time.perf_counter()
        handle_times.append(t1 - t0)
        tf_times.append(t2 - t1)
    sink.close()
    print(f"\n3. tf per FeatureBatch ({scenario_name} stream), baseline: WorldModel.handle")
    print(
        f"   tf: mean {statistics.mean(tf_times) * 1e6:.1f} us, worst {max(tf_times) * 1e6:.1f} us;"
        f" handle: mean {statistics.mean(handle_times) * 1e6:.1f} us,"
        f" worst {max(handle_times) * 1e3:.2f} ms ({len(messages)} batches)"
    )


class _Timed(Sink):
    """Runs another sink and adds up the wall-clock time spent inside it."""

    def __init__(self, inner: Sink) -> None:
        self.inner, self.seconds = inner, 0.0

    def _timed(self, method, *args):
        t0 = time.perf_counter()
        method(*args)
        self.seconds += time.perf_counter() - t0

    def start(self, world):
        self._timed(self.inner.start, world)

    def data(self, item):
        self._timed(self.inner.data, item)

    def update(self, item, update):
        self._timed(self.inner.update, item, update)

    def finish(self, world, stats):
        self._timed(self.inner.finish, world, stats)


def share_of_run(scenario_name: str, repeat: int, folder: Path) -> list[dict]:
    scenario = load_scenario(scenario_name)
    rows = []
    messages: list[dict] = []
    write_run(run_scenario(scenario), folder / "warm-up")  # imports, JIT, caches
    for k in range(repeat):
        t0 = time.perf_counter()
        bare = run_scenario(scenario)
        write_run(bare, folder / f"bare-{k}")
        bare_total = time.perf_counter() - t0
        t0 = time.perf_counter()
        timed = _Timed(McapWriter(folder / f"run-{k}.mcap"))
        out = run_scenario(scenario, sinks=[timed])
        write_run(out, folder / f"run-{k}")
        total = time.perf_counter() - t0
        rows.append((timed.seconds, out.world_seconds, total, bare.world_seconds, bare_total))
        messages = out.sim.messages
    size = (folder / "run-0.mcap").stat().st_size
    n_cycles = timed.inner.n_cycles  # type: ignore[attr-defined]
    sink_s = [r[0] for r in rows]
    print(f"\n2. share of `victimfusion run {scenario_name}` ({repeat} runs; mean, worst)")
    print(
        f"   time inside the MCAP sink: {statistics.mean(sink_s):.3f} s, worst {max(sink_s):.3f} s"
        f" ({n_cycles} fusion cycles, {len(messages)} batches; run.mcap {size / 1024:.0f} KiB)"
    )
    loop_share = [r[0] / r[1] * 100 for r in rows]
    total_share = [r[0] / r[2] * 100 for r in rows]
    print(
        f"   share of the world-model loop: {statistics.mean(loop_share):.1f} %,"
        f" worst {max(loop_share):.1f} %; of the whole command:"
        f" {statistics.mean(total_share):.1f} %, worst {max(total_share):.1f} %"
    )
    print(
        f"   baseline without the sink: loop {statistics.mean(r[3] for r in rows):.3f} s,"
        f" command {statistics.mean(r[4] for r in rows):.3f} s;"
        f" with it: loop {statistics.mean(r[1] for r in rows):.3f} s,"
        f" command {statistics.mean(r[2] for r in rows):.3f} s"
    )
    return messages


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[100, 1000])
    parser.add_argument("--cycles", type=int, default=20)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--scenario", default="moving-robot")
    parser.add_argument("--quick", action="store_true")
    args = parser.parse_args()
    if args.quick:
        args.sizes, args.cycles, args.repeat, args.scenario = [100], 3, 1, "ideal"
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        per_cycle(args.sizes, args.cycles, folder)
        messages = share_of_run(args.scenario, args.repeat, folder)
        per_batch(messages, args.scenario, folder)


if __name__ == "__main__":
    main()
