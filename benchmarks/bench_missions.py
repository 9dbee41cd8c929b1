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

``--sites N`` (and ``--held-out N``) also runs generated sites of unseen
kinds (:mod:`victimfusion.sim.sites`: rubble fields, rooms, held-out
corridors; silent, calling, trapped, crawling, child and paired victims; dogs,
mannequins, posters, engines, pipes, sunlit rubble, tarps; two robots) and
prints per family and profile: recall of detectable victims, false victims
per site, possible victims at no victim per site, victim position error, and
the time to report (first detection of a victim's feature to the first fusion
cycle with a victim-class object within 0.5 m), median and worst.

Run:  python3 benchmarks/bench_missions.py --arenas 50     (moving-robot seeds 1-20,
                                          long-distance, ideal, generated arenas 1-50)
      python3 benchmarks/bench_missions.py --seeds 1 2 --explain
      python3 benchmarks/bench_missions.py --scenarios --seeds 1 --sites 10 --held-out 5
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
from victimfusion.sim.sites import HELD_OUT_SEED, generate_site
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
        "--scenarios", nargs="*", default=["moving-robot", "long-distance", "ideal"]
    )
    parser.add_argument(
        "--arenas", type=int, default=0, help="also N generated arenas (seeds 1..N)"
    )
    parser.add_argument("--explain", action="store_true", help="explain each false/missed victim")
    parser.add_argument("--sites", type=int, default=0, help="N generated sites (seeds 1..N)")
    parser.add_argument(
        "--held-out", type=int, default=0, help=f"N held-out sites (seeds {HELD_OUT_SEED}..)"
    )
    args = parser.parse_args(argv)
    configs = {p: load_config(profile=p) for p in PROFILES}
    if args.sites or args.held_out:
        seeds = list(range(1, args.sites + 1))
        seeds += list(range(HELD_OUT_SEED, HELD_OUT_SEED + args.held_out))
        site_table(seeds, configs)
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


VICTIM_CLASS = ("victim", "possible_victim", "verified_victim")


def run_site(seed: int, configs) -> tuple[str, dict[str, dict]]:
    """One generated site, simulated once, through each profile's world model.

    Returns:
        (family label, profile -> figures of the site).
    """
    scenario, family, held_out = generate_site(seed)
    sim = simulate(scenario, config=configs["default"])
    first_seen: dict[str, float] = {}  # victim name -> first stamp one of its features was found
    feature_owner = {f["id"]: t["name"] for t in sim.ground_truth["objects"]
                     if t["type"] == "victim" for f in t["features"]}
    for frame in sim.ground_truth["frames"]:
        for label in frame["labels"]:
            name = feature_owner.get(label["id"])
            if name is not None and name not in first_seen:
                first_seen[name] = frame["stamp"]
    truth = {t["name"]: t for t in sim.ground_truth["objects"] if t["type"] == "victim"}
    out = {}
    for p, config in configs.items():
        wm = WorldModel(config, occlusion=OcclusionTest(make_caster(scenario, sim.grid)))
        reported: dict[str, float] = {}
        for message in sim.messages:
            if message.get("feature_type") not in (None, *config.feature_types):
                continue  # the thesis profile has no co2 or sound types
            update = wm.handle(message)
            if update is None or update.objects is None:
                continue
            claimed = [o.position for o in update.objects if o.type in VICTIM_CLASS]
            for name, t in truth.items():
                if name not in reported and any(
                    math.dist(c, t["position"]) <= 0.5 for c in claimed
                ):
                    reported[name] = float(update.stamp or 0.0)
        tracks, objects = wm.tracks_document(), wm.objects_document()
        ev = evaluate_run(sim.messages, sim.ground_truth, tracks, objects, config)
        v = ev["victims"]
        delays = [reported[n] - first_seen[n] for n in reported if n in first_seen]
        errors = [e["distance"] for e in ev["position_errors"]
                  if e["distance"] is not None and e["type"] == "victim"
                  and e["found_type"] in VICTIM_CLASS]
        out[p] = {"detectable": v["detectable_victims"],
                  "found": v["detectable_victims"] - v["missed_detectable_victims"],
                  "false": v["false_victims"], "false_pv": sum(1 for o in v["per_object"]
                                  if o["type"] == "possible_victim"
                                  and o["verdict"] == "false_victim"),
                  "delays": delays, "errors": errors}
    return f"{family}{' (held out)' if held_out else ''}", out


def site_table(seeds: Sequence[int], configs) -> None:
    """The issue's table for generated sites: per family and profile."""
    rows: dict[tuple[str, str], dict] = {}
    for seed in seeds:
        family, per = run_site(seed, configs)
        for p, r in per.items():
            acc = rows.setdefault((family, p), {"sites": 0, "detectable": 0, "found": 0,
                                                "false": 0, "false_pv": 0, "delays": [],
                                                "errors": []})
            acc["sites"] += 1
            for k in ("detectable", "found", "false", "false_pv"):
                acc[k] += r[k]
            acc["delays"] += r["delays"]
            acc["errors"] += r["errors"]
    print("| family | profile | sites | recall of detectable | false victims / site "
          "| possible victims at no victim / site | victim error mean / worst [m] "
          "| time to report median / worst [s] |")
    print("|" + "---|" * 8)
    for (family, p), a in sorted(rows.items()):
        n = a["sites"]
        err = a["errors"]
        delays = sorted(a["delays"])
        e_txt = f"{sum(err) / len(err):.2f} / {max(err):.2f}" if err else "-"
        d_txt = f"{delays[len(delays) // 2]:.1f} / {delays[-1]:.1f}" if delays else "-"
        print(f"| {family} | {p} | {n} | {a['found'] / max(a['detectable'], 1):.2f} "
              f"({a['found']}/{a['detectable']}) | {a['false'] / n:.2f} | {a['false_pv'] / n:.2f} "
              f"| {e_txt} | {d_txt} |")


if __name__ == "__main__":
    main()
