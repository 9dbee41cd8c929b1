"""Feature detectors (thesis 4.2): images in, FeatureBatches in ``map`` out.

One module per detector, each registered by its type name:

==========  ==============================  =========  ====================
type        detector                        image      placement
==========  ==============================  =========  ====================
``color``   :class:`ColorDetector` (4.2.1)   colour     depth (4.1.1)
``face``    :class:`FaceDetector` (4.2.2)    colour     depth
``hole``    :class:`HoleDetector` (4.2.3)    depth      depth
``motion``  :class:`MotionDetector` (4.2.4)  depth      depth
``qr``      :class:`QrDetector` (4.2.5)      colour     depth, else ray cast
``heat``    :class:`HeatDetector` (4.2.6)    thermal    ray cast (4.1.2)
``co2``     :class:`Co2Detector` (7.1)       CO2 ppm    at the sensor (sphere)
``sound``   :class:`SoundDetector` (7.1)     audio      ray cast (2 mics), else
                                                       at the sensor (sphere)
==========  ==============================  =========  ====================

Detectors of sensors that are not cameras take a
:class:`~victimfusion.detectors.sample.ScalarSample` or an
:class:`~victimfusion.detectors.sample.AudioBlock` instead of a Frame
(:class:`SampleDetector`); a new sensor is one module registered by name.

Shared pieces: :mod:`.frame` (the input), :mod:`.base` (Table 5.1 settings,
frame-rate gating, scaling, the registry), :mod:`.blobs` (mask → blobs),
:mod:`.placement` (blob → Feature), :mod:`.camera_motion` (the 5.2
``CameraMotionDetector``), :mod:`.annotate` (drawing), :mod:`.run` (config,
files, running). Quick start::

    from victimfusion.detectors import build_detectors, load_frames, run_detectors

    detectors = build_detectors({"kinect_face": {"type": "face"}})
    frames = load_frames(color="rgb.png", depth="depth.png", camera="kinect.yaml",
                         pose="1,0,0.5,0,0,0,1")
    batches, image = run_detectors(detectors, frames, annotate=True)
"""

from .annotate import draw_detections
from .base import (
    BlobSettings,
    Detection,
    Detector,
    DetectorSettings,
    PlacementSettings,
    SampleDetector,
    SensorSettings,
    detector_class,
    detector_types,
    register_detector,
)
from .blobs import Blob, clean_mask, mask_to_blobs
from .camera_motion import CameraMotionGate
from .co2 import Co2Detector, Co2Settings
from .color import ColorDetector, ColorSettings, hsv_mask
from .face import FaceDetector, FaceSettings, available_cascades
from .frame import Frame
from .heat import HeatDetector, HeatSettings, temperature_mask
from .hole import HoleDetector, HoleSettings, find_holes
from .motion import MotionDetector, MotionSettings
from .qr import QrDetector, QrSettings, read_codes
from .run import (
    build_detector,
    build_detectors,
    detector_settings,
    load_frame,
    load_frames,
    load_image,
    parse_pose,
    run_detections,
    run_detectors,
    select_detectors,
    unrunnable,
)
from .sample import AudioBlock, ScalarSample
from .sound import SoundDetector, SoundSettings

__all__ = [
    "AudioBlock",
    "Blob",
    "BlobSettings",
    "CameraMotionGate",
    "Co2Detector",
    "Co2Settings",
    "ColorDetector",
    "ColorSettings",
    "Detection",
    "Detector",
    "DetectorSettings",
    "FaceDetector",
    "FaceSettings",
    "Frame",
    "HeatDetector",
    "HeatSettings",
    "HoleDetector",
    "HoleSettings",
    "MotionDetector",
    "MotionSettings",
    "PlacementSettings",
    "QrDetector",
    "QrSettings",
    "SampleDetector",
    "ScalarSample",
    "SensorSettings",
    "SoundDetector",
    "SoundSettings",
    "available_cascades",
    "build_detector",
    "build_detectors",
    "clean_mask",
    "detector_class",
    "detector_settings",
    "detector_types",
    "draw_detections",
    "find_holes",
    "hsv_mask",
    "load_frame",
    "load_frames",
    "load_image",
    "mask_to_blobs",
    "parse_pose",
    "read_codes",
    "register_detector",
    "run_detections",
    "run_detectors",
    "select_detectors",
    "temperature_mask",
    "unrunnable",
]
