"""The ray-rectangle tests of :mod:`victimfusion.sim.render` compiled with numba (optional).

The same tests and the same order as the numpy path (surfaces in scene
order, each over its projected bounding box, nearer hits win, strictly), so
the results agree with it. numba is installed with victimfusion.
"""

from __future__ import annotations

import numba
import numpy as np

_NEAR_M = 0.01


@numba.njit(cache=True, nogil=True)
def _rotate(rays_opt, rot, out):  # pragma: no cover - jitted
    h, w = rays_opt.shape[:2]
    for r in range(h):
        for c in range(w):
            x, y, z = rays_opt[r, c, 0], rays_opt[r, c, 1], rays_opt[r, c, 2]
            for j in range(3):
                out[r, c, j] = rot[j, 0] * x + rot[j, 1] * y + rot[j, 2] * z


@numba.njit(cache=True, nogil=True)
def _cos(rays, inv_norm, surf, normal, cos):  # pragma: no cover - jitted
    h, w = surf.shape
    for r in range(h):
        for c in range(w):
            i = surf[r, c]
            if i < 0:
                continue
            d = rays[r, c, 0] * normal[i, 0] + rays[r, c, 1] * normal[i, 1]
            d += rays[r, c, 2] * normal[i, 2]
            cos[r, c] = abs(d) * inv_norm[r, c]


@numba.njit(cache=True, nogil=True)
def _trace(
    rays, origin, chosen, boxes, corner, a, b, normal, inv_a2, inv_b2, mask_atlas, mask_at,
    best, surf, s_best, w_best, thr_t, thr_id,
):  # pragma: no cover - jitted
    for k in range(chosen.shape[0]):
        i = chosen[k]
        r0, r1, c0, c1 = boxes[k, 0], boxes[k, 1], boxes[k, 2], boxes[k, 3]
        if r0 == r1:
            continue
        nx, ny, nz = normal[i, 0], normal[i, 1], normal[i, 2]
        rx = corner[i, 0] - origin[0]
        ry = corner[i, 1] - origin[1]
        rz = corner[i, 2] - origin[2]
        num = rx * nx + ry * ny + rz * nz
        ra = rx * a[i, 0] + ry * a[i, 1] + rz * a[i, 2]
        rb = rx * b[i, 0] + ry * b[i, 1] + rz * b[i, 2]
        mrow, mh, mw = mask_at[i, 0], mask_at[i, 1], mask_at[i, 2]
        for r in range(r0, r1):
            for c in range(c0, c1):
                dx, dy, dz = rays[r, c, 0], rays[r, c, 1], rays[r, c, 2]
                den = dx * nx + dy * ny + dz * nz
                if den == 0.0:
                    continue
                t = num / den
                if not (t > _NEAR_M and t < best[r, c]):
                    continue
                s = (t * (dx * a[i, 0] + dy * a[i, 1] + dz * a[i, 2]) - ra) * inv_a2[i]
                if not (s >= 0.0 and s < 1.0):
                    continue
                w = (t * (dx * b[i, 0] + dy * b[i, 1] + dz * b[i, 2]) - rb) * inv_b2[i]
                if not (w >= 0.0 and w < 1.0):
                    continue
                if mh > 0:
                    mr = min(int(w * mh), mh - 1)
                    mc = min(int(s * mw), mw - 1)
                    m = mask_atlas[mrow + mr, mc]
                    if m > 0:
                        if t < thr_t[r, c]:
                            thr_t[r, c] = t
                            thr_id[r, c] = m
                        continue
                best[r, c] = t
                surf[r, c] = i
                s_best[r, c] = s
                w_best[r, c] = w


def rotate(rays_opt, rot):
    """The optical-frame rays turned into ``map`` by the 3x3 ``rot``."""
    out = np.empty(rays_opt.shape)
    _rotate(rays_opt, rot, out)
    return out


def cos(rays, inv_norm, surf, normal):
    """|cos| of the angle between each pixel's ray and the normal of the surface it hit."""
    out = np.zeros(surf.shape)
    _cos(rays, inv_norm, surf, normal, out)
    return out


def trace(rays, origin, chosen, boxes, corner, a, b, normal, inv_a2, inv_b2, mask_atlas, mask_at):
    """Depth, surface, s, w and opening images (see ``render._trace_numpy``)."""
    h, w = rays.shape[:2]
    best = np.full((h, w), np.inf)
    surf = np.full((h, w), -1, np.int64)
    s_best = np.zeros((h, w))
    w_best = np.zeros((h, w))
    thr_t = np.full((h, w), np.inf)
    thr_id = np.zeros((h, w), np.int64)
    _trace(
        rays, origin, chosen.astype(np.int64), boxes, corner, a, b,
        normal, inv_a2, inv_b2, mask_atlas, mask_at, best, surf, s_best, w_best, thr_t, thr_id,
    )
    through = np.where(thr_t < best, thr_id, 0)
    return best, surf, s_best, w_best, through


@numba.njit(cache=True, nogil=True)
def _texels(surf, s, w, tex, repeat, atlas, out):  # pragma: no cover - jitted
    h, wd = surf.shape
    for r in range(h):
        for c in range(wd):
            i = surf[r, c]
            if i < 0:
                continue
            th, tw = tex[i, 1], tex[i, 2]
            fs = s[r, c] * repeat[i, 0]
            fw = w[r, c] * repeat[i, 1]
            fs -= np.floor(fs)
            fw -= np.floor(fw)
            col = min(int(fs * tw), tw - 1)
            row = tex[i, 0] + min(int(fw * th), th - 1)
            out[r, c, 0] = atlas[row, col, 0]
            out[r, c, 1] = atlas[row, col, 1]
            out[r, c, 2] = atlas[row, col, 2]


def texels(surf, s, w, tex, repeat, atlas):
    """The texel of every pixel (black where ``surf`` is -1)."""
    out = np.zeros((*surf.shape, 3), np.uint8)
    _texels(surf, s, w, tex, repeat, atlas, out)
    return out
