"""The victim simulator (thesis 5.6, ROS node ``victim_simulation``).

"Each update [the SimObjects] randomly place their features around them to
simulate noise. They also use the feature's probability to determine if it
was detected. Each robot determines if the features are inside its field of
view defined by the view distance and the view angle. It also performs a
simple 2d raycast to determine if a feature is occluded by the map. Finally
all visible SimFeatures are published as feature messages." (5.6)

:func:`simulate` does exactly that, faster than real time and with a seeded
:class:`numpy.random.Generator`, and adds the false features of chapter 6:
random clutter inside the field of view and persistent false features at
fixed places (the faces in the wood grain of Figure 6.4, the heat projected
onto a wall through a hole of Figure 4.5(a)). Each sensor ticks at its own
rate; every tick each of its detectors emits one FeatureBatch, empty ones
included (DESIGN.md), carrying the sensor's pose, its frustum and
P_seen/P_unseen. The ground truth records the objects and, for every emitted
feature, whether it was true (and of which object) or false.

The core has no I/O and no clock: the result is data (message dicts and a
ground-truth dict); :mod:`victimfusion.sim.runs` writes the files.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..config import Config, load_config
from ..geometry.fov import points_in_view
from ..geometry.grid import OccupancyGrid
from ..geometry.raycast import GridRayCaster
from ..messages import FeatureBatch, FrustumFov, SensorView, message_to_dict
from .motion import ObjectPath
from .mount import mount_frame
from .scenario import Scenario, SensorSpec
from .world import RobotPath, build_grid

__all__ = [
    "SimResult",
    "TrueFeature",
    "detection_probability",
    "make_caster",
    "simulate",
    "true_features",
]

#: Batches are validated as FeatureBatch before they are emitted.
_VALIDATE = FeatureBatch.model_validate


@dataclass(frozen=True)
class TrueFeature:
    """A feature of a placed object (or a persistent false feature) in ``map``."""

    id: str
    sim_type: str
    feature_type: str
    position: tuple[float, float, float]
    radius: float
    probability: float
    sigma: tuple[float, float, float]
    radius_sigma: float
    text: str | None
    object_index: int | None  # None for a persistent false feature
    facing_deg: float | None = None  # the surface's direction (map yaw), for angle_rates
    angle_rates: tuple[tuple[float, float], ...] = ()  # (view angle deg, factor), sorted
    range_rates: tuple[tuple[float, float], ...] = ()  # (distance m, factor), sorted
    temperature_c: float | None = None  # mean over the blob (eq. 4.5), C
    temperature_sigma: float = 0.0
    size_m: float | None = None  # metric size (a face's height), m
    size_sigma: float = 0.0


def detection_probability(
    f: TrueFeature, sensor_position: np.ndarray, position: np.ndarray | None = None
) -> float:
    """The feature's detection probability from this sensor position.

    ``position`` is where the feature is now (a moving object's); None: ``f.position``.

    ``probability`` times the ``range_rates`` factor at the distance and, for a
    surface with ``facing_deg``, the ``angle_rates`` factor at the view angle
    (Table 6.15: the angle between the surface and the view direction, 90
    degrees frontal; seen from behind the surface, 0).
    """
    p = f.probability
    if not (f.angle_rates or f.range_rates) or p == 0.0:
        return p
    offset = sensor_position - np.asarray(f.position if position is None else position)
    if f.range_rates:
        xs, ys = zip(*f.range_rates, strict=True)
        p *= float(np.interp(float(np.linalg.norm(offset)), xs, ys))
    if f.angle_rates and f.facing_deg is not None:
        yaw = math.radians(f.facing_deg)
        flat = math.hypot(offset[0], offset[1])
        cos = (offset[0] * math.cos(yaw) + offset[1] * math.sin(yaw)) / max(flat, 1e-9)
        angle = 90.0 - math.degrees(math.acos(min(max(cos, -1.0), 1.0)))
        xs, ys = zip(*f.angle_rates, strict=True)
        p *= float(np.interp(angle, xs, ys)) if angle > 0.0 else 0.0
    return p


def _rates(rates: dict[float, float]) -> tuple[tuple[float, float], ...]:
    return tuple(sorted((float(k), float(v)) for k, v in rates.items()))


@dataclass
class SimResult:
    """What one simulation run produced.

    Attributes:
        scenario: the scenario simulated.
        seed: the seed of the :class:`numpy.random.Generator`.
        grid: the world (occupancy grid).
        messages: the FeatureBatch stream as JSON-ready dicts, in stamp order
            (one ``features.jsonl`` line each).
        ground_truth: the ``ground_truth.json`` document (see :func:`simulate`).
    """

    scenario: Scenario
    seed: int
    grid: OccupancyGrid
    messages: list[dict[str, Any]]
    ground_truth: dict[str, Any]
    paths: dict[str, np.ndarray] = field(default_factory=dict)


def make_caster(scenario: Scenario, grid: OccupancyGrid) -> GridRayCaster:
    """The 2D ray caster of the scenario's map (floor and ceiling of ``map``)."""
    return GridRayCaster(grid, floor=scenario.map.floor, ceiling=scenario.map.ceiling)


def _rotate(offset: tuple[float, float, float], yaw: float) -> np.ndarray:
    c, s = math.cos(yaw), math.sin(yaw)
    x, y, z = offset
    return np.array([c * x - s * y, s * x + c * y, z])


def true_features(
    scenario: Scenario, text_types: Iterable[str] = ("qr",)
) -> tuple[list[TrueFeature], list[TrueFeature]]:
    """The object features and the persistent false features of a scenario.

    Features whose config type is in ``text_types`` get a text: the
    object's ``texts`` entry, the feature's ``text`` or ``<object>/<feature>``.
    """
    text_types = set(text_types)
    features: list[TrueFeature] = []
    for i, obj in enumerate(scenario.objects):
        otype = scenario.object_types[obj.type]
        name = obj.name or f"{obj.type} {i + 1}"
        yaw = math.radians(obj.yaw_deg)
        for j, f in enumerate(otype.features):
            ftype = scenario.feature_types[f.feature].type
            text = obj.texts.get(f.feature, f.text)
            if text is None and ftype in text_types:
                text = f"{name}/{f.feature}"
            pos = np.asarray(obj.position, dtype=float) + _rotate(f.offset, yaw)
            features.append(
                TrueFeature(
                    id=f"o{i}/f{j}",
                    sim_type=f.feature,
                    feature_type=ftype,
                    position=tuple(float(c) for c in pos),  # type: ignore[arg-type]
                    radius=f.radius,
                    probability=obj.probability.get(f.feature, f.probability),
                    sigma=f.sigma,
                    radius_sigma=f.radius_sigma,
                    text=text,
                    object_index=i,
                    facing_deg=obj.facing_deg,
                    angle_rates=_rates(f.angle_rates),
                    range_rates=_rates(f.range_rates),
                    temperature_c=f.temperature_c,
                    temperature_sigma=f.temperature_sigma,
                    size_m=f.size_m,
                    size_sigma=f.size_sigma,
                )
            )
    false: list[TrueFeature] = []
    for k, p in enumerate(scenario.false_features.persistent):
        ftype = scenario.feature_types[p.feature].type
        text = p.text if p.text is not None or ftype not in text_types else f"false/{k}"
        false.append(
            TrueFeature(
                id=f"false/{k}",
                sim_type=p.feature,
                feature_type=ftype,
                position=p.position,
                radius=p.radius,
                probability=p.probability,
                sigma=p.sigma,
                radius_sigma=p.radius_sigma,
                text=text,
                object_index=None,
                facing_deg=p.facing_deg,
                angle_rates=_rates(p.angle_rates),
                range_rates=_rates(p.range_rates),
                temperature_c=p.temperature_c,
                temperature_sigma=p.temperature_sigma,
                size_m=p.size_m,
                size_sigma=p.size_sigma,
            )
        )
    return features, false


def _sensor_view(sensor: SensorSpec, pose: tuple[float, float, float]) -> SensorView:
    position, orientation = mount_frame(sensor, pose)
    return SensorView(
        frame=sensor.name,
        position=position,
        orientation=orientation,
        fov=FrustumFov(
            h_fov_deg=sensor.view_angle_deg,
            v_fov_deg=sensor.v_fov_deg,
            min_range=sensor.min_range,
            max_range=sensor.view_distance,
        ),
    )


def _attributes(rng: np.random.Generator, f: TrueFeature) -> dict[str, float]:
    """The physical attributes of one detection of ``f`` (FeatureBatch's optional fields).

    The blob's maximum lies 0.5-3 C above its mean (the warmest skin or the
    radiator's fins against the blob's cooler rim).
    """
    out: dict[str, float] = {}
    if f.temperature_c is not None:
        t = f.temperature_c + rng.normal() * f.temperature_sigma
        out["temperature_c"] = round(float(t), 2)
        out["temperature_max_c"] = round(float(t + rng.uniform(0.5, 3.0)), 2)
    if f.size_m is not None:
        out["size_m"] = round(float(max(f.size_m + rng.normal() * f.size_sigma, 0.2 * f.size_m)), 4)
    return out


def _noisy(
    rng: np.random.Generator,
    f: TrueFeature,
    bias: np.ndarray | None = None,
    position: np.ndarray | None = None,
) -> tuple[list[float], float]:
    base = np.asarray(f.position if position is None else position)
    pos = base + rng.normal(0.0, 1.0, 3) * np.asarray(f.sigma)
    if bias is not None:
        pos = pos + bias
    radius = max(f.radius + rng.normal(0.0, 1.0) * f.radius_sigma, 0.2 * f.radius)
    return [float(c) for c in pos], float(radius)


def simulate(
    scenario: Scenario,
    seed: int | None = None,
    config: Config | None = None,
    progress: Callable[[float, float], None] | None = None,
    should_stop: Callable[[], bool] | None = None,
) -> SimResult:
    """Run a scenario and return the FeatureBatch stream and the ground truth.

    Args:
        scenario: the scenario (see :func:`~victimfusion.sim.scenario.load_scenario`).
        seed: the seed; None uses the scenario's ``seed``. The same seed gives
            the same stream, bit for bit.
        config: the world model's config: it names the feature types a
            scenario may use and which of them carry a text (``text_match``);
            None loads the built-in default.
        progress: called as ``progress(stamp, duration)`` every few ticks.
        should_stop: polled before each tick; True ends the simulation there
            (a signal): the result is the scenario up to that stamp, and its
            ground truth's ``duration`` says so.

    Returns:
        A :class:`SimResult`. ``ground_truth`` holds ``objects`` (each with its
        expected config object type, position and features), the persistent
        ``false_features`` and one ``frames`` entry per message: the ids of
        the object features the detector could see (in view, not occluded)
        and a ``labels`` entry per emitted feature (``source`` ``object``,
        ``persistent`` or ``clutter``; the feature id; the simulated type).

    Raises:
        ScenarioError: the scenario names feature types the config lacks, or
            its map file cannot be loaded.
    """
    config = config if config is not None else load_config()
    scenario.check_config_types(config.feature_types, config.source)
    seed = scenario.seed if seed is None else int(seed)
    rng = np.random.default_rng(seed)
    # attributes draw from their own stream: the positions stay those of a run without them
    attr_rng = np.random.default_rng([seed, 45])
    grid = build_grid(scenario.map, scenario.base_dir, scenario.source)
    caster = make_caster(scenario, grid)
    text_types = [n for n, t in config.feature_types.items() if t.text_match]
    objects_f, false_f = true_features(scenario, text_types)
    candidates = objects_f + false_f
    cand_pos = np.array([f.position for f in candidates], dtype=float).reshape(-1, 3)
    cand_type = np.array([f.feature_type for f in candidates], dtype=object)
    n_object_features = len(objects_f)
    # Moving objects (7.1): their features follow the object's path, offset as placed.
    obj_paths = [ObjectPath(o.position, o.motion) for o in scenario.objects]
    moving_idx = np.array(
        [k for k, f in enumerate(objects_f) if obj_paths[f.object_index].moves], dtype=np.int64
    )
    moving_offset = cand_pos[moving_idx] - np.array(
        [obj_paths[objects_f[k].object_index].start_position for k in moving_idx.tolist()]
    ).reshape(-1, 3)

    paths = [RobotPath(r) for r in scenario.robots]
    duration = scenario.duration
    if duration is None:
        duration = max(p.duration for p in paths)

    ticks: list[tuple[float, int, int]] = []  # (stamp, robot, sensor)
    order = 0
    for r, robot in enumerate(scenario.robots):
        for s, sensor in enumerate(robot.sensors):
            n = int(math.ceil(duration * sensor.rate_hz - 1e-9))
            ticks.extend((k / sensor.rate_hz, order, r * 1000 + s) for k in range(n))
            order += 1
    ticks.sort()

    clutter_by_type: dict[str, list[Any]] = {}
    for c in scenario.false_features.clutter:
        clutter_by_type.setdefault(scenario.feature_types[c.feature].type, []).append(c)

    messages: list[dict[str, Any]] = []
    frames: list[dict[str, Any]] = []
    n_clutter = 0
    for k, (stamp, _, key) in enumerate(ticks):
        if should_stop is not None and should_stop():
            duration = stamp
            break
        robot = scenario.robots[key // 1000]
        sensor = robot.sensors[key % 1000]
        pose = paths[key // 1000].pose(stamp)
        view = _sensor_view(sensor, pose)
        if len(moving_idx):
            cand_pos[moving_idx] = moving_offset + np.array(
                [obj_paths[objects_f[k].object_index].position(stamp) for k in moving_idx.tolist()]
            )
        visible = np.zeros(len(candidates), dtype=bool)
        relevant = np.isin(cand_type, list(sensor.detectors)) if len(candidates) else visible
        if relevant.any():
            idx = np.flatnonzero(relevant)
            in_view = points_in_view(view, cand_pos[idx])
            idx = idx[in_view]
            if len(idx):
                sensor_pos = np.asarray(view.position, dtype=float)
                visible[idx] = caster.visible_many(sensor_pos, cand_pos[idx])
        for det in sensor.detectors:
            features: list[dict[str, Any]] = []
            labels: list[dict[str, Any]] = []
            seen_ids: list[str] = []
            bias = np.asarray(sensor.bias, dtype=float)
            sensor_pos = np.asarray(view.position, dtype=float)
            for i in np.flatnonzero(visible & (cand_type == det)).tolist():
                f = candidates[i]
                if i < n_object_features:
                    seen_ids.append(f.id)
                if rng.random() < detection_probability(f, sensor_pos, cand_pos[i]):
                    pos, radius = _noisy(rng, f, bias, cand_pos[i])
                    feature = {"position": pos, "radius": radius, "text": f.text}
                    feature.update(_attributes(attr_rng, f))
                    features.append(feature)
                    labels.append(
                        {
                            "source": "object" if i < n_object_features else "persistent",
                            "id": f.id,
                            "feature": f.sim_type,
                        }
                    )
            for c in clutter_by_type.get(det, ()):
                if c.sensor is not None and c.sensor != sensor.name:
                    continue
                for pos in _clutter_points(rng, c, sensor, view, caster):
                    pos = [a + b for a, b in zip(pos, sensor.bias, strict=True)]
                    radius = max(c.radius + rng.normal() * c.radius_sigma, 0.2 * c.radius)
                    text = f"clutter/{n_clutter}" if det in text_types else None
                    features.append({"position": pos, "radius": float(radius), "text": text})
                    labels.append(
                        {"source": "clutter", "id": f"clutter/{n_clutter}", "feature": c.feature}
                    )
                    n_clutter += 1
            p_seen, p_unseen = sensor.probabilities(det)
            batch = _VALIDATE(
                {
                    "stamp": round(stamp, 9),
                    "detector": f"{sensor.name}_{det}",
                    "feature_type": det,
                    "sensor": view,
                    "p_seen": p_seen,
                    "p_unseen": p_unseen,
                    "features": features,
                }
            )
            frames.append(
                {
                    "line": len(messages),
                    "stamp": batch.stamp,
                    "robot": robot.name,
                    "sensor": sensor.name,
                    "feature_type": det,
                    "pose": [pose[0], pose[1], pose[2]],
                    "visible": seen_ids,
                    "labels": labels,
                }
            )
            messages.append(message_to_dict(batch))
        if progress is not None and k % 50 == 0:
            progress(stamp, duration)
    if any(r.life_sensors for r in scenario.robots):
        from .life_run import life_sign_batches

        life_messages, life_frames = life_sign_batches(
            scenario, config, paths, duration, caster, seed
        )
        pairs = sorted(  # stable: the camera stream keeps its order at equal stamps
            zip(messages + life_messages, frames + life_frames, strict=True),
            key=lambda mf: mf[0]["stamp"],
        )
        messages, frames = [m for m, _ in pairs], [f for _, f in pairs]
    if progress is not None:
        progress(duration, duration)

    ground_truth = {
        "scenario": scenario.name,
        "seed": seed,
        "duration": duration,
        "feature_types": {
            n: {"type": s.type, "label": scenario.feature_label(n)}
            for n, s in scenario.feature_types.items()
        },
        "objects": [
            {
                "index": i,
                "name": obj.name or f"{obj.type} {i + 1}",
                "sim_type": obj.type,
                "type": scenario.object_types[obj.type].type,
                "position": list(obj.position),
                "features": [_feature_doc(f) for f in objects_f if f.object_index == i],
                **_motion_doc(obj, obj_paths[i], duration),
            }
            for i, obj in enumerate(scenario.objects)
        ],
        "false_features": [
            {**_feature_doc(f), "name": p.name or f.id}
            for f, p in zip(false_f, scenario.false_features.persistent, strict=True)
        ],
        "robots": [
            {
                "name": r.name,
                "radius": r.radius,
                "path": p.polyline().tolist(),
                "trajectory": [list(p.pose(t)) for t in np.linspace(0.0, duration, 200).tolist()],
            }
            for r, p in zip(scenario.robots, paths, strict=True)
        ],
        "frames": frames,
    }
    if any(r.life_sensors for r in scenario.robots):
        from .life_run import add_life_ground_truth

        add_life_ground_truth(scenario, ground_truth)
    return SimResult(
        scenario=scenario,
        seed=seed,
        grid=grid,
        messages=messages,
        ground_truth=ground_truth,
        paths={r.name: p.polyline() for r, p in zip(scenario.robots, paths, strict=True)},
    )


def _motion_doc(obj: Any, path: ObjectPath, duration: float) -> dict[str, Any]:
    """Ground truth of a moving object: its motion, end position and trajectory.

    ``position`` becomes where it is at the end of the run (what the final
    objects are compared with); ``start`` is where it began; ``trajectory``
    is ``[[t, x, y, z], ...]``. Static objects get nothing (unchanged ground truth).
    """
    if obj.motion is None:
        return {}
    if not path.moves:
        return {"motion": obj.motion.kind}
    return {
        "motion": obj.motion.kind,
        "start": list(obj.position),
        "position": [float(c) for c in path.position(duration)],
        "trajectory": path.trajectory(duration),
    }


def _feature_doc(f: TrueFeature) -> dict[str, Any]:
    return {
        "id": f.id,
        "feature": f.sim_type,
        "feature_type": f.feature_type,
        "position": list(f.position),
        "radius": f.radius,
        "probability": f.probability,
        "text": f.text,
    }


def _clutter_points(
    rng: np.random.Generator,
    clutter: Any,
    sensor: SensorSpec,
    view: SensorView,
    caster: GridRayCaster,
) -> list[list[float]]:
    """``Poisson(rate)`` random points inside the view that the map does not hide.

    Candidates are drawn in the view's sector and height range and kept when
    they lie inside the frustum and are not hidden; drawing goes on (a bounded
    number of rounds) until ``n`` are kept, so the rate holds even where most
    of the sector lies outside the vertical field of view.
    """
    n = int(rng.poisson(clutter.rate))
    if n == 0:
        return []
    r_min, r_max = sensor.min_range, sensor.view_distance
    half = math.radians(sensor.view_angle_deg) / 2.0
    qz, qw = view.orientation[2], view.orientation[3]
    yaw = 2.0 * math.atan2(qz, qw)
    sx, sy, _ = view.position
    kept: list[np.ndarray] = []
    for _ in range(16):
        m = 4 * n
        r = np.sqrt(rng.uniform(r_min * r_min, r_max * r_max, m))
        a = rng.uniform(-half, half, m)
        z = rng.uniform(clutter.z_range[0], clutter.z_range[1], m)
        pts = np.column_stack([sx + r * np.cos(yaw + a), sy + r * np.sin(yaw + a), z])
        ok = points_in_view(view, pts)
        if ok.any():
            idx = np.flatnonzero(ok)
            ok[idx] = caster.visible_many(np.asarray(view.position, dtype=float), pts[idx])
        kept.extend(pts[ok])
        if len(kept) >= n:
            break
    return [[float(c) for c in p] for p in kept[:n]]
