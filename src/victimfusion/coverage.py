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
``objects.json`` and draws it in the report.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from typing import Any

import numpy as np

from .errors import VictimFusionError
from .geometry.fov import points_in_view
from .messages import FeatureBatch, parse_message
from .tracking.tracker import OcclusionTest

__all__ = ["coverage_map"]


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
    x0, y0, x1, y1 = bounds
    cols = max(1, int(np.ceil((x1 - x0) / cell)))
    rows = max(1, int(np.ceil((y1 - y0) / cell)))
    xs = x0 + (np.arange(cols) + 0.5) * cell
    ys = y0 + (np.arange(rows) + 0.5) * cell
    gx, gy = np.meshgrid(xs, ys)
    centres = np.column_stack([gx.ravel(), gy.ravel(), np.full(gx.size, height)])
    looks: dict[str, np.ndarray] = {}
    last: dict[tuple[str, str], float] = {}
    view_key: tuple | None = None
    seen = np.zeros(0, dtype=np.int64)
    for message in messages:
        if "verification" in message:
            continue
        batch = parse_message(message)
        if not isinstance(batch, FeatureBatch) or batch.sensor.fov is None:
            continue
        key = (batch.sensor.frame, batch.feature_type)
        if key in last and batch.stamp - last[key] < min_interval:
            continue
        last[key] = batch.stamp
        counts = looks.setdefault(batch.feature_type, np.zeros(len(centres), dtype=np.int64))
        s = batch.sensor
        this_view = (batch.stamp, s.frame, s.position, s.orientation, s.fov)
        if this_view != view_key:  # the detectors of one sensor tick share the view
            view_key = this_view
            seen = np.flatnonzero(points_in_view(s, centres))
            if occlusion is not None and len(seen):
                try:
                    seen = seen[np.asarray(occlusion(s, centres[seen]), dtype=bool)]
                except VictimFusionError:
                    seen = np.zeros(0, dtype=np.int64)  # the map cannot answer: no look
        counts[seen] += 1
    return {
        "origin": [float(x0), float(y0)],
        "resolution": float(cell),
        "height": float(height),
        "shape": [rows, cols],
        "min_interval": float(min_interval),
        "looks": {k: v.reshape(rows, cols).tolist() for k, v in looks.items()},
    }
