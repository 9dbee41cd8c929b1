"""The runtime boundary: pure reads, update events, one loop with one bad-input policy."""

from __future__ import annotations

import hashlib
import json
import subprocess
import sys

import pytest

from tests.helpers import batch
from victimfusion import load_config
from victimfusion.errors import MessageError
from victimfusion.geometry.visibility import OcclusionTest
from victimfusion.runtime import (
    Input,
    JsonlSource,
    JsonlWriter,
    ResultFiles,
    Sink,
    SourceError,
    run,
)
from victimfusion.sim import make_caster
from victimfusion.sim.scenario import load_scenario
from victimfusion.sim.simulator import simulate
from victimfusion.world import WorldModel

FACE = [((2.0, 0.0, 0.3), 0.1)]


@pytest.fixture(scope="module")
def moving_sim():
    return simulate(load_scenario("moving-robot"), seed=11)


def _replay(sim, poll: bool) -> tuple[str, str, int]:
    wm = WorldModel(load_config(), occlusion=OcclusionTest(make_caster(sim.scenario, sim.grid)))
    for message in sim.messages:
        wm.handle(message)
        if poll:  # a console that polls after every message
            wm.objects()
            wm.tracks()
    wm.flush()
    return (
        json.dumps(wm.tracks_document()),
        json.dumps(wm.objects_document()),
        wm.n_fusions,
    )


def test_polling_changes_nothing(moving_sim):
    """Reading objects() after every message gave 3 027 fusions instead of 155 and swapped ids."""
    quiet = _replay(moving_sim, poll=False)
    polled = _replay(moving_sim, poll=True)
    assert polled == quiet  # byte-identical tracks.json and objects.json, same fusion count
    duration = moving_sim.messages[-1]["stamp"] - moving_sim.messages[0]["stamp"]
    assert quiet[2] <= duration / 1.0 + 2  # one cycle per interval (1 s) and the final flush


def test_handle_returns_the_objects_when_it_fused():
    wm = WorldModel()
    first = wm.handle(batch(0.0, "face", FACE))
    assert first.kind == "batch" and first.fused  # the first message starts the first cycle
    assert first.batch is not None and first.batch.created == (1,)
    quiet = [wm.handle(batch(0.1 * i, "face", FACE)) for i in range(1, 5)]
    assert not any(u.fused for u in quiet) and wm.objects() == []  # tentative at 0.0 s
    late = wm.handle(batch(1.0, "face", FACE))
    assert late.fused and [o.type for o in late.objects] == ["face"]
    assert list(late.objects) == wm.objects()
    assert wm.flush().objects is None  # nothing changed since


def test_a_verification_fuses_at_once_and_a_rejected_one_changes_nothing():
    wm = WorldModel()
    for i in range(5):
        wm.handle(batch(0.1 * i, "face", FACE))
    wm.flush()
    (face,) = wm.objects()
    fusions, before = wm.n_fusions, wm.objects()
    with pytest.raises(MessageError, match="object/99"):
        wm.handle(
            {"stamp": 0.6, "verification": {"action": "add", "type": "verified_victim",
                                            "object": "object/99"}}
        )
    assert wm.n_fusions == fusions and wm.objects() == before  # no fusion forced
    update = wm.handle(
        {"stamp": 0.6, "verification": {"action": "add", "type": "verified_victim",
                                        "object": face.id}}
    )
    assert update.kind == "verification_add" and update.track_id == "verified_victim/1"
    assert update.fused and [(o.id, o.type) for o in update.objects] == [
        (face.id, "verified_victim")
    ]


@pytest.mark.parametrize("spelling", ["never", "off", "false"])
def test_fusion_interval_never_from_yaml(tmp_path, spelling):
    cfg = tmp_path / "robot.yaml"
    cfg.write_text(f"fusion:\n  interval: {spelling}\n")
    config = load_config(cfg)
    assert config.fusion.interval == "never" and config.fusion.interval_seconds is None
    wm = WorldModel(config)
    updates = [wm.handle(batch(0.5 * i, "face", FACE)) for i in range(10)]
    assert not any(u.fused for u in updates) and wm.n_fusions == 0
    assert wm.flush().fused and len(wm.objects()) == 1


def test_a_null_interval_in_a_user_file_keeps_the_default(tmp_path):
    cfg = tmp_path / "robot.yaml"
    cfg.write_text("fusion:\n  interval: null\n")  # null removes the key: the default comes back
    assert load_config(cfg).fusion.interval == 1.0


def test_the_tracker_imports_no_opencv():
    code = (
        "import sys, victimfusion.world, victimfusion.tracking.tracker; "
        "print('cv2' in sys.modules)"
    )
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert res.stdout.strip() == "False"


def test_load_config_builds_no_detector(monkeypatch):
    import cv2

    def boom(*args, **kwargs):
        raise AssertionError("load_config built a Haar cascade")

    monkeypatch.setattr(cv2, "CascadeClassifier", boom)
    assert len(load_config().detectors) >= 5  # validated: settings only


# ------------------------------------------------------------------------------- the loop


class Recorder(Sink):
    def __init__(self):
        self.events = []

    def start(self, world):
        self.events.append("start")

    def update(self, item, update):
        self.events.append(("update", None if item is None else item.where, update.kind))

    def skipped(self, item, reason):
        self.events.append(("skipped", item.where))

    def finish(self, world, stats):
        self.events.append(("finish", stats.accepted, stats.skipped))


def test_the_loop_reports_and_skips_bad_input_and_goes_on():
    lines = []
    source = [
        Input("s:1", message=batch(0.0, "face", FACE)),
        Input("s:2", error="not JSON"),
        Input("s:3", message={"stamp": 0.1, "detector": "x", "feature_type": "nose"}),
        Input("s:4", message=batch(0.2, "face", FACE)),
    ]
    sink = Recorder()
    stats = run(source, WorldModel(), [sink], report=lines.append)
    assert (stats.messages, stats.accepted, stats.skipped) == (4, 2, 2)
    assert lines[0] == "s:2: skipped: not JSON"
    assert lines[1].startswith("s:3: skipped: ")
    assert sink.events[0] == "start" and sink.events[-1] == ("finish", 2, 2)
    assert ("update", None, "flush") in sink.events  # the end of the stream fuses


def test_ctrl_c_still_writes_the_outputs(tmp_path):
    def source():
        for i in range(5):
            yield Input(f"s:{i}", message=batch(0.1 * i, "face", FACE))
        raise KeyboardInterrupt

    stats = run(source(), WorldModel(), [ResultFiles(tmp_path)])
    assert stats.interrupted
    objects = json.loads((tmp_path / "objects.json").read_text())
    assert [o["type"] for o in objects["objects"]] == ["face"]


def test_result_files_write_a_manifest_of_what_belongs_together(tmp_path):
    source = [Input(f"s:{i}", message=batch(0.5 * i, "face", FACE)) for i in range(8)]
    sink = ResultFiles(tmp_path, checkpoint_every=1.0)
    run(source, WorldModel(), [sink])
    assert sink.n_written >= 3  # checkpoints at 0, 1, 2, 3 s of stream, and the end
    manifest = json.loads((tmp_path / "manifest.json").read_text())
    for name, digest in manifest["sha256"].items():
        assert hashlib.sha256((tmp_path / name).read_bytes()).hexdigest() == digest
    assert manifest["stamp"] == 3.5 and manifest["messages"] == 8
    assert not list(tmp_path.glob(".*.tmp"))  # no temporary file left behind


def test_jsonl_writer_and_source_round_trip(tmp_path):
    path = tmp_path / "features.jsonl"
    messages = [batch(0.1 * i, "face", FACE) for i in range(5)]
    run([Input(f"m:{i}", message=m) for i, m in enumerate(messages)], WorldModel(),
        [JsonlWriter(path)])
    assert not (tmp_path / "features.jsonl.part").exists()
    with JsonlSource(path) as source:
        items = list(source)
    assert [i.where for i in items] == [f"{path}:{n}" for n in range(1, 6)]
    assert all(i.error is None for i in items)


@pytest.mark.parametrize(
    ("head", "what"),
    [
        (b"\x89MCAP0\r\n", "an MCAP file"),
        (b"#ROSBAG V2.0\n", "a ROS 1 bag"),
        (b"SQLite format 3\x00", "SQLite"),
    ],
)
def test_a_recording_is_not_read_as_json_lines(tmp_path, head, what):
    path = tmp_path / "run.dat"
    path.write_bytes(head + b"\x00" * 64)
    with pytest.raises(SourceError, match=what) as exc, JsonlSource(path):
        pass
    assert "victimfusion replay" in str(exc.value)


def test_a_ros2_bag_folder_is_not_read_as_json_lines(tmp_path):
    (tmp_path / "metadata.yaml").write_text("rosbag2_bagfile_information: {}\n")
    with pytest.raises(SourceError, match="ROS 2 bag folder"), JsonlSource(tmp_path):
        pass
