"""Benchmark of the victim simulator (thesis 5.6): simulated seconds per wall-clock second.

    python benchmarks/bench_sim.py [SCENARIO] [--repeat N]

Measures the built-in ``moving-robot`` scenario (thesis 6.3) by default:
the simulation alone, and the simulation plus the world model (tracking,
fusion and classification with the map's occlusion test), as ``victimfusion
run`` does it (without writing files or the report).
"""

from __future__ import annotations

import argparse
import time

from victimfusion.config import load_config
from victimfusion.geometry.visibility import OcclusionTest
from victimfusion.sim import load_scenario, make_caster, simulate
from victimfusion.world import WorldModel


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenario", nargs="?", default="moving-robot")
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    scenario = load_scenario(args.scenario)
    config = load_config()
    sim_times, world_times = [], []
    for seed in range(args.repeat):
        t0 = time.perf_counter()
        result = simulate(scenario, seed=seed, config=config)
        t1 = time.perf_counter()
        wm = WorldModel(config, occlusion=OcclusionTest(make_caster(scenario, result.grid)))
        for message in result.messages:
            wm.handle(message)
        wm.objects()
        t2 = time.perf_counter()
        sim_times.append(t1 - t0)
        world_times.append(t2 - t1)
    duration = result.ground_truth["duration"]
    sim = min(sim_times)
    both = min(s + w for s, w in zip(sim_times, world_times, strict=True))
    print(f"scenario {args.scenario}: {duration:.1f} s simulated, {len(result.messages)} batches")
    print(f"simulation alone:          {sim:7.3f} s wall  -> {duration / sim:8.1f} sim-s per s")
    print(f"simulation + world model:  {both:7.3f} s wall  -> {duration / both:8.1f} sim-s per s")


if __name__ == "__main__":
    main()
