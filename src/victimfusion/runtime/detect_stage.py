"""The one detector stage: frames and samples -> every configured detector -> FeatureBatches.

Thesis 4.2, 5.3, 5.4, Table 5.1. This module is the only place detectors are
selected (by the config's detector names, or a scenario sensor's feature
types), built and run: replay, the bus's detector node, both simulators
(``sim/sensor_level.py``, ``sim/life_run.py``) and ``victimfusion detect``
use it, so a rendered run and a replay of the same frames give the same
features.

The detectors do their own gating: each runs at most at its ``frame_rate``
(Table 5.1) by the frames' stamps, the motion detector compares consecutive
depth frames and, like any detector with ``max_camera_speed_m_s``, skips
frames while the camera moves (the ``CameraMotionDetector`` of 5.2). The
stage hands each frame to the detectors of its sensor; one FeatureBatch per
detector run becomes one :class:`~victimfusion.runtime.loop.Input`, and (on
request) the annotated image of each detector an :class:`~.events.Annotated`
event for the sinks.

    stage = DetectorStage.from_config(config, {"rgbd": Sensor(("color", "depth"))})
    for item in stage(source):  # Inputs with Frame events in, FeatureBatch Inputs out
        ...
"""

from __future__ import annotations

import time
from collections import Counter, defaultdict
from collections.abc import Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from ..config import Config
from ..detectors.annotate import base_image, draw_detections
from ..detectors.base import Detection, SampleDetector
from ..detectors.run import (
    build_detector,
    build_detectors,
    detector_colours,
    load_frames,
    run_detections,
    run_detectors,
    select_detectors,
    unrunnable,
)
from ..errors import ConfigError, DetectorError
from .events import SAMPLE_TYPES, Annotated, Frame
from .loop import Input

__all__ = [
    "DetectorStage",
    "Sensor",
    "detect_files",
    "detectors_for",
    "validate_detector_settings",
]


@dataclass(frozen=True)
class Sensor:
    """What a sensor gives and which detectors it feeds.

    Attributes:
        kinds: Its data: ``color``, ``depth``, ``thermal`` (a camera), ``co2``, ``audio``.
        names: Only these detectors of the config (the sensor's ``detectors``
            list); None: every detector whose data the sensor has.
        feature_types: Or only the detectors of these feature types (a
            scenario sensor's ``detectors``).
        where: The config section ``names`` came from, for the error message.
    """

    kinds: tuple[str, ...]
    names: Sequence[str] | None = None
    feature_types: Sequence[str] | None = None
    where: str = "sensors.cameras"


def detectors_for(
    config: Config, kinds: Iterable[str], names: Sequence[str] | None = None,
    where: str = "sensors.cameras", feature_types: Sequence[str] | None = None,
) -> list[SampleDetector]:
    """Fresh detector instances for one sensor with data ``kinds``.

    Each sensor gets its own instances: the motion detector's previous depth
    image and every detector's frame-rate and camera-motion state belong to
    one camera.

    Args:
        config: The config (its ``detectors`` section).
        kinds: The sensor's data (``color``, ``depth``, ``thermal``, ``co2``, ``audio``).
        names: Only these detectors (the camera's ``detectors`` list); None: all
            whose data the sensor has.
        where: The config section ``names`` came from, for the error message.
        feature_types: Only the detectors of these feature types (None: any).

    Raises:
        ConfigError: invalid detector settings, or a name no detector has.
    """
    kinds = set(kinds)
    detectors = build_detectors(detector_colours(config), source=config.source)
    if names is not None:
        known = {d.name for d in detectors}
        unknown = [n for n in names if n not in known]
        if unknown:
            raise ConfigError(
                f"{config.source}: {where}: detectors {unknown} are not configured; "
                f"known: {', '.join(sorted(known)) or '(none)'}"
            )
        detectors = [d for d in detectors if d.name in names]
    if feature_types is not None:
        detectors = [d for d in detectors if d.settings.feature_type in feature_types]
    return [d for d in detectors if set(d.needs()) <= kinds]


def validate_detector_settings(config: Config) -> None:
    """Build every detector of the config once (``victimfusion config check``).

    Raises:
        ConfigError: a detector's settings are invalid (naming it).
    """
    build_detectors(config.detectors, source=config.source)


def detect_files(config: Config, names: Sequence[str], caster: Any, annotate: bool,
                 say: Any, **images: Any) -> tuple[list[Any], Any]:
    """``victimfusion detect``: the config's detectors (or ``names``) on image files.

    Args:
        config: The config (its ``detectors``).
        names: Only these detectors, in this order (``--detector``); empty: all.
        caster: The map's ray caster for the heat detector, or None.
        annotate: Also return the image with the features drawn.
        say: Gets a line per detector that cannot run on the images (a warning for a
            named one) and why a detector that ran found nothing, where it can tell.
        images: ``color``, ``depth``, ``thermal``, ``camera``, ``thermal_camera``,
            ``pose``, ``stamp`` (see :func:`victimfusion.detectors.run.load_frames`).

    Returns:
        ``(batches, image or None)``.

    Raises:
        ConfigError: no detector can run on the images, or an unknown name.
        VictimFusionError: an image cannot be read.
    """
    detectors = build_detectors(detector_colours(config), source=config.source)
    if names:
        detectors = select_detectors(detectors, names)
    frames = load_frames(raycaster=caster, **images)
    missing = unrunnable(detectors, frames)
    runnable = [d for d in detectors if d.name not in missing]
    for name, needs in missing.items():  # what did not run, and what it would need
        given = [n for n in needs if n in ("color", "depth", "thermal")]
        hint = (f"give {' and '.join(f'--{n}' for n in given)}" if len(given) == len(needs)
                else "samples, not images: replay or live feed it")
        say(f"{'warning' if names else 'note'}: {name} needs {' and '.join(needs)} "
            f"({hint}); not run")
    if not runnable:
        raise ConfigError("none of the configured detectors can run on the given images")
    batches, image = run_detectors(runnable, frames, annotate=annotate)
    by_name = {d.name: d for d in runnable}
    for batch in batches:  # an empty batch with a reason the user can act on
        why_none = getattr(by_name.get(batch.detector), "why_none", None)
        if batch.features or why_none is None:
            continue
        for frame in (frames if isinstance(frames, list | tuple) else [frames]):
            why = why_none(frame)
            if why:
                say(f"note: {batch.detector}: {why}")
                break
    return batches, image


class DetectorStage:
    """Runs the detectors of each sensor on its frames and samples; makes the runtime inputs.

    Args:
        detectors: Detector instances by sensor name (see :meth:`from_config`).
        annotate: Add an :class:`~.events.Annotated` event (detector -> BGR image with
            its features drawn) for the sinks that show images.

    Attributes:
        counts: Detector runs (``runs``), skipped runs (``skipped``) and
            errors (``errors``) by detector name.
        seconds: Time spent in each detector (for benchmarks).
        disabled: Names of detectors switched off (``victimfusion detector stop``).
    """

    def __init__(self, detectors: Mapping[str, Sequence[SampleDetector]] | None = None,
                 annotate: bool = False):
        self.detectors = {k: list(v) for k, v in (detectors or {}).items()}
        self.annotate = annotate
        self.counts: dict[str, Counter[str]] = defaultdict(Counter)
        self.seconds: Counter[str] = Counter()
        self.n_features: Counter[str] = Counter()
        self.disabled: set[str] = set()
        self.config: Config | None = None

    # ---------------------------------------------------------------- building
    @classmethod
    def from_config(cls, config: Config, sensors: Mapping[str, Sensor],
                    annotate: bool = False) -> DetectorStage:
        """The config's detectors for each sensor (see :func:`detectors_for`).

        Raises:
            ConfigError: invalid detector settings, or a name no detector has.
        """
        stage = cls(annotate=annotate)
        stage.config = config
        for name, sensor in sensors.items():
            stage.add_sensor(name, sensor)
        return stage

    @classmethod
    def from_settings(cls, settings: Mapping[str, Sequence[Mapping[str, Any]]],
                      where: Mapping[str, str] | None = None) -> DetectorStage:
        """Detectors from settings documents (a scenario's life sensors), by sensor name.

        Raises:
            ConfigError: invalid settings (prefixed with ``where[sensor]``).
        """
        built: dict[str, list[SampleDetector]] = {}
        for name, documents in settings.items():
            try:
                built[name] = [build_detector(d) for d in documents]
            except ConfigError as exc:
                prefix = (where or {}).get(name)
                raise ConfigError(f"{prefix}: {exc}" if prefix else str(exc)) from None
        return cls(built)

    def add_sensor(self, name: str, sensor: Sensor) -> list[SampleDetector]:
        """Build the config's detectors for one more sensor (it replaces a same-named one)."""
        if self.config is None:
            raise ConfigError("DetectorStage.add_sensor needs a stage made by from_config")
        made = detectors_for(self.config, sensor.kinds, sensor.names, sensor.where,
                             sensor.feature_types)
        self.detectors[name] = made
        return made

    def unused(self) -> dict[str, list[str]]:
        """The config's detectors no sensor of this stage feeds: name -> the data it needs."""
        if self.config is None:
            return {}
        used = {d.name for ds in self.detectors.values() for d in ds}
        return {d.name: list(d.needs())
                for d in detectors_for(self.config, ("color", "depth", "thermal"))
                if d.name not in used}

    def names(self) -> set[str]:
        """Every detector name of the stage and of its config."""
        known = {d.name for ds in self.detectors.values() for d in ds}
        return known | set(self.config.detectors if self.config is not None else ())

    # ----------------------------------------------------------------- running
    def detect(self, sample: Frame | Any) -> tuple[list[Detection], list[tuple[str, str]]]:
        """Every enabled detector of ``sample.sensor`` on one frame or sample.

        Returns:
            ``(detections, errors)``: what each detector that ran found (in detector
            order; skipped runs give nothing) and ``(detector, reason)`` per
            detector that raised a DetectorError.
        """
        found: list[Detection] = []
        errors: list[tuple[str, str]] = []
        for detector in self.detectors.get(sample.sensor, ()):
            if detector.name in self.disabled:
                continue
            t0 = time.perf_counter()
            try:
                detections = run_detections([detector], sample)
            except DetectorError as exc:
                self.counts[detector.name]["errors"] += 1
                errors.append((detector.name, str(exc)))
                continue
            finally:
                self.seconds[detector.name] += time.perf_counter() - t0
            if detections:
                self.counts[detector.name]["runs"] += 1
                found.extend(detections)
            else:
                self.counts[detector.name]["skipped"] += 1
        for d in found:
            self.n_features[d.detector] += len(d.batch.features)
        return found, errors

    def process(self, where: str, frame: Frame | Any, events: Sequence[Any] = (),
                stamp: float | None = None) -> list[Input]:
        """The inputs of one sample (a camera Frame, a CO2 reading, an audio block): an
        events input (``events`` plus the Annotated images, if any), then one error
        input per failed detector, then one input per FeatureBatch, in detector order.
        Detectors are looked up by ``frame.sensor``."""
        found, errors = self.detect(frame)
        out_events = list(events)
        drawn = [d for d in found if d.image is not None]  # image detectors only
        if self.annotate and drawn:
            out_events.append(Annotated(
                stamp=float(frame.stamp),
                images={d.detector: draw_detections(base_image(frame), [d]) for d in drawn},
                features={  # each drawn feature in map (position) and in the image
                    d.detector: [
                        {**f.model_dump(mode="json"), "u": b.u, "v": b.v,
                         "width_px": b.width_px, "height_px": b.height_px}
                        for f, b in zip(d.batch.features, d.blobs, strict=True)
                    ]
                    for d in drawn
                },
            ))
        out: list[Input] = []
        if out_events:
            out.append(Input(where, events=tuple(out_events),
                             stamp=float(frame.stamp) if stamp is None else stamp))
        out.extend(Input(f"{where} {name}", error=reason) for name, reason in errors)
        out.extend(Input(f"{where} {d.detector}", message=d.batch) for d in found)
        return out

    def __call__(self, inputs: Iterable[Input]) -> Iterator[Input]:
        """The stage over a stream: each input with a Frame or Sample event becomes its
        detectors' inputs (its other events kept, on the first); the rest passes as it is."""
        for item in inputs:
            sample = item.event((Frame, *SAMPLE_TYPES))
            if sample is None:
                yield item
                continue
            rest = tuple(e for e in item.events if e is not sample)
            yield from self.process(item.where, sample, rest, item.stamp)
