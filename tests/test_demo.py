"""A newcomer's first steps after ``pip install``: --version, ``demo``, ``replay --example``."""

from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

import pytest

from victimfusion import __version__

EXE = Path(sys.executable).with_name("victimfusion")
CMD = [str(EXE)] if EXE.exists() else [sys.executable, "-m", "victimfusion"]

pytest.importorskip("rosbags")
pytest.importorskip("skimage")
pytest.importorskip("segno")


def run(*args, cwd=None):
    return subprocess.run([*CMD, *map(str, args)], capture_output=True, text=True, cwd=cwd,
                          timeout=300)


def test_version():
    res = run("--version")
    assert res.returncode == 0, res.stderr
    assert res.stdout.strip() == f"victimfusion {__version__}"


def test_demo_writes_the_recordings_it_names(tmp_path):
    res = run("demo", tmp_path / "demo", "--format", "ros1", "--format", "sqlite3")
    assert res.returncode == 0, res.stderr
    assert (tmp_path / "demo" / "robot.bag").is_file()
    assert (tmp_path / "demo" / "robot_sqlite3" / "metadata.yaml").is_file()
    assert not (tmp_path / "demo" / "robot_mcap").exists()
    assert f"victimfusion replay {tmp_path / 'demo' / 'robot.bag'}" in res.stdout
    listed = run("replay", "--list", tmp_path / "demo" / "robot.bag")
    assert listed.returncode == 0, listed.stderr
    assert "camera rgbd: color /camera/rgb/image_color" in listed.stdout


def test_demo_names_a_wrong_format(tmp_path):
    res = run("demo", tmp_path / "demo", "--format", "rosbag")
    assert res.returncode == 2
    assert "--format 'rosbag': accepted: mcap, sqlite3, ros1" in res.stderr


def test_replay_example_finds_the_victim_and_the_qr_text_and_writes_a_report(tmp_path):
    # as after `pip install 'victimfusion[demo]'`: nothing but the package, in an empty folder
    res = run("replay", "--example", "--out", tmp_path / "run", "--no-mcap", cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    assert (tmp_path / "runs" / "demo-recording" / "robot_mcap" / "metadata.yaml").is_file()
    assert "1 victims, 0 possible victims, 1 QR codes" in res.stdout
    assert re.search(r"victim object/\d+ \(victim\) at \(0\.0\d, 1\.50, 0\.9\d\)", res.stdout)
    assert "QR 'ROOM-7 VICTIM' at (-0.05, 1.50, 0.45)" in res.stdout
    page = (tmp_path / "run" / "report.html").read_text()
    objects = json.loads((tmp_path / "run" / "objects.json").read_text())["objects"]
    for o in objects:
        assert f"<td>{o['id']}</td>" in page
    assert "<h2>Found</h2>" in page and "QR &#x27;ROOM-7 VICTIM&#x27;" in page
    assert page.count('src="data:image/jpeg;base64,') == len(objects)  # the evidence strips
    assert "robot path" in page and "ground truth object" not in page
    # export works on any run folder (here: no journal, the objects.json of the replay)
    exported = run("export", tmp_path / "run")
    assert exported.returncode == 0, exported.stderr
    rows = (tmp_path / "run" / "export" / "victims.csv").read_text().splitlines()
    assert len(rows) == 2 and ",victim," in rows[1]
    assert (tmp_path / "run" / "export" / "victims.png").stat().st_size > 0
    # evaluate says what an evaluation needs, and what a replay has instead
    evaluated = run("evaluate", "--run", tmp_path / "run")
    assert evaluated.returncode == 2
    assert "A replay of a robot's recording has no ground truth" in evaluated.stderr
    # a RECORDING beside --example is a contradiction, said as such
    both = run("replay", tmp_path / "x.bag", "--example", cwd=tmp_path)
    assert both.returncode == 2 and "give no RECORDING with it" in both.stderr


# ------------------------------------------------------------- no silent dead ends


def _photo(tmp_path):
    import cv2
    import numpy as np
    import skimage.data

    photo = tmp_path / "photo.png"  # a real face, about 100 px high
    cv2.imwrite(str(photo), cv2.resize(cv2.cvtColor(skimage.data.astronaut(), cv2.COLOR_RGB2BGR),
                                       (640, 480)))
    far = tmp_path / "far.png"  # a constant depth: the whole image 5 m away
    cv2.imwrite(str(far), np.full((480, 640), 5000, np.uint16))
    return photo, far


def test_detect_says_what_did_not_run_and_why_a_face_was_rejected(tmp_path):
    photo, far = _photo(tmp_path)
    res = run("detect", "--color", photo)
    assert res.returncode == 0, res.stderr
    assert ("note: kinect_face_person needs color and depth (give --color and --depth); not run"
            in res.stderr)
    assert "note: thermal_heat needs thermal (give --thermal); not run" in res.stderr
    res = run("detect", "--color", photo, "--depth", far)
    assert res.returncode == 0, res.stderr
    batches = [json.loads(line) for line in res.stdout.splitlines()]
    faces = [b for b in batches if b["feature_type"] == "face"]
    assert faces and not any(b["features"] for b in faces)
    assert re.search(r"note: kinect_face_person: 1 face\(s\) in the image, none 0\.\d+-0\.\d+ m "
                     r"high .*: 1\.\d\d m; is the depth image", res.stderr), res.stderr


def test_a_one_frame_track_says_its_tracks_are_tentative(tmp_path):
    segno = pytest.importorskip("segno")
    import cv2
    import numpy as np

    code = tmp_path / "code.png"
    segno.make_qr("VICTIM-42").save(str(code), scale=8, border=4)
    image = np.full((480, 640, 3), 255, np.uint8)
    qr = cv2.imread(str(code))
    image[100:100 + qr.shape[0], 200:200 + qr.shape[1]] = qr
    cv2.imwrite(str(code), image)
    depth = tmp_path / "depth.png"
    cv2.imwrite(str(depth), np.full((480, 640), 1500, np.uint16))
    detected = run("detect", "--color", code, "--depth", depth, "--detector", "kinect_qr")
    assert detected.returncode == 0, detected.stderr
    res = subprocess.run([*CMD, "track", "-", "--out", str(tmp_path / "t")], input=detected.stdout,
                         capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr
    assert "0 tracks, 0 objects" in res.stdout
    assert "note: 1 tentative track(s) not shown (1 qr: 3 features needed)" in res.stderr
