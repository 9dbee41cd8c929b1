"""Sensor-level simulation figures: render speed, a whole run's wall time, detection rates.

    PYTHONPATH=src python benchmarks/bench_render.py            # everything (a few minutes)
    PYTHONPATH=src python benchmarks/bench_render.py --quick    # fewer frames, ideal only

1. Frames rendered per second on one core (the process is pinned to one CPU
   and BLAS to one thread): an RGB-D frame (colour 640x480 + 16UC1 depth with
   the basic noise) and a thermal frame (160x120, eq. 4.4), at poses along
   the robot's path of ``ideal`` (17 surfaces) and ``moving-robot`` (71
   surfaces). Baseline: numpy testing every pixel against every surface;
   then numpy over each surface's projected bounding box; then numba.
   Mean and worst frame, in CPU time of the process (the machine is shared,
   so wall time would measure the other users' load).
2. The wall time of ``run --sensor-level`` (rendering, the real detectors,
   tracking, fusion, evaluation) for ``ideal`` and ``moving-robot``.
3. Detection rates (eq. 6.1/6.3) measured on the rendered frames beside the
   thesis' Tables 6.1, 6.5 and 6.10, with the default config (faces searched at
   half resolution, scale factor 1.2, 4 neighbours) and with the face
   detectors as the OpenCV tutorial the thesis cites (full resolution, 1.1, 2).
"""

from __future__ import annotations

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("NUMBA_NUM_THREADS", "1")

import argparse  # noqa: E402
import contextlib  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

from victimfusion.config import config_from_mapping, load_config  # noqa: E402
from victimfusion.geometry.transforms import OPTICAL_TO_BODY  # noqa: E402
from victimfusion.sim import load_scenario  # noqa: E402
from victimfusion.sim.render import THERMAL, VISIBLE, render  # noqa: E402
from victimfusion.sim.sensor_level import SensorLevelSim, sensor_pose  # noqa: E402
from victimfusion.sim.sensor_run import run_sensor_scenario  # noqa: E402
from victimfusion.sim.sensors import color_image, depth_image, thermal_image  # noqa: E402

#: P_TP (and P_TN where the thesis has negatives) of Tables 6.1 and 6.10.
THESIS = {
    "ideal": ("Table 6.1", {"face": (1.0, None), "heat": (1.0, None), "hole": (1.0, None),
                            "qr_big": (0.614, None), "qr_small": (0.8509, None)}),
    "long-distance": ("Table 6.5", {"face": (0.2724, None), "heat": (1.0, None),
                                    "hole": (0.9982, 0.0), "qr_big": (0.104, None),
                                    "qr_side": (0.0, None), "qr_small": (0.0, None)}),
    "moving-robot": ("Table 6.10", {"face": (0.6164, 0.755), "heat": (0.6367, 0.6446),
                                    "hole": (0.5896, 0.113), "qr_big": (0.6854, 1.0),
                                    "qr_small": (0.0, None)}),
}


def pin_one_core() -> None:
    with contextlib.suppress(AttributeError, OSError):  # Linux only
        os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})


def frame_times(sim: SensorLevelSim, n: int, backend: str, cull: bool) -> dict[str, list[float]]:
    """Seconds per RGB-D and per thermal frame at ``n`` poses along the path."""
    out: dict[str, list[float]] = {"rgbd": [], "thermal": []}
    rng = np.random.default_rng(0)
    stamps = np.linspace(0.0, sim.duration, n, endpoint=False)
    robot = sim.scenario.robots[0]
    path = sim.paths[0]
    for kind, layer in (("rgbd", VISIBLE), ("thermal", THERMAL)):
        sensor = next(s for s in robot.sensors if s.image_kind == kind)
        camera = sim.cameras[sensor.name]
        noise, params = sim.noise[sensor.name]
        scene = sim.scene(0.0)
        optical = sensor_pose(sensor, path.pose(0.0)).compose(OPTICAL_TO_BODY)
        render(scene, camera, optical, layer, backend, cull)  # warm up (numba compiles)
        for t in stamps:
            optical = sensor_pose(sensor, path.pose(float(t))).compose(OPTICAL_TO_BODY)
            t0 = time.process_time()
            hits = render(sim.scene(float(t)), camera, optical, layer, backend, cull)
            if kind == "rgbd":
                color_image(hits, rng)
                depth_image(hits, rng, noise, params)
            else:
                thermal_image(hits, rng, sim.scenario.arena.ambient_c)
            out[kind].append(time.process_time() - t0)
    return out


def render_speed(names: list[str], n: int) -> None:
    print(f"## Frames rendered per second (one core, CPU time; load average "
          f"{os.getloadavg()[0]:.1f})\n")
    print("| scenario | surfaces | ray casting | RGB-D fps (mean) | worst frame | "
          "thermal fps (mean) | worst frame |")
    print("| --- | --- | --- | --- | --- | --- | --- |")
    variants = [("numpy, every pixel x every surface (baseline)", "numpy", False),
                ("numpy, projected bounding boxes", "numpy", True)]
    try:
        import numba  # noqa: F401

        variants.append(("numba, projected bounding boxes", "numba", True))
    except ImportError:
        pass
    for name in names:
        sim = SensorLevelSim(load_scenario(name))
        surfaces = len(sim.arena.surfaces(0.0))
        for label, backend, cull in variants:
            times = frame_times(sim, n, backend, cull)
            r, th = np.array(times["rgbd"]), np.array(times["thermal"])
            print(f"| {name} | {surfaces} | {label} | {1 / r.mean():.1f} | "
                  f"{r.max() * 1e3:.1f} ms | {1 / th.mean():.0f} | {th.max() * 1e3:.1f} ms |")
    print()


def tutorial_faces():
    """The default config with the face detectors as in the OpenCV tutorial the thesis cites.

    Full resolution, ``scaleFactor`` 1.1 and 2 neighbours (4.2.2, footnote 4).
    """
    data = load_config().model_dump(mode="json")
    for det in data["detectors"].values():
        if det.get("type") == "face":
            det.update(use_scaling=False, scale_factor=1.1, min_neighbors=2)
    return config_from_mapping(data, source="<tutorial face settings>")


def runs(names: list[str]) -> None:
    print("## run --sensor-level: wall time and detection rates\n")
    configs = [("default config (faces at half resolution)", load_config()),
               ("face detectors as the OpenCV tutorial (full resolution, scale factor 1.1, "
                "2 neighbours)", tutorial_faces())]
    for name in names:
        sc = load_scenario(name)
        for label, config in configs:
            t0, c0 = time.perf_counter(), time.process_time()
            result = run_sensor_scenario(sc, config)
            wall, cpu = time.perf_counter() - t0, time.process_time() - c0
            ev = result.evaluation
            info = ev["sensor_level"]
            print(f"### {name}, {label}\n")
            print(f"{result.sim.ground_truth['duration']:.1f} s simulated, "
                  f"{info['frames_rendered']} frames ({info['backend']}): wall time {wall:.1f} s, "
                  f"CPU time {cpu:.1f} s; wall time of rendering {info['render_seconds']:.1f} s, "
                  f"of the detectors {info['detector_seconds']:.1f} s, of tracking, fusion and "
                  f"evaluation {wall - info['render_seconds'] - info['detector_seconds']:.1f} s "
                  f"(load average {os.getloadavg()[0]:.1f})\n")
            table, thesis = THESIS.get(name, ("", {}))
            print(f"| detector | P | N | TP | FP | TN | FN | P_TP | P_TN | {table} P_TP | "
                  f"{table} P_TN |")
            print("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |")
            for row in ev["detection_rates"]:
                ref = thesis.get(row["feature"], (None, None))

                def fmt(x):
                    return "*" if x is None else f"{x:.3g}"

                print(f"| {row['label']} | {row['P']} | {row['N']} | {row['TP']} | {row['FP']} "
                      f"| {row['TN']} | {row['FN']} | {fmt(row['P_TP'])} | {fmt(row['P_TN'])} "
                      f"| {fmt(ref[0])} | {fmt(ref[1])} |")
            rows = ev["objects"]
            print()
            print(f"objects: {sum(r['correct'] for r in rows)} correct, "
                  f"{sum(r['wrong_type'] for r in rows)} of the wrong type, "
                  f"{sum(r['missing'] for r in rows)} missing, {sum(r['false'] for r in rows)} "
                  f"false, of {len(result.sim.ground_truth['objects'])} in the arena\n")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer frames, ideal only")
    parser.add_argument("--scenario", action="append", help="only these scenarios")
    parser.add_argument("--no-speed", action="store_true", help="skip the frames/s table")
    args = parser.parse_args()
    pin_one_core()
    names = args.scenario or (["ideal"] if args.quick else ["ideal", "long-distance",
                                                            "moving-robot"])
    if not args.no_speed:
        render_speed([n for n in names if n != "long-distance"], 5 if args.quick else 30)
    runs(names)


if __name__ == "__main__":
    main()
