"""Ray casting of textured rectangles: what a pinhole camera sees in the 3D arena.

The arena (:mod:`victimfusion.sim.arena`) is a list of :class:`Surface`
rectangles: walls (with openings cut by a mask, the holes of Figure 4.5(a)),
the faces of boxes, floor, ceiling, ramps, faces, bodies, QR sheets and
decoys. :func:`render` casts one ray per pixel (eq. 4.6, with z = 1 in the
optical frame, so the hit distance *is* the depth along the optical axis of
eq. 4.1/4.2) and returns, per pixel: the depth, the surface it hit, the texel
coordinates, and the nearest opening the ray passed through on its way.

Two ways to cast, same results:

* ``numpy``: one vectorised pass per surface over the pixels of the
  surface's projected bounding box (the surface's corners, clipped to the
  near plane, projected into the image), so a small face costs a few
  thousand rays instead of the whole image. ``cull=False`` tests every pixel
  against every surface (the baseline of ``benchmarks/bench_render.py``).
* ``numba`` (installed with victimfusion): the same tests in one
  compiled loop over the same bounding boxes.

The result is geometry only; :mod:`victimfusion.sim.sensors` turns it into
colour, 16UC1 depth and thermal images.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..errors import GeometryError
from ..geometry.camera import PinholeCamera
from ..geometry.transforms import Transform

__all__ = ["THERMAL", "VISIBLE", "Hits", "PackedScene", "Surface", "render"]

#: Layer bits: a surface seen by the colour/depth camera, by the thermal camera.
VISIBLE = 1
THERMAL = 2

_NEAR_M = 0.01


@dataclass(eq=False)
class Surface:
    """A rectangle ``corner + s·a + w·b`` for s, w in [0, 1) (``a`` ⟂ ``b``).

    ``a`` runs along the texture's columns (left to right seen from the
    front), ``b`` along its rows (top to bottom); the surface is seen from
    both sides.

    Attributes:
        corner: The top-left corner in ``map`` (metres).
        a: The edge along the texture's columns.
        b: The edge along the texture's rows.
        texture: BGR uint8 image, or None for ``color`` alone.
        color: BGR colour used without a texture.
        tile_m: The texture repeats every ``tile_m`` metres; None stretches it once.
        temperature_c: The surface's temperature for the thermal camera.
        mask: int32 image over the rectangle: 0 solid, k > 0 an opening with
            id k that rays pass through; None = solid everywhere.
        depth_valid: False for surfaces the depth camera cannot measure
            (black, specular): their pixels read 0.
        layers: :data:`VISIBLE` | :data:`THERMAL`.
        owner: Index of the arena thing it belongs to (-1: structure).
        part: A name for the ground truth (``wall``, ``face``, ``body`` ...).
    """

    corner: np.ndarray
    a: np.ndarray
    b: np.ndarray
    texture: np.ndarray | None = None
    color: tuple[int, int, int] = (160, 160, 160)
    tile_m: float | None = None
    temperature_c: float = 20.0
    mask: np.ndarray | None = None
    depth_valid: bool = True
    layers: int = VISIBLE | THERMAL
    owner: int = -1
    part: str = "structure"

    def __post_init__(self) -> None:
        self.corner = np.asarray(self.corner, dtype=float)
        self.a = np.asarray(self.a, dtype=float)
        self.b = np.asarray(self.b, dtype=float)
        la, lb = float(np.linalg.norm(self.a)), float(np.linalg.norm(self.b))
        if la <= 0.0 or lb <= 0.0:
            raise GeometryError(f"surface {self.part!r}: edges must have a length, got {la}, {lb}")
        if abs(float(self.a @ self.b)) > 1e-6 * la * lb:
            raise GeometryError(f"surface {self.part!r}: edges a and b must be perpendicular")

    @property
    def normal(self) -> np.ndarray:
        """Unit normal ``a × b`` (pointing out of the front)."""
        n = np.cross(self.a, self.b)
        return n / np.linalg.norm(n)

    def corners(self) -> np.ndarray:
        """The four corners (4, 3)."""
        c = self.corner
        return np.array([c, c + self.a, c + self.a + self.b, c + self.b])


@dataclass
class PackedScene:
    """The surfaces of one instant as arrays, and the texture and mask atlases."""

    surfaces: list[Surface]
    corner: np.ndarray
    a: np.ndarray
    b: np.ndarray
    normal: np.ndarray
    inv_a2: np.ndarray
    inv_b2: np.ndarray
    layers: np.ndarray
    temperature_c: np.ndarray
    depth_valid: np.ndarray
    owner: np.ndarray
    # texture atlas: rows stacked; per surface (row0, h, w, repeat_a, repeat_b)
    atlas: np.ndarray
    tex: np.ndarray  # (n, 3) int: row0, h, w
    repeat: np.ndarray  # (n, 2) float
    mask_atlas: np.ndarray
    mask_at: np.ndarray  # (n, 3) int: row0, h, w (h = 0: no mask)

    @classmethod
    def pack(cls, surfaces: list[Surface]) -> PackedScene:
        """Pack ``surfaces`` (textures shared by identity are stored once)."""
        n = len(surfaces)
        textures: list[np.ndarray] = []
        index: dict[int, int] = {}
        tex = np.zeros((n, 3), np.int64)
        repeat = np.ones((n, 2))
        masks: list[np.ndarray] = []
        mask_at = np.zeros((n, 3), np.int64)
        for i, s in enumerate(surfaces):
            image = s.texture if s.texture is not None else None
            if image is None:
                image = np.array([[s.color]], np.uint8)
            key = id(image)
            if key not in index:
                index[key] = len(textures)
                textures.append(image)
            tex[i, 1:] = image.shape[:2]
            tex[i, 0] = index[key]  # resolved to a row below
            if s.tile_m is not None and s.texture is not None:
                repeat[i] = (np.linalg.norm(s.a) / s.tile_m, np.linalg.norm(s.b) / s.tile_m)
            if s.mask is not None:
                mask_at[i] = (sum(m.shape[0] for m in masks), *s.mask.shape)
                masks.append(s.mask.astype(np.int32))
        width = max(t.shape[1] for t in textures) if textures else 1
        rows = []
        starts = []
        row = 0
        for t in textures:
            starts.append(row)
            pad = np.zeros((t.shape[0], width, 3), np.uint8)
            pad[:, : t.shape[1]] = t
            rows.append(pad)
            row += t.shape[0]
        tex[:, 0] = [starts[k] for k in tex[:, 0]] if n else []
        rows.append(np.zeros((1, width, 3), np.uint8))  # "nothing hit": black
        atlas = np.concatenate(rows)
        # Entry -1 (no surface) reads the black row: index -1 of tex/repeat is it.
        tex = np.vstack([tex, [[row, 1, 1]]])
        repeat = np.vstack([repeat, [[1.0, 1.0]]])
        mwidth = max((m.shape[1] for m in masks), default=1)
        mask_atlas = np.zeros((max(1, sum(m.shape[0] for m in masks)), mwidth), np.int32)
        r = 0
        for m in masks:
            mask_atlas[r : r + m.shape[0], : m.shape[1]] = m
            r += m.shape[0]
        a = np.array([s.a for s in surfaces]).reshape(n, 3)
        b = np.array([s.b for s in surfaces]).reshape(n, 3)
        return cls(
            surfaces=surfaces,
            corner=np.array([s.corner for s in surfaces]).reshape(n, 3),
            a=a,
            b=b,
            normal=np.array([s.normal for s in surfaces]).reshape(n, 3),
            inv_a2=1.0 / np.einsum("ij,ij->i", a, a),
            inv_b2=1.0 / np.einsum("ij,ij->i", b, b),
            layers=np.array([s.layers for s in surfaces], np.int64),
            temperature_c=np.array([s.temperature_c for s in surfaces], float),
            depth_valid=np.array([s.depth_valid for s in surfaces], bool),
            owner=np.array([s.owner for s in surfaces], np.int64),
            atlas=atlas,
            tex=tex,
            repeat=repeat,
            mask_atlas=mask_atlas,
            mask_at=mask_at,
        )


@dataclass
class Hits:
    """Per pixel: what the ray of that pixel hit (all arrays (height, width)).

    Attributes:
        depth_m: Distance along the optical axis to the hit (eq. 4.2's z), NaN: nothing.
        surface: Index of the surface hit (into ``scene.surfaces``), -1: nothing.
        s: Texture coordinate along ``a`` in [0, 1).
        w: Texture coordinate along ``b`` in [0, 1).
        through: Id of the nearest opening the ray passed through before its
            hit (0: none), for the ground truth of holes.
        cos: |cos| of the angle between the ray and the surface normal.
    """

    scene: PackedScene
    depth_m: np.ndarray
    surface: np.ndarray
    s: np.ndarray
    w: np.ndarray
    through: np.ndarray
    cos: np.ndarray = field(repr=False)
    backend: str = "numpy"

    @property
    def owner(self) -> np.ndarray:
        """Index of the arena thing each pixel shows (-1: structure or nothing)."""
        out = np.full(self.surface.shape, -1, np.int64)
        hit = self.surface >= 0
        out[hit] = self.scene.owner[self.surface[hit]]
        return out

    def texels(self) -> np.ndarray:
        """The BGR texel of each pixel (black where nothing was hit)."""
        sc = self.scene
        if self.backend == "numba":
            from . import _render_numba

            return _render_numba.texels(
                self.surface, self.s, self.w, sc.tex, sc.repeat, sc.atlas
            )
        # Gathers over all pixels; "nothing" (-1) reads the extra black entry at the end.
        i = self.surface.ravel()
        row0, h, w = sc.tex[i, 0], sc.tex[i, 1], sc.tex[i, 2]
        fs = self.s.ravel() * sc.repeat[i, 0]
        fw = self.w.ravel() * sc.repeat[i, 1]
        fs -= np.floor(fs)
        fw -= np.floor(fw)
        col = np.minimum((fs * w).astype(np.int64), w - 1)
        row = row0 + np.minimum((fw * h).astype(np.int64), h - 1)
        return sc.atlas[row, col].reshape(*self.surface.shape, 3)


_RAY_CACHE: dict[tuple, np.ndarray] = {}


def _camera_rays(camera: PinholeCamera) -> np.ndarray:
    """Rays through every pixel centre in the optical frame, z = 1 (eq. 4.6), (h, w, 3)."""
    key = (camera.fx, camera.fy, camera.cx, camera.cy, camera.width, camera.height)
    rays = _RAY_CACHE.get(key)
    if rays is None:
        v, u = np.mgrid[0 : camera.height, 0 : camera.width]
        rays = _RAY_CACHE[key] = camera.pixel_to_ray(u, v)
        if len(_RAY_CACHE) > 16:
            _RAY_CACHE.pop(next(iter(_RAY_CACHE)))
    return rays


def _bbox(
    corners_opt: np.ndarray, camera: PinholeCamera
) -> tuple[int, int, int, int] | None:
    """Pixel rows/cols (r0, r1, c0, c1) covering a polygon in the optical frame, or None.

    The polygon is clipped to the near plane z = 1 cm first (Sutherland–Hodgman).
    """
    pts = []
    n = len(corners_opt)
    for k in range(n):
        p, q = corners_opt[k], corners_opt[(k + 1) % n]
        p_in, q_in = p[2] >= _NEAR_M, q[2] >= _NEAR_M
        if p_in:
            pts.append(p)
        if p_in != q_in:
            f = (_NEAR_M - p[2]) / (q[2] - p[2])
            pts.append(p + f * (q - p))
    if not pts:
        return None
    arr = np.array(pts)
    u = camera.fx * arr[:, 0] / arr[:, 2] + camera.cx
    v = camera.fy * arr[:, 1] / arr[:, 2] + camera.cy
    c0 = max(int(math.floor(u.min())) - 1, 0)
    c1 = min(int(math.ceil(u.max())) + 2, camera.width)
    r0 = max(int(math.floor(v.min())) - 1, 0)
    r1 = min(int(math.ceil(v.max())) + 2, camera.height)
    if c0 >= c1 or r0 >= r1:
        return None
    return r0, r1, c0, c1


def _boxes(
    scene: PackedScene, camera: PinholeCamera, origin: np.ndarray, rot: np.ndarray,
    chosen: np.ndarray, cull: bool,
) -> np.ndarray:
    """Per chosen surface its pixel box (r0, r1, c0, c1); r0 = r1 = 0 when not in view."""
    boxes = np.zeros((len(chosen), 4), np.int64)
    full = (0, camera.height, 0, camera.width)
    for k, i in enumerate(chosen):
        if not cull:
            boxes[k] = full
            continue
        s = scene.surfaces[i]
        corners = (s.corners() - origin) @ rot  # map -> optical
        box = _bbox(corners, camera)
        if box is not None:
            boxes[k] = box
    return boxes


def render(
    scene: PackedScene,
    camera: PinholeCamera,
    optical_to_map: Transform,
    layer: int = VISIBLE,
    backend: str = "numpy",
    cull: bool = True,
) -> Hits:
    """Cast the camera's rays through the scene (surfaces with ``layer`` set).

    Args:
        scene: The packed surfaces.
        camera: Intrinsics (the image size of the result).
        optical_to_map: The optical frame's pose in ``map`` (z forward).
        layer: :data:`VISIBLE` (colour and depth) or :data:`THERMAL`.
        backend: ``numpy`` or ``numba`` (numba is installed with victimfusion).
        cull: Test only the pixels inside each surface's projected bounding
            box (False: every pixel against every surface, the baseline).

    Raises:
        GeometryError: an unknown backend, or ``numba`` without numba.
    """
    rot = optical_to_map.as_matrix()[:3, :3]
    origin = np.asarray(optical_to_map.position, dtype=float)
    if backend == "numba":
        try:
            from . import _render_numba
        except ImportError as exc:
            raise GeometryError(
                "backend 'numba' needs numba (a dependency of victimfusion: "
                f"pip install numba) ({exc})"
            ) from None
        rays = _render_numba.rotate(_camera_rays(camera), rot)
    elif backend != "numpy":
        raise GeometryError(f"backend {backend!r} is not known; accepted: numpy, numba")
    else:
        rays = _camera_rays(camera) @ rot.T  # optical -> map directions, (h, w, 3)
    chosen = np.flatnonzero(scene.layers & layer)
    boxes = _boxes(scene, camera, origin, rot, chosen, cull)
    shape = (camera.height, camera.width)
    if backend == "numba":
        depth, surf, s, w, through = _render_numba.trace(
            rays, origin, chosen, boxes, scene.corner, scene.a, scene.b, scene.normal,
            scene.inv_a2, scene.inv_b2, scene.mask_atlas, scene.mask_at,
        )
    elif backend == "numpy":
        depth, surf, s, w, through = _trace_numpy(rays, origin, chosen, boxes, scene, shape)
    else:
        raise GeometryError(f"backend {backend!r} is not known; accepted: numpy, numba")
    # |cos| between ray and normal, for the lamp at the camera (no surface: 0).
    if backend == "numba":
        cos = _render_numba.cos(rays, _inverse_norms(camera), surf, scene.normal)
    else:
        normals = np.vstack([scene.normal, [[0.0, 0.0, 0.0]]])[surf]
        cos = np.abs(np.einsum("hwi,hwi->hw", rays, normals)) * _inverse_norms(camera)
    depth = np.where(surf >= 0, depth, np.nan)
    return Hits(scene, depth, surf, s, w, through, cos, backend)


def _inverse_norms(camera: PinholeCamera) -> np.ndarray:
    key = ("norm", camera.fx, camera.fy, camera.cx, camera.cy, camera.width, camera.height)
    inv = _RAY_CACHE.get(key)
    if inv is None:
        inv = _RAY_CACHE[key] = 1.0 / np.linalg.norm(_camera_rays(camera), axis=-1)
    return inv


def _trace_numpy(
    rays: np.ndarray,
    origin: np.ndarray,
    chosen: np.ndarray,
    boxes: np.ndarray,
    scene: PackedScene,
    shape: tuple[int, int],
) -> tuple[np.ndarray, ...]:
    best = np.full(shape, np.inf)
    surf = np.full(shape, -1, np.int64)
    s_best = np.zeros(shape)
    w_best = np.zeros(shape)
    thr_t = np.full(shape, np.inf)
    thr_id = np.zeros(shape, np.int64)
    for k, i in enumerate(chosen):
        r0, r1, c0, c1 = boxes[k]
        if r0 == r1:
            continue
        d = rays[r0:r1, c0:c1]
        n = scene.normal[i]
        rel0 = scene.corner[i] - origin
        with np.errstate(divide="ignore", invalid="ignore"):
            t = (rel0 @ n) / (d @ n)
        bsub = best[r0:r1, c0:c1]
        ok = (t > _NEAR_M) & (t < bsub)
        if not ok.any():
            continue
        # X - corner = t·d - rel0; its coordinates along a and b.
        s = (t * (d @ scene.a[i]) - rel0 @ scene.a[i]) * scene.inv_a2[i]
        w = (t * (d @ scene.b[i]) - rel0 @ scene.b[i]) * scene.inv_b2[i]
        ok &= (s >= 0.0) & (s < 1.0) & (w >= 0.0) & (w < 1.0)
        row0, mh, mw = scene.mask_at[i]
        if mh:
            rr = row0 + np.minimum((np.where(ok, w, 0) * mh).astype(np.int64), mh - 1)
            cc = np.minimum((np.where(ok, s, 0) * mw).astype(np.int64), mw - 1)
            m = scene.mask_atlas[rr, cc]
            passed = ok & (m > 0)
            if passed.any():
                tsub = thr_t[r0:r1, c0:c1]
                nearer = passed & (t < tsub)
                tsub[nearer] = t[nearer]
                thr_id[r0:r1, c0:c1][nearer] = m[nearer]
            ok &= m == 0
        bsub[ok] = t[ok]
        surf[r0:r1, c0:c1][ok] = i
        s_best[r0:r1, c0:c1][ok] = s[ok]
        w_best[r0:r1, c0:c1][ok] = w[ok]
    through = np.where(thr_t < best, thr_id, 0)
    return best, surf, s_best, w_best, through
