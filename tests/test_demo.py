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
    # a RECORDING beside --example is a contradiction, said as such
    both = run("replay", tmp_path / "x.bag", "--example", cwd=tmp_path)
    assert both.returncode == 2 and "give no RECORDING with it" in both.stderr
