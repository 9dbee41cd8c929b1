"""The coverage map: where each feature type's sensors have looked (beyond the thesis).

"No victim here" and "never looked here" look the same on a map of objects.
:func:`coverage_map` replays a FeatureBatch stream's sensor views (pose and
field of view) over a grid of cells at one height and counts, per feature
type, the views that could see each cell centre: inside the field of view
(:func:`~victimfusion.geometry.fov.points_in_view`) and not hidden by the map
(:class:`~victimfusion.geometry.visibility.OcclusionTest`) — the test the
trackers use for "unseen" (4.3). Views of one sensor closer in time than
``min_interval`` seconds are thinned (they see nearly the same cells), so the
counts are looks at that rate, not frames.

``victimfusion run`` writes the result as ``coverage.json`` beside
``objects.json`` and draws it in the report; :class:`CoverageCounter` is the
same count kept live, one batch at a time, and
:class:`~victimfusion.runtime.files.ResultFiles` writes it as ``coverage.json``
with every ``tracks.json``/``objects.json`` of ``track``, ``replay``, ``live``
and the console. Without fixed bounds its grid grows with the cells looked at
(within ``max_range`` of each sensor), aligned to multiples of ``cell``.

The document (``coverage.json``)::

    {"origin": [x, y],          # map metres of the corner of cell [0][0]
     "resolution": 0.25,        # cell edge, metres
     "height": 0.4,             # z of the cell centres
     "shape": [rows, cols],     # row 0 at origin y, column 0 at origin x
     "min_interval": 0.5,       # seconds between two counted views of a sensor and type
     "looks": {"face": [[0, 2, ...], ...], "heat": ...}}   # views per cell and type

``looks`` is empty and ``shape`` [0, 0] before the first view.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from typing import Any

import numpy as np

from .errors import VictimFusionError
from .geometry.fov import points_in_view
from .messages import FeatureBatch, SphereFov, parse_message
from .tracking.tracker import OcclusionTest

__all__ = ["CoverageCounter", "coverage_map"]


class CoverageCounter:
    """The looks per cell and feature type, counted one batch at a time.

    Args:
        bounds: (x_min, y_min, x_max, y_max) of a fixed grid, or None for a grid
            that grows with the cells looked at.
        cell: cell edge in metres.
        height: z of the cell centres.
        min_interval: stream seconds between two counted views of one sensor and type.
        max_range: without bounds, cells further than this from the sensor are not
            tested (the detectors' useful range; also bounds the work per view).
    """

    def __init__(
        self,
        bounds: tuple[float, float, float, float] | None = None,
        cell: float = 0.25,
        height: float = 0.4,
        min_interval: float = 0.5,
        max_range: float = 8.0,
    ) -> None:
        if not cell > 0.0:
            raise VictimFusionError(f"coverage cell = {cell}: must be above 0 m")
        self.bounds = bounds
        self.cell = float(cell)
        self.height = float(height)
        self.min_interval = float(min_interval)
        self.max_range = float(max_range)
        self._last: dict[tuple[str, str], float] = {}
        self._view_key: tuple | None = None
        self._seen = np.zeros((0, 2), dtype=np.int64)
        self._looks: dict[str, dict[tuple[int, int], int]] = {}
        self._fixed: tuple[np.ndarray, np.ndarray] | None = None
        if bounds is not None:
            x0, y0, x1, y1 = bounds
            cols = max(1, int(np.ceil((x1 - x0) / cell)))
            rows = max(1, int(np.ceil((y1 - y0) / cell)))
            jj, ii = np.meshgrid(np.arange(cols), np.arange(rows))
            index = np.column_stack([ii.ravel(), jj.ravel()])
            centres = np.column_stack(
                [
                    x0 + (index[:, 1] + 0.5) * cell,
                    y0 + (index[:, 0] + 0.5) * cell,
                    np.full(len(index), self.height),
                ]
            )
            self._fixed = (index, centres)
            self._shape = (rows, cols)

    def due(self, frame: str, feature_type: str, stamp: float) -> bool:
        """Whether a view of this sensor and type at ``stamp`` would be counted."""
        last = self._last.get((frame, feature_type))
        return last is None or stamp - last >= self.min_interval

    def observe(self, batch: FeatureBatch, occlusion: OcclusionTest | None = None) -> None:
        """Count the cells ``batch``'s sensor could see (thinned to ``min_interval``)."""
        if batch.sensor.fov is None:
            return
        key = (batch.sensor.frame, batch.feature_type)
        if key in self._last and batch.stamp - self._last[key] < self.min_interval:
            return
        self._last[key] = batch.stamp
        counts = self._looks.setdefault(batch.feature_type, {})
        s = batch.sensor
        this_view = (batch.stamp, s.frame, s.position, s.orientation, s.fov)
        if this_view != self._view_key:  # the detectors of one sensor tick share the view
            self._view_key = this_view
            index, centres = self._candidates(batch)
            seen = np.flatnonzero(points_in_view(s, centres)) if len(centres) else []
            seen = np.asarray(seen, dtype=np.int64)
            if occlusion is not None and len(seen):
                try:
                    seen = seen[np.asarray(occlusion(s, centres[seen]), dtype=bool)]
                except VictimFusionError:
                    seen = np.zeros(0, dtype=np.int64)  # the map cannot answer: no look
            self._seen = index[seen]
        for i, j in self._seen.tolist():
            counts[(i, j)] = counts.get((i, j), 0) + 1

    def _candidates(self, batch: FeatureBatch) -> tuple[np.ndarray, np.ndarray]:
        """(cell indices, cell centres) that the view may see."""
        if self._fixed is not None:
            return self._fixed
        fov = batch.sensor.fov
        far = fov.radius if isinstance(fov, SphereFov) else fov.max_range  # type: ignore[union-attr]
        reach = min(self.max_range, far)
        px, py, _ = batch.sensor.position
        c = self.cell
        i0, i1 = int(np.floor((py - reach) / c)), int(np.floor((py + reach) / c))
        j0, j1 = int(np.floor((px - reach) / c)), int(np.floor((px + reach) / c))
        jj, ii = np.meshgrid(np.arange(j0, j1 + 1), np.arange(i0, i1 + 1))
        index = np.column_stack([ii.ravel(), jj.ravel()])
        centres = np.column_stack(
            [(index[:, 1] + 0.5) * c, (index[:, 0] + 0.5) * c, np.full(len(index), self.height)]
        )
        return index, centres

    def document(self) -> dict[str, Any]:
        """The ``coverage.json`` document (see the module doc)."""
        if self._fixed is not None:
            x0, y0 = self.bounds[0], self.bounds[1]  # type: ignore[index]
            rows, cols = self._shape
            i_min = j_min = 0
        else:
            cells = [k for counts in self._looks.values() for k in counts]
            if not cells:
                rows = cols = i_min = j_min = 0
                x0 = y0 = 0.0
            else:
                ij = np.array(cells)
                i_min, j_min = (int(v) for v in ij.min(axis=0))
                i_max, j_max = (int(v) for v in ij.max(axis=0))
                rows, cols = i_max - i_min + 1, j_max - j_min + 1
                x0, y0 = j_min * self.cell, i_min * self.cell
        looks = {}
        for ftype, counts in self._looks.items():
            grid = np.zeros((rows, cols), dtype=np.int64)
            for (i, j), n in counts.items():
                grid[i - i_min, j - j_min] = n
            looks[ftype] = grid.tolist()
        return {
            "origin": [float(x0), float(y0)],
            "resolution": self.cell,
            "height": self.height,
            "shape": [rows, cols],
            "min_interval": self.min_interval,
            "looks": looks,
        }


def coverage_map(
    messages: Iterable[Mapping[str, Any]],
    bounds: tuple[float, float, float, float],
    occlusion: OcclusionTest | None = None,
    cell: float = 0.25,
    height: float = 0.4,
    min_interval: float = 0.5,
) -> dict[str, Any]:
    """Looks per cell and feature type (the ``coverage.json`` document).

    Args:
        messages: FeatureBatch dicts (verifications are skipped).
        bounds: (x_min, y_min, x_max, y_max) of the grid in ``map``, metres.
        occlusion: the map's occlusion test; None = field of view alone.
        cell: cell edge in metres.
        height: the z of the cell centres (where victims and holes are).
        min_interval: stream seconds between two counted views of one sensor and type.

    Returns:
        ``{"origin": [x, y], "resolution", "height", "shape": [rows, cols],
        "looks": {feature_type: rows of counts}}``, row 0 at ``y_min``.
    """
    counter = CoverageCounter(bounds, cell, height, min_interval)
    for message in messages:
        if "verification" in message:
            continue
        batch = parse_message(message)
        if isinstance(batch, FeatureBatch):
            counter.observe(batch, occlusion)
    return counter.document()
