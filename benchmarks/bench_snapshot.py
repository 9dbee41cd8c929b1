"""Benchmark of a snapshot: the world model's explicit state against the object itself.

    python benchmarks/bench_snapshot.py [--scenario moving-robot] [--repeat 20]

The world model after the whole simulated mission (profile ``default``) is
saved and restored as a journal's snapshot does it now (``WorldModel.state()``
-> ``encode_state`` -> ``decode_state`` -> ``WorldModel.from_state``) and, as
the same-run baseline, as it was done before the versioned state (the
``WorldModel`` object itself through ``encode_state``/``decode_state``, attribute
by attribute). Prints the mean and the worst of ``--repeat`` runs of each, the
ratio new/old of the means, and the snapshot's size.
"""

from __future__ import annotations

import argparse
import statistics
import time

from victimfusion.config import load_config
from victimfusion.runtime.statecodec import decode_state, encode_state
from victimfusion.sim.scenario import load_scenario
from victimfusion.sim.simulator import simulate
from victimfusion.world import WorldModel


def _timed(fn, repeat: int) -> tuple[float, float, object]:
    times, out = [], None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return statistics.mean(times), max(times), out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="moving-robot")
    parser.add_argument("--repeat", type=int, default=20)
    args = parser.parse_args()
    config = load_config()
    sim = simulate(load_scenario(args.scenario), seed=1, config=config)
    world = WorldModel(config)
    for message in sim.messages:
        world.handle(message)
    world.flush()
    n_tracks = sum(len(t) for t in world.trackers.values())
    print(f"profile default, scenario {args.scenario}: {len(sim.messages)} messages, "
          f"{n_tracks} tracks, {len(world.objects())} objects; {args.repeat} runs each")

    def new_save():
        return encode_state({"world": world.state(), "extra": None})

    def old_save():
        occlusion, world.occlusion = world.occlusion, None
        try:
            return encode_state({"world": world, "extra": None})
        finally:
            world.occlusion = occlusion

    new_mean, new_max, (new_doc, new_arrays) = _timed(new_save, args.repeat)
    old_mean, old_max, (old_doc, old_arrays) = _timed(old_save, args.repeat)
    new_load_mean, new_load_max, _ = _timed(
        lambda: WorldModel.from_state(decode_state(new_doc, new_arrays)["world"], config),
        args.repeat)
    old_load_mean, old_load_max, _ = _timed(
        lambda: decode_state(old_doc, old_arrays)["world"], args.repeat)
    for name, (nm, nx), (om, ox) in (
        ("save", (new_mean, new_max), (old_mean, old_max)),
        ("load", (new_load_mean, new_load_max), (old_load_mean, old_load_max)),
    ):
        print(f"{name}: explicit state {1000 * nm:.2f} ms (worst {1000 * nx:.2f}), "
              f"object {1000 * om:.2f} ms (worst {1000 * ox:.2f}); ratio {nm / om:.2f}")
    print(f"size: explicit state {len(new_doc) + len(new_arrays)} bytes, "
          f"object {len(old_doc) + len(old_arrays)} bytes")


if __name__ == "__main__":
    main()
