"""End-to-end: the ``victimfusion`` command as a user runs it."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from tests.helpers import batch

# The console script of the Python that runs the tests (not another install on PATH).
EXE = Path(sys.executable).with_name("victimfusion")
CMD = [str(EXE)] if EXE.exists() else [sys.executable, "-m", "victimfusion"]


def run(*args, input=None, cwd=None):
    return subprocess.run(
        [*CMD, *args], input=input, capture_output=True, text=True, cwd=cwd, timeout=120
    )


def test_track_on_the_built_in_example(tmp_path):
    res = run("track", "--out", str(tmp_path / "out"))
    assert res.returncode == 0, res.stderr
    objects = json.loads((tmp_path / "out" / "objects.json").read_text())
    tracks = json.loads((tmp_path / "out" / "tracks.json").read_text())
    types = sorted(o["type"] for o in objects["objects"])
    # the example's victim was verified by the operator at the end
    assert types == ["face", "heated_hole", "hole", "qr_code", "verified_victim"]
    assert objects["stamp"] == tracks["stamp"] == 15.0
    for t in tracks["tracks"]:
        assert set(t) == {
            "id",
            "feature_type",
            "position",
            "radius",
            "probability",
            "n_features",
            "n_visible",
            "text",
        }
    assert "verified_victim" in res.stdout and "objects" in res.stdout


def test_track_default_output_folder_is_under_runs(tmp_path):
    res = run("track", cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    (folder,) = (tmp_path / "runs").iterdir()
    assert folder.name.startswith("track-") and (folder / "objects.json").exists()


def test_bad_lines_are_reported_with_line_numbers_and_skipped(tmp_path):
    good = [json.dumps(batch(0.1 * i, "face", [((2.0, 0.0, 0.3), 0.1)])) for i in range(5)]
    lines = [
        good[0],
        "{broken json",
        good[1],
        json.dumps(batch(0.3, "smoke", [])),
        "",
        good[2],
        json.dumps(batch(0.4, "face", [((2.0, 0.0, 0.3), -0.1)])),
        good[3],
        good[4],
    ]
    stream = tmp_path / "stream.jsonl"
    stream.write_text("\n".join(lines) + "\n")
    res = run("track", str(stream), "--out", str(tmp_path / "out"))
    assert res.returncode == 0
    assert f"{stream}:2: skipped: invalid JSON" in res.stderr
    assert f"{stream}:4: skipped: feature_type = 'smoke': unknown feature type" in res.stderr
    assert f"{stream}:7: skipped: invalid FeatureBatch: features.0.radius = -0.1" in res.stderr
    (track,) = json.loads((tmp_path / "out" / "tracks.json").read_text())["tracks"]
    assert track["n_features"] == 5
    assert "8 messages, 3 skipped" in res.stdout.replace("\n", " ")


def test_track_reads_stdin(tmp_path):
    text = "".join(
        json.dumps(batch(0.1 * i, "hole", [((1.0, 0.5, 0.2), 0.1)])) + "\n" for i in range(4)
    )
    res = run("track", "-", "--out", str(tmp_path), input=text)
    assert res.returncode == 0, res.stderr
    (obj,) = json.loads((tmp_path / "objects.json").read_text())["objects"]
    assert obj["type"] == "hole" and obj["tracks"] == ["hole/1"]


def test_unreadable_input_exits_non_zero(tmp_path):
    res = run("track", str(tmp_path / "missing.jsonl"), "--out", str(tmp_path))
    assert res.returncode == 2 and "missing.jsonl: no such input file" in res.stderr
    res = run("track", str(tmp_path), "--out", str(tmp_path / "o"))
    assert res.returncode == 2 and "is a directory" in res.stderr


def test_track_with_a_bad_config_exits_non_zero(tmp_path):
    cfg = tmp_path / "bad.yaml"
    cfg.write_text("fusion:\n  penalty_no_feature: -3\n")
    res = run("track", "--config", str(cfg), "--out", str(tmp_path))
    assert res.returncode == 2
    assert "bad.yaml: fusion.penalty_no_feature = -3" in res.stderr


def test_config_show_and_check(tmp_path):
    res = run("config", "show")
    assert res.returncode == 0 and "new_track_score: 1.5" in res.stdout
    good = tmp_path / "good.yaml"
    good.write_text("feature_types:\n  face:\n    assignment: global\n")
    res = run("config", "check", str(good))
    assert res.returncode == 0 and "ok" in res.stdout
    assert "assignment: {method: global}" in run("config", "show", "--config", str(good)).stdout
    bad = tmp_path / "bad.yaml"
    bad.write_text("feature_types:\n  face:\n    assignment: hungarian\n")
    res = run("config", "check", str(bad))
    assert res.returncode == 2
    assert 'bad.yaml: feature_types.face: assignment = "hungarian"' in res.stderr


def test_detect_finds_qr_codes_in_an_image(tmp_path):
    segno = pytest.importorskip("segno")
    import cv2
    import numpy as np

    png = tmp_path / "code.png"
    segno.make_qr("VICTIM-42").save(str(png), scale=8, border=4)
    code = cv2.imread(str(png))
    image = np.full((480, 640, 3), 255, np.uint8)
    image[100 : 100 + code.shape[0], 200 : 200 + code.shape[1]] = code
    cv2.imwrite(str(png), image)
    depth = np.full((480, 640), 1500, np.uint16)  # a wall 1.5 m in front of the camera
    depth_png = tmp_path / "depth.png"
    cv2.imwrite(str(depth_png), depth)
    res = run(
        "detect",
        "--color",
        str(png),
        "--depth",
        str(depth_png),
        "--detector",
        "kinect_qr",
        "--annotate",
        str(tmp_path / "annotated.png"),
    )
    assert res.returncode == 0, res.stderr
    (line,) = res.stdout.splitlines()
    fb = json.loads(line)
    assert fb["feature_type"] == "qr" and fb["detector"] == "kinect_qr"
    (feature,) = fb["features"]
    assert feature["text"] == "VICTIM-42"
    assert feature["position"][0] == pytest.approx(1.5, abs=0.05)  # x forward (REP-103)
    assert Path(tmp_path / "annotated.png").stat().st_size > 0
    # ... and the batch replays through the world model
    stream = tmp_path / "qr.jsonl"
    stream.write_text(line + "\n")
    assert run("track", str(stream), "--out", str(tmp_path / "t")).returncode == 0


def test_detect_errors(tmp_path):
    res = run("detect", "--color", str(tmp_path / "none.png"))
    assert res.returncode == 2 and "none.png" in res.stderr
    res = run("detect", "--detector", "kinect_smell", "--color", str(tmp_path / "none.png"))
    assert res.returncode == 2


def test_detect_heat_through_a_map(tmp_path):
    import cv2
    import numpy as np

    from victimfusion.geometry import OccupancyGrid

    data = np.zeros((80, 120), dtype=np.int8)  # 6 m x 4 m, 0.05 m cells, origin (-1, -2)
    data[:, 80:82] = 100  # a wall at x = 3.0 m
    OccupancyGrid(data, 0.05, origin=(-1.0, -2.0, 0.0)).save(tmp_path / "arena.yaml")
    thermal = np.full((120, 160), 20 * 10 + 1000, np.uint16)  # 20 degrees C (eq. 4.4)
    thermal[55:65, 75:85] = 35 * 10 + 1000  # a 35 degree blob in the middle
    # 80 degrees: outside the thesis' 25-50; the default profile's warm segmentation
    # reports it at its true temperature and the classifier's person band rejects it
    thermal[10:20, 10:20] = 80 * 10 + 1000
    png = tmp_path / "thermal.png"
    cv2.imwrite(str(png), thermal)
    res = run(
        "detect",
        "--thermal",
        str(png),
        "--map",
        str(tmp_path / "arena.yaml"),
        "--pose",
        "0,0,1.0,0,0,0,1",
        "--detector",
        "thermal_heat",
    )
    assert res.returncode == 0, res.stderr
    (fb,) = [json.loads(line) for line in res.stdout.splitlines()]
    hot, feature = sorted(fb["features"], key=lambda f: -f["temperature_c"])
    assert hot["temperature_max_c"] == pytest.approx(80.0, abs=0.5)
    assert feature["temperature_c"] == pytest.approx(35.0, abs=0.5)
    x, y, z = feature["position"]
    assert x == pytest.approx(3.0, abs=0.06) and abs(y) < 0.05 and z == pytest.approx(1.0, abs=0.05)
    # the config's map is used when --map is not given
    cfg = tmp_path / "robot.yaml"
    cfg.write_text("map:\n  file: arena.yaml\n")
    res = run("detect", "--thermal", str(png), "--config", str(cfg), "--pose", "0,0,1.0,0,0,0,1")
    (fb,) = [json.loads(line) for line in res.stdout.splitlines()]
    body = min(fb["features"], key=lambda f: f["temperature_c"])
    assert body["position"][0] == pytest.approx(3.0, abs=0.06)
    # without a map: the default distance along the ray (2 m)
    res = run("detect", "--thermal", str(png), "--pose", "0,0,1.0,0,0,0,1")
    (fb,) = [json.loads(line) for line in res.stdout.splitlines()]
    body = min(fb["features"], key=lambda f: f["temperature_c"])
    assert body["position"][0] == pytest.approx(2.0, abs=0.05)


def test_a_line_that_is_not_utf8_is_skipped_not_the_replay(tmp_path):
    good = [json.dumps(batch(t, "hole", [((1.0, 0.5, 0.2), 0.1)])).encode() for t in (0, 1, 2)]
    stream = tmp_path / "mixed.jsonl"
    bad = b'{"stamp": 1, "detector": "\xff"}'
    stream.write_bytes(b"\n".join([good[0], bad, good[1], good[2]]) + b"\n")
    res = run("track", str(stream), "--out", str(tmp_path / "out"))
    assert res.returncode == 0
    assert f"{stream}:2: skipped: not UTF-8 text" in res.stderr
    (track,) = json.loads((tmp_path / "out" / "tracks.json").read_text())["tracks"]
    assert track["n_features"] == 3


def test_track_says_a_recording_is_for_replay(tmp_path):
    bag = tmp_path / "run.mcap"
    bag.write_bytes(b"\x89MCAP0\r\n" + b"\x00" * 100)
    res = run("track", str(bag), "--out", str(tmp_path / "out"))
    assert res.returncode == 2
    assert "this is an MCAP file" in res.stderr and "victimfusion replay" in res.stderr
    assert not (tmp_path / "out" / "objects.json").exists()


def test_track_on_a_file_without_a_single_message_fails(tmp_path):
    stream = tmp_path / "notes.jsonl"
    stream.write_text('{"hello": 1}\n[1, 2]\nnot json\n')
    res = run("track", str(stream), "--out", str(tmp_path / "out"))
    assert res.returncode == 2
    assert "0 of 3 lines were messages" in res.stderr


def test_user_text_is_never_read_as_markup(tmp_path):
    stream = tmp_path / "[bold]odd[red] :100:.jsonl"
    good = json.dumps(batch(0.0, "face", [((2.0, 0.0, 0.3), 0.1)]))
    stream.write_text("not json\n" + good + "\n")
    res = run("track", str(stream), "--out", str(tmp_path / "out"))
    assert res.returncode == 0, res.stderr
    assert f"{stream}:1: skipped" in res.stderr  # printed as it is: no markup, no emoji
