"""``victimfusion replay`` as a user runs it (a subprocess), and what the core must not import."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[2] / "src"


def _invoke(*args):
    """The command in this process (for the quick error paths)."""
    from typer.testing import CliRunner

    from victimfusion.cli import app

    return CliRunner().invoke(app, [str(a) for a in args])


def _cli(*args, cwd=None):
    env = {**os.environ, "PYTHONPATH": str(SRC)}
    return subprocess.run([sys.executable, "-m", "victimfusion", *map(str, args)],
                          capture_output=True, text=True, env=env, cwd=cwd, timeout=300)


def test_replay_of_a_plain_mcap_file_writes_a_run_folder_that_track_reads_again(bags, tmp_path):
    folder, truth = bags["mcap"]
    plain = tmp_path / "robot.mcap"  # the MCAP file alone, without the bag's metadata.yaml
    shutil.copy(next(folder.glob("*.mcap")), plain)
    out = tmp_path / "run"
    result = _cli("replay", plain, "--out", out)
    assert result.returncode == 0, result.stderr
    for name in ("features.jsonl", "tracks.json", "objects.json", "manifest.json",
                 "config.yaml", "map.yaml", "map.pgm"):
        assert (out / name).is_file(), name
    assert not list(out.glob("*.part")) and not list(out.glob(".*"))
    objects = json.loads((out / "objects.json").read_text())["objects"]
    assert any(o["type"] == "victim" and sum((a - b) ** 2 for a, b in
               zip(o["position"], truth.face, strict=True)) < 0.01 for o in objects)
    assert "victim" in result.stdout and "40 rgbd, 40 thermal frames" in result.stdout
    # the replay's features, tracked again with the config it wrote, give the same objects
    again = tmp_path / "again"
    result = _cli("track", out / "features.jsonl", "--config", out / "config.yaml",
                  "--out", again)
    assert result.returncode == 0, result.stderr
    assert json.loads((again / "objects.json").read_text()) == json.loads(
        (out / "objects.json").read_text())


def test_replay_writes_an_mcap_with_the_detectors_images_and_evidence(bags, tmp_path):
    from tests.runtime.mcap_read import read_mcap

    out = tmp_path / "run"
    result = _cli("replay", bags["sqlite3"][0], "--out", out, "--rate", "1000")
    assert result.returncode == 0, result.stderr
    assert "run.mcap" in result.stdout and "evidence" in result.stdout
    messages, channels = read_mcap(out / "run.mcap")
    assert {"/map", "/tf", "/objects"} <= set(channels)
    images = [t for t in channels if t.startswith("/annotated/")]
    assert any("face" in t for t in images) and any("heat" in t for t in images), images
    (_, last), *_ = reversed(messages["/objects"])
    assert last["objects"] == json.loads((out / "objects.json").read_text())["objects"]
    index = json.loads((out / "evidence" / "index.json").read_text())
    strips = {o["id"]: o for o in index["objects"]}
    victim = next(o for o in last["objects"] if o["type"] == "victim")
    # the victim's strip shows its face and its heat, each from the detector that saw it
    assert {f["detector"] for f in strips[victim["id"]]["frames"]} >= {
        "kinect_face_person", "thermal_heat"}
    assert (out / "evidence" / strips[victim["id"]]["file"]).is_file()


def test_list_names_each_topic_with_what_it_feeds(bags):
    result = _cli("replay", "--list", bags["ros1"][0])
    assert result.returncode == 0, result.stderr
    lines = {line.split("│")[1].strip(): line for line in result.stdout.splitlines()
             if line.startswith("│")}
    assert "rgbd.color" in lines["/camera/rgb/image_color"]
    assert "rgbd.depth" in lines["/camera/depth_registered/image_raw"]
    assert "10.0 Hz" in lines["/thermal/image_raw"] or "9.8 Hz" in lines["/thermal/image_raw"]
    assert "tf (static)" in lines["/tf_static"] and "map" in lines["/map"]
    assert "camera thermal: thermal /thermal/image_raw" in result.stdout
    assert "detectors: thermal_heat" in result.stdout


def test_unreadable_recordings_exit_2_with_a_clear_error(tmp_path):
    missing = _invoke("replay", tmp_path / "nope.bag")
    assert missing.exit_code == 2 and "no such recording" in missing.stderr
    junk = tmp_path / "notes.bag"
    junk.write_text('{"stamp": 1.0}\n')
    result = _invoke("replay", junk)
    assert result.exit_code == 2 and "not a recording" in result.stderr
    broken = tmp_path / "broken.bag"
    broken.write_bytes(b"#ROSBAG V2.0\n" + b"\x00" * 64)
    result = _invoke("replay", broken)
    assert result.exit_code == 2 and "broken.bag" in result.stderr
    assert result.exception is None or isinstance(result.exception, SystemExit)


def test_a_recording_without_the_configured_topics_exits_2_naming_its_image_topics(
        bags, tmp_path):
    config = tmp_path / "c.yaml"
    config.write_text("sensors:\n  cameras:\n    rgbd:\n      color: /front/image\n"
                      "      depth: null\n    thermal: null\n")
    result = _invoke("replay", bags["ros1"][0], "--config", config)
    assert result.exit_code == 2
    assert "none of the configured camera topics" in result.stderr
    assert "/camera/rgb/image_color" in result.stderr


def test_track_given_a_bag_says_to_use_replay(bags):
    for path in (bags["ros1"][0], bags["sqlite3"][0], next(bags["mcap"][0].glob("*.mcap"))):
        result = _invoke("track", path)
        assert result.exit_code == 2
        assert "victimfusion replay" in result.stderr


def test_the_core_does_not_import_rosbags():
    code = ("import sys, victimfusion, victimfusion.world, victimfusion.runtime, "
            "victimfusion.cli; print('rosbags' in sys.modules)")
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                            env={**os.environ, "PYTHONPATH": str(SRC)}, timeout=120)
    assert result.stdout.strip() == "False", result.stderr


def test_without_rosbags_the_error_says_what_to_install(tmp_path):
    bag = tmp_path / "x.bag"
    bag.write_bytes(b"#ROSBAG V2.0\n")
    code = ("import sys; sys.modules['rosbags'] = None\n"
            "from victimfusion.runtime.recording import Recording\n"
            "from victimfusion.errors import RecordingError\n"
            "try:\n    Recording(sys.argv[1]).__enter__()\n"
            "except RecordingError as e:\n    print(e)\n")
    result = subprocess.run([sys.executable, "-c", code, str(bag)], capture_output=True,
                            text=True, env={**os.environ, "PYTHONPATH": str(SRC)}, timeout=120)
    assert "pip install 'victimfusion[ros]'" in result.stdout, result.stderr


@pytest.mark.parametrize(("yaml_text", "expected"), [
    ("sensors:\n  cameras:\n    rgbd:\n      colour: /x\n",
     "sensors.cameras.rgbd.colour: unknown key"),
    ("sensors:\n  cameras:\n    rgbd:\n      color: camera/x\n", "sensors.cameras.rgbd.color.0"),
    ("sensors:\n  tf_wait_s: -1\n", "sensors.tf_wait_s = -1"),
    ("sensors:\n  cameras:\n    extra: {slop_s: 0.1}\n", "a camera needs at least one image topic"),
])
def test_sensors_config_errors_name_the_key(tmp_path, yaml_text, expected):
    from victimfusion.config import load_config
    from victimfusion.errors import ConfigError

    path = tmp_path / "c.yaml"
    path.write_text(yaml_text)
    with pytest.raises(ConfigError) as err:
        load_config(path)
    assert expected in str(err.value) and str(path) in str(err.value)


def test_a_damaged_recording_stops_with_exit_2_and_keeps_what_was_read(bags, tmp_path):
    import struct

    folder = tmp_path / "damaged"
    shutil.copytree(bags["mcap"][0], folder)
    mcap = next(folder.glob("*.mcap"))
    data = bytearray(mcap.read_bytes())
    chunks, pos = [], 8  # MCAP records: opcode (1 byte), length (uint64), content
    while pos < len(data) - 9 and data[pos] != 0x0F:
        length = struct.unpack("<Q", data[pos + 1 : pos + 9])[0]
        if data[pos] == 0x06:
            chunks.append(pos)
        pos += 9 + length
    third = chunks[2]
    data[third + 9 : third + 39] = b"\xff" * 30  # the third chunk's header: its checksum fails
    mcap.write_bytes(bytes(data))
    out = tmp_path / "run"
    result = _cli("replay", folder, "--out", out)
    assert result.returncode == 2
    assert "the recording is damaged after" in result.stderr and "Traceback" not in result.stderr
    assert json.loads((out / "tracks.json").read_text())["tracks"]  # read up to there
    assert (out / "features.jsonl").is_file()


def test_sigterm_stops_a_replay_and_writes_what_was_replayed(bags, replays, tmp_path):
    import signal
    import time

    out = tmp_path / "run"
    env = {**os.environ, "PYTHONPATH": str(SRC)}
    proc = subprocess.Popen(
        [sys.executable, "-m", "victimfusion", "replay", str(bags["ros1"][0]), "--out", str(out),
         "--rate", "0.5", "--no-mcap"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env,
    )
    def taken() -> int:  # the first checkpoint (by default at the first batch) says it
        try:
            return int(json.loads((out / "manifest.json").read_text())["messages"])
        except (OSError, ValueError, KeyError):
            return 0

    try:
        # a batch was taken (so it stops mid-run, not before any output); the recording's
        # eight seconds at half speed are far from over
        deadline = time.monotonic() + 120
        while taken() < 1 and time.monotonic() < deadline:
            time.sleep(0.05)
        assert proc.poll() is None and taken() >= 1
        proc.send_signal(signal.SIGTERM)
        _, stderr = proc.communicate(timeout=120)
    finally:
        proc.kill()
    assert proc.returncode == 143, stderr  # 128 + SIGTERM
    assert "interrupted" in stderr
    assert json.loads((out / "objects.json").read_text())["objects"] is not None
    assert (out / "features.jsonl").is_file() and not (out / "features.jsonl.part").exists()
    manifest = json.loads((out / "manifest.json").read_text())
    written = (out / "features.jsonl").read_text().splitlines()
    assert 0 < manifest["messages"] == len(written) < len(replays["ros1"].batches)  # stopped early


def test_sigkill_at_random_moments_of_a_replay_leaves_a_consistent_last_checkpoint(
    bags, tmp_path
):
    import hashlib
    import random
    import time

    from victimfusion.runtime.files import read_result_set

    env = {**os.environ, "PYTHONPATH": str(SRC)}
    rng = random.Random(3)
    for k in range(4):
        out = tmp_path / f"run{k}"
        proc = subprocess.Popen(
            [sys.executable, "-m", "victimfusion", "replay", str(bags["ros1"][0]), "--out",
             str(out), "--rate", "2", "--no-mcap", "--checkpoint", "0"],
            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env,
        )
        try:
            deadline = time.monotonic() + 120
            while not (out / "current").is_symlink() and time.monotonic() < deadline:
                time.sleep(0.02)
            time.sleep(rng.uniform(0.0, 2.0))
        finally:
            proc.kill()
            proc.wait(timeout=30)
        folder = out / os.readlink(out / "current")
        manifest = json.loads((folder / "manifest.json").read_text())
        for name in ("tracks.json", "objects.json"):
            digest = hashlib.sha256((folder / name).read_bytes()).hexdigest()
            assert digest == manifest["sha256"][name]
        result = read_result_set(out)
        assert result["objects"]["stamp"] == result["tracks"]["stamp"] == manifest["stamp"]
        assert manifest["messages"] >= 1


def test_replay_checks_out_before_any_frame_is_replayed(bags, tmp_path):
    a_file = tmp_path / "file"
    a_file.write_text("x")
    for out, fragment in ((a_file, "is a file"), (a_file / "sub", "which is a file"),
                          (Path("/proc/victimfusion-out"), "cannot write results there")):
        result = _cli("replay", bags["ros1"][0], "--out", out, "--no-mcap")
        assert result.returncode == 2 and fragment in result.stderr, result.stderr
        assert "Traceback" not in result.stderr
