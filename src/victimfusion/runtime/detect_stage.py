"""Frames -> every configured detector -> runtime inputs (thesis 4.2, 5.3, 5.4, Table 5.1).

The detectors do their own gating: each runs at most at its ``frame_rate``
(Table 5.1) by the frames' stamps, the motion detector compares consecutive
depth frames and, like any detector with ``max_camera_speed_m_s``, skips
frames while the camera moves (the ``CameraMotionDetector`` of 5.2). This
stage only hands each frame to the detectors of its camera, one
FeatureBatch per detector run becomes one :class:`~victimfusion.runtime.
loop.Input`, and (on request) the annotated image of each detector is
added as data for the sinks.
"""

from __future__ import annotations

import time
from collections import Counter, defaultdict
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

from ..config import Config
from ..detectors.annotate import base_image, draw_detections
from ..detectors.base import SampleDetector
from ..detectors.frame import Frame
from ..detectors.run import build_detectors, detector_colours, run_detections
from ..errors import ConfigError, DetectorError
from .loop import Input

__all__ = ["DetectorStage", "detectors_for"]


def detectors_for(
    config: Config, kinds: Iterable[str], names: Sequence[str] | None = None,
    where: str = "sensors.cameras",
) -> list[SampleDetector]:
    """Fresh detector instances for one camera with images ``kinds``.

    Each camera gets its own instances: the motion detector's previous depth
    image and every detector's frame-rate and camera-motion state belong to
    one camera.

    Args:
        config: The config (its ``detectors`` section).
        kinds: The camera's images (``color``, ``depth``, ``thermal``).
        names: Only these detectors (the camera's ``detectors`` list); None: all
            whose images the camera has.
        where: The config section ``names`` came from, for the error message.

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
    return [d for d in detectors if set(d.needs()) <= kinds]


class DetectorStage:
    """Runs the detectors of each camera on its frames and makes the runtime inputs.

    Args:
        detectors: Detector instances by camera name.
        annotate: Add ``data["annotated"]`` (detector -> BGR image with its
            features drawn), ``data["stamp"]`` and ``data["features"]``
            (detector -> list of feature dicts) for the sinks that show images.

    Attributes:
        counts: Detector runs (``runs``), skipped runs (``skipped``) and
            errors (``errors``) by detector name.
        seconds: Time spent in each detector (for benchmarks).
    """

    def __init__(self, detectors: Mapping[str, Sequence[SampleDetector]], annotate: bool = False):
        self.detectors = {k: list(v) for k, v in detectors.items()}
        self.annotate = annotate
        self.counts: dict[str, Counter[str]] = defaultdict(Counter)
        self.seconds: Counter[str] = Counter()
        self.n_features: Counter[str] = Counter()

    def process(self, where: str, frame: Frame | Any, data: Mapping[str, Any] | None = None
                ) -> list[Input]:
        """The inputs of one sample (a camera Frame, a CO2 reading, an audio block): a data
        input (``data`` plus the annotated images, if any), then one input per
        FeatureBatch, in detector order. Detectors are looked up by ``frame.sensor``."""
        found = []
        errors = []
        for detector in self.detectors.get(frame.sensor, ()):
            t0 = time.perf_counter()
            try:
                detections = run_detections([detector], frame)
            except DetectorError as exc:
                self.counts[detector.name]["errors"] += 1
                errors.append(Input(f"{where} {detector.name}", error=str(exc)))
                continue
            finally:
                self.seconds[detector.name] += time.perf_counter() - t0
            if detections:
                self.counts[detector.name]["runs"] += 1
                found.extend(detections)
            else:
                self.counts[detector.name]["skipped"] += 1
        out: list[Input] = []
        extra: dict[str, Any] = dict(data or {})
        drawn = [d for d in found if d.image is not None]  # image detectors only
        if self.annotate and drawn:
            extra["annotated"] = {
                d.detector: draw_detections(base_image(frame), [d]) for d in drawn
            }
            extra["stamp"] = float(frame.stamp)
            extra["features"] = {  # each drawn feature in map (position) and in the image
                d.detector: [
                    {**f.model_dump(mode="json"), "u": b.u, "v": b.v,
                     "width_px": b.width_px, "height_px": b.height_px}
                    for f, b in zip(d.batch.features, d.blobs, strict=True)
                ]
                for d in drawn
            }
        if extra:
            out.append(Input(where, data=extra))
        out.extend(errors)
        for d in found:
            self.n_features[d.detector] += len(d.batch.features)
            out.append(Input(f"{where} {d.detector}", message=d.batch))
        return out
