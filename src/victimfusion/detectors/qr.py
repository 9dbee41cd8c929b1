"""QR code detection and decoding with zxing-cpp (thesis 4.2.5, Figures 4.13-4.14).

The thesis used ZBar; victimfusion uses ``zxingcpp.read_barcodes`` (ZXing's
C++ port), which finds every code in the frame at any rotation. Each code's
decoded text goes into ``Feature.text`` (the QR tracker only matches features
of the same text, 4.3). The code's four corners give its centre, its side
lengths and its rotation; it is placed with the depth image when the frame
has one, else by ray casting (``placement: auto``).

Small codes need resolution (4.2.5: "some of the QR codes are very small");
``use_scaling`` trades them for speed.
"""

from __future__ import annotations

import math
from typing import Literal

import cv2
import numpy as np
import zxingcpp
from pydantic import Field, field_validator

from ..settings.types import Flag, Integer, Number
from .base import Detector, DetectorSettings, PlacementSettings, register_detector
from .blobs import Blob
from .frame import Frame

__all__ = ["QrDetector", "QrSettings", "read_codes"]


def _formats(names: tuple[str, ...]) -> zxingcpp.BarcodeFormats:
    return zxingcpp.barcode_formats_from_str(",".join(names))


def read_codes(
    grey: np.ndarray,
    formats: tuple[str, ...] = ("QRCode",),
    try_rotate: bool = True,
    try_downscale: bool = True,
    try_invert: bool = False,
) -> list[Blob]:
    """All codes in a grey uint8 image as blobs with their decoded ``text`` (4.2.5).

    A blob's centre is the mean of the code's corners, its width and height
    the mean lengths of its top/bottom and left/right sides, and its angle the
    direction of its top side.
    """
    results = zxingcpp.read_barcodes(
        grey,
        formats=_formats(formats),
        try_rotate=try_rotate,
        try_downscale=try_downscale,
        try_invert=try_invert,
    )
    blobs = []
    for code in results:
        if not code.valid:
            continue
        p = code.position
        corners = np.array(
            [[c.x, c.y] for c in (p.top_left, p.top_right, p.bottom_right, p.bottom_left)],
            dtype=float,
        )
        top, right = corners[1] - corners[0], corners[2] - corners[1]
        bottom, left = corners[2] - corners[3], corners[3] - corners[0]
        width = 0.5 * (np.hypot(*top) + np.hypot(*bottom))
        height = 0.5 * (np.hypot(*left) + np.hypot(*right))
        centre = corners.mean(axis=0)
        blobs.append(
            Blob(
                u=float(centre[0]),
                v=float(centre[1]),
                width_px=max(float(width), 1.0),
                height_px=max(float(height), 1.0),
                area_px=float(width * height),
                angle_deg=math.degrees(math.atan2(top[1], top[0])),
                text=code.text,
            )
        )
    return blobs


class QrSettings(DetectorSettings, PlacementSettings):
    """Settings of the QR code detector (4.2.5).

    Attributes:
        formats: zxing-cpp symbologies to read (``QRCode``, ``MicroQRCode``,
            ``DataMatrix``, ``Aztec``, ...).
        try_rotate: Also search codes rotated by 90°/270°.
        try_downscale: Also search downscaled copies (finds large codes faster).
        try_invert: Also search light-on-dark codes.
    """

    type: Literal["qr"] = Field(
        default="qr",
        description="The detector type (the registry key: color, face, co2, ...).",
    )
    feature_type: str = Field(
        default="qr", pattern=r"^[a-z][a-z0-9_]*$",
        description="The feature type it publishes (face, heat, ...); Table 5.1's \"name of the "
        "detected feature\".",
    )
    formats: tuple[str, ...] = Field(
        default=("QRCode",),
        description="zxing-cpp symbologies to read (QRCode, MicroQRCode, DataMatrix, Aztec, "
        "...).",
    )
    try_rotate: Flag = Field(
        default=True,
        description="Also search codes rotated by 90°/270°.",
    )
    try_downscale: Flag = Field(
        default=True,
        description="Also search downscaled copies (finds large codes faster).",
    )
    try_invert: Flag = Field(
        default=False,
        description="Also search light-on-dark codes.",
    )
    placement: Literal["depth", "raycast", "auto"] = Field(
        default="auto",
        description="depth (TransformationWithDepth, needs a depth image), raycast "
        "(TransformationWithRaycasting over the frame's map), or auto (depth when "
        "the frame has one).",
    )
    max_range_m: Number = Field(
        default=3.0, gt=0.0,
        description="Far plane of the field of view: the farthest a feature of this detector can"
        " be found (for a sphere view its radius).",
    )
    annotation_color_bgr: tuple[Integer, Integer, Integer] = Field(
        default=(255, 255, 0),
        description="Colour of the ellipses in the annotated image (Figures 4.7-4.15) (cyan, "
        "Figure 4.14).",
    )

    @field_validator("formats")
    @classmethod
    def _known_formats(cls, value: tuple[str, ...]) -> tuple[str, ...]:
        if not value:
            raise ValueError("formats: at least one barcode format is needed, e.g. [QRCode]")
        for name in value:
            try:
                _formats((name,))
            except ValueError:
                raise ValueError(
                    f"unknown barcode format {name!r}; e.g. QRCode, MicroQRCode, DataMatrix, "
                    "Aztec, PDF417, Code128, EAN13"
                ) from None
        return value


@register_detector
class QrDetector(Detector):
    """Finds and decodes QR codes in the colour image (4.2.5)."""

    type_name = "qr"
    settings_model = QrSettings
    image = "color"

    def find_blobs(self, frame: Frame) -> list[Blob]:
        s: QrSettings = self.settings  # type: ignore[assignment]
        assert frame.color is not None
        small, su, sv = self.downscale(frame.color)
        grey = cv2.cvtColor(small, cv2.COLOR_BGR2GRAY)
        blobs = read_codes(grey, s.formats, s.try_rotate, s.try_downscale, s.try_invert)
        return self.upscale_blobs(blobs, su, sv)
