"""One pipeline behind every door: a rendered scenario gives byte-identical objects.json
from ``run --sensor-level``, a ``replay`` of the bag it wrote, ``live`` on that bag and
the three-process node graph (sensors, detectors, world on Zenoh).

The doors share the detector stage (the same detectors, selected by name, on the same
frames), the map's ray caster and the world model; the bag carries what the renderer
made (colour as bgr8, depth as 16UC1 millimetres, thermal as mono16, eq. 4.1 and 4.4),
so the detectors see the same pixels. The bus doors are given queues and time-outs
large enough that no frame is dropped on a loaded machine (a dropped frame is the one
thing that may make a bus run differ from a replay, by design: detectors keep the newest
frames when they fall behind).
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

pytest.importorskip("rosbags")

SRC = Path(__file__).resolve().parents[1] / "src"
ENV = {**os.environ, "PYTHONPATH": str(SRC)}
MINI = Path(__file__).parent / "sim" / "data" / "sensor-mini.yaml"
CMD = [sys.executable, "-m", "victimfusion"]

#: The bag's topics (sim/bag.py) as the replay's cameras, with the detectors the
#: scenario's sensors run (its feature types face, hole, qr and heat).
SENSORS = {
    "cameras": {
        "rgbd": None,
        "kinect": {
            "color": ["/kinect/color/image_raw"],
            "depth": ["/kinect/depth/image_raw"],
            "camera_info": ["/kinect/color/camera_info"],
            "detectors": ["kinect_face_person", "kinect_face_doll", "kinect_hole",
                          "kinect_qr"],
        },
        "thermal": {
            "thermal": ["/thermal/thermal/image_raw"],
            "camera_info": ["/thermal/thermal/camera_info"],
            "detectors": ["thermal_heat"],
        },
    },
}
#: Nothing dropped, nothing skipped as stale while the machine is busy.
BUS = {"image_queue": 1000, "stale_after_s": 30.0, "frame_timeout_s": 120.0}


def _cli(*args: str, timeout: float = 300) -> subprocess.CompletedProcess:
    return subprocess.run([*CMD, *args], capture_output=True, text=True, timeout=timeout,
                          env=ENV)


@pytest.fixture(scope="module")
def rendered(tmp_path_factory):
    """The sensor-level run, its bag, and the config a replay of the bag needs."""
    tmp = tmp_path_factory.mktemp("doors")
    run_dir, bag = tmp / "run", tmp / "bag"
    scenario = yaml.safe_load(MINI.read_text())
    scenario["duration"] = 1.0  # 2 Kinect and 4 thermal frames: the person is found already
    short = tmp / "sensor-mini-1s.yaml"
    short.write_text(yaml.safe_dump(scenario, sort_keys=False))
    proc = _cli("run", str(short), "--sensor-level", "--out", str(run_dir), "--write-bag",
                str(bag), "--no-mcap", "-q")
    assert proc.returncode == 0, proc.stderr
    # the run's own config (standing alone, its map the scenario's world) + the bag's topics
    config = yaml.safe_load((run_dir / "config.yaml").read_text())
    config["map"]["file"] = str(run_dir / config["map"]["file"])
    config["sensors"] = SENSORS
    config["bus"] = BUS
    path = tmp / "replay.yaml"
    path.write_text(yaml.safe_dump(config, sort_keys=False))
    return run_dir, bag, path


def test_replay_and_live_give_the_objects_of_the_rendered_run(rendered, tmp_path):
    run_dir, bag, config = rendered
    expected = (run_dir / "objects.json").read_bytes()
    assert b'"victim"' in expected  # the scenario's person is found at all

    replayed = tmp_path / "replay"
    proc = _cli("replay", str(bag), "-c", str(config), "--out", str(replayed), "--no-mcap",
                "-q")
    assert proc.returncode == 0, proc.stderr
    assert (replayed / "objects.json").read_bytes() == expected

    live = tmp_path / "live"
    proc = _cli("live", "--recording", str(bag), "-c", str(config), "--out", str(live),
                "--rate", "1000", "-q")
    assert proc.returncode == 0, proc.stderr
    assert (live / "objects.json").read_bytes() == expected


def test_the_three_process_graph_gives_the_objects_of_the_rendered_run(rendered, tmp_path):
    pytest.importorskip("zenoh")
    from tests.bus.test_processes import graph

    run_dir, bag, config = rendered
    out = tmp_path / "world"
    with graph(tmp_path, config.read_text()) as g:
        world = g.start(0, "node", "world", "--until-end", "--out", str(out), log="world")
        g.start(1, "node", "detectors", log="detectors")
        sensors = g.start(2, "node", "sensors", "--recording", str(bag), "--rate", "1000",
                          "--wait-for", "detectors", "--wait-for", "world", log="sensors")
        assert sensors.wait(timeout=120) == 0, g.log("sensors")
        assert world.wait(timeout=120) == 0, g.log("world")
    assert "12 messages, 0 skipped" in g.log("world"), g.log("world")
    assert (out / "objects.json").read_bytes() == (run_dir / "objects.json").read_bytes()
