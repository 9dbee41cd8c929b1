"""The evaluation of chapter 6 on hand-made examples (eq. 6.1-6.4, sigma, matching)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from victimfusion.config import load_config
from victimfusion.evaluation import (
    detection_rates,
    feature_noise,
    match,
    match_objects,
    match_tracks,
    p_tn,
    p_tp,
    to_markdown,
)
from victimfusion.evaluation.tables import fmt_rate


def test_eq_6_1_to_6_4_on_the_numbers_of_table_6_1_and_6_10():
    assert p_tp(140, 88) == pytest.approx(0.614, abs=5e-4)  # Table 6.1, QR Code (big)
    assert p_tp(180, 112) == pytest.approx(0.6164, abs=5e-5)  # Table 6.10, Face
    assert p_tn(182, 59) == pytest.approx(0.755, abs=5e-4)  # Table 6.10, Face
    assert p_tn(6, 47) == pytest.approx(0.113, abs=5e-4)  # Table 6.10, Hole
    assert p_tn(0, 0) is None and fmt_rate(p_tn(0, 0)) == "*"  # N = 0 -> "*"
    assert fmt_rate(1.0) == "1" and fmt_rate(0.61403) == "0.614"


def _ground_truth():
    """Two frames of one face detector, two of one QR detector (big + small codes)."""
    objects = [
        {
            "index": 0,
            "name": "Person 1",
            "type": "victim",
            "position": [1.0, 0.0, 0.3],
            "features": [
                {
                    "id": "o0/f0",
                    "feature": "face",
                    "feature_type": "face",
                    "position": [1.0, 0.0, 0.3],
                    "radius": 0.07,
                    "text": None,
                }
            ],
        },
        {
            "index": 1,
            "name": "QR Code Sheet 1",
            "type": "qr_code",
            "position": [1.0, 1.0, 0.4],
            "features": [
                {
                    "id": "o1/f0",
                    "feature": "qr_big",
                    "feature_type": "qr",
                    "position": [1.0, 1.07, 0.4],
                    "radius": 0.06,
                    "text": "A",
                },
                {
                    "id": "o1/f1",
                    "feature": "qr_small",
                    "feature_type": "qr",
                    "position": [1.0, 0.93, 0.4],
                    "radius": 0.03,
                    "text": "B",
                },
            ],
        },
    ]
    frames = [
        # face seen and detected, plus one false face
        {
            "sensor": "kinect",
            "stamp": 0.0,
            "feature_type": "face",
            "visible": ["o0/f0"],
            "labels": [
                {"source": "object", "id": "o0/f0", "feature": "face"},
                {"source": "clutter", "id": "clutter/0", "feature": "face"},
            ],
        },
        # face seen, missed
        {
            "sensor": "kinect",
            "stamp": 1.0,
            "feature_type": "face",
            "visible": ["o0/f0"],
            "labels": [],
        },
        # face out of view: one true negative, then one false positive
        {"sensor": "kinect", "stamp": 2.0, "feature_type": "face", "visible": [], "labels": []},
        {
            "sensor": "kinect",
            "stamp": 3.0,
            "feature_type": "face",
            "visible": [],
            "labels": [{"source": "persistent", "id": "false/0", "feature": "face"}],
        },
        # both codes visible, only the small one detected
        {
            "sensor": "kinect",
            "stamp": 0.0,
            "feature_type": "qr",
            "visible": ["o1/f0", "o1/f1"],
            "labels": [{"source": "object", "id": "o1/f1", "feature": "qr_small"}],
        },
    ]
    return {
        "scenario": "hand",
        "seed": 0,
        "duration": 4.0,
        "feature_types": {
            "face": {"type": "face", "label": "Face"},
            "qr_big": {"type": "qr", "label": "QR Code (big)"},
            "qr_small": {"type": "qr", "label": "QR Code (small)"},
        },
        "objects": objects,
        "false_features": [],
        "robots": [],
        "frames": frames,
    }


def test_detection_rates_count_tp_fp_tn_fn_per_frame():
    rows = {r["feature"]: r for r in detection_rates(_ground_truth())}
    face = rows["face"]
    assert (face["TP"], face["FP"], face["TN"], face["FN"]) == (1, 2, 1, 1)
    assert (face["P"], face["N"]) == (2, 3)
    assert face["P_TP"] == pytest.approx(0.5) and face["P_TN"] == pytest.approx(1 / 3)
    assert face["P_FN"] == pytest.approx(0.5) and face["P_FP"] == pytest.approx(2 / 3)
    big, small = rows["qr_big"], rows["qr_small"]
    assert (big["TP"], big["FN"], big["N"], big["P_TN"]) == (0, 1, 0, None)
    assert (small["TP"], small["FN"], small["P_TP"]) == (1, 0, 1.0)


def test_sigma_is_pooled_over_clusters_and_outliers_are_excluded():
    gt = _ground_truth()
    gt["objects"].append(
        {
            "index": 2,
            "name": "Face 1",
            "type": "face",
            "position": [3.0, 0.0, 0.3],
            "features": [
                {
                    "id": "o2/f0",
                    "feature": "face",
                    "feature_type": "face",
                    "position": [3.0, 0.0, 0.3],
                    "radius": 0.07,
                    "text": None,
                }
            ],
        }
    )
    a = [[1.00, 0.0, 0.3], [1.02, 0.0, 0.3], [1.04, 0.0, 0.3]]  # var_x 0.0004 (ddof 1)
    b = [[3.0, 0.0, 0.3], [3.1, 0.0, 0.3]]  # var_x 0.005
    outlier = [[2.0, 0.0, 0.3]]  # 1 m from both faces
    feats = [{"position": p, "radius": 0.07, "text": None} for p in a + b + outlier]
    messages = [{"feature_type": "face", "features": feats}]
    row = next(r for r in feature_noise(messages, gt, 0.3) if r["feature_type"] == "face")
    pooled = math.sqrt((2 * 0.0004 + 1 * 0.005) / 3)
    assert row["sigma_x"] == pytest.approx(pooled)
    assert row["sigma_y"] == pytest.approx(0.0) and row["sigma_radius"] == pytest.approx(0.0)
    assert (row["n"], row["outliers"]) == (5, 1)


def test_matching_is_one_to_one_and_within_the_distance():
    # Greedy would pair a0-b0 (0.1) and leave a1 without a partner; the assignment
    # pairs a0-b1 and a1-b0 for a smaller total.
    a = [[0.0, 0.0], [0.3, 0.0]]
    b = [[0.1, 0.0], [-0.3, 0.0]]
    pairs = {(i, j) for i, j, _ in match(a, b, 0.35)}
    assert pairs == {(0, 1), (1, 0)}
    assert match(a, [[5.0, 0.0]], 0.5) == []
    allowed = np.array([[False], [True]])
    assert [(i, j) for i, j, _ in match(a, [[0.1, 0.0]], 0.5, allowed)] == [(1, 0)]


def test_tracks_correct_false_missing_and_qr_texts():
    gt = _ground_truth()
    tracks = [
        {"id": "face/1", "feature_type": "face", "position": [1.05, 0.0, 0.3], "text": None},
        {"id": "face/2", "feature_type": "face", "position": [0.0, 3.0, 0.3], "text": None},
        # at the big code's place, but with the small code's text
        {"id": "qr/1", "feature_type": "qr", "position": [1.0, 1.07, 0.4], "text": "B"},
    ]
    rows, pairs = match_tracks(tracks, gt, 0.5)
    got = {r["feature"]: (r["correct"], r["false"], r["missing"]) for r in rows}
    assert got["face"] == (1, 1, 0)
    assert got["qr_big"] == (0, 0, 1)
    assert got["qr_small"] == (1, 0, 0)
    assert {p["track"]: p["feature"] for p in pairs} == {"face/1": "o0/f0", "qr/1": "o1/f1"}


def test_objects_correct_wrong_type_false_missing_and_position_error():
    gt = _ground_truth()
    gt["objects"].append(
        {"index": 2, "name": "Hole 1", "type": "hole", "position": [4.0, 0.0, 0.3], "features": []}
    )
    objects = [
        {"id": "object/1", "type": "victim", "position": [1.1, -0.05, 0.3]},
        {"id": "object/2", "type": "hole", "position": [1.0, 1.0, 0.45]},  # the QR sheet
        {"id": "object/3", "type": "face", "position": [9.0, 9.0, 0.3]},
    ]
    rows, errors = match_objects(objects, gt, load_config(), 0.5)
    got = {r["type"]: (r["correct"], r["false"], r["missing"], r["wrong_type"]) for r in rows}
    assert got["victim"] == (1, 0, 0, 0)
    assert got["qr_code"] == (0, 0, 0, 1)
    assert got["face"] == (0, 1, 0, 0)
    assert got["hole"] == (0, 0, 1, 0)
    assert "verified_victim" not in got  # operator types are not rows of Table 6.4
    e = errors[0]
    assert (e["x"], e["y"], e["z"]) == pytest.approx((0.1, -0.05, 0.0))
    assert e["distance"] == pytest.approx(math.hypot(0.1, 0.05))
    assert errors[2]["found"] is None


def test_markdown_has_the_tables_of_chapter_6():
    from victimfusion.evaluation import evaluate_run

    gt = _ground_truth()
    ev = evaluate_run([], gt, {"tracks": []}, {"objects": []}, load_config())
    md = to_markdown(ev)
    for title in (
        "Detection Rates",
        "Standard Deviation of Position and Radius",
        "Position Error",
        "Feature Tracks",
        "Objects",
    ):
        assert f"## {title}" in md
    assert "| QR Code (big) | 1 | 0 | 0 | 0 | 0 | 1 | 0 | * |" in md
    assert "| Person 1 | - | - | - | - | missing |" in md


def test_the_report_map_keeps_thin_walls_of_a_large_grid():
    import numpy as np

    from victimfusion.geometry.grid import OccupancyGrid
    from victimfusion.report import MAP_IMAGE_PX, _map_image

    data = np.zeros((4000, 4000), np.int8)  # 200 m x 200 m at 0.05 m
    data[:, 2000] = 100  # one cell thin wall
    data[:100, :100] = -1
    img, extent = _map_image(OccupancyGrid(data, 0.05))
    assert max(img.shape) <= MAP_IMAGE_PX
    assert (img < 0.3).any(axis=0).sum() == 1  # the wall is one dark column
    assert img[0, 0] == 0.8  # an unexplored corner stays unexplored
    block = 0.05 * 4000 / img.shape[1]  # the last block is padded with unknown cells
    assert extent[0] == 0.0 and 200.0 <= extent[1] < 200.0 + block


def test_the_report_map_is_turned_by_its_yaw():
    # REP-105: a map's origin may be turned; the report draws the map where the map frame
    # has it, so a wall along the map image's x axis of a map turned 90 degrees runs along y
    import math

    import numpy as np

    from victimfusion import load_config
    from victimfusion.geometry.grid import OccupancyGrid
    from victimfusion.report import _turned_extent, render_map_svg

    data = np.zeros((20, 40), np.int8)  # 2 m x 1 m at 0.05 m
    straight = OccupancyGrid(data, 0.05, (1.0, 2.0, 0.0))
    turned = OccupancyGrid(data, 0.05, (1.0, 2.0, math.pi / 2))
    assert _turned_extent(straight) == (1.0, 3.0, 2.0, 3.0)
    x0, x1, y0, y1 = _turned_extent(turned)
    assert (x0, x1, y0, y1) == pytest.approx((0.0, 1.0, 2.0, 4.0))
    cfg = load_config()
    svg_straight = render_map_svg(straight, {}, [], [], cfg)
    svg_turned = render_map_svg(turned, {}, [], [], cfg)
    assert svg_straight != svg_turned


def test_report_labels_of_near_objects_do_not_overlap_and_stay_inside():
    # four objects 3 cm apart and a ground-truth name at the same place, one at the edge
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    from victimfusion.report import _place_labels

    fig, ax = plt.subplots(figsize=(6, 6))
    ax.set_xlim(0, 2)
    ax.set_ylim(0, 2)
    labels = [(ax, "Person 1", (1.0, 1.0), (4, 4), "#222222", "normal")]
    labels += [(ax, f"{i} FALSE VICTIM", (1.0 + 0.03 * i, 1.0), (4, -9), "#d00000", "bold")
               for i in range(4)]
    labels.append((ax, "7 correct", (1.99, 1.99), (4, 4), "#006400", "bold"))
    _place_labels(fig, labels)
    renderer = fig.canvas.get_renderer()
    boxes = [t.get_window_extent(renderer) for t in ax.texts]
    assert len(boxes) == 6
    for i, a in enumerate(boxes):
        assert not any(a.overlaps(b) for b in boxes[i + 1:])
    inside = ax.get_window_extent(renderer)
    assert boxes[-1].x1 <= inside.x1 and boxes[-1].y1 <= inside.y1  # turned to stay inside
    plt.close(fig)


def test_matching_finds_the_most_matches_on_a_long_chain():
    # Review regression: places 0.5 m apart along a snake; a_i sits at place i and b_i at
    # place i + 1, so a perfect one-to-one matching within 0.5 m exists. The cheapest
    # assignment with a small "no match" cost used to give up one pair for it.
    import numpy as np

    from victimfusion.evaluation.metrics import match

    sites = []
    for r in range(3):
        xs = [i * 0.5 for i in range(7)]
        xs = xs[::-1] if r % 2 else xs
        sites += [(x, r * 0.75) for x in xs]
        if r < 2:
            sites.append((xs[-1] + (0.3 if r % 2 == 0 else -0.3), r * 0.75 + 0.375))
    n = len(sites) - 1
    a = [(*sites[i], 0.0) for i in range(n)]
    b = [(*sites[i + 1], 0.0) for i in range(n)]
    assert np.allclose(
        [np.hypot(p[0] - q[0], p[1] - q[1]) for p, q in zip(a, b, strict=True)], 0.5, atol=0.1
    )
    assert len(match(a, b, 0.5)) == n


def test_matching_prefers_an_object_of_the_true_type():
    # A victim at 0; a heat source found 0.1 m away and a victim 0.3 m away: the victim
    # is the correct match, the heat source a false object (not a "wrong type").
    from victimfusion.evaluation.metrics import match_objects

    objects = [
        {"id": "object/1", "type": "heat_source", "position": [0.1, 0, 0]},
        {"id": "object/2", "type": "victim", "position": [0.3, 0, 0]},
    ]
    truth = {
        "objects": [
            {
                "index": 0,
                "name": "Person 1",
                "type": "victim",
                "position": [0, 0, 0],
                "features": [],
            }
        ]
    }
    rows, errors = match_objects(objects, truth, None, 0.5)
    by_type = {r["type"]: r for r in rows}
    assert by_type["victim"]["correct"] == 1 and by_type["victim"]["wrong_type"] == 0
    assert by_type["heat_source"]["false"] == 1
    assert errors[0]["found"] == "object/2"
