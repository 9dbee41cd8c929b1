"""The YuNet face detector (OpenCV's ``cv2.FaceDetectorYN``) with its bundled, verified model.

YuNet [Wu et al., "YuNet: A tiny millisecond-level face detector", 2023] is a
small CNN (about 75k parameters) trained on WIDER Face; OpenCV runs it on the
CPU through its DNN module. The ONNX file ``models/face_detection_yunet_2023mar.onnx``
is the one of the OpenCV model zoo (github.com/opencv/opencv_zoo,
``models/face_detection_yunet/``, MIT licence: ``models/LICENSE-YuNet``); its
SHA-256 is :data:`YUNET_SHA256`, the zoo's Git LFS object id, and is checked
before the bytes are handed to OpenCV (the bytes checked are the bytes loaded).
See ``models/README.md`` for where the copy came from.
"""

from __future__ import annotations

import hashlib
from pathlib import Path

import cv2
import numpy as np

from ..errors import DetectorError
from .blobs import Blob

__all__ = ["YUNET_MODEL", "YUNET_SHA256", "YuNet", "read_verified_model"]

#: The bundled model file.
YUNET_MODEL = Path(__file__).parent / "models" / "face_detection_yunet_2023mar.onnx"
#: SHA-256 of the OpenCV zoo's face_detection_yunet_2023mar.onnx (232589 bytes).
YUNET_SHA256 = "8f2383e4dd3cfbb4553ea8718107fc0423210dc964f9f4280604804ed2552fa4"


def read_verified_model(path: str | Path, sha256: str | None) -> bytes:
    """The bytes of a model file, checked against its SHA-256.

    Args:
        path: The ONNX file.
        sha256: Its expected SHA-256 (hex); None skips the check.

    Returns:
        The file's bytes.

    Raises:
        DetectorError: the file cannot be read or its SHA-256 differs.
    """
    path = Path(path).expanduser()
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise DetectorError(f"YuNet model {str(path)!r} cannot be read: {exc.strerror}") from None
    if sha256 is not None:
        digest = hashlib.sha256(data).hexdigest()
        if digest != sha256.lower():
            raise DetectorError(
                f"YuNet model {str(path)!r} has SHA-256 {digest} ({len(data)} bytes), "
                f"expected {sha256.lower()}: the file is corrupted or not the model it "
                "claims to be (reinstall victimfusion, or give the right yunet_sha256)"
            )
    return data


class YuNet:
    """One ``cv2.FaceDetectorYN`` fed images of any size.

    Args:
        path: The ONNX model file.
        sha256: Its expected SHA-256, or None not to check.
        score_threshold: Lowest face score kept (0-1).
        nms_threshold: IoU above which overlapping faces are suppressed.
        top_k: Candidate boxes kept before non-maximum suppression. Each face
            gives a few dozen; 5000 as in the model zoo's demo (with 50, a
            frame of 24 faces loses 10 of them).

    Raises:
        DetectorError: the model fails its check or OpenCV cannot load it.
    """

    def __init__(self, path: str | Path, sha256: str | None, score_threshold: float,
                 nms_threshold: float, top_k: int = 5000) -> None:
        data = read_verified_model(path, sha256)
        try:
            self._net = cv2.FaceDetectorYN.create(
                "onnx", np.frombuffer(data, np.uint8), np.zeros(0, np.uint8), (320, 240),
                score_threshold, nms_threshold, top_k,
            )
        except cv2.error as exc:
            raise DetectorError(
                f"YuNet model {str(path)!r} could not be loaded by OpenCV: {exc.err}"
            ) from None
        self._size = (320, 240)

    def faces_px(self, bgr: np.ndarray) -> list[tuple[Blob, float]]:
        """The faces in a BGR image, in its pixels, with their scores (best first)."""
        h, w = bgr.shape[:2]
        if (w, h) != self._size:
            self._net.setInputSize((w, h))
            self._size = (w, h)
        _, faces = self._net.detect(np.ascontiguousarray(bgr))
        if faces is None:
            return []
        out = []
        for x, y, fw, fh, *_, score in faces:  # box, 5 landmarks, score
            out.append((
                Blob(u=float(x + fw / 2.0 - 0.5), v=float(y + fh / 2.0 - 0.5),
                     width_px=float(fw), height_px=float(fh), area_px=float(fw * fh)),
                float(score),
            ))
        return out
