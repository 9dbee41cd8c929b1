"""Evaluation of moving objects by their trajectory (7.1; not in the thesis).

A static object is judged by the final objects (chapter 6). A moving one is
judged at every fusion cycle after it was first detected: the reported
object nearest to where it truly was at that stamp (its ground-truth
``trajectory``, interpolated), within ``match_distance``. Per moving object:

* ``cycles``: fusion cycles since its first detection; ``reported``: those
  with a reported object within ``match_distance``; ``reported_rate``;
* ``mean_error`` / ``max_error``: position error (m) over the reported cycles;
* ``object_ids``: distinct object ids matched over the run (1 = it kept its
  identity; a chain of objects otherwise);
* ``tracks``: distinct feature tracks that took any of its features, and
  ``tracks_counted``: those that took at least ``min_features`` of them (the
  tracks per victim; 1 per feature type = one track followed it).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np


def true_position(obj: Mapping[str, Any], stamp: float) -> np.ndarray:
    """Where a ground-truth object is at ``stamp`` (its trajectory, else its position)."""
    traj = obj.get("trajectory")
    if not traj:
        return np.asarray(obj["position"], dtype=float)
    a = np.asarray(traj, dtype=float)
    return np.array([np.interp(stamp, a[:, 0], a[:, k]) for k in (1, 2, 3)])


def evaluate_moving(
    ground_truth: Mapping[str, Any],
    history: Sequence[tuple[float, Sequence[tuple[str, str, Sequence[float]]]]],
    track_features: Mapping[str, Mapping[str, int]],
    match_distance: float = 0.5,
    min_features: int = 3,
) -> list[dict[str, Any]]:
    """One row per moving ground-truth object (those with a ``trajectory``).

    Args:
        ground_truth: the simulator's ground truth (``objects``, ``frames``).
        history: ``(stamp, [(object id, type, position), ...])`` per fusion cycle.
        track_features: ``{track id: {true feature id: features assigned}}``.
        match_distance: the largest error that still counts as reported, m.
        min_features: features a track needs of the object to count.
    """
    first_seen: dict[int, float] = {}
    for frame in ground_truth.get("frames", []):
        for label in frame["labels"]:
            if label["source"] == "object":
                i = int(label["id"][1:].split("/")[0])
                first_seen.setdefault(i, frame["stamp"])
    rows = []
    for obj in ground_truth["objects"]:
        if not obj.get("trajectory"):
            continue
        i = obj["index"]
        own = {f["id"] for f in obj["features"]}
        errors: list[float] = []
        ids: list[str] = []
        cycles = 0
        start = first_seen.get(i)
        for stamp, objects in history:
            if start is None or stamp < start:
                continue
            cycles += 1
            if not objects:
                continue
            truth = true_position(obj, stamp)
            d = [float(np.linalg.norm(np.asarray(p, dtype=float) - truth)) for _, _, p in objects]
            k = int(np.argmin(d))
            if d[k] <= match_distance:
                errors.append(d[k])
                if objects[k][0] not in ids:
                    ids.append(objects[k][0])
        per_track = {
            t: sum(n for f, n in counts.items() if f in own) for t, counts in track_features.items()
        }
        rows.append(
            {
                "object": obj["name"],
                "motion": obj.get("motion"),
                "cycles": cycles,
                "reported": len(errors),
                "reported_rate": len(errors) / cycles if cycles else None,
                "mean_error": float(np.mean(errors)) if errors else None,
                "max_error": float(np.max(errors)) if errors else None,
                "object_ids": ids,
                "tracks": sorted(t for t, n in per_track.items() if n > 0),
                "tracks_counted": sorted(t for t, n in per_track.items() if n >= min_features),
            }
        )
    return rows
