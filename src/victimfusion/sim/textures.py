"""Textures of the sensor-level arena: real face photos, wood grain, QR codes, plain colours.

Everything here is generated or ships inside an installed package, so nothing
is downloaded at run time:

* Faces: scikit-image's ``astronaut`` photo (Eileen Collins, NASA, public
  domain) cropped to her head, and the 25x25 faces of its ``lfw_subset``
  (Labeled Faces in the Wild) as further people. ``face_texture(name)``
  accepts ``astronaut``, ``lfw:N`` (N = 0..99) and ``doll`` (the astronaut's
  face, pale and smooth, as a baby doll's).
* Surfaces: scikit-image's ``brick``, ``gravel`` and ``grass``; a procedural
  wood grain (:func:`wood_grain`, optionally with a faint face in it, the false
  face of Figure 6.4(b)); plain colours.
* QR codes: :func:`qr_texture` renders the text with segno (black modules on
  white with the four-module quiet zone).

Textures are BGR uint8 arrays (rows top to bottom, columns left to right as
seen from the front of the surface they cover).
"""

from __future__ import annotations

from functools import lru_cache

import cv2
import numpy as np

from ..errors import ScenarioError

__all__ = [
    "FACE_NAMES",
    "SURFACE_NAMES",
    "face_texture",
    "qr_texture",
    "solid",
    "surface_texture",
    "wood_grain",
]

#: Face textures by name (plus ``lfw:N``).
FACE_NAMES = ("astronaut", "doll")
#: Surface textures by name.
SURFACE_NAMES = ("brick", "gravel", "grass", "wood", "plain")

#: The astronaut's head in the 512x512 photo (rows, columns): hair to chin, with margin.
_ASTRONAUT_HEAD = (slice(20, 200), slice(135, 305))
#: Where the cascade frames her face inside that crop: the face's height relative to the crop's.
ASTRONAUT_FACE_FRACTION = 0.55


def _skimage():
    try:
        import skimage.data
    except ImportError as exc:  # pragma: no cover - scikit-image is in the test/sim extra
        raise ScenarioError(
            "the sensor-level arena needs scikit-image for its photo textures: "
            "pip install victimfusion[sim3d]"
        ) from exc
    return skimage.data


@lru_cache(maxsize=32)
def face_texture(name: str) -> np.ndarray:
    """The head texture ``name`` (BGR uint8); its face fills :data:`ASTRONAUT_FACE_FRACTION`.

    Raises:
        ScenarioError: an unknown name, naming the accepted ones.
    """
    data = _skimage()
    if name in ("astronaut", "doll"):
        rgb = data.astronaut()[_ASTRONAUT_HEAD]
        bgr = cv2.cvtColor(np.ascontiguousarray(rgb), cv2.COLOR_RGB2BGR)
        if name == "doll":  # pale, smooth plastic
            bgr = cv2.bilateralFilter(bgr, 9, 40, 9)
            bgr = cv2.addWeighted(bgr, 0.8, np.full_like(bgr, 235), 0.2, 0.0)
        return bgr
    if name.startswith("lfw:"):
        try:
            index = int(name[4:])
        except ValueError:
            index = -1
        if not 0 <= index < 100:
            raise ScenarioError(f"face {name!r}: lfw faces are lfw:0 .. lfw:99")
        grey = data.lfw_subset()[index]  # the first 100 of the subset are faces
        # The 25x25 crops hold the face only; pad them with a head-coloured border so
        # the cascade sees the face's outline as in the astronaut crop.
        up = cv2.resize((grey * 255).astype(np.uint8), (100, 100), interpolation=cv2.INTER_CUBIC)
        head = cv2.copyMakeBorder(up, 30, 30, 22, 22, cv2.BORDER_REPLICATE)
        return cv2.cvtColor(head, cv2.COLOR_GRAY2BGR)
    raise ScenarioError(
        f"face {name!r}: unknown; accepted: {', '.join(FACE_NAMES)} or lfw:0 .. lfw:99"
    )


def wood_grain(
    size_px: tuple[int, int] = (256, 256), seed: int = 0, face: bool = False
) -> np.ndarray:
    """A procedural plywood texture: stretched growth rings with noise (BGR uint8).

    With ``face`` a faint, blurred face is blended into the grain, the pattern
    the Haar cascade takes for a face (Figure 6.4(b)).
    """
    h, w = size_px
    rng = np.random.default_rng(seed)
    y, x = np.mgrid[0:h, 0:w].astype(np.float32)
    noise = cv2.GaussianBlur(rng.normal(0, 1, (h, w)).astype(np.float32), (0, 0), 6) * 25
    rings = np.sin((np.hypot((x - 0.3 * w) * 0.15, y - 1.7 * h) + noise) * 0.35)
    tone = 0.5 + 0.25 * rings + 0.05 * rng.normal(0, 1, (h, w)).astype(np.float32)
    if face:
        head = cv2.cvtColor(face_texture("astronaut"), cv2.COLOR_BGR2GRAY).astype(np.float32)
        head = cv2.resize(head, (w // 2, h // 2)) / 255.0
        head = cv2.GaussianBlur(head, (0, 0), 1.0)
        y0, x0 = h // 4, w // 4
        patch = tone[y0 : y0 + h // 2, x0 : x0 + w // 2]
        tone[y0 : y0 + h // 2, x0 : x0 + w // 2] = 0.35 * patch + 0.65 * head
    tone = np.clip(tone, 0.0, 1.0)
    bgr = np.stack([tone * 120 + 40, tone * 160 + 60, tone * 190 + 65], axis=-1)
    return np.clip(bgr, 0, 255).astype(np.uint8)


@lru_cache(maxsize=16)
def surface_texture(name: str) -> np.ndarray:
    """A tileable surface texture by name (:data:`SURFACE_NAMES`), BGR uint8.

    Raises:
        ScenarioError: an unknown name.
    """
    if name == "wood":
        return wood_grain((256, 256), seed=1)
    if name == "plain":
        return np.full((4, 4, 3), 170, np.uint8)
    if name in ("brick", "gravel", "grass"):
        grey = getattr(_skimage(), name)()
        return cv2.cvtColor(np.ascontiguousarray(grey), cv2.COLOR_GRAY2BGR)
    raise ScenarioError(f"texture {name!r}: unknown; accepted: {', '.join(SURFACE_NAMES)}")


def solid(bgr: tuple[int, int, int]) -> np.ndarray:
    """A 1x1 texture of one colour."""
    return np.array([[bgr]], dtype=np.uint8)


@lru_cache(maxsize=64)
def qr_texture(text: str, module_px: int = 4) -> np.ndarray:
    """The QR code of ``text`` with its quiet zone, ``module_px`` texels per module (BGR uint8).

    Raises:
        ScenarioError: segno is missing or cannot encode the text.
    """
    try:
        import segno
    except ImportError as exc:  # pragma: no cover - segno is in the test/sim extra
        raise ScenarioError(
            "QR sheets need segno: pip install victimfusion[sim3d]"
        ) from exc
    try:
        code = segno.make_qr(text, error="m")
    except Exception as exc:  # segno raises its own DataOverflowError and ValueError
        raise ScenarioError(f"QR text {text!r}: segno cannot encode it: {exc}") from None
    matrix = np.array(list(code.matrix_iter(scale=1, border=4)), dtype=np.uint8)
    grey = np.where(matrix > 0, 0, 255).astype(np.uint8)
    grey = np.kron(grey, np.ones((module_px, module_px), np.uint8))
    return cv2.cvtColor(grey, cv2.COLOR_GRAY2BGR)
