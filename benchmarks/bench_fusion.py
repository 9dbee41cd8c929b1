"""Object-fusion time: production ``fuse`` against the literal Algorithm 2 (``fuse_literal``).

Scenes use the 7 feature types of the thesis profile (``load_config(profile="thesis")``:
face, heat, hole, motion, qr with 3 slots, verified_victim, false_victim; 9 slots).

* **realistic**: scenes of 1-4 tracks of different types within 0.3 m (victims
  face+heat+motion, heated holes heat+hole, holes, QR sheets of 1-3 codes, a
  few operator verifications) plus random single tracks, one scene per 25 m^2
  on average, so the area grows with the count (10 tracks: about 9 m x 9 m,
  1000 tracks: about 90 m x 90 m);
* **dense**: the same kinds of scene with every track within 2 m of every
  other (a ball of 2 m diameter): one cluster, the worst case for production.

Each measurement runs in a child process (fork) with a time cap and a memory
cap and is repeated until it has taken about 0.2 s (the best time is kept).
The literal algorithm is skipped at larger counts once a run took more than
``--grow-limit`` seconds or hit its cap (``--literal-cap``); production on the
dense scene likewise. Where both ran, the script asserts that they chose the
same objects (same tracks, same scores, same order).

Run:  python3 benchmarks/bench_fusion.py [--sizes 10 30 100 300 1000]
      python3 benchmarks/bench_fusion.py --quick        (smoke run, a few seconds)
"""

from __future__ import annotations

import argparse
import multiprocessing as mp
import queue
import resource
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from victimfusion.config import load_config
from victimfusion.fusion.hypothesis import FusionRules, FusionTrack, Hypothesis
from victimfusion.fusion.literal import fuse_literal
from victimfusion.fusion.objects import track_weight
from victimfusion.fusion.search import clusters, fuse

AREA_PER_SCENE = 25.0  # m^2
SCENE_RADIUS = 0.15  # tracks of a scene lie within 2 * 0.15 = 0.3 m of each other
DENSE_DIAMETER = 2.0  # m

#: Kinds of scene with their relative frequency (type names of the default config).
SCENES: tuple[tuple[tuple[str, ...], float], ...] = (
    (("face", "heat", "motion"), 3.0),  # a victim
    (("face", "heat"), 2.0),
    (("heat", "motion"), 1.0),
    (("face", "heat", "motion", "hole"), 1.0),  # a victim in a hole
    (("heat", "hole"), 2.0),  # a heated hole
    (("hole",), 1.0),
    (("qr", "qr", "qr"), 1.0),  # a sheet of codes
    (("qr", "qr"), 1.0),
    (("qr",), 1.0),
    (("verified_victim", "face", "heat"), 0.3),
    (("false_victim", "heat"), 0.3),
    (("single",), 3.0),  # one track of a random detector type
)
SINGLE_TYPES = ("face", "heat", "hole", "motion", "qr")
RADIUS = {"face": 0.1, "heat": 0.2, "hole": 0.25, "motion": 0.2, "qr": 0.05,
          "verified_victim": 0.3, "false_victim": 0.3}


def make_scene(n_tracks: int, dense: bool, seed: int) -> list[FusionTrack]:
    """``n_tracks`` FusionTracks of the default config, keys in type order then age."""
    config = load_config(profile="thesis")
    rules = FusionRules.from_config(config)
    type_index = {name: k for k, name in enumerate(rules.type_names)}
    rng = np.random.default_rng(seed)
    kinds = [k for k, _ in SCENES]
    freq = np.array([f for _, f in SCENES])
    groups: list[list[str]] = []
    total = 0
    while total < n_tracks:
        kind = list(kinds[rng.choice(len(kinds), p=freq / freq.sum())])
        if kind == ["single"]:
            kind = [SINGLE_TYPES[rng.integers(len(SINGLE_TYPES))]]
        kind = kind[: n_tracks - total]
        groups.append(kind)
        total += len(kind)
    if dense:
        centre_radius = DENSE_DIAMETER / 2.0 - SCENE_RADIUS
        centres = _in_ball(rng, len(groups), centre_radius) + [0.0, 0.0, 1.0]
    else:
        side = float(np.sqrt(AREA_PER_SCENE * len(groups)))
        centres = rng.uniform(0.0, 1.0, (len(groups), 3)) * [side, side, 1.0]
    raw = []
    for group, centre in zip(groups, centres, strict=True):
        offsets = _in_ball(rng, len(group), SCENE_RADIUS)
        for name, offset in zip(group, offsets, strict=True):
            radius = RADIUS[name] * float(rng.uniform(0.8, 1.25))
            raw.append((type_index[name], name, tuple(float(c) for c in centre + offset), radius,
                        float(rng.uniform(0.6, 0.99))))
    raw.sort(key=lambda r: r[0])  # stable: type order, then creation order ("age")
    method = config.fusion.position_method
    return [
        FusionTrack(key=i, id=f"{name}/{i}", type_index=k, position=pos, radius=radius,
                    probability=prob,
                    weight=track_weight(method, config.feature_types[name].fusion_weight, radius))
        for i, (k, name, pos, radius, prob) in enumerate(raw)
    ]


def _in_ball(rng: np.random.Generator, n: int, radius: float) -> np.ndarray:
    direction = rng.normal(size=(n, 3))
    direction /= np.linalg.norm(direction, axis=1, keepdims=True)
    return direction * radius * rng.uniform(0.0, 1.0, (n, 1)) ** (1.0 / 3.0)


# --------------------------------------------------------------------------- measuring


@dataclass(frozen=True)
class Timing:
    status: str  # "ok", "timeout" or "memory"
    seconds: float = float("nan")  # best of the repeats
    repeats: int = 0
    chosen: tuple[tuple[tuple[int, ...], float], ...] = ()  # (track keys, score) per object


Fuser = Callable[[FusionRules, Sequence[FusionTrack]], list[Hypothesis]]


def _child(fn: Fuser, rules: FusionRules, tracks: list[FusionTrack], memory_bytes: int,
           out: mp.Queue) -> None:
    resource.setrlimit(resource.RLIMIT_AS, (memory_bytes, memory_bytes))
    try:
        best = float("inf")
        spent = 0.0
        repeats = 0
        while spent < 0.2 or repeats < 1:
            t0 = time.perf_counter()
            chosen = fn(rules, tracks)
            took = time.perf_counter() - t0
            best, spent, repeats = min(best, took), spent + took, repeats + 1
            if repeats >= 50:
                break
        out.put(Timing("ok", best, repeats, tuple((h.key, h.score) for h in chosen)))
    except MemoryError:
        out.put(Timing("memory"))


def measure(fn: Fuser, rules: FusionRules, tracks: list[FusionTrack], cap: float,
            memory_gib: float) -> Timing:
    """Time ``fn(rules, tracks)`` in a child process, giving up after ``cap`` seconds."""
    ctx = mp.get_context("fork")
    out: mp.Queue = ctx.Queue()
    proc = ctx.Process(target=_child, args=(fn, rules, tracks, int(memory_gib * 2**30), out))
    proc.start()
    try:
        # The repeats may add up to 0.2 s beyond the first run.
        result = out.get(timeout=cap + 1.0)
    except queue.Empty:
        result = Timing("timeout")
    if result.status == "timeout":
        proc.terminate()
    proc.join()
    if proc.exitcode not in (0, None) and result.status == "ok":
        result = Timing("memory")
    return result


def fmt_time(t: Timing | None, cap: float) -> str:
    if t is None:
        return "skipped"
    if t.status == "timeout":
        return f"> {cap:g} s"
    if t.status == "memory":
        return "out of mem"
    if t.seconds < 1e-3:
        return f"{t.seconds * 1e6:.0f} us"
    if t.seconds < 1.0:
        return f"{t.seconds * 1e3:.1f} ms"
    return f"{t.seconds:.2f} s"


def _ratio(x: float) -> str:
    return f"{x:.2f}x" if x < 10 else f"{x:,.0f}x"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[10, 30, 100, 300, 1000],
                        help="numbers of tracks")
    parser.add_argument("--literal-cap", type=float, default=30.0,
                        help="seconds after which a literal run is abandoned")
    parser.add_argument("--production-cap", type=float, default=60.0,
                        help="seconds after which a production run is abandoned")
    parser.add_argument("--grow-limit", type=float, default=10.0,
                        help="after a run longer than this, larger counts are skipped")
    parser.add_argument("--memory-gib", type=float, default=6.0,
                        help="address-space limit of each measuring process")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--quick", action="store_true",
                        help="smoke run: 10 and 30 tracks, 2 s caps")
    args = parser.parse_args()
    if args.quick:
        args.sizes, args.literal_cap, args.production_cap, args.grow_limit = [10, 30], 2, 2, 1

    rules = FusionRules.from_config(load_config(profile="thesis"))
    print(f"default config: {len(rules.type_names)} feature types "
          f"({', '.join(rules.type_names)}), {rules.total_slots} slots, "
          f"cluster reach {rules.penalty_no_feature * (rules.total_slots - 1):g} m")
    header = (f"{'scene':<10}{'tracks':>7}{'clusters':>9}{'largest':>8}{'objects':>8}"
              f"{'production':>13}{'literal':>13}{'speed-up':>10}  same objects")
    print(header)
    print("-" * len(header))
    for dense in (False, True):
        literal_on = production_on = True
        for n in args.sizes:
            tracks = make_scene(n, dense, args.seed + n)
            groups = clusters(rules, tracks)
            prod = lit = None
            if production_on:
                prod = measure(fuse, rules, tracks, args.production_cap, args.memory_gib)
                if prod.status != "ok" or prod.seconds > args.grow_limit:
                    production_on = False
            if literal_on:
                lit = measure(fuse_literal, rules, tracks, args.literal_cap, args.memory_gib)
                if lit.status != "ok" or lit.seconds > args.grow_limit:
                    literal_on = False
            same = "-"
            n_objects = "-"
            if prod is not None and prod.status == "ok":
                n_objects = str(len(prod.chosen))
            if prod is not None and lit is not None and prod.status == lit.status == "ok":
                assert prod.chosen == lit.chosen, (
                    f"{'dense' if dense else 'realistic'} scene of {n} tracks: production "
                    f"chose {len(prod.chosen)} objects, literal {len(lit.chosen)}; they differ"
                )
                same = "yes (asserted)"
            speedup = "-"
            if prod is not None and lit is not None and prod.status == lit.status == "ok":
                speedup = _ratio(lit.seconds / prod.seconds)
            elif prod is not None and prod.status == "ok" and lit is not None:
                speedup = "> " + _ratio(args.literal_cap / prod.seconds)
            print(f"{'dense' if dense else 'realistic':<10}{n:>7}{len(groups):>9}"
                  f"{max(len(g) for g in groups):>8}{n_objects:>8}"
                  f"{fmt_time(prod, args.production_cap):>13}"
                  f"{fmt_time(lit, args.literal_cap):>13}{speedup:>10}  {same}")
    print("\nclusters/largest: independent groups of production's split and the size of the "
          "largest;\n'skipped': not run because a smaller count took more than "
          f"{args.grow_limit:g} s or hit its cap;\n'> X s': abandoned at the cap "
          "(a speed-up '> N x' is then a lower bound).")


if __name__ == "__main__":
    main()
