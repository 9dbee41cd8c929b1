"""The evaluation of thesis chapter 6, computed from a run and its ground truth.

* Detection rates per detector (eq. 6.1-6.4): TP are detected features, FP
  falsely detected features, FN missing features (a true feature in view and
  not occluded that was not detected), TN the input images without any
  feature; N = TN + FP, P = TP + FN. ``P_TN`` is None ("*" in the tables)
  when N = 0, "because P_TN would be infinite".
* Noise per detector: the features are assigned to the nearest true feature
  of the same type; "features, that are too far away from all the objects,
  are outliers". The standard deviation of the position and the radius is
  computed per cluster and the clusters are combined (pooled variance).
* Position error per object: calculated minus ground-truth position (Table 6.7).
* Feature tracks and objects at the end of the run (Tables 6.3/6.4):
  N_correct, N_false, N_missing and, for objects, N_wrong_type, with a
  one-to-one matching within ``match_distance`` metres
  (:func:`scipy.optimize.linear_sum_assignment`).

Everything here is a pure function of data (message dicts, the
``ground_truth.json``, ``tracks.json`` and ``objects.json`` documents).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

import numpy as np

from ..config import Config
from .matching import match
from .victims import victim_counts

__all__ = [
    "detection_rates",
    "evaluate_run",
    "feature_noise",
    "match",
    "match_objects",
    "match_tracks",
    "p_tn",
    "p_tp",
    "type_label",
]

_LABELS = {
    "qr": "QR Code",
    "qr_code": "QR Code Sheet",
    "heat_source": "Heat Source",
    "heated_hole": "Heated Hole",
    "victim": "Victim",
}


def type_label(name: str) -> str:
    """A feature or object type's name as the thesis' tables write it."""
    return _LABELS.get(name, name.replace("_", " ").title())


def p_tp(tp: int, fn: int) -> float | None:
    """Eq. 6.1: P_TP = TP / P = TP / (TP + FN); None when P = 0."""
    p = tp + fn
    return tp / p if p else None


def p_tn(tn: int, fp: int) -> float | None:
    """Eq. 6.3: P_TN = TN / N = TN / (FP + TN); None ("*") when N = 0."""
    n = tn + fp
    return tn / n if n else None


def _rates_row(tp: int, fp: int, tn: int, fn: int) -> dict[str, Any]:
    ptp, ptn = p_tp(tp, fn), p_tn(tn, fp)
    return {
        "P": tp + fn,
        "N": tn + fp,
        "TP": tp,
        "FP": fp,
        "TN": tn,
        "FN": fn,
        "P_TP": ptp,
        "P_FN": None if ptp is None else 1.0 - ptp,  # eq. 6.2
        "P_TN": ptn,
        "P_FP": None if ptn is None else 1.0 - ptn,  # eq. 6.4
    }


def detection_rates(ground_truth: Mapping[str, Any]) -> list[dict[str, Any]]:
    """Table 6.1/6.5/6.10: P, N, TP, FP, TN, FN, P_TP, P_TN per simulated feature type.

    Counted per frame (one message = one input image of one detector) from
    the ground truth's ``frames``: TP the detected true features, FN the
    true features in view and not occluded that were missed, FP the false
    features, TN the frames with neither a true feature in view nor a false
    feature.
    """
    types: Mapping[str, Any] = ground_truth["feature_types"]
    sim_of: dict[str, str] = {}
    for obj in ground_truth["objects"]:
        for f in obj["features"]:
            sim_of[f["id"]] = f["feature"]
    counts = {s: [0, 0, 0, 0] for s in types}  # TP, FP, TN, FN
    by_config: dict[str, list[str]] = {}
    for s, spec in types.items():
        by_config.setdefault(spec["type"], []).append(s)
    for frame in ground_truth.get("frames", []):
        sims = by_config.get(frame["feature_type"], [])
        if not sims:
            continue
        visible: dict[str, set[str]] = {s: set() for s in sims}
        for fid in frame["visible"]:
            visible[sim_of[fid]].add(fid)
        detected: dict[str, set[str]] = {s: set() for s in sims}
        false: dict[str, int] = dict.fromkeys(sims, 0)
        for label in frame["labels"]:
            if label["source"] == "object":
                detected[label["feature"]].add(label["id"])
            else:
                false[label["feature"]] += 1
        for s in sims:
            c = counts[s]
            c[0] += len(detected[s])
            c[1] += false[s]
            c[3] += len(visible[s] - detected[s])
            if not visible[s] and not false[s]:
                c[2] += 1
    rows = []
    for s, spec in types.items():
        tp, fp, tn, fn = counts[s]
        rows.append(
            {
                "feature": s,
                "label": spec.get("label") or s,
                "feature_type": spec["type"],
                **_rates_row(tp, fp, tn, fn),
            }
        )
    return rows


def _true_features(ground_truth: Mapping[str, Any]) -> list[dict[str, Any]]:
    out = []
    for obj in ground_truth["objects"]:
        for f in obj["features"]:
            out.append({**f, "object": obj["index"]})
    return out


def feature_noise(
    messages: Iterable[Mapping[str, Any]],
    ground_truth: Mapping[str, Any],
    outlier_distance: float = 0.3,
) -> list[dict[str, Any]]:
    """Table 6.2/6.6/6.11: sigma_X, sigma_Y, sigma_Z and sigma_radius per detector (feature type).

    Each feature of the stream is assigned to the nearest true feature of the
    same type (and text, for QR-like features) closer than
    ``outlier_distance``; the others are outliers (chapter 6). Per cluster
    the sample variance (ddof 1) is taken; the clusters are combined as the
    pooled variance sum((n_i - 1) var_i) / sum(n_i - 1).
    """
    truth = _true_features(ground_truth)
    by_type: dict[str, list[dict[str, Any]]] = {}
    for f in truth:
        by_type.setdefault(f["feature_type"], []).append(f)
    clusters: dict[str, list[list[float]]] = {}
    outliers: dict[str, int] = {}
    order: list[str] = []
    for spec in ground_truth["feature_types"].values():
        if spec["type"] not in order:
            order.append(spec["type"])
    for msg in messages:
        if "features" not in msg:
            continue
        ftype = msg["feature_type"]
        candidates = by_type.get(ftype, [])
        if ftype not in order:
            order.append(ftype)
        for feat in msg["features"]:
            pos = np.asarray(feat["position"], dtype=float)
            best, best_d = None, outlier_distance
            for t in candidates:
                if t["text"] is not None and feat.get("text") not in (None, t["text"]):
                    continue
                d = float(np.linalg.norm(pos - np.asarray(t["position"])))
                if d <= best_d:
                    best, best_d = t, d
            if best is None:
                outliers[ftype] = outliers.get(ftype, 0) + 1
                continue
            clusters.setdefault(best["id"], []).append([*pos.tolist(), float(feat["radius"])])
    type_of = {f["id"]: f["feature_type"] for f in truth}
    rows = []
    for ftype in order:
        sums = np.zeros(4)
        dof = 0
        n = 0
        for fid, values in clusters.items():
            if type_of[fid] != ftype:
                continue
            arr = np.asarray(values)
            n += len(arr)
            if len(arr) >= 2:
                sums += arr.var(axis=0, ddof=1) * (len(arr) - 1)
                dof += len(arr) - 1
        sigma = np.sqrt(sums / dof) if dof else np.full(4, np.nan)
        rows.append(
            {
                "feature_type": ftype,
                "label": type_label(ftype),
                "n": n,
                "outliers": outliers.get(ftype, 0),
                "sigma_x": _num(sigma[0]),
                "sigma_y": _num(sigma[1]),
                "sigma_z": _num(sigma[2]),
                "sigma_radius": _num(sigma[3]),
            }
        )
    return rows


def _num(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


def match_tracks(
    tracks: Sequence[Mapping[str, Any]],
    ground_truth: Mapping[str, Any],
    match_distance: float = 0.5,
) -> tuple[list[dict[str, Any]], list[dict[str, Any]]]:
    """Table 6.3/6.8/6.13: N_correct, N_false, N_missing per simulated feature type.

    Tracks of each config feature type are matched one-to-one to the true
    features of that type (QR-like tracks only to features with their text).
    A true feature without a track is missing (whatever its detection
    probability); a track without a true feature is false and counted in the
    row of the simulated type, among those of its config type, with the
    nearest true feature.

    Returns:
        (rows, pairs): the table rows and one entry per matched pair.
    """
    types: Mapping[str, Any] = ground_truth["feature_types"]
    truth = _true_features(ground_truth)
    rows = {
        s: {
            "feature": s,
            "label": spec.get("label") or s,
            "feature_type": spec["type"],
            "correct": 0,
            "false": 0,
            "missing": 0,
        }
        for s, spec in types.items()
    }
    pairs: list[dict[str, Any]] = []
    config_types = list(
        dict.fromkeys([s["type"] for s in types.values()] + [t["feature_type"] for t in tracks])
    )
    for ftype in config_types:
        mine = [t for t in tracks if t["feature_type"] == ftype]
        true = [f for f in truth if f["feature_type"] == ftype]
        allowed = np.array(
            [
                [
                    f["text"] is None or t.get("text") is None or t.get("text") == f["text"]
                    for f in true
                ]
                for t in mine
            ],
            dtype=bool,
        ).reshape(len(mine), len(true))
        matched = match(
            [t["position"] for t in mine], [f["position"] for f in true], match_distance, allowed
        )
        got_t = {i for i, _, _ in matched}
        got_f = {j for _, j, _ in matched}
        for i, j, d in matched:
            rows[true[j]["feature"]]["correct"] += 1
            pairs.append({"track": mine[i]["id"], "feature": true[j]["id"], "distance": d})
        for j, f in enumerate(true):
            if j not in got_f:
                rows[f["feature"]]["missing"] += 1
        sims = [s for s, spec in types.items() if spec["type"] == ftype]
        for i, t in enumerate(mine):
            if i in got_t:
                continue
            if true:
                d = [float(np.linalg.norm(np.subtract(t["position"], f["position"]))) for f in true]
                row = true[int(np.argmin(d))]["feature"]
            elif sims:
                row = sims[0]
            else:
                row = ftype
                rows.setdefault(
                    ftype,
                    {
                        "feature": ftype,
                        "label": type_label(ftype),
                        "feature_type": ftype,
                        "correct": 0,
                        "false": 0,
                        "missing": 0,
                    },
                )
            rows[row]["false"] += 1
    return list(rows.values()), pairs


def _object_rows(config: Config | None, present: Iterable[str]) -> list[str]:
    names: list[str] = []
    if config is not None:
        verification = {n for n, t in config.feature_types.items() if t.verification}
        for name, otype in config.object_types.items():
            positive = {f for f, w in otype.weights.items() if w > 0}
            if positive and positive <= verification:
                continue
            names.append(name)
    for name in present:
        if name not in names:
            names.append(name)
    return names


def match_objects(
    objects: Sequence[Mapping[str, Any]],
    ground_truth: Mapping[str, Any],
    config: Config | None = None,
    match_distance: float = 0.5,
) -> tuple[list[dict[str, Any]], list[dict[str, Any]]]:
    """Table 6.4/6.9/6.14 and Table 6.7/6.12.

    Detected objects are matched one-to-one to the ground-truth objects
    within ``match_distance`` whatever their type, as many as possible; among
    equally many matches, objects of the true type are preferred. A matched object of the
    right type is correct, of another type a wrong type (counted in the row
    of the true type); an unmatched detected object is false (row of its
    type), an unmatched true object missing.

    Returns:
        (rows, errors): the table rows, and per ground-truth object its
        matched object and position error (calculated - true; None if missing).
    """
    truth = ground_truth["objects"]
    present = [o["type"] for o in truth] + [o["type"] for o in objects]
    rows = {
        n: {
            "type": n,
            "label": type_label(n),
            "correct": 0,
            "false": 0,
            "missing": 0,
            "wrong_type": 0,
        }
        for n in _object_rows(config, present)
    }
    # Between two objects within reach, the one of the true type is preferred.
    other_type = np.array(
        [[float(o["type"] != t["type"]) for t in truth] for o in objects]
    ).reshape(len(objects), len(truth))
    matched = match(
        [o["position"] for o in objects],
        [t["position"] for t in truth],
        match_distance,
        penalty=match_distance * other_type,
    )
    by_truth = {j: (i, d) for i, j, d in matched}
    got = {i for i, _, _ in matched}
    errors = []
    for j, t in enumerate(truth):
        entry: dict[str, Any] = {
            "object": t["name"],
            "type": t["type"],
            "found": None,
            "found_type": None,
            "x": None,
            "y": None,
            "z": None,
            "distance": None,
        }
        if j in by_truth:
            i, d = by_truth[j]
            o = objects[i]
            err = np.subtract(o["position"], t["position"])
            entry.update(
                found=o["id"],
                found_type=o["type"],
                x=float(err[0]),
                y=float(err[1]),
                z=float(err[2]),
                distance=d,
            )
            rows[t["type"]]["correct" if o["type"] == t["type"] else "wrong_type"] += 1
        else:
            rows[t["type"]]["missing"] += 1
        errors.append(entry)
    for i, o in enumerate(objects):
        if i not in got:
            rows[o["type"]]["false"] += 1
    return list(rows.values()), errors


def evaluate_run(
    messages: Sequence[Mapping[str, Any]],
    ground_truth: Mapping[str, Any],
    tracks_document: Mapping[str, Any],
    objects_document: Mapping[str, Any],
    config: Config | None = None,
    match_distance: float = 0.5,
    outlier_distance: float = 0.3,
) -> dict[str, Any]:
    """The whole chapter-6 evaluation of one run (the ``evaluation.json`` document)."""
    tracks = list(tracks_document.get("tracks", []))
    objects = list(objects_document.get("objects", []))
    track_rows, track_pairs = match_tracks(tracks, ground_truth, match_distance)
    object_rows, errors = match_objects(objects, ground_truth, config, match_distance)
    min_detections = 3
    if config is not None and config.feature_types:
        min_detections = min(t.min_features for t in config.feature_types.values())
    victims = victim_counts(objects, ground_truth, errors, match_distance, min_detections)
    found = [e["distance"] for e in errors if e["distance"] is not None]
    return {
        "scenario": ground_truth.get("scenario"),
        "seed": ground_truth.get("seed"),
        "profile": None if config is None else config.profile,
        "victims": victims,
        "duration": ground_truth.get("duration"),
        "match_distance": match_distance,
        "outlier_distance": outlier_distance,
        "frames": _frame_counts(ground_truth),
        "detection_rates": detection_rates(ground_truth),
        "noise": feature_noise(messages, ground_truth, outlier_distance),
        "position_errors": errors,
        "mean_position_error": float(np.mean(found)) if found else None,
        "tracks": track_rows,
        "track_matches": track_pairs,
        "objects": object_rows,
        "totals": {
            "true_objects": len(ground_truth["objects"]),
            "detected_objects": len(objects),
            "true_features": sum(len(o["features"]) for o in ground_truth["objects"]),
            "tracks": len(tracks),
        },
    }


def _frame_counts(ground_truth: Mapping[str, Any]) -> dict[str, int]:
    """Cycles per sensor ("The Kinect runs for 228 cycles"), one detector's frames each."""
    seen: dict[str, set[float]] = {}
    for frame in ground_truth.get("frames", []):
        seen.setdefault(frame["sensor"], set()).add(frame["stamp"])
    return {s: len(v) for s, v in seen.items()}
