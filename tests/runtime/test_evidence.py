"""Evidence strips: real images (scikit-image's astronaut) on synthetic inputs, real world-model
updates; each object's strip shows the frames where its tracks were seen from nearest."""

from __future__ import annotations

import json

import cv2
import numpy as np
import pytest

from tests.helpers import batch
from victimfusion import load_config
from victimfusion.runtime import Input, run
from victimfusion.runtime.events import Annotated
from victimfusion.runtime.evidence import EvidenceStrips
from victimfusion.world import WorldModel

skimage_data = pytest.importorskip("skimage.data")

VICTIM = (3.0, 0.0, 0.5)


def _frame(k: int) -> np.ndarray:
    """The astronaut (BGR, 320x240) with a patch of grey level 50 k in its lower left corner."""
    image = cv2.cvtColor(skimage_data.astronaut(), cv2.COLOR_RGB2BGR)
    image = cv2.resize(image, (320, 240), interpolation=cv2.INTER_AREA)
    image[190:240, 0:60] = 50 * k  # a grey patch tells the frames apart
    return image


def _inputs(image_after_batch: bool = False, offset: float = 0.0, path=(0.0, 1.0, 2.0, 1.0, 0.0)):
    """A robot driving to 1 m from a victim (face + heat) and back: sensor x = 0, 1, 2, 1, 0."""
    for k, x in enumerate(path):
        stamp = float(k)
        for feature_type, detector in (("face", "kinect_face"), ("heat", "thermal_heat")):
            message = batch(stamp, feature_type, [(VICTIM, 0.15)], sensor_position=(x, 0.0, 0.5))
            message["detector"] = detector
            drawn = {
                "position": [VICTIM[0] + offset, *VICTIM[1:]],
                "radius": 0.15,
                "u": 160.0,
                "v": 100.0,
            }
            events = (Annotated(stamp, {detector: _frame(k)}, {detector: [drawn]}),)
            where = f"test@{stamp}s {detector}"
            if image_after_batch:
                yield Input(where, message=message)
                yield Input(where + " image", events=events)
            else:
                yield Input(where, message=message, events=events)


def _run(tmp_path, inputs):
    world = WorldModel(load_config())
    sink = EvidenceStrips(tmp_path / "evidence")
    stats = run(inputs, world, [sink])
    assert stats.skipped == 0
    return world, sink


@pytest.mark.parametrize("image_after_batch", [False, True])
def test_the_strip_shows_each_tracks_nearest_view(tmp_path, image_after_batch):
    world, sink = _run(tmp_path, _inputs(image_after_batch))
    (victim,) = world.objects()
    assert victim.type == "victim" and sorted(victim.tracks) == ["face/1", "heat/1"]
    index = json.loads((tmp_path / "evidence" / "index.json").read_text())
    (entry,) = index["objects"]
    assert entry["id"] == victim.id and entry["file"] == "object-1.jpg"
    frames = {f["track"]: f for f in entry["frames"]}
    assert set(frames) == {"face/1", "heat/1"}
    for f in frames.values():  # the nearest view: frame 2, the sensor 1.0 m from the victim
        assert f["stamp"] == 2.0 and f["distance"] == pytest.approx(1.0)
    assert {f["detector"] for f in frames.values()} == {"kinect_face", "thermal_heat"}
    strip = cv2.imread(str(tmp_path / "evidence" / "object-1.jpg"))
    assert strip.shape == (20 + 240 + 20, 2 * 320, 3)  # title, two frames, captions
    assert sink.written == [tmp_path / "evidence" / "object-1.jpg"]
    # both tiles are frame 2 of the astronaut (its grey patch; the picture away from the ring)
    for tile in (strip[20 : 20 + 240, :320], strip[20 : 20 + 240, 320:]):
        assert tile[195:235, 5:55].mean() == pytest.approx(100, abs=6)
        assert np.abs(tile[:150, 200:].astype(int) - _frame(2)[:150, 200:].astype(int)).mean() < 8


def test_the_frame_that_created_the_track_counts(tmp_path):
    # driving away: the nearest view is the very first frame, whose feature created the tracks
    world, sink = _run(tmp_path, _inputs(path=(2.0, 1.5, 1.0, 0.5, 0.0)))
    (entry,) = json.loads((tmp_path / "evidence" / "index.json").read_text())["objects"]
    assert {f["stamp"] for f in entry["frames"]} == {0.0}
    assert {f["track"] for f in entry["frames"]} == {"face/1", "heat/1"}


def test_features_that_were_not_drawn_on_the_frame_give_no_evidence(tmp_path):
    world, sink = _run(tmp_path, _inputs(offset=0.5))
    assert world.objects() and sink.written == []
    assert not (tmp_path / "evidence").exists()


def test_without_annotated_images_nothing_is_written(tmp_path):
    inputs = (Input(i.where, message=i.message) for i in _inputs())
    world, sink = _run(tmp_path, inputs)
    assert world.objects() and sink.written == [] and sink.n_frames == 0
    assert not (tmp_path / "evidence").exists()


def test_bad_settings_are_refused(tmp_path):
    with pytest.raises(ValueError, match="max_frames = 0"):
        EvidenceStrips(tmp_path, max_frames=0)
