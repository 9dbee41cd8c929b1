"""What a rescue team counts: false, missed and duplicate victims, verdicts per object."""

from __future__ import annotations

from victimfusion.config import load_config
from victimfusion.evaluation import evaluate_run, match_objects, to_markdown
from victimfusion.evaluation.victims import victim_counts


def _truth(frames=None):
    def obj(i, name, type_, pos, features=()):
        return {
            "index": i,
            "name": name,
            "type": type_,
            "position": pos,
            "features": [
                {
                    "id": f"o{i}/f{k}",
                    "feature": f,
                    "feature_type": f,
                    "position": pos,
                    "radius": 0.1,
                    "text": None,
                }
                for k, f in enumerate(features)
            ],
        }

    return {
        "feature_types": {"face": {"type": "face"}, "hole": {"type": "hole"}},
        "objects": [
            obj(0, "Person 1", "victim", [0.0, 0.0, 0.3], ["face"]),
            obj(1, "Hole 1", "hole", [3.0, 0.0, 0.3], ["hole"]),
            obj(2, "Person 2", "victim", [6.0, 0.0, 0.3], ["face"]),
            obj(3, "Person 3", "victim", [9.0, 0.0, 0.3], ["face"]),
        ],
        "frames": frames or [],
    }


def _frames(detected: dict[str, int]):
    frames = []
    for fid, n in detected.items():
        for k in range(n):
            frames.append(
                {
                    "stamp": float(k),
                    "sensor": "kinect",
                    "feature_type": "face",
                    "visible": [fid],
                    "labels": [{"source": "object", "id": fid, "feature": "face"}],
                }
            )
    return frames


def _counts(objects, truth):
    _, errors = match_objects(objects, truth, None, 0.5)
    return victim_counts(objects, truth, errors, 0.5, 3)


def test_a_victim_that_matches_a_hole_as_wrong_type_is_a_false_victim():
    # The thesis' table books a false face fused with Hole 1 as "Hole 1, wrong type";
    # the rescue team counts it as a false victim.
    truth = _truth(_frames({"o0/f0": 5, "o2/f0": 1}))
    objects = [
        {"id": "object/1", "type": "victim", "position": [0.1, 0.0, 0.3]},
        {"id": "object/2", "type": "victim", "position": [3.0, 0.2, 0.3]},  # at Hole 1
        {"id": "object/3", "type": "victim", "position": [0.0, 0.15, 0.3]},  # Person 1 again
        {"id": "object/4", "type": "face", "position": [20.0, 0.0, 0.3]},
    ]
    rows, errors = match_objects(objects, truth, None, 0.5)
    assert {r["type"]: r["wrong_type"] for r in rows}["hole"] == 1
    assert {r["type"]: r["false"] for r in rows}["victim"] == 1  # the duplicate only
    v = victim_counts(objects, truth, errors, 0.5, 3)
    assert v["false_victims"] == 1 and v["false_victim_ids"] == ["object/2"]
    assert v["duplicate_victims"] == 1 and v["duplicate_victim_ids"] == ["object/3"]
    assert v["found_victims"] == 1 and v["true_victims"] == 3
    # Person 2 was detected once (not enough for a track), Person 3 never: both missed,
    # neither detectable with 3 detections needed.
    assert [m["name"] for m in v["missed"]] == ["Person 2", "Person 3"]
    assert v["missed_victims"] == 2 and v["missed_detectable_victims"] == 0
    verdicts = {o["id"]: o["verdict"] for o in v["per_object"]}
    assert verdicts == {
        "object/1": "correct",
        "object/2": "false_victim",
        "object/3": "duplicate_victim",
        "object/4": "false",
    }
    assert [m["name"] for m in v["missed_objects"]] == ["Person 2", "Person 3"]


def test_a_detected_victim_without_a_victim_object_is_a_missed_detectable_victim():
    truth = _truth(_frames({"o0/f0": 3}))
    objects = [{"id": "object/1", "type": "face", "position": [0.0, 0.0, 0.3]}]
    v = _counts(objects, truth)
    assert v["missed_detectable_victims"] == 1 and v["missed"][0]["name"] == "Person 1"
    assert v["false_victims"] == 0
    assert v["per_object"][0]["verdict"] == "wrong_type"


def test_a_verified_victim_is_never_false_and_finds_its_victim():
    truth = _truth()  # without frames every victim is detectable
    objects = [
        {"id": "object/1", "type": "verified_victim", "position": [0.0, 0.0, 0.3]},
        {"id": "object/2", "type": "verified_victim", "position": [3.0, 0.0, 0.3]},
    ]
    v = _counts(objects, truth)
    assert v["false_victims"] == 0 and v["found_victims"] == 1
    assert v["missed_detectable_victims"] == 2


def test_evaluation_md_and_summary_show_false_and_missed_victims_first():
    truth = _truth(_frames({"o0/f0": 4}))
    objects = {"objects": [{"id": "object/7", "type": "victim", "position": [3.0, 0.0, 0.3]}]}
    ev = evaluate_run([], truth, {"tracks": []}, objects, load_config(profile="thesis"))
    assert ev["victims"]["false_victims"] == 1 and ev["profile"] == "thesis"
    md = to_markdown(ev)
    first_table = md.index("## ")
    assert md.index("1 false victims, 1 missed detectable victims") < first_table
    assert md[first_table:].startswith("## Victims")
    assert "| 1 (object/7) |" in md


def test_the_report_marks_each_object_and_each_missed_object_with_its_id():
    import numpy as np

    from victimfusion.geometry.grid import OccupancyGrid
    from victimfusion.report import render_report

    truth = _truth(_frames({"o0/f0": 4}))
    objects = {
        "objects": [
            {
                "id": "object/1",
                "type": "victim",
                "position": [0.0, 0.1, 0.3],
                "radius": 0.1,
                "probability": 0.9,
                "tracks": ["face/1"],
            },
            {
                "id": "object/7",
                "type": "victim",
                "position": [3.0, 0.0, 0.3],
                "radius": 0.1,
                "probability": 0.9,
                "tracks": ["face/2"],
            },
        ]
    }
    config = load_config(profile="thesis")
    ev = evaluate_run([], truth, {"tracks": []}, objects, config)
    grid = OccupancyGrid(np.zeros((40, 240), np.int8), 0.05, origin=(-1.0, -1.0, 0.0))
    page = render_report(grid, truth, {"tracks": []}, objects, ev, config)
    assert page.index("false victims") < page.index("objects found correctly")
    assert ">1 correct<" in page and ">7 FALSE VICTIM<" in page
    # Person 2 and Person 3 are missed; Hole 1 is matched (by the false victim, as wrong type)
    assert ">missed Person 2<" in page and ">missed Person 3<" in page
    assert ">missed Hole 1<" not in page


def test_a_possible_victims_co2_area_around_a_found_victim_is_an_area_report():
    truth = _truth()
    found = {"id": "object/1", "type": "victim", "position": [0.05, 0.0, 0.3], "radius": 0.1}
    area = {"id": "object/2", "type": "possible_victim", "position": [1.5, 0.0, 0.4],
            "radius": 2.5}  # a CO2 sensor's sphere 1.5 m from Person 1
    far = {"id": "object/3", "type": "possible_victim", "position": [1.5, 5.0, 0.4],
           "radius": 2.5}  # nobody within its 2.5 m
    big_victim = {"id": "object/4", "type": "victim", "position": [1.5, 0.0, 0.4],
                  "radius": 2.5}  # only possible victims are areas: this one is false
    v = _counts([found, area, far, big_victim], truth)
    verdicts = {o["id"]: o["verdict"] for o in v["per_object"]}
    assert verdicts == {"object/1": "correct", "object/2": "area_report",
                        "object/3": "false_victim", "object/4": "false_victim"}
    assert v["false_victims"] == 2 and v["duplicate_victims"] == 0
