"""Cost of one constant-velocity Kalman step per track: ours (numpy, all tracks at once)
against filterpy (one ``KalmanFilter`` per track).

The filter is the 6-state ``cv_kalman`` of ``tracking/position.py`` (F, Q of a
white-noise acceleration with q = 0.5 m^2/s^3, H = [I 0], R = sigma^2 I).
N tracks (default 1000) start at random places with P_0 = diag(sigma^2 I,
I); each step predicts every track by dt = 0.1 s and updates it with one
measurement (a target walking at 0.5 m/s plus noise). Rows:

* ``ours predict+update``: ``CvKalman.predict`` + ``CvKalman.update`` over the
  N rows of a ``TrackTable`` (what the tracker calls per batch);
* ``filterpy predict+update``: ``kf.predict(); kf.update(z)`` for each of the N
  filters (filterpy 1.4/2.0, the same F, Q, H, R, P_0).

Figures are microseconds per track and step: the mean over the steps and the
worst step (``time.perf_counter`` around each step). A check line gives the
largest difference of the states after all steps (the same equations, so
about 1e-12).

Run:  python3 benchmarks/bench_cv_kalman.py [--tracks 1000] [--steps 50]
Needs ``pip install -e '.[bench]'`` for filterpy (the filterpy row is skipped without it).
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from victimfusion.tracking.position import CvKalman, CvKalmanSettings
from victimfusion.tracking.table import TrackTable

Q_PSD, SIGMA, DT = 0.5, 0.05, 0.1


def table_of(n: int, start: np.ndarray) -> tuple[TrackTable, CvKalman]:
    est = CvKalman(CvKalmanSettings(acceleration_psd=Q_PSD, measurement_sigma=SIGMA))
    t = TrackTable()
    est.attach(t)
    rows = t.append(
        number=np.arange(n, dtype=np.int64), position=start.copy(), radius=np.full(n, 0.1),
        n_features=np.ones(n, dtype=np.int64), n_visible=np.ones(n, dtype=np.int64),
        probability=np.full(n, 0.5), log_odds=np.zeros(n), kalman_variance=np.ones((n, 4)),
        text=np.array([None] * n, dtype=object), first_stamp=np.zeros(n), last_stamp=np.zeros(n),
    )
    est.init(t, rows, start, np.full(n, 0.1), 0.0)
    return t, est


def run_ours(start: np.ndarray, zs: list[np.ndarray]) -> tuple[list[float], np.ndarray]:
    t, est = table_of(len(start), start)
    rows = np.arange(len(start))
    dt = np.full(len(start), DT)
    radii = np.full(len(start), 0.1)
    times = []
    for k, z in enumerate(zs):
        t.n_features[rows] += 1
        t.last_stamp[rows] = (k + 1) * DT
        t0 = time.perf_counter()
        est.predict(t, rows, dt)
        est.update(t, rows, z, radii)
        times.append(time.perf_counter() - t0)
    return times, np.hstack([t.extra["filter_position"], t.extra["velocity"]])


def run_filterpy(start: np.ndarray, zs: list[np.ndarray]) -> tuple[list[float], np.ndarray]:
    from filterpy.kalman import KalmanFilter

    eye = np.eye(3)
    F = np.block([[eye, DT * eye], [0 * eye, eye]])
    Q = Q_PSD * np.block([[DT**3 / 3 * eye, DT**2 / 2 * eye], [DT**2 / 2 * eye, DT * eye]])
    H = np.hstack([eye, 0 * eye])
    filters = []
    for p in start:
        kf = KalmanFilter(dim_x=6, dim_z=3)
        kf.x = np.concatenate([p, np.zeros(3)])[:, None]
        kf.F, kf.Q, kf.H, kf.R = F.copy(), Q.copy(), H.copy(), SIGMA**2 * eye
        kf.P = np.diag([SIGMA**2] * 3 + [1.0] * 3)
        filters.append(kf)
    times = []
    for z in zs:
        t0 = time.perf_counter()
        for kf, zi in zip(filters, z, strict=True):
            kf.predict()
            kf.update(zi[:, None])
        times.append(time.perf_counter() - t0)
    return times, np.array([kf.x[:, 0] for kf in filters])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--tracks", type=int, default=1000)
    ap.add_argument("--steps", type=int, default=50)
    args = ap.parse_args()
    rng = np.random.default_rng(7)
    n = args.tracks
    start = rng.uniform(0.0, 50.0, (n, 3))
    heading = rng.normal(size=(n, 3))
    velocity = 0.5 * heading / np.linalg.norm(heading, axis=1)[:, None]
    zs = [
        start + velocity * (k + 1) * DT + rng.normal(0.0, SIGMA, (n, 3)) for k in range(args.steps)
    ]
    print(f"cv_kalman step (predict dt = {DT} s + update), {n} tracks, {args.steps} steps; "
          "microseconds per track and step")
    results = {"ours predict+update": run_ours(start, zs)}
    try:
        results["filterpy predict+update"] = run_filterpy(start, zs)
    except ImportError:
        print("  filterpy not installed: pip install -e '.[bench]'")
    for name, (times, _) in results.items():
        per = np.array(times) / n * 1e6
        print(f"  {name:26s} mean {per.mean():8.2f}   worst step {per.max():8.2f}")
    if len(results) == 2:
        ours, theirs = (r[1] for r in results.values())
        ratio = np.mean(results["filterpy predict+update"][0]) / np.mean(
            results["ours predict+update"][0]
        )
        print(f"  ours is {ratio:.0f}x faster per step; largest state difference "
              f"{np.abs(ours - theirs).max():.1e}")


if __name__ == "__main__":
    main()
