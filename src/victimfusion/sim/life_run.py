"""The robots' CO2 sensors and microphones in a simulation: samples through the real detectors.

For every life sensor of every robot (:class:`~victimfusion.sim.life_signs.
LifeSensorSpec`) and each of its ticks, :func:`life_sign_batches` makes the
sample the sensor would deliver at the robot's pose (a
:class:`~victimfusion.detectors.sample.ScalarSample` of the CO2 plumes of all
breathing objects plus ambient level, drift and noise; an
:class:`~victimfusion.detectors.sample.AudioBlock` of every calling object,
delayed and spread to each microphone) and runs the configured detector on it
(:mod:`victimfusion.detectors.co2`, ``.sound``; the sound detector casts its
bearing through the scenario's map). Each batch the detector sends is one
message of the stream, with a ground-truth frame: the life signs in the
sensor's range (``visible``) and a label per feature (``object`` when a
source is in range, else ``clutter``).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from ..config import Config
from ..detectors.sample import AudioBlock, ScalarSample
from ..errors import ConfigError, ScenarioError
from ..messages import message_to_dict
from ..runtime.pipeline import DetectorStage
from .life_signs import mic_block, plume_ppm
from .mount import mount_pose
from .scenario import Scenario

__all__ = ["LIFE_FEATURES", "add_life_ground_truth", "life_sign_batches", "life_sources"]

#: The simulated feature of each life sign (ground truth) and its config feature type.
LIFE_FEATURES = {"co2": ("co2", "CO2"), "voice": ("sound", "Voice")}


def life_sources(scenario: Scenario) -> list[dict[str, Any]]:
    """The life signs of the scenario's objects: one entry per (object, sign)."""
    out = []
    for i, obj in enumerate(scenario.objects):
        signs = scenario.object_types[obj.type].life_signs
        if signs is None:
            continue
        mouth = np.asarray(obj.position, dtype=float) + np.array([0.0, 0.0, signs.mouth_height])
        for key, spec in (("co2", signs.co2), ("voice", signs.voice)):
            if spec is not None:
                out.append({"id": f"o{i}/{key}", "object": i, "sign": key, "spec": spec,
                            "position": mouth})
    return out


def life_sign_batches(
    scenario: Scenario,
    config: Config,
    paths: Sequence[Any],
    duration: float,
    caster: Any,
    seed: int,
) -> tuple[list[dict[str, Any]], list[dict[str, Any]]]:
    """The FeatureBatch messages and ground-truth frames of all life sensors, by stamp.

    Raises:
        ScenarioError: a sensor's detector settings are invalid, or its
            feature type is not in the config.
    """
    rng = np.random.default_rng([seed, 71])  # its own stream: the cameras' stay as they were
    sources = life_sources(scenario)
    ticks: list[tuple[float, int, int]] = []
    stages = {}
    for r, robot in enumerate(scenario.robots):
        for k, sensor in enumerate(robot.life_sensors):
            settings = {"type": sensor.detector_type, "name": sensor.name, **sensor.detector}
            try:  # the scenario's own detector settings, built and run by the one stage
                stage = DetectorStage.from_settings({sensor.name: [settings]})
            except ConfigError as exc:
                raise ScenarioError(
                    f"{scenario.source}: robots.{r}.life_sensors.{k}.detector: {exc}"
                ) from None
            (det,) = stage.detectors[sensor.name]
            if det.settings.feature_type not in config.feature_types:
                raise ScenarioError(
                    f"{scenario.source}: robots.{r}.life_sensors.{k}: feature type "
                    f"{det.settings.feature_type!r} is not in {config.source} (the default "
                    "profile has co2 and sound; the thesis profile has neither)"
                )
            stages[(r, k)] = stage
            n = int(math.ceil(duration * sensor.rate_hz - 1e-9))
            ticks.extend((j / sensor.rate_hz, r, k) for j in range(n))
    ticks.sort()
    messages: list[dict[str, Any]] = []
    frames: list[dict[str, Any]] = []
    for stamp, r, k in ticks:
        sensor = scenario.robots[r].life_sensors[k]
        robot_pose = paths[r].pose(stamp)
        pose = mount_pose(sensor, robot_pose)
        stage = stages[(r, k)]
        (det,) = stage.detectors[sensor.name]
        sign = "co2" if sensor.kind == "co2" else "voice"
        mine = [s for s in sources if s["sign"] == sign]
        if sensor.kind == "co2":
            excess = sum(
                float(plume_ppm(np.linalg.norm(pose.position - s["position"]), s["spec"], stamp))
                for s in mine
            )
            ppm = (sensor.ambient_ppm + sensor.drift_ppm_per_min * stamp / 60.0 + excess
                   + rng.normal(0.0, sensor.noise_ppm))
            sample: Any = ScalarSample(stamp=stamp, value=max(ppm, 0.0), sensor=sensor.name,
                                       pose=pose, raycaster=caster)
        else:
            mics_body = np.array(sensor.mics, dtype=float)
            audio = mic_block(
                sensor, pose.apply(mics_body),
                [(s["position"], s["spec"], seed * 1000 + s["object"]) for s in mine],
                stamp, rng,
            )
            sample = AudioBlock(stamp=stamp, samples=audio, sample_rate_hz=sensor.sample_rate_hz,
                                mic_positions=mics_body, sensor=sensor.name, pose=pose,
                                raycaster=caster)
        found, errors = stage.detect(sample)
        if errors:  # the simulator made a bad sample: a bug, not input
            raise ScenarioError(f"{scenario.source}: life sensor {sensor.name}: {errors[0][1]}")
        if not found:
            continue
        batch = found[0].batch
        reach = det.settings.max_range_m
        in_range = [s for s in mine if np.linalg.norm(pose.position - s["position"]) <= reach]
        labels = [
            {"source": "object", "id": in_range[0]["id"], "feature": sign}
            if in_range else {"source": "clutter", "id": None, "feature": sign}
            for _ in batch.features
        ]
        messages.append(message_to_dict(batch))
        frames.append({
            "stamp": batch.stamp,
            "sensor": sensor.name,
            "feature_type": batch.feature_type,
            "pose": list(robot_pose),
            "visible": [s["id"] for s in in_range],
            "labels": labels,
        })
    return messages, frames


def add_life_ground_truth(scenario: Scenario, ground_truth: dict[str, Any]) -> None:
    """Add the life signs to a ground truth: their feature types and each object's features.

    The simulated feature types are ``co2`` and ``voice`` (config types ``co2``
    and ``sound``), so the detection-rate tables (6.1) get a row for each.
    """
    types = ground_truth["feature_types"]
    for sim_name, (ftype, label) in LIFE_FEATURES.items():
        if sim_name in types and types[sim_name]["type"] != ftype:
            raise ScenarioError(
                f"{scenario.source}: feature_types.{sim_name}: the name is taken by the life "
                f"signs (type {ftype}); rename it"
            )
        types.setdefault(sim_name, {"type": ftype, "label": label})
    by_object = {o["index"]: o for o in ground_truth["objects"]}
    for s in life_sources(scenario):
        ftype = LIFE_FEATURES[s["sign"]][0]
        by_object[s["object"]]["features"].append({
            "id": s["id"], "feature": s["sign"], "feature_type": ftype,
            "position": [float(c) for c in s["position"]], "radius": 0.0,
            "probability": None, "text": None,
        })
