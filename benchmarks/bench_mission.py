"""Benchmark of a long mission: does the world model keep up with real time?

    python benchmarks/bench_mission.py [--minutes 20] [--speed 1.0] [--factors 1 10]
                                       [--profile default|thesis]

A robot with the sensors of the built-in ``moving-robot`` scenario (thesis
6.3: an RGB-D camera at 3 Hz for faces, holes and QR codes, a thermal camera
at 10.7 Hz) drives along a corridor at ``--speed`` m/s for ``--minutes``,
past a victim, a heated hole, a hole and a QR sheet every 20 m, with the
random clutter of that scenario (the thesis' false-positive rates) times each
``--factors`` entry. The stream is simulated first; then it is fed through
the world model (with the map's occlusion test) and every simulated minute
the benchmark prints the stream seconds per wall second of that minute
(real time = 1) and per CPU second of this process (what the world model
itself costs, whatever else loads the machine), the live and counted tracks,
the objects, the process' resident memory, and the mean and worst fusion
cycle of that minute. The world model runs the bundled ``--profile``
(``default``, what users get; ``thesis`` beside it on request), named in
the output.

Each factor runs twice in the same process: as the world model is now
(tentative tracks expire, incremental fusion), and as a baseline with
``tentative_timeout: null`` and a full fusion every cycle (the behaviour
before). The summary gives the mean and the worst minute of each.
"""

from __future__ import annotations

import argparse
import copy
import os
import time
from pathlib import Path

import yaml

from victimfusion.config import config_from_mapping, load_config
from victimfusion.fusion.search import FusionCache
from victimfusion.geometry.visibility import OcclusionTest
from victimfusion.sim import make_caster, simulate
from victimfusion.sim.scenario import scenario_from_mapping
from victimfusion.world import WorldModel

SCENARIOS = Path(__file__).resolve().parents[1] / "src/victimfusion/sim/scenarios"


def mission(minutes: float, speed: float, clutter_factor: float):
    """The corridor mission as a scenario (see the module doc)."""
    base = yaml.safe_load((SCENARIOS / "moving-robot.yaml").read_text())
    length = minutes * 60.0 * speed
    data = copy.deepcopy(base)
    data["name"] = f"mission-{minutes:g}min-x{clutter_factor:g}"
    width = 4.0
    data["map"] = {
        "resolution": 0.1,
        "bounds": [-1.0, -1.0, length + 3.0, width + 1.0],
        "walls": [
            {"start": [-1.0, 0.0], "end": [length + 3.0, 0.0]},
            {"start": [-1.0, width], "end": [length + 3.0, width]},
        ],
    }
    objects = []
    for k, x in enumerate(range(10, int(length), 20)):
        objects += [
            {"name": f"Person {k}", "type": "sitting_victim", "position": [x, width - 0.3, 0.2]},
            {"name": f"Heated Hole {k}", "type": "heated_hole",
             "position": [x + 3.0, width - 0.12, 0.35]},
            {"name": f"Hole {k}", "type": "hole", "position": [x + 7.0, width - 0.12, 0.3]},
            {"name": f"QR {k}", "type": "qr_sheet", "position": [x + 11.0, width - 0.1, 0.6],
             "texts": {"qr_big": f"sheet {k}"}},
        ]
    data["objects"] = objects
    data["false_features"] = {
        "persistent": [],
        "clutter": [
            {**c, "rate": c["rate"] * clutter_factor} for c in base["false_features"]["clutter"]
        ],
    }
    robot = data["robots"][0]
    robot["position"] = [0.0, 1.0]
    robot["yaw_deg"] = 0.0
    robot["waypoints"] = [{"position": [length, 1.0], "speed": speed}]
    for sensor in robot["sensors"]:
        sensor["yaw_deg"] = 60.0  # looking ahead and to the left, at the objects
    return scenario_from_mapping(data, data["name"], SCENARIOS)


def rss_mb() -> float:
    with open(f"/proc/{os.getpid()}/statm") as fh:
        return int(fh.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 1e6


class _FullFusionWorld(WorldModel):
    """The baseline: a full fusion every cycle (no cluster or object reused)."""

    def _fuse(self):
        self._fusion_cache, self._object_cache = FusionCache(), {}
        return super()._fuse()


def replay(messages, config, occlusion, baseline: bool):
    """Feed the stream; one row per simulated minute.

    Row: (minute, stream s per wall s, stream s per CPU s of this process, live
    tracks, counted tracks, objects, RSS MB, the fusion cycles' mean and worst
    CPU ms, their worst wall ms). CPU time leaves out what other jobs on a
    loaded machine take; wall time is what a robot sees.
    """
    if baseline:
        data = config.model_dump(mode="json")
        for ft in data["feature_types"].values():
            ft["tentative_timeout"] = None
        config = config_from_mapping(data, "<baseline>")
    wm = (_FullFusionWorld if baseline else WorldModel)(config, occlusion=occlusion)
    rows = []
    minute, start = 1, messages[0]["stamp"]
    wall0, cpu0 = time.perf_counter(), time.process_time()
    cycles: list[tuple[float, float]] = []  # (cpu, wall) of each fusion cycle
    for msg in messages:
        while msg["stamp"] - start >= 60.0 * minute:
            wall, cpu = time.perf_counter(), time.process_time()
            cpu_ms = [1e3 * c for c, _ in cycles] or [0.0]
            rows.append((minute, 60.0 / max(wall - wall0, 1e-9), 60.0 / max(cpu - cpu0, 1e-9),
                         len(wm.tracks(include_tentative=True)), len(wm.tracks()),
                         len(wm.objects()), rss_mb(), sum(cpu_ms) / len(cpu_ms), max(cpu_ms),
                         1e3 * max((w for _, w in cycles), default=0.0)))
            minute, cycles = minute + 1, []
            wall0, cpu0 = time.perf_counter(), time.process_time()
        w0, c0 = time.perf_counter(), time.process_time()
        update = wm.handle(msg)
        if update.fused:
            cycles.append((time.process_time() - c0, time.perf_counter() - w0))
    wm.flush()
    return rows, wm


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--minutes", type=float, default=20.0)
    parser.add_argument("--speed", type=float, default=1.0, help="m/s")
    parser.add_argument("--factors", type=float, nargs="+", default=[1.0, 10.0])
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--no-baseline", action="store_true",
                        help="Only the world model as it is now.")
    parser.add_argument("--profile", default="default", help="bundled profile (default)")
    args = parser.parse_args()
    config = load_config(profile=args.profile)
    print(f"profile: {args.profile}")
    for factor in args.factors:
        scenario = mission(args.minutes, args.speed, factor)
        t0 = time.perf_counter()
        sim = simulate(scenario, seed=args.seed, config=config)
        print(f"\n== clutter x{factor:g}: {len(sim.messages)} batches, "
              f"{sum(len(m['features']) for m in sim.messages)} features, "
              f"simulated in {time.perf_counter() - t0:.1f} s")
        occlusion = OcclusionTest(make_caster(scenario, sim.grid))
        results = {}
        runs = (("now", False),) if args.no_baseline else (("now", False), ("baseline", True))
        for label, baseline in runs:
            rows, wm = replay(sim.messages, config, occlusion, baseline)
            results[label] = rows
            print(f"-- {label}: minute, stream s per wall s, per CPU s, live tracks, counted, "
                  "objects, RSS MB, fusion cycle CPU ms mean / worst, worst wall ms")
            for minute, rate, cpu_rate, live, counted, objects, mem, mean, worst, wall in rows:
                print(f"   {minute:3d}  {rate:7.1f}  {cpu_rate:7.1f}  {live:6d}  {counted:6d}  "
                      f"{objects:5d}  {mem:6.0f}  {mean:7.2f}  {worst:7.2f}  {wall:8.2f}")
            print(f"   end: {len(wm.tracks(include_tentative=True))} live tracks, "
                  f"{len(wm.tracks())} counted, {len(wm.objects())} objects")
        for label, rows in results.items():
            if rows:
                wall = [r[1] for r in rows]
                cpu = [r[2] for r in rows]
                print(f"   {label:8s}: stream s per wall s mean {sum(wall) / len(wall):.1f}, "
                      f"worst minute {min(wall):.1f}; per CPU s mean {sum(cpu) / len(cpu):.1f}, "
                      f"worst minute {min(cpu):.1f}; live tracks at the end {rows[-1][3]}, "
                      f"counted {rows[-1][4]}; fusion cycle CPU mean "
                      f"{sum(r[7] for r in rows) / len(rows):.2f} ms, worst "
                      f"{max(r[8] for r in rows):.2f} ms (last minute {rows[-1][7]:.2f} / "
                      f"{rows[-1][8]:.2f}); RSS {rows[-1][6]:.0f} MB")


if __name__ == "__main__":
    main()
