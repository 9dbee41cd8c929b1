"""Mission figures: the thesis profile against the default profile on the same runs.

For every scenario and seed, the simulator stream is produced once and fed
through a world model of each profile (same features, same ground truth);
the evaluation counts what a rescue team counts (``evaluation.victims``):

* false victims per run (a victim object with no true victim within 0.5 m),
* missed detectable victims (a true victim detected in enough frames for a
  track, with no victim object within 0.5 m) and duplicate victims,
* wrong types (Table 6.4/6.9/6.14's N_wrong type over all object types),
* worst and mean position error of the found victims and of every matched object.

``--explain`` prints, for each remaining false, duplicate or missed victim, the
tracks of the object (type, probability, features/visible, position) and the
nearest ground truth, so every one can be told from its tracks.

Run:  python3 benchmarks/bench_missions.py --arenas 50     (moving-robot seeds 1-20,
                                          long-distance, ideal, generated arenas 1-50)
      python3 benchmarks/bench_missions.py --seeds 1 2 --explain
"""

from __future__ import annotations

import argparse
import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field

from victimfusion.config import load_config
from victimfusion.evaluation import evaluate_run
from victimfusion.geometry.visibility import OcclusionTest
from victimfusion.sim import Scenario, load_scenario, simulate
from victimfusion.sim.generate import generate_scenario
from victimfusion.sim.simulator import make_caster
from victimfusion.world import WorldModel

PROFILES = ("thesis", "default")


@dataclass
class Tally:
    runs: int = 0
    false_victims: int = 0
    missed_detectable: int = 0
    missed: int = 0
    duplicates: int = 0
    wrong_types: int = 0
    worst_false: int = 0
    victim_errors: list[float] = field(default_factory=list)
    object_errors: list[float] = field(default_factory=list)
    seconds: float = 0.0
    notes: list[str] = field(default_factory=list)


def run_one(scenario, seed: int | None, configs) -> dict[str, tuple]:
    """One simulation, one world model per profile.

    Returns:
        profile -> (evaluation, tracks, objects, world model seconds, ground truth).
    """
    sim = simulate(scenario, seed=seed, config=configs["default"])
    out = {}
    for name, config in configs.items():
        t0 = time.perf_counter()
        wm = WorldModel(config, occlusion=OcclusionTest(make_caster(scenario, sim.grid)))
        for message in sim.messages:
            wm.handle(message)
        tracks, objects = wm.tracks_document(), wm.objects_document()
        seconds = time.perf_counter() - t0
        ev = evaluate_run(sim.messages, sim.ground_truth, tracks, objects, config)
        out[name] = (ev, tracks, objects, seconds, sim.ground_truth)
    return out


def explain(ev: dict, tracks: dict, objects: dict, truth: dict) -> list[str]:
    """One line per false/duplicate/missed victim, with the object's tracks."""
    by_track = {t["id"]: t for t in tracks["tracks"]}
    by_object = {o["id"]: o for o in objects["objects"]}
    lines = []
    v = ev["victims"]

    def nearest(pos: Sequence[float]) -> str:
        best = min(truth["objects"], key=lambda t: math.dist(t["position"], pos))
        return f"{best['name']} ({best['type']}) {math.dist(best['position'], pos):.2f} m"

    def falses(pos: Sequence[float]) -> str:
        near = [
            f"{f['name'] or f['feature']} {math.dist(f['position'], pos):.2f} m"
            for f in truth.get("false_features", [])
            if math.dist(f["position"], pos) < 0.6
        ]
        return ", ".join(near) or "-"

    for kind, ids in (("FALSE", v["false_victim_ids"]), ("DUPLICATE", v["duplicate_victim_ids"])):
        for oid in ids:
            o = by_object[oid]
            parts = []
            for tid in o["tracks"]:
                t = by_track.get(tid)
                if t is not None:
                    parts.append(
                        f"{tid} p={t['probability']:.2f} {t['n_features']}/{t['n_visible']} "
                        f"at ({', '.join(f'{c:.2f}' for c in t['position'])})"
                    )
            scores = sorted(o["scores"].items(), key=lambda kv: -kv[1])[:3]
            lines.append(
                f"{kind} {oid}: {'; '.join(parts)}; scores "
                f"{', '.join(f'{k} {s:.2f}' for k, s in scores)}; nearest truth "
                f"{nearest(o['position'])}; persistent false features near: "
                f"{falses(o['position'])}"
            )
    for m in v["missed"]:
        if not m["detectable"]:
            continue
        t = next(t for t in truth["objects"] if t["name"] == m["name"])
        near = [
            f"{o['id']} {o['type']} {math.dist(o['position'], t['position']):.2f} m "
            f"[{', '.join(o['tracks'])}]"
            for o in objects["objects"]
            if math.dist(o["position"], t["position"]) < 1.0
        ]
        lines.append(
            f"MISSED {m['name']} ({m['detections']} detections): objects within 1 m: "
            f"{'; '.join(near) or 'none'}"
        )
    return lines


def main(argv: Sequence[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=list(range(1, 21)))
    parser.add_argument(
        "--scenarios", nargs="+", default=["moving-robot", "long-distance", "ideal"]
    )
    parser.add_argument(
        "--arenas", type=int, default=0, help="also N generated arenas (seeds 1..N)"
    )
    parser.add_argument("--explain", action="store_true", help="explain each false/missed victim")
    args = parser.parse_args(argv)
    configs = {p: load_config(profile=p) for p in PROFILES}
    rows: list[tuple[str, str, Tally]] = []
    groups: list[tuple[str, list[tuple[Scenario, int | None]]]] = []
    for name in args.scenarios:
        scenario = load_scenario(name)
        if name == "moving-robot":
            label = f"{name} seeds {args.seeds[0]}-{args.seeds[-1]}"
            groups.append((label, [(scenario, s) for s in args.seeds]))
        else:
            groups.append((name, [(scenario, None)]))
    if args.arenas:
        arenas = [(generate_scenario(s), None) for s in range(1, args.arenas + 1)]
        groups.append((f"generated arenas 1-{args.arenas}", arenas))
    for label, runs in groups:
        tallies = {p: Tally() for p in PROFILES}
        for scenario, seed in runs:
            name = scenario.name
            results = run_one(scenario, seed, configs)
            for p, (ev, tracks, objects, seconds, truth) in results.items():
                t = tallies[p]
                v = ev["victims"]
                t.runs += 1
                t.false_victims += v["false_victims"]
                t.worst_false = max(t.worst_false, v["false_victims"])
                t.missed_detectable += v["missed_detectable_victims"]
                t.missed += v["missed_victims"]
                t.duplicates += v["duplicate_victims"]
                t.wrong_types += sum(r["wrong_type"] for r in ev["objects"])
                t.seconds += seconds
                for e in ev["position_errors"]:
                    if e["distance"] is None:
                        continue
                    t.object_errors.append(e["distance"])
                    if e["type"] == "victim" and e["found_type"] in ("victim", "verified_victim"):
                        t.victim_errors.append(e["distance"])
                if args.explain:
                    for line in explain(ev, tracks, objects, truth):
                        t.notes.append(f"{name} seed {ev['seed']}: {line}")
        for p in PROFILES:
            rows.append((label, p, tallies[p]))

    def fmt(errors: list[float]) -> str:
        if not errors:
            return "-"
        return f"{max(errors):.3f} / {sum(errors) / len(errors):.3f}"

    header = (
        "| runs | profile | false victims / run (worst run) | missed detectable | missed all "
        "| duplicates | wrong types | victim error worst / mean [m] "
        "| object error worst / mean [m] | world model s / run |"
    )
    print(header)
    print("|" + "---|" * 10)
    for label, p, t in rows:
        print(
            f"| {label} | {p} | {t.false_victims / t.runs:.2f} ({t.worst_false}) "
            f"| {t.missed_detectable} | {t.missed} | {t.duplicates} | {t.wrong_types} "
            f"| {fmt(t.victim_errors)} | {fmt(t.object_errors)} | {t.seconds / t.runs:.2f} |"
        )
    if args.explain:
        for _label, p, t in rows:
            for note in t.notes:
                print(f"[{p}] {note}")


if __name__ == "__main__":
    main()
