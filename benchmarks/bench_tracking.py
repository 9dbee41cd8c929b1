"""Feature-tracking throughput: victimfusion's FeatureTracker against norfair and Stone Soup.

The stream (the same for every tracker, seeded, generated before any timing):
N static targets at random places in a 50 m x 50 m x 2 m box, each detected
with probability 0.7 per frame with Gaussian noise sigma = 0.03 m per axis,
plus 2 clutter detections per frame uniform in the box; 200 frames at 10 Hz,
the detections of a frame in random order. For victimfusion each frame is one
FeatureBatch of type ``face`` (feature radius 0.05 m, p_seen 0.7, p_unseen
0.4) whose field of view is a sphere around the box centre that covers the
whole box, so every track is updated in every frame (Algorithm 1, 4.3).

Rows (detections per second, ``time.perf_counter`` around the update calls only):

* ``vf <profile> (WorldModel, fusion 1 Hz)``: ``WorldModel.handle`` on the
  decoded JSON dicts as a user runs it: message validation, tracking (with
  the default profile's track merging and evidence counting) and the
  profile's fusion every stream second (``fusion.interval: 1``, the bundled
  value);
* ``vf <profile> (WorldModel, fusion off)``: the same with
  ``fusion.interval: null``;
* ``vf <profile> (tracker)``: bare ``FeatureTracker.handle`` on pre-parsed
  ``FeatureBatch`` objects;
* with ``--global``, the same WorldModel/tracker rows with ``assignment:
  global`` instead of the profiles' greedy one (Algorithm 1).

``<profile>`` is ``default`` (what users get) and ``thesis`` (``profile:
thesis``), both in every run (``--profiles``);
* ``norfair``: ``Tracker(distance_function="euclidean", distance_threshold=0.3)``
  with its defaults otherwise, one ``Detection`` of shape (1, 3) per detection
  (norfair accepts 2 or 3 dimensions; "euclidean" is scipy's cdist over the
  flattened points, so it is the 3D distance);
* ``Stone Soup``: ``MultiTargetTracker`` with a 3D random-walk Kalman
  predictor/updater (``LinearGaussian`` measurement model), a
  ``DistanceHypothesiser`` with ``Mahalanobis`` (missed distance 4),
  ``GNNWith2DAssignment``, a ``MultiMeasurementInitiator`` (3 points) and
  ``UpdateTimeStepsDeleter`` (10 steps).

The Detection objects of the baselines are built before timing, like our
pre-parsed batches. A run that takes less than ``--repeat-seconds`` (2 s) is
repeated (fresh tracker, at most 5 runs, 2 s in all) and the fastest is kept,
the same rule for every tracker. Every run stops after the first frame that
ends past ``--budget-seconds``; such a rate is over the frames done and marked
with ``*``.

The quality lines show that a fast result is not a wrong one: tracks that count
at the end (ours: ``min_features`` reached; norfair: initialised; Stone Soup:
confirmed) against N, and the fraction of targets with such a track within 0.1 m.

Run:  python3 benchmarks/bench_tracking.py [--sizes 10 100 1000] [--budget-seconds 60] [--global]
      python3 benchmarks/bench_tracking.py --quick        (smoke run, a few seconds)
      python3 benchmarks/bench_tracking.py --profile      (cProfile of ours at the largest N)
Needs ``pip install -e '.[bench]'`` for the baselines (skipped with a note if missing).
"""

from __future__ import annotations

import argparse
import cProfile
import datetime as dt
import io
import math
import pstats
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.spatial import cKDTree

from victimfusion.config import Config, config_from_mapping, profile_mapping
from victimfusion.messages import FeatureBatch
from victimfusion.tracking.tracker import FeatureTracker
from victimfusion.world import WorldModel

BOX = np.array([50.0, 50.0, 2.0])  # metres
P_DETECT = 0.7
SIGMA = 0.03  # metres, per axis
CLUTTER_PER_FRAME = 2
RATE_HZ = 10.0
FEATURE_RADIUS = 0.05
P_SEEN, P_UNSEEN = 0.7, 0.4
FEATURE_TYPE = "face"
QUALITY_RADIUS = 0.1  # metres


# --------------------------------------------------------------------------- the stream


@dataclass(frozen=True)
class Stream:
    targets: np.ndarray  # (N, 3)
    stamps: np.ndarray  # (frames,)
    frames: list[np.ndarray]  # per frame (m, 3), targets and clutter shuffled

    @property
    def n_detections(self) -> int:
        return sum(len(f) for f in self.frames)


def make_stream(n_targets: int, n_frames: int, seed: int) -> Stream:
    rng = np.random.default_rng(seed)
    targets = rng.uniform(0.0, 1.0, (n_targets, 3)) * BOX
    frames = []
    for _ in range(n_frames):
        seen = targets[rng.random(n_targets) < P_DETECT]
        noisy = seen + rng.normal(0.0, SIGMA, seen.shape)
        clutter = rng.uniform(0.0, 1.0, (CLUTTER_PER_FRAME, 3)) * BOX
        frame = np.concatenate([noisy, clutter])
        frames.append(frame[rng.permutation(len(frame))])
    stamps = np.arange(n_frames) / RATE_HZ
    return Stream(targets, stamps, frames)


def batch_dicts(stream: Stream) -> list[dict[str, Any]]:
    """The FeatureBatch JSON objects of the stream (DESIGN.md interchange format)."""
    centre = (BOX / 2.0).tolist()
    fov_radius = float(np.linalg.norm(BOX / 2.0)) + 1.0  # covers the whole box
    out = []
    for stamp, frame in zip(stream.stamps.tolist(), stream.frames, strict=True):
        out.append(
            {
                "stamp": stamp,
                "detector": "bench",
                "feature_type": FEATURE_TYPE,
                "sensor": {
                    "frame": "bench",
                    "position": centre,
                    "orientation": [0.0, 0.0, 0.0, 1.0],
                    "fov": {"kind": "sphere", "radius": fov_radius},
                },
                "p_seen": P_SEEN,
                "p_unseen": P_UNSEEN,
                "features": [
                    {"position": p, "radius": FEATURE_RADIUS, "text": None}
                    for p in frame.tolist()
                ],
            }
        )
    return out


def bench_config(profile: str, assignment: str | None = None, fusion: bool = False) -> Config:
    """A bundled profile, optionally with another assignment method; fusion at the profile's
    1 Hz or off."""
    data = profile_mapping(profile)
    if assignment is not None:
        data["feature_types"][FEATURE_TYPE]["assignment"] = {"method": assignment}
    if not fusion:
        data["fusion"]["interval"] = None
    return config_from_mapping(data, f"<bench, profile {profile}, assignment {assignment}>")


@dataclass(frozen=True)
class Row:
    """One of our rows: a profile, WorldModel or bare tracker, fusion on or off."""

    profile: str
    world: bool
    fusion: bool = False
    assignment: str | None = None  # None: the profile's own (greedy)

    @property
    def label(self) -> str:
        how = "greedy" if self.assignment is None else self.assignment
        where = ("WorldModel, fusion 1 Hz" if self.fusion else "WorldModel, fusion off"
                 ) if self.world else "tracker"
        return f"vf {self.profile} {how} ({where})"


# --------------------------------------------------------------------------- measuring


@dataclass(frozen=True)
class Result:
    rate: float  # detections per second
    frames_done: int
    n_frames: int
    seconds: float
    n_tracks: int  # tracks that count at the end
    found: float  # fraction of targets with such a track within QUALITY_RADIUS

    @property
    def partial(self) -> bool:
        return self.frames_done < self.n_frames


def quality(estimates: np.ndarray, targets: np.ndarray) -> tuple[int, float]:
    estimates = np.asarray(estimates, dtype=float).reshape(-1, 3)
    if not len(estimates):
        return 0, 0.0
    d, _ = cKDTree(estimates).query(targets, distance_upper_bound=QUALITY_RADIUS)
    return len(estimates), float(np.mean(np.isfinite(d)))


def run_frames(
    stream: Stream,
    inputs: Sequence[Any],
    step: Callable[[int, Any], None],
    estimates: Callable[[], np.ndarray],
    budget: float,
) -> Result:
    """Feed ``inputs`` (one per frame) to ``step`` until done or the budget is spent."""
    elapsed = 0.0
    done = n_det = 0
    for i, item in enumerate(inputs):
        t0 = time.perf_counter()
        step(i, item)
        elapsed += time.perf_counter() - t0
        done += 1
        n_det += len(stream.frames[i])
        if elapsed > budget:
            break
    n_tracks, found = quality(estimates(), stream.targets)
    return Result(n_det / elapsed, done, len(inputs), elapsed, n_tracks, found)


REPEAT = {"seconds": 2.0, "runs": 5}  # set from the command line


def best_of(run: Callable[..., Result], *args: Any) -> Result:
    """The fastest of fresh runs, repeated while they took less than ``min_seconds`` in all.

    Short runs are at the mercy of other processes; a run of a few seconds or
    more is done once. The same rule holds for every tracker.
    """
    min_seconds, max_runs = REPEAT["seconds"], REPEAT["runs"]
    best = run(*args)
    spent, runs = best.seconds, 1
    while spent < min_seconds and runs < max_runs:
        r = run(*args)
        spent, runs = spent + r.seconds, runs + 1
        if r.rate > best.rate:
            best = r
    return best


def counted_positions(tracker: FeatureTracker) -> np.ndarray:
    return tracker.table.position[tracker.counted_rows()]


def run_world(stream: Stream, dicts: list[dict[str, Any]], row: Row, budget: float):
    wm = WorldModel(bench_config(row.profile, row.assignment, row.fusion))
    return run_frames(
        stream,
        dicts,
        lambda _i, d: wm.handle(d),
        lambda: counted_positions(wm.trackers[FEATURE_TYPE]),
        budget,
    )


def run_tracker(stream: Stream, batches: list[FeatureBatch], row: Row, budget: float):
    cfg = bench_config(row.profile, row.assignment).feature_types[FEATURE_TYPE]
    tracker = FeatureTracker(FEATURE_TYPE, cfg)
    return run_frames(
        stream,
        batches,
        lambda _i, b: tracker.handle(b),
        lambda: counted_positions(tracker),
        budget,
    )


def run_norfair(stream: Stream, budget: float) -> Result:
    from norfair import Detection, Tracker

    tracker = Tracker(distance_function="euclidean", distance_threshold=0.3)
    inputs = [[Detection(points=p.reshape(1, 3)) for p in frame] for frame in stream.frames]
    alive: list[Any] = []

    def step(_i: int, detections: list[Any]) -> None:
        nonlocal alive
        alive = tracker.update(detections=detections)

    def estimates() -> np.ndarray:
        return np.array([o.estimate.reshape(3) for o in alive]).reshape(-1, 3)

    return run_frames(stream, inputs, step, estimates, budget)


def run_stonesoup(stream: Stream, budget: float) -> Result:
    from stonesoup.dataassociator.neighbour import GNNWith2DAssignment
    from stonesoup.deleter.time import UpdateTimeStepsDeleter
    from stonesoup.hypothesiser.distance import DistanceHypothesiser
    from stonesoup.initiator.simple import MultiMeasurementInitiator
    from stonesoup.measures import Mahalanobis
    from stonesoup.models.measurement.linear import LinearGaussian
    from stonesoup.models.transition.linear import (
        CombinedLinearGaussianTransitionModel,
        RandomWalk,
    )
    from stonesoup.predictor.kalman import KalmanPredictor
    from stonesoup.tracker.simple import MultiTargetTracker
    from stonesoup.types.array import CovarianceMatrix, StateVector
    from stonesoup.types.detection import Detection
    from stonesoup.types.state import GaussianState
    from stonesoup.updater.kalman import KalmanUpdater

    # Static targets: a 3D random walk with a tiny diffusion (m^2/s).
    transition = CombinedLinearGaussianTransitionModel([RandomWalk(1e-5)] * 3)
    measurement = LinearGaussian(
        ndim_state=3, mapping=(0, 1, 2), noise_covar=CovarianceMatrix(np.eye(3) * SIGMA**2)
    )
    predictor = KalmanPredictor(transition)
    updater = KalmanUpdater(measurement)
    hypothesiser = DistanceHypothesiser(
        predictor, updater, measure=Mahalanobis(), missed_distance=4.0
    )
    prior = GaussianState(StateVector(BOX / 2.0), CovarianceMatrix(np.diag(BOX**2)))
    initiator = MultiMeasurementInitiator(
        prior_state=prior,
        measurement_model=measurement,
        deleter=UpdateTimeStepsDeleter(time_steps_since_update=3),
        data_associator=GNNWith2DAssignment(hypothesiser),
        updater=updater,
        min_points=3,
    )
    t0 = dt.datetime(2024, 1, 1)
    inputs = []
    for stamp, frame in zip(stream.stamps.tolist(), stream.frames, strict=True):
        when = t0 + dt.timedelta(seconds=stamp)
        dets = {
            Detection(StateVector(p), timestamp=when, measurement_model=measurement)
            for p in frame
        }
        inputs.append((when, dets))
    # The detector is the prepared list of (time, detections); each next() is one frame.
    tracker = MultiTargetTracker(
        initiator=initiator,
        deleter=UpdateTimeStepsDeleter(time_steps_since_update=10),
        detector=inputs,
        data_associator=GNNWith2DAssignment(hypothesiser),
        updater=updater,
    )
    frames = iter(tracker)

    def estimates() -> np.ndarray:
        tracks = tracker.tracks
        return np.array([np.asarray(t.state_vector, dtype=float).ravel() for t in tracks])

    return run_frames(stream, inputs, lambda _i, _x: next(frames), estimates, budget)


# --------------------------------------------------------------------------- output


def fmt_rate(r: Result | None) -> str:
    if r is None:
        return "n/a"
    return f"{r.rate:,.0f}{'*' if r.partial else ' '}"


def fmt_ratio(a: Result | None, b: Result | None) -> str:
    if a is None or b is None:
        return "n/a"
    return f"{a.rate / b.rate:,.1f}x"


def profile_ours(stream: Stream, dicts: list[dict[str, Any]], row: Row, top: int) -> None:
    wm = WorldModel(bench_config(row.profile, row.assignment, row.fusion))
    prof = cProfile.Profile()
    prof.enable()
    for d in dicts:
        wm.handle(d)
    prof.disable()
    out = io.StringIO()
    stats = pstats.Stats(prof, stream=out).strip_dirs().sort_stats("cumulative")
    stats.print_stats(top)
    print(f"\ncProfile, WorldModel.handle, {row.label}, N = {len(stream.targets)} "
          f"(cumulative, top {top}):")
    print("\n".join(line for line in out.getvalue().splitlines() if line.strip()))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[10, 100, 1000],
                        help="numbers of static targets N")
    parser.add_argument("--frames", type=int, default=200, help="frames per run (10 Hz)")
    parser.add_argument("--budget-seconds", type=float, default=60.0,
                        help="time budget of each run; a run stops after the frame that passes it")
    parser.add_argument("--repeat-seconds", type=float, default=2.0,
                        help="repeat runs shorter than this (at most 5 runs), keep the fastest")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--no-baselines", action="store_true", help="only victimfusion")
    parser.add_argument("--quick", action="store_true",
                        help="smoke run: N = 10, 100, 30 frames, 2 s budget, 0.2 s repeats")
    parser.add_argument("--profile", action="store_true",
                        help="also cProfile WorldModel.handle at the largest N")
    parser.add_argument("--profiles", nargs="+", default=["default", "thesis"],
                        help="the bundled profiles measured (default: default and thesis)")
    parser.add_argument("--global", dest="with_global", action="store_true",
                        help="also the rows with assignment: global")
    args = parser.parse_args()
    if args.quick:
        args.sizes, args.frames, args.budget_seconds = [10, 100], 30, 2.0
        args.repeat_seconds = 0.2
    REPEAT["seconds"] = args.repeat_seconds

    baselines: dict[str, Callable[[Stream, float], Result]] = {}
    if not args.no_baselines:
        for name, fn, module in (
            ("norfair", run_norfair, "norfair"),
            ("Stone Soup", run_stonesoup, "stonesoup"),
        ):
            try:
                __import__(module)
                baselines[name] = fn
            except ImportError:
                print(f"note: {module} is not installed (pip install -e '.[bench]'); skipped")

    print(f"stream: N static targets in {BOX[0]:.0f} x {BOX[1]:.0f} x {BOX[2]:.0f} m, "
          f"p_detect {P_DETECT}, sigma {SIGMA} m, {CLUTTER_PER_FRAME} clutter/frame, "
          f"{args.frames} frames at {RATE_HZ:.0f} Hz, seed {args.seed}; "
          f"budget {args.budget_seconds:g} s per run")

    # Warm-up (imports, first calls, caches) on a small stream, untimed, for every tracker.
    warm = make_stream(10, 5, args.seed)
    warm_dicts = batch_dicts(warm)
    ours: list[Row] = []
    for profile in args.profiles:
        for assignment in (None, "global") if args.with_global else (None,):
            ours += [Row(profile, True, True, assignment), Row(profile, True, False, assignment),
                     Row(profile, False, False, assignment)]
    warm_batches = [FeatureBatch.model_validate(d) for d in warm_dicts]
    for row in ours:
        if row.world:
            run_world(warm, warm_dicts, row, math.inf)
        else:
            run_tracker(warm, warm_batches, row, math.inf)
    for fn in baselines.values():
        fn(warm, math.inf)

    rows = [r.label for r in ours] + list(baselines)
    results: dict[int, dict[str, Result | None]] = {}
    for n in args.sizes:
        stream = make_stream(n, args.frames, args.seed + n)
        dicts = batch_dicts(stream)
        batches = [FeatureBatch.model_validate(d) for d in dicts]
        budget = args.budget_seconds
        res: dict[str, Result | None] = {
            r.label: best_of(run_world, stream, dicts, r, budget) if r.world
            else best_of(run_tracker, stream, batches, r, budget)
            for r in ours
        }
        for name, fn in baselines.items():
            try:
                res[name] = best_of(fn, stream, budget)
            except Exception as exc:  # a baseline's crash must not hide our figures
                print(f"  {name} at N = {n} failed: {type(exc).__name__}: {exc}")
                res[name] = None
        results[n] = res
        print(f"  N = {n}: {stream.n_detections} detections in {args.frames} frames done")

    if len(args.profiles) > 1:
        base = args.profiles[-1]
        print(f"\nEach profile against {base} in this run (ratio of detections per second)")
        print("".ljust(max(len(r) for r in rows) + 14)
              + "".join(f"N = {n}".rjust(13) for n in args.sizes))
        for row in ours:
            if row.profile == base:
                continue
            other = Row(base, row.world, row.fusion, row.assignment).label
            print(f"{row.label} / {base}".ljust(max(len(r) for r in rows) + 14) + "".join(
                fmt_ratio(results[n][row.label], results[n][other]).rjust(13)
                for n in args.sizes))

    width = max(len(r) for r in rows) + 2
    col = 13
    print("\nDetections per second (* = stopped by the time budget, rate over the frames done)")
    print("".ljust(width) + "".join(f"N = {n}".rjust(col) for n in args.sizes))
    for row in rows:
        print(row.ljust(width) + "".join(fmt_rate(results[n].get(row)).rjust(col)
                                          for n in args.sizes))
    partial = [(n, row, r) for n in args.sizes for row, r in results[n].items()
               if r is not None and r.partial]
    for n, row, r in partial:
        print(f"  * {row}, N = {n}: {r.frames_done} of {r.n_frames} frames in {r.seconds:.1f} s")

    if baselines:
        print("\nSpeed-up of victimfusion over the baselines (ratio of detections per second)")
        print("".ljust(width + 12) + "".join(f"N = {n}".rjust(col) for n in args.sizes))
        for row in ours:
            for name in baselines:
                label = f"{row.label} / {name}"
                print(label.ljust(width + 12) + "".join(
                    fmt_ratio(results[n][row.label], results[n].get(name)).rjust(col)
                    for n in args.sizes))

    print(f"\nQuality at the end: tracks that count / N, and the fraction of targets with "
          f"such a track within {QUALITY_RADIUS} m")
    print("".ljust(width) + "".join(f"N = {n}".rjust(col + 6) for n in args.sizes))
    for row in rows:
        cells = []
        for n in args.sizes:
            r = results[n].get(row)
            cells.append("n/a" if r is None else f"{r.n_tracks}/{n} {r.found:6.3f}")
        print(row.ljust(width) + "".join(c.rjust(col + 6) for c in cells))
    if partial:
        print("  (a run stopped by the budget is judged at the frame where it stopped)")

    if args.profile:
        n = max(args.sizes)
        stream = make_stream(n, args.frames, args.seed + n)
        dicts = batch_dicts(stream)
        for row in ours:
            if row.world and row.fusion:
                profile_ours(stream, dicts, row, top=25)
    if not math.isfinite(sum(r.rate for res in results.values() for r in res.values() if r)):
        raise SystemExit("a rate is not finite")


if __name__ == "__main__":
    main()
