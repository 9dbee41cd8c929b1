"""Static and moving victims with the position estimators ``mean`` and ``cv_kalman``.

For each built-in scenario (the thesis' 6.1-6.3 and ``walking-victim``) and
profile, every feature type but the operator's gets ``position: {method:
mean}`` or ``{method: cv_kalman}`` (its defaults) and the run is evaluated
(chapter 6 and, for moving objects, by trajectory). Columns: tracks and
objects at the end, objects of the right type, victims found of the true
ones, false and duplicate victims, the mean position error of the matched
objects (m); for the walking victim the tracks that took its features, the
distinct object ids it was reported as, the share of fusion cycles it was
reported within 0.5 m, and its mean position error over those cycles.

Run:  python3 benchmarks/bench_moving_victims.py [--profiles thesis default]
"""

from __future__ import annotations

import argparse

from victimfusion.config import config_from_mapping, profile_mapping
from victimfusion.sim import load_scenario
from victimfusion.sim.runs import run_scenario

SCENARIOS = ("ideal", "long-distance", "moving-robot", "walking-victim")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--profiles", nargs="+", default=["thesis", "default"])
    ap.add_argument("--scenarios", nargs="+", default=list(SCENARIOS))
    args = ap.parse_args()
    print("| profile | scenario | position | tracks | objects | right type | victims | false "
          "| duplicate | error m | walker: tracks | ids | reported | error m |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for profile in args.profiles:
        for name in args.scenarios:
            scenario = load_scenario(name)
            for method in ("mean", "cv_kalman"):
                data = profile_mapping(profile)
                for spec in data["feature_types"].values():
                    if not spec.get("verification"):
                        spec["position"] = {"method": method}
                run = run_scenario(scenario, config_from_mapping(data, f"<{profile}, {method}>"))
                ev = run.evaluation
                v = ev["victims"]
                right = sum(1 for o in v["per_object"] if o["verdict"] == "correct")
                moving = ev.get("moving", [])
                walker = (
                    f"{len(moving[0]['tracks'])} | {len(moving[0]['object_ids'])} | "
                    f"{moving[0]['reported_rate']:.2f} | {moving[0]['mean_error']:.3f}"
                    if moving
                    else "| | |"
                )
                print(
                    f"| {profile} | {name} | {method} | {ev['totals']['tracks']} | "
                    f"{ev['totals']['detected_objects']} | {right} | "
                    f"{v['found_victims']}/{v['true_victims']} | {v['false_victims']} | "
                    f"{v['duplicate_victims']} | {ev['mean_position_error']:.3f} | {walker} |",
                    flush=True,
                )


if __name__ == "__main__":
    main()
