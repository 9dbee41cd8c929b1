"""What a rescue team counts: false victims, missed victims, and a verdict per object.

The tables of chapter 6 (6.4/6.9/6.14) match detected objects one-to-one to
the ground truth *whatever their type*, so a false face fused with a hole
becomes "Hole 1, wrong type" and the Person row shows no false victim. A
rescue team counts differently (DESIGN.md, evaluation):

* a **false victim** is a victim-typed object (``victim``) with no true victim
  within the match distance, even when it also matches another ground-truth
  object as "wrong type". An operator's ``verified_victim`` is never false:
  the operator has looked;
* a **missed victim** is a true victim with no victim-typed object within the
  match distance; it is *detectable* when at least one of its features was
  detected in ``min_detections`` frames or more (enough for a track to count),
  so a victim the scenario never lets any sensor detect (the thesis' "last
  victim", heating pad off) is reported apart;
* a **duplicate victim** is a victim-typed object within reach of a true victim
  that another victim-typed object already stands for (one-to-one matching
  among victims): one person reported twice.

Every detected object also gets a verdict for the report's map: ``correct``,
``wrong_type``, ``false``, ``false_victim`` or ``duplicate_victim``; every
ground-truth object that no object matches is ``missed``.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from .matching import match

#: Object types a rescue team takes for a person (a possible victim, heard or
#: smelled but not seen, is a place a team goes to look).
VICTIM_TYPES = ("victim", "verified_victim", "possible_victim")
#: Object types the operator has confirmed (never false).
VERIFIED_TYPES = ("verified_victim",)


def detections_per_object(ground_truth: Mapping[str, Any]) -> dict[int, int]:
    """The most frames in which any one feature of each ground-truth object was detected."""
    per_feature: Counter[str] = Counter()
    for frame in ground_truth.get("frames", []):
        for label in frame["labels"]:
            if label["source"] == "object":
                per_feature[label["id"]] += 1
    out = {}
    for obj in ground_truth["objects"]:
        out[obj["index"]] = max((per_feature[f["id"]] for f in obj.get("features", [])), default=0)
    return out


def victim_counts(
    objects: Sequence[Mapping[str, Any]],
    ground_truth: Mapping[str, Any],
    position_errors: Sequence[Mapping[str, Any]],
    match_distance: float = 0.5,
    min_detections: int = 3,
) -> dict[str, Any]:
    """False, missed and duplicate victims, and one verdict per object and missed truth.

    Args:
        objects: the run's objects (``objects.json`` entries).
        ground_truth: the simulator's ground truth (``objects`` with ``type``
            and ``position``; ``frames`` for detectability; without frames every
            victim counts as detectable).
        position_errors: :func:`~victimfusion.evaluation.metrics.match_objects`'
            per-truth entries (their ``found`` ids give correct/wrong type).
        match_distance: metres within which an object stands for a true object.
        min_detections: detections of one feature that make a victim detectable.

    Returns:
        The ``victims`` section of ``evaluation.json``.
    """

    truth = list(ground_truth["objects"])
    has_frames = bool(ground_truth.get("frames"))
    detections = detections_per_object(ground_truth) if has_frames else {}
    victims = [t for t in truth if t["type"] in VICTIM_TYPES]
    claimed = [o for o in objects if o["type"] in VICTIM_TYPES]
    pa = np.asarray([o["position"] for o in claimed], dtype=float).reshape(len(claimed), 3)
    pb = np.asarray([t["position"] for t in victims], dtype=float).reshape(len(victims), 3)
    dist = np.linalg.norm(pa[:, None, :] - pb[None, :, :], axis=2)
    # A possible victim with a radius beyond the match distance is an area report
    # ("someone within r of here": a CO2 sensor's sphere, 7.1): a true victim inside it
    # is near. (Only the default profile has the type: the thesis' counts are unchanged.)
    reach = np.array([
        max(match_distance, float(o.get("radius") or 0.0))
        if o["type"] == "possible_victim" else match_distance
        for o in claimed
    ])
    near = dist <= reach[:, None]
    pairs = match(pa.tolist(), pb.tolist(), match_distance)
    stands_for = {i: j for i, j, _ in pairs}
    found_truth = {j for _, j, _ in pairs}

    verdict: dict[str, dict[str, Any]] = {}
    for i, o in enumerate(claimed):
        if not near[i].any():
            if o["type"] in VERIFIED_TYPES:
                continue  # the operator's word; judged by the one-to-one matching below
            verdict[o["id"]] = {"verdict": "false_victim", "truth": None}
        elif i not in stands_for:
            j = int(np.argmin(np.where(near[i], dist[i], np.inf)))
            # An area report around a victim found by another object adds no false claim.
            kind = "area_report" if reach[i] > match_distance else "duplicate_victim"
            verdict[o["id"]] = {"verdict": kind, "truth": victims[j]["name"]}
    by_found = {e["found"]: e for e in position_errors if e["found"] is not None}
    per_object = []
    for o in objects:
        v = verdict.get(o["id"])
        if v is None:
            e = by_found.get(o["id"])
            if e is None:
                v = {"verdict": "false", "truth": None}
            else:
                same = e["found_type"] == e["type"]
                v = {"verdict": "correct" if same else "wrong_type", "truth": e["object"]}
        per_object.append({"id": o["id"], "type": o["type"], **v})
    matched_names = {e["object"] for e in position_errors if e["found"] is not None}
    missed_objects = [
        {"name": t["name"], "type": t["type"], "position": list(t["position"])}
        for t in truth
        if t["name"] not in matched_names
    ]
    missed = []
    for j, t in enumerate(victims):
        if j in found_truth:
            continue
        n = detections.get(t["index"], 0) if has_frames else None
        missed.append(
            {
                "name": t["name"],
                "detections": n,
                "detectable": n is None or n >= min_detections,
            }
        )
    false_ids = [o["id"] for o in per_object if o["verdict"] == "false_victim"]
    possible = [o for o in per_object if o["type"] == "possible_victim"]
    duplicate_ids = [o["id"] for o in per_object if o["verdict"] == "duplicate_victim"]
    return {
        "true_victims": len(victims),
        "detectable_victims": len(victims) - sum(1 for m in missed if not m["detectable"]),
        "found_victims": len(found_truth),
        "false_victims": len(false_ids),
        "missed_victims": len(missed),
        "missed_detectable_victims": sum(1 for m in missed if m["detectable"]),
        "duplicate_victims": len(duplicate_ids),
        # possible victims reported, and those with no true victim within reach
        "possible_victims": len(possible),
        "false_possible_victims": sum(1 for o in possible if o["verdict"] == "false_victim"),
        "false_victim_ids": false_ids,
        "duplicate_victim_ids": duplicate_ids,
        "missed": missed,
        "per_object": per_object,
        "missed_objects": missed_objects,
        "min_detections": min_detections,
    }
