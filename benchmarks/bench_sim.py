"""Benchmark of the victim simulator (thesis 5.6): simulated seconds per wall-clock second.

    python benchmarks/bench_sim.py [SCENARIO] [--repeat N]

Measures the built-in ``moving-robot`` scenario (thesis 6.3) by default:
the simulation alone, and the simulation plus the world model (tracking,
fusion and classification with the map's occlusion test), as ``victimfusion
run`` does it (without writing files or the report), once per profile: the
``thesis`` rules as the baseline beside the ``default`` profile (contrary
evidence, merging, pair gate), on the same streams.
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
    configs = {p: load_config(profile=p) for p in ("thesis", "default")}
    sim_times: list[float] = []
    world_times: dict[str, list[float]] = {p: [] for p in configs}
    for seed in range(args.repeat):
        t0 = time.perf_counter()
        result = simulate(scenario, seed=seed, config=configs["default"])
        sim_times.append(time.perf_counter() - t0)
        for name, config in configs.items():
            t1 = time.perf_counter()
            wm = WorldModel(config, occlusion=OcclusionTest(make_caster(scenario, result.grid)))
            for message in result.messages:
                wm.handle(message)
            wm.objects()
            world_times[name].append(time.perf_counter() - t1)
    duration = result.ground_truth["duration"]
    sim = min(sim_times)
    print(f"scenario {args.scenario}: {duration:.1f} s simulated, {len(result.messages)} batches")
    print(f"simulation alone:          {sim:7.3f} s wall  -> {duration / sim:8.1f} sim-s per s")
    for name, times in world_times.items():
        both = sim + min(times)
        worst = max(s + w for s, w in zip(sim_times, times, strict=True))
        print(
            f"simulation + world model ({name:7}): best {both:7.3f} s, worst {worst:7.3f} s wall"
            f"  -> {duration / both:8.1f} sim-s per s"
        )


if __name__ == "__main__":
    main()
