"""The sensor-level simulation: render the arena along the robot's path, run the real detectors.

Where the feature-level simulator (5.6, :mod:`victimfusion.sim.simulator`)
draws features from configured detection rates, this one renders what each
sensor sees at its rate (:mod:`~victimfusion.sim.render`,
:mod:`~victimfusion.sim.sensors`) and runs the config's detectors (4.2) on
the frames, so the detection rates, the noise and the objects of chapter 6
come out of the detectors themselves:

    sim = SensorLevelSim(scenario, config)
    for item in sim.inputs(): ...             # runtime Inputs, one per FeatureBatch
    sim.ground_truth                          # objects, decoys, per-frame labels

:meth:`SensorLevelSim.inputs` is a source of runtime Inputs: one per
FeatureBatch (with ``Transforms`` and ``Progress`` events on the first of a
tick). The frames go through the runtime's one
:class:`~victimfusion.runtime.detect_stage.DetectorStage` (the stage a bag
replay uses; the detectors apply their own ``frame_rate`` and camera-motion
gate), with one set of detector instances per sensor: the config's detectors
of the sensor's feature types (``detectors``). The stage's detections, blobs
included, also give the ground-truth labels.

Ground truth per frame (for eq. 6.1-6.4): a true feature is *visible* when
its centre projects into the image, lies within the sensor's range, faces
the camera (within 80°, holes from either side) and the rendered depth at
its pixel is not nearer than it (occlusion); a detected feature is labelled
by the pixels of its blob: the arena thing most of the blob's central half
shows (for holes: the opening the rays passed through) that has a true
feature of that type is the match (``object`` or, for decoys,
``persistent``); anything else is ``clutter``.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..config import Config, load_config
from ..detectors.base import Detection, Detector
from ..detectors.frame import Frame
from ..errors import DetectorError, GeometryError, ScenarioError
from ..geometry.camera import PinholeCamera
from ..geometry.grid import OccupancyGrid
from ..geometry.transforms import OPTICAL_TO_BODY, Transform
from ..messages import message_to_dict
from ..runtime import Input
from ..runtime.pipeline import DetectorStage, Progress, Sensor, Transforms
from .arena import Arena, Thing, TruthFeature
from .mount import mount_pose
from .render import THERMAL, VISIBLE, Hits, PackedScene, render
from .scenario import Scenario, SensorSpec, WallSpec
from .sensors import color_image, depth_image, depth_noise_function, thermal_image
from .simulator import SimResult, make_caster
from .world import RobotPath, build_grid, rasterise_walls

__all__ = ["RenderedFrame", "SensorLevelSim", "default_backend", "sensor_camera", "sensor_pose"]

#: A true feature must face the camera within this angle to count as visible.
_MAX_VIEW_ANGLE_DEG = 80.0
#: ... and appear at least this many pixels in radius.
_MIN_RADIUS_PX = 2.0
#: The share of a blob's central pixels a thing must show to be its match.
_MIN_SHARE = 0.3


def default_backend() -> str:
    """``numba`` when it is installed (installed with victimfusion), else ``numpy``."""
    try:
        import numba  # noqa: F401
    except ImportError:
        return "numpy"
    return "numba"


def sensor_camera(sensor: SensorSpec, base_dir: str | Path, source: str) -> PinholeCamera:
    """The sensor's intrinsics: its ``camera_info`` YAML or an ideal pinhole.

    Raises:
        ScenarioError: the calibration file cannot be read (naming the key).
    """
    if sensor.camera_info is not None:
        path = Path(sensor.camera_info)
        if not path.is_absolute():
            path = Path(base_dir) / path
        try:
            return PinholeCamera.from_yaml(path)
        except GeometryError as exc:
            raise ScenarioError(
                f"{source}: sensor {sensor.name!r}: camera_info = {sensor.camera_info!r}: {exc}"
            ) from None
    thermal = sensor.image_kind == "thermal"
    w, h = sensor.resolution or ((160, 120) if thermal else (640, 480))
    return PinholeCamera.from_fov(w, h, sensor.view_angle_deg, name=sensor.name)


def sensor_pose(sensor: SensorSpec, pose: tuple[float, float, float]) -> Transform:
    """The camera body frame in ``map`` at robot pose (x, y, yaw): mount, height, yaw, pitch."""
    return mount_pose(sensor, pose)


def sensor_grid(scenario: Scenario, arena: Arena) -> OccupancyGrid:
    """The 2D map of a sensor-level run: the map's walls plus the arena's walls and boxes.

    A robot's mapping would see the arena's walls; a map ``file`` is used as it is.
    """
    spec = scenario.map
    if spec.file is not None:
        return build_grid(spec, scenario.base_dir, scenario.source)
    assert spec.bounds is not None
    walls = list(spec.walls) + [
        WallSpec(start=s, end=e, thickness=t) for s, e, t in arena.map_segments()
    ]
    return rasterise_walls(walls, spec.bounds, spec.resolution)


@dataclass
class RenderedFrame:
    """One rendered sensor frame: the detectors' input and the renderer's ground truth."""

    robot: str
    sensor: SensorSpec
    frame: Frame
    hits: Hits


class SensorLevelSim:
    """Render a scenario's arena along its robots' paths and run the real detectors.

    Args:
        scenario: A scenario with an ``arena``.
        config: The config: its ``detectors`` run on the frames, its feature
            types name what the scenario may use. None loads the default.
        seed: The noise seed (None: the scenario's).
        backend: ``numpy`` or ``numba`` ray casting (None: numba if installed).
        on_frame: Called with every :class:`RenderedFrame` (e.g. a bag writer).

    Raises:
        ScenarioError: the scenario has no arena, names unknown types, or a
            camera file or depth-noise model cannot be loaded.
        ConfigError: the config's detectors are invalid.
    """

    def __init__(
        self,
        scenario: Scenario,
        config: Config | None = None,
        seed: int | None = None,
        backend: str | None = None,
        on_frame: Callable[[RenderedFrame], None] | None = None,
    ) -> None:
        if scenario.arena is None:
            raise ScenarioError(
                f"{scenario.source}: no arena: section; a sensor-level run needs the 3D arena "
                "(walls, victims, QR sheets, ...) to render"
            )
        self.scenario = scenario
        self.config = config if config is not None else load_config()
        scenario.check_config_types(self.config.feature_types, self.config.source)
        self.seed = scenario.seed if seed is None else int(seed)
        self.rng = np.random.default_rng(self.seed)
        self.backend = backend or default_backend()
        self.on_frame = on_frame
        sim_types = {n: s.type for n, s in scenario.feature_types.items()}
        base = build_grid(scenario.map, scenario.base_dir, scenario.source)
        x0, y0 = base.origin[0], base.origin[1]
        bounds = (x0, y0, x0 + base.width * base.resolution, y0 + base.height * base.resolution)
        self.arena = Arena(
            scenario.arena, bounds, [(w.start, w.end) for w in scenario.map.walls], sim_types,
            scenario.source,
        )
        self.grid = sensor_grid(scenario, self.arena)
        self.caster = make_caster(scenario, self.grid)
        self.paths = [RobotPath(r) for r in scenario.robots]
        self.duration = scenario.duration or max(p.duration for p in self.paths)
        self._static_scene = (
            PackedScene.pack(self.arena.surfaces(0.0)) if self.arena.is_static else None
        )
        self.cameras: dict[str, PinholeCamera] = {}
        sensors: dict[str, Sensor] = {}
        self.noise: dict[str, tuple[Callable[..., np.ndarray], dict[str, Any]]] = {}
        for r, robot in enumerate(scenario.robots):
            for k, sensor in enumerate(robot.sensors):
                self.cameras[sensor.name] = sensor_camera(sensor, scenario.base_dir,
                                                          scenario.source)
                kinds = ("thermal",) if sensor.image_kind == "thermal" else ("color", "depth")
                sensors[sensor.name] = Sensor(kinds, feature_types=tuple(sensor.detectors))
                params = dict(sensor.depth_noise)
                model = str(params.pop("model", "kinect"))
                if model in ("kinect", "stereo"):  # shadow bands scale with the focal length
                    params.setdefault("focal_px", float(self.cameras[sensor.name].fx))
                self.noise[sensor.name] = (
                    depth_noise_function(model, f"robots.{r}.sensors.{k}.depth_noise.model"),
                    params,
                )
        self.stage = DetectorStage.from_config(self.config, sensors)
        self.messages: list[dict[str, Any]] = []
        self.frames: list[dict[str, Any]] = []
        self.render_seconds = 0.0
        self.detect_seconds = 0.0
        self.n_rendered = 0
        self._n_clutter = 0
        self._types = self._feature_types()
        self._life_features: dict[str, tuple[str, dict[str, Any]]] = {}

    @property
    def detectors(self) -> dict[str, list[Detector]]:
        """The detector instances of each sensor (the stage's)."""
        return self.stage.detectors  # type: ignore[return-value]

    # ---------------------------------------------------------------- rendering
    def ticks(self) -> list[tuple[float, int, int]]:
        """(stamp, robot, sensor) of every sensor frame, in stamp order."""
        out = []
        for r, robot in enumerate(self.scenario.robots):
            for s, sensor in enumerate(robot.sensors):
                n = int(math.ceil(self.duration * sensor.rate_hz - 1e-9))
                out.extend((k / sensor.rate_hz, r, s) for k in range(n))
        out.sort()
        return out

    def scene(self, stamp: float) -> PackedScene:
        """The packed surfaces at ``stamp``."""
        if self._static_scene is not None:
            return self._static_scene
        return PackedScene.pack(self.arena.surfaces(stamp))

    def render_frame(self, stamp: float, r: int, s: int) -> RenderedFrame:
        """Render the images of sensor ``s`` of robot ``r`` at ``stamp``."""
        robot = self.scenario.robots[r]
        sensor = robot.sensors[s]
        camera = self.cameras[sensor.name]
        pose = sensor_pose(sensor, self.paths[r].pose(stamp))
        optical = pose.compose(OPTICAL_TO_BODY)
        scene = self.scene(stamp)
        images: dict[str, np.ndarray] = {}
        if sensor.image_kind == "thermal":
            hits = render(scene, camera, optical, THERMAL, self.backend)
            images["thermal"] = thermal_image(hits, self.rng, self.scenario.arena.ambient_c)
        else:
            hits = render(scene, camera, optical, VISIBLE, self.backend)
            images["color"] = color_image(hits, self.rng)
            noise, params = self.noise[sensor.name]
            images["depth"] = depth_image(hits, self.rng, noise, params)
        frame = Frame(
            stamp=float(stamp), camera=camera, pose=pose, sensor=sensor.name,
            raycaster=self.caster, **images,
        )
        return RenderedFrame(robot.name, sensor, frame, hits)

    # ---------------------------------------------------------------- the source
    def _life_inputs(self) -> list[tuple[float, dict[str, Any], dict[str, Any]]]:
        """(stamp, message, frame) of the CO2 sensors and microphones (sim/life_run.py)."""
        if not any(r.life_sensors for r in self.scenario.robots):
            return []
        from .life_run import LIFE_FEATURES, life_sign_batches, life_sources

        messages, frames = life_sign_batches(
            self.scenario, self.config, self.paths, self.duration, self.caster, self.seed
        )
        for sim_name, (ftype, label) in LIFE_FEATURES.items():
            self._types.setdefault(sim_name, {"type": ftype, "label": label})
        # The life signs belong to the arena's object of the same name (the same person).
        by_name = {t.name: t for t in self.arena.objects()}
        owners = {}
        for src in life_sources(self.scenario):
            obj = self.scenario.objects[src["object"]]
            owners[src["id"]] = by_name.get(obj.name or "")
        self._life_features = {
            sid: (owner.name, {"id": sid, "feature": sid.rpartition("/")[2],
                               "feature_type": LIFE_FEATURES[sid.rpartition("/")[2]][0],
                               "position": [float(c) for c in owner.position], "radius": 0.0,
                               "probability": None, "text": None})
            for sid, owner in owners.items() if owner is not None
        }
        for frame in frames:  # signs of objects the arena does not have are false features
            frame["visible"] = [v for v in frame["visible"] if v in self._life_features]
            for label in frame["labels"]:
                if label["source"] == "object" and label["id"] not in self._life_features:
                    label.update(source="clutter", id=None)
        return [(m["stamp"], m, f) for m, f in zip(messages, frames, strict=True)]

    def inputs(self) -> Iterator[Input]:
        """The runtime source: render each tick, run the detectors, yield their batches.

        The robots' CO2 sensors and microphones (``life_sensors``) are read by
        their detectors too; their batches join the stream in stamp order.
        """
        name = self.scenario.name
        life = self._life_inputs()
        k_life = 0
        for stamp, r, s in self.ticks():
            while k_life < len(life) and life[k_life][0] <= stamp:
                _, message, frame = life[k_life]
                k_life += 1
                frame["line"] = len(self.messages)
                self.messages.append(message)
                self.frames.append(frame)
                yield Input(f"{name}@{message['stamp']:.3f}s {message['detector']}",
                            message=message)
            t0 = time.perf_counter()
            rendered = self.render_frame(stamp, r, s)
            t1 = time.perf_counter()
            detections, errors = self.stage.detect(rendered.frame)
            self.detect_seconds += time.perf_counter() - t1
            if errors:  # the renderer made a frame a detector cannot take: a bug
                raise DetectorError(f"{name}@{stamp:.3f}s {errors[0][0]}: {errors[0][1]}")
            self.render_seconds += t1 - t0
            self.n_rendered += 1
            if self.on_frame is not None:
                self.on_frame(rendered)
            events = (
                Transforms([(float(stamp), "map", rendered.sensor.name, rendered.frame.pose)]),
                Progress(float(stamp), float(self.duration), "s simulated"),
            )
            lines = self._record(stamp, rendered, detections)
            if not detections:
                yield Input(f"{name}@{stamp:.3f}s {rendered.sensor.name}", events=events,
                            stamp=float(stamp))
            for k, (det, line) in enumerate(zip(detections, lines, strict=True)):
                yield Input(
                    f"{name}@{stamp:.3f}s {det.detector}",
                    message=self.messages[line],
                    events=events if k == 0 else (),
                )
        for _, message, frame in life[k_life:]:
            frame["line"] = len(self.messages)
            self.messages.append(message)
            self.frames.append(frame)
            yield Input(f"{name}@{message['stamp']:.3f}s {message['detector']}", message=message)

    # ---------------------------------------------------------------- ground truth
    def _feature_types(self) -> dict[str, dict[str, Any]]:
        types = {
            n: {"type": s.type, "label": self.scenario.feature_label(n)}
            for n, s in self.scenario.feature_types.items()
        }
        known = {v["type"] for v in types.values()}
        for thing in self.arena.things:
            for f in thing.features:
                if f.sim_type not in types:
                    types[f.sim_type] = {"type": f.feature_type, "label": f.sim_type.title()}
                    known.add(f.feature_type)
        for dets in self.detectors.values():
            for d in dets:
                t = d.settings.feature_type
                if t not in known:
                    types[t] = {"type": t, "label": t.replace("_", " ").title()}
                    known.add(t)
        return types

    def _sim_of(self, config_type: str) -> str:
        for name, spec in self._types.items():
            if spec["type"] == config_type:
                return name
        return config_type

    def _record(
        self, stamp: float, rendered: RenderedFrame, detections: list[Detection]
    ) -> list[int]:
        """Append the batches and their ground-truth frames; returns the batches' lines."""
        lines = []
        by_type: dict[str, list[tuple[int, Detection]]] = {}
        for det in detections:
            lines.append(len(self.messages))
            self.messages.append(message_to_dict(det.batch))
            by_type.setdefault(det.batch.feature_type, []).append((lines[-1], det))
        pose = self.paths[[r.name for r in self.scenario.robots].index(rendered.robot)].pose(stamp)
        for ftype, dets in by_type.items():
            labels = []
            for _, det in dets:
                for blob, feat in zip(det.blobs, det.batch.features, strict=True):
                    labels.append(self._label(rendered, ftype, blob, feat.text))
            self.frames.append(
                {
                    "line": dets[0][0],
                    "stamp": float(stamp),
                    "robot": rendered.robot,
                    "sensor": rendered.sensor.name,
                    "feature_type": ftype,
                    "pose": [pose[0], pose[1], pose[2]],
                    "visible": [f.id for f in self.visible(rendered, ftype)],
                    "labels": labels,
                }
            )
        return lines

    def visible(self, rendered: RenderedFrame, feature_type: str) -> list[TruthFeature]:
        """The true object features of ``feature_type`` this frame shows (see the module doc)."""
        frame, hits, sensor = rendered.frame, rendered.hits, rendered.sensor
        to_optical = frame.optical_to_map.inverse()
        cam = np.asarray(frame.optical_to_map.position, dtype=float)
        camera = frame.camera
        out = []
        for thing in self.arena.objects():
            for f in thing.features:
                if f.feature_type != feature_type:
                    continue
                p = np.asarray(f.position)
                x, y, z = to_optical.apply(p)
                if not (max(sensor.min_range, 1e-3) <= z <= sensor.view_distance):
                    continue
                u, v = camera.fx * x / z + camera.cx, camera.fy * y / z + camera.cy
                ui, vi = int(round(u)), int(round(v))
                if not (0 <= ui < camera.width and 0 <= vi < camera.height):
                    continue
                if f.radius * camera.fx / z < _MIN_RADIUS_PX:
                    continue
                if f.normal is not None:
                    to_cam = (cam - p) / np.linalg.norm(cam - p)
                    cos = float(np.dot(to_cam, f.normal))
                    if feature_type == "hole":
                        cos = abs(cos)
                    if cos < math.cos(math.radians(_MAX_VIEW_ANGLE_DEG)):
                        continue
                seen = hits.depth_m[vi, ui]
                if np.isfinite(seen) and seen < z - max(0.05, f.radius):
                    continue  # something nearer hides it
                out.append(f)
        return out

    def _label(
        self, rendered: RenderedFrame, feature_type: str, blob: Any, text: str | None
    ) -> dict[str, Any]:
        hits = rendered.hits
        h, w = hits.surface.shape
        hw, hh = max(1.0, blob.width_px / 4), max(1.0, blob.height_px / 4)
        u0, u1 = max(int(blob.u - hw), 0), min(int(blob.u + hw) + 1, w)
        v0, v1 = max(int(blob.v - hh), 0), min(int(blob.v + hh) + 1, h)
        owners = hits.owner[v0:v1, u0:u1].ravel()
        if feature_type == "hole":
            through = hits.through[v0:v1, u0:u1].ravel()
            mapped = np.array([self.arena.opening_owner.get(int(k), -1) for k in through])
            owners = np.where(through > 0, mapped, owners)
        things = self.arena.things
        candidates = [
            t for t in np.unique(owners[owners >= 0]).tolist()
            if any(f.feature_type == feature_type for f in things[t].features)
        ]
        chosen: Thing | None = None
        if feature_type == "qr" and text is not None:
            for t in things:
                if any(f.text == text for f in t.features):
                    chosen = t
        if chosen is None and candidates:
            counts = [(int(np.sum(owners == t)), t) for t in candidates]
            n, best = max(counts)
            if n >= _MIN_SHARE * owners.size:
                chosen = things[best]
        if chosen is not None:
            feats = [f for f in chosen.features if f.feature_type == feature_type]
            if text is not None and any(f.text == text for f in feats):
                feats = [f for f in feats if f.text == text]
            f = self._nearest_in_image(rendered, feats, blob)
            source = "object" if chosen.is_object else "persistent"
            return {"source": source, "id": f.id, "feature": f.sim_type}
        label = {"source": "clutter", "id": f"clutter/{self._n_clutter}",
                 "feature": self._sim_of(feature_type)}
        self._n_clutter += 1
        return label

    @staticmethod
    def _nearest_in_image(
        rendered: RenderedFrame, feats: list[TruthFeature], blob: Any
    ) -> TruthFeature:
        if len(feats) == 1:
            return feats[0]
        to_optical = rendered.frame.optical_to_map.inverse()
        cam = rendered.frame.camera
        best, best_d = feats[0], math.inf
        for f in feats:
            x, y, z = to_optical.apply(np.asarray(f.position))
            if z <= 0:
                continue
            d = math.hypot(cam.fx * x / z + cam.cx - blob.u, cam.fy * y / z + cam.cy - blob.v)
            if d < best_d:
                best, best_d = f, d
        return best

    @property
    def ground_truth(self) -> dict[str, Any]:
        """The ``ground_truth.json`` document (same keys as the feature-level simulator's)."""
        objects = self.arena.objects()
        decoys = self.arena.decoys()
        return {
            "scenario": self.scenario.name,
            "seed": self.seed,
            "duration": self.duration,
            "level": "sensor",
            "feature_types": self._types,
            "objects": [
                {
                    "index": i,
                    "name": t.name,
                    "sim_type": t.kind,
                    "type": t.object_type,
                    "position": list(t.position),
                    "features": [_truth_doc(f) for f in t.features] + [
                        doc for owner, doc in self._life_features.values() if owner == t.name
                    ],
                }
                for i, t in enumerate(objects)
            ],
            "false_features": [
                {**_truth_doc(f), "name": t.name} for t in decoys for f in t.features
            ],
            "robots": [
                {
                    "name": r.name,
                    "radius": r.radius,
                    "path": p.polyline().tolist(),
                    "trajectory": [
                        list(p.pose(t)) for t in np.linspace(0.0, self.duration, 200).tolist()
                    ],
                }
                for r, p in zip(self.scenario.robots, self.paths, strict=True)
            ],
            "frames": self.frames,
        }

    def result(self) -> SimResult:
        """The run as a :class:`SimResult` (what ``write_run`` writes)."""
        return SimResult(
            scenario=self.scenario,
            seed=self.seed,
            grid=self.grid,
            messages=self.messages,
            ground_truth=self.ground_truth,
            paths={r.name: p.polyline() for r, p in zip(self.scenario.robots, self.paths,
                                                          strict=True)},
        )


def _truth_doc(f: TruthFeature) -> dict[str, Any]:
    return {
        "id": f.id,
        "feature": f.sim_type,
        "feature_type": f.feature_type,
        "position": list(f.position),
        "radius": f.radius,
        "probability": None,
        "text": f.text,
    }

