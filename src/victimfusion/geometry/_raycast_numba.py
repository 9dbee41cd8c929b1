"""The grid traversal of :mod:`victimfusion.geometry.raycast` compiled with numba (optional).

Same loop, same floating-point operations and the same tie rule as
``GridRayCaster._walk_one`` (Amanatides–Woo; a tie between a column and a
row boundary steps the row), so results are identical to the numpy path.
numba is installed with victimfusion; without it the numpy path runs.
"""

from __future__ import annotations

import numba
import numpy as np


@numba.njit(cache=True, nogil=True)
def walk_many(
    col,
    row,
    step_c,
    step_r,
    next_c,
    next_r,
    delta_c,
    delta_r,
    limit,
    limit_code,
    cells,
    unknown_passes,
    dist,
    codes,
):  # pragma: no cover - jitted
    """Walk each ray through ``cells``; writes ``dist`` and ``codes`` (kind codes of raycast)."""
    height, width = cells.shape
    for i in range(col.shape[0]):
        c, r = col[i], row[i]
        nc, nr = next_c[i], next_r[i]
        if not (0 <= c < width and 0 <= r < height):
            dist[i], codes[i] = 0.0, 4  # border
            continue
        while True:
            if nc < nr:
                t = nc
                if t >= limit[i]:
                    dist[i], codes[i] = limit[i], limit_code[i]
                    break
                c += step_c[i]
                nc += delta_c[i]
            else:
                t = nr
                if t >= limit[i]:
                    dist[i], codes[i] = limit[i], limit_code[i]
                    break
                r += step_r[i]
                nr += delta_r[i]
            if not (0 <= c < width and 0 <= r < height):
                dist[i], codes[i] = t, 4  # border
                break
            cell = cells[r, c]
            if cell == 1:
                dist[i], codes[i] = t, 0  # obstacle
                break
            if cell == 2 and not unknown_passes:
                dist[i], codes[i] = t, 3  # unknown
                break
    return dist, codes


def warm_up() -> None:
    """Compile (or load from cache) once."""
    one = np.zeros(1)
    ints = np.zeros(1, dtype=np.int64)
    walk_many(
        ints,
        ints,
        ints,
        ints,
        one,
        one,
        one,
        one,
        one,
        np.zeros(1, np.int8),
        np.zeros((1, 1), np.int8),
        False,
        np.zeros(1),
        np.zeros(1, np.int8),
    )
