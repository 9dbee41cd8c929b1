"""``victimfusion replay`` of CO2 and audio topics (thesis 7.1): a rosbags-written bag."""

from __future__ import annotations

import json
import math
import sqlite3

import numpy as np
import pytest

from tests.runtime.lifebag import CONFIG, MOUNT_Z, ROBOT, SOURCE, write_life_bag
from tests.runtime.test_replay_cli import _cli
from victimfusion.config import load_config
from victimfusion.errors import ConfigError
from victimfusion.runtime.pipeline import Pipeline

pytest.importorskip("rosbags")


@pytest.fixture(scope="module")
def life_bag(tmp_path_factory):
    root = tmp_path_factory.mktemp("lifebag")
    bag = root / "life"
    write_life_bag(bag)
    cfg = root / "robot.yaml"
    cfg.write_text(CONFIG, encoding="utf-8")
    return bag, cfg


def test_list_names_the_co2_and_audio_topics(life_bag):
    bag, cfg = life_bag
    result = _cli("replay", bag, "--config", cfg, "--list")
    assert result.returncode == 0, result.stderr
    for topic, feeds in (("/co2", "co2_a.co2"), ("/co2_pa", "co2_b.co2"), ("/audio", "mics.audio")):
        line = next(ln for ln in result.stdout.splitlines() if topic + " " in ln or
                    ln.strip().startswith(topic))
        assert feeds in line, result.stdout


def test_replay_of_co2_and_audio_finds_the_voice_and_the_co2(life_bag, tmp_path):
    bag, cfg = life_bag
    out = tmp_path / "run"
    result = _cli("replay", bag, "--config", cfg, "--out", out)
    assert result.returncode == 0, result.stderr
    text = result.stdout + result.stderr
    # one Float32 is NaN and one audio block is cut: 79 and 159 samples are made
    assert "79 co2_a, 80 co2_b, 159 mics samples -> " in " ".join(text.split())
    # the NaN reading and the cut audio block are reported with their topic; the rest goes on
    assert "/co2" in text and "Float32 data nan ppm is not a finite number" in text
    assert "/audio" in text and "not a whole number of 2-channel s16le frames" in text
    batches = [json.loads(ln) for ln in (out / "features.jsonl").read_text().splitlines()]
    co2 = [b for b in batches if b["feature_type"] == "co2"]
    sound = [b for b in batches if b["feature_type"] == "sound"]
    assert {b["sensor"]["frame"] for b in co2} == {"co2_a", "co2_b"}
    assert all(b["sensor"]["fov"] == {"kind": "sphere", "radius": 2.5} for b in co2)
    found = [b for b in co2 if b["features"]]
    assert found and min(b["stamp"] for b in found) >= 1_700_000_000.0 + 20.0
    f = found[0]["features"][0]  # at the sensor: base_link + the mount
    assert f["position"] == pytest.approx([ROBOT[0], ROBOT[1], MOUNT_Z]) and f["radius"] == 2.5
    # FluidPressure mapped to ppm: both sensors alarm from the same readings
    assert {b["sensor"]["frame"] for b in found} == {"co2_a", "co2_b"}
    heard = [f for b in sound for f in b["features"]]
    assert len(heard) >= 10
    bearing = math.degrees(math.atan2(SOURCE[1] - ROBOT[1], SOURCE[0] - ROBOT[0]))
    got = [math.degrees(math.atan2(h["position"][1] - ROBOT[1], h["position"][0] - ROBOT[0]))
           for h in heard]
    assert float(np.median(got)) == pytest.approx(bearing, abs=4.0)
    objects = json.loads((out / "objects.json").read_text())["objects"]
    assert any(o["type"] == "possible_victim" and "sound/1" in o["tracks"] for o in objects)


@pytest.mark.parametrize(
    ("yaml_text", "expected"),
    [
        ("sensors: {audio: {m: {topic: /a, frame: f, sample_rate_hz: 16000, channels: 2}}}",
         "mic_positions: needed for 2 channels"),
        ("sensors: {audio: {m: {topic: /a, frame: f, sample_rate_hz: 16000, "
         "sample_format: u8}}}", "sensors.audio.m.sample_format"),
        ("sensors: {co2: {c: {topic: co2}}}", "sensors.co2.c.topic"),
        ("sensors: {co2: {c: {topic: /co2, unit: mg}}}", "sensors.co2.c.unit"),
    ],
)
def test_life_sensor_config_errors_name_the_key(tmp_path, yaml_text, expected):
    path = tmp_path / "robot.yaml"
    path.write_text(yaml_text + "\n", encoding="utf-8")
    with pytest.raises(ConfigError, match="robot.yaml") as err:
        load_config(path)
    assert expected in str(err.value)


def test_a_bag_without_message_definitions_reads_audio_data_registered_from_its_msg(tmp_path):
    from rosbags.rosbag2 import Reader

    from victimfusion.runtime.recording import Recording

    bag = tmp_path / "v8"
    write_life_bag(bag, version=8)
    # as rosbag2 of ROS 2 Humble writes them: no message definitions in the bag
    db = sqlite3.connect(next(bag.glob("*.db3")))
    with db:
        db.execute("DELETE FROM message_definitions")
    db.close()
    with Reader(bag) as reader:  # the bag itself does not define AudioData
        audio = next(c for c in reader.connections if c.topic == "/audio")
        assert not audio.msgdef.data
    path = tmp_path / "robot.yaml"
    path.write_text(CONFIG, encoding="utf-8")
    config = load_config(path)
    with Recording(bag) as rec:
        pipeline = Pipeline.for_recording(rec, config)
        source = pipeline.source
        inputs = list(pipeline.inputs())
    assert source.life["mics"].counts["samples"] == 159
    batches = [i.message for i in inputs if i.message is not None]
    assert any(b.feature_type == "sound" and b.features for b in batches)
    errors = [i.error for i in inputs if i.error]
    assert len(errors) == 2 and source.counts["bad_message"] == 2


def test_an_unknown_detector_of_a_co2_sensor_names_its_section(life_bag, tmp_path):
    from victimfusion.runtime.recording import Recording

    bag, _ = life_bag
    path = tmp_path / "robot.yaml"
    path.write_text("sensors: {co2: {co2_a: {topic: /co2, frame: co2_link, detectors: [nope]}}}\n",
                    encoding="utf-8")
    with Recording(bag) as rec, pytest.raises(ConfigError, match=r"sensors.co2.co2_a: detectors "
                                                                 r"\['nope'\] are not configured"):
        Pipeline.for_recording(rec, load_config(path))
