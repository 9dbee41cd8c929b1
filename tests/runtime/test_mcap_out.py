"""run.mcap: written by the runtime's MCAP sink, read back with the mcap reader, every channel
decoded (thesis 5.5.4: markers per type, colours of eq. 5.1/5.2, labels)."""

from __future__ import annotations

import json
import subprocess
import sys

import cv2
import numpy as np
import pytest

from victimfusion import load_config
from victimfusion.colors import marker_color
from victimfusion.documents import ObjectsDocument, TracksDocument
from victimfusion.geometry.grid import OccupancyGrid
from victimfusion.geometry.transforms import Transform
from victimfusion.runtime import Input, JsonlSource, ResultFiles, run
from victimfusion.runtime.events import Annotated, MapUpdate, Transforms
from victimfusion.runtime.scene import VizUnavailable, stamp_ns
from victimfusion.world import WorldModel

pytest.importorskip("foxglove", reason="needs the viz extra")
pytest.importorskip("mcap_protobuf", reason="needs mcap-protobuf-support (test extra)")

from victimfusion.runtime.mcap_out import McapWriter  # noqa: E402

from .mcap_read import read_mcap  # noqa: E402


def _grid() -> OccupancyGrid:
    data = np.zeros((20, 30), np.int8)
    data[0, :] = 100
    data[:, 0] = 100
    data[5:8, 10:12] = -1
    return OccupancyGrid(data, resolution=0.1, origin=(-1.0, -1.5, 0.0))


def _image() -> np.ndarray:
    image = np.full((120, 160, 3), 40, np.uint8)
    cv2.circle(image, (80, 60), 20, (0, 0, 255), 2)
    return image


def _stream(grid, image):
    yield Input("map", events=(MapUpdate(grid),))
    yield Input(
        "tf",
        events=(Transforms([
            (0.0, "map", "base_link", Transform([1.0, 2.0, 0.0])),
            (0.0, "base_link", "kinect", Transform([0.1, 0.0, 0.5])),
        ]),),
    )
    yield Input(
        "image",
        events=(Annotated(
            0.5, {"kinect_face": image, "broken": np.zeros((4, 4), np.float32)},
            {"kinect_face": []},
        ),),
        stamp=0.5,
    )
    with JsonlSource(None) as source:
        yield from source


@pytest.fixture(scope="module")
def example_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("mcap")
    world = WorldModel(load_config())
    sink = McapWriter(out / "run.mcap")
    stats = run(_stream(_grid(), _image()), world, [sink, ResultFiles(out)])
    messages, channels = read_mcap(out / "run.mcap")
    return out, world, stats, sink, messages, channels


def test_every_channel_decodes_and_the_file_is_complete(example_run):
    out, _, stats, sink, messages, channels = example_run
    assert stats.skipped == 0
    assert not (out / "run.mcap.part").exists()
    assert {"/map", "/tf", "/objects", "/annotated/kinect_face"} <= set(messages)
    assert sum(len(v) for v in messages.values()) == sink.n_messages
    for topic, (encoding, schema) in channels.items():
        if topic.startswith("/markers/"):
            assert (encoding, schema.name) == ("protobuf", "foxglove.SceneUpdate"), topic
    assert "/annotated/broken" not in messages  # a float image is skipped, the run goes on


def test_the_map_is_a_foxglove_grid_of_the_occupancy_values(example_run):
    ((_, grid_msg),) = example_run[4]["/map"]
    grid = _grid()
    assert grid_msg.frame_id == "map"
    assert grid_msg.column_count == grid.width and grid_msg.row_stride == grid.width
    assert grid_msg.cell_size.x == grid.resolution == grid_msg.cell_size.y
    assert (grid_msg.pose.position.x, grid_msg.pose.position.y) == (-1.0, -1.5)
    cells = np.frombuffer(grid_msg.data, np.int8).reshape(grid.height, grid.width)
    np.testing.assert_array_equal(cells, grid.data)
    assert grid_msg.fields[0].name == "occupancy"


def test_tf_has_the_given_transforms_and_every_batchs_sensor_pose(example_run):
    links = {}
    for _, msg in example_run[4]["/tf"]:
        for t in msg.transforms:
            links.setdefault((t.parent_frame_id, t.child_frame_id), []).append(t)
    assert {("map", "base_link"), ("base_link", "kinect"), ("map", "thermal")} <= set(links)
    first = links[("map", "base_link")][0]
    assert (first.translation.x, first.translation.y) == (1.0, 2.0)
    # the example's first batch: the kinect at (-0.5, 0, 0.5), turned 90 degrees left
    sensor = links[("map", "kinect")][0]
    assert (sensor.translation.x, sensor.translation.z) == (-0.5, 0.5)
    assert sensor.rotation.z == pytest.approx(0.707107, abs=1e-6)


def test_the_last_tables_are_the_result_files_and_follow_their_schemas(example_run):
    out, world, _, _, messages, channels = example_run
    log_time, objects = messages["/objects"][-1]
    assert objects == json.loads((out / "objects.json").read_text())
    assert log_time == stamp_ns(world.stamp)
    ObjectsDocument.model_validate(objects)
    TracksDocument.model_validate_json((out / "tracks.json").read_text())
    encoding, schema = channels["/objects"]
    assert encoding == "json" and schema.encoding == "jsonschema"
    assert json.loads(schema.data) == ObjectsDocument.model_json_schema()
    assert schema.name == "victimfusion.Objects"
    for _, doc in messages["/objects"]:
        ObjectsDocument.model_validate(doc)


def test_markers_one_topic_per_type_coloured_by_eq_5_1_5_2_with_labels(example_run):
    out, world, _, _, messages, _ = example_run
    config = world.config
    objects = json.loads((out / "objects.json").read_text())["objects"]
    assert objects, "the example finds objects"
    for obj in objects:
        _, update = messages[f"/markers/objects/{obj['type']}"][-1]
        assert [d.type for d in update.deletions] == [1]  # ALL: the cycle replaces the topic
        entity = {e.id: e for e in update.entities}[obj["id"]]
        assert entity.frame_id == "map"
        (sphere,) = entity.spheres
        expected = marker_color(config.object_types[obj["type"]].color, obj["probability"])
        assert (sphere.color.r, sphere.color.g, sphere.color.b) == pytest.approx(expected)
        assert sphere.size.x == pytest.approx(2 * obj["radius"])
        pos = sphere.pose.position
        assert (pos.x, pos.y, pos.z) == pytest.approx(obj["position"])
        (label,) = entity.texts
        assert obj["id"] in label.text and obj["type"] in label.text
        meta = {kv.key: kv.value for kv in entity.metadata}
        assert meta["type"] == obj["type"] and meta["tracks"] == ", ".join(obj["tracks"])
    tracks = json.loads((out / "tracks.json").read_text())["tracks"]
    for track in tracks:
        _, update = messages[f"/markers/tracks/{track['feature_type']}"][-1]
        entity = {e.id: e for e in update.entities}[track["id"]]
        expected = marker_color(
            config.feature_types[track["feature_type"]].color, track["probability"]
        )
        color = entity.spheres[0].color
        assert (color.r, color.g, color.b) == pytest.approx(expected)
        assert entity.texts[0].text.startswith(track["id"])
    # a type without tracks or objects gets no messages (nothing to replace)
    shown = {t["feature_type"] for t in tracks}
    for name in config.feature_types:
        if name not in shown and f"/markers/tracks/{name}" in messages:
            assert all(not u.entities for _, u in messages[f"/markers/tracks/{name}"][-1:])


def test_annotated_images_are_compressed_images_that_decode_to_the_frame(example_run):
    ((log_time, msg),) = example_run[4]["/annotated/kinect_face"]
    assert msg.format == "jpeg" and log_time == stamp_ns(0.5)
    image = cv2.imdecode(np.frombuffer(msg.data, np.uint8), cv2.IMREAD_COLOR)
    assert image.shape == (120, 160, 3)
    assert np.abs(image.astype(int) - _image().astype(int)).mean() < 4.0  # JPEG, nearly equal


def test_an_object_that_goes_away_leaves_its_topic_empty(tmp_path):
    from victimfusion.messages import ObjectSnapshot

    world = WorldModel(load_config())
    sink = McapWriter(tmp_path / "gone.mcap", image_format="png")
    sink.start(world)
    victim = ObjectSnapshot("object/1", "victim", (1.0, 0.0, 0.3), 0.2, 0.9, {}, ("face/1",))
    surer = ObjectSnapshot("object/1", "victim", (1.0, 0.0, 0.3), 0.2, 0.95, {}, ("face/1",))
    sink.publish_cycle(1.0, [], [victim])
    sink.publish_cycle(1.5, [], [victim])  # unchanged: the same entity again
    sink.publish_cycle(1.8, [], [surer])  # brighter (eq. 5.1/5.2): a new entity
    sink.publish_cycle(2.0, [], [])
    sink.publish_images({"cam": np.zeros((8, 8), np.uint8)}, 2.5)
    sink.close()
    messages, _ = read_mcap(tmp_path / "gone.mcap")
    updates = [u for _, u in messages["/markers/objects/victim"]]
    assert [[e.id for e in u.entities] for u in updates] == [["object/1"]] * 3 + [[]]
    assert [d.type for d in updates[3].deletions] == [1]  # gone: every entity deleted
    stamps = [
        u.entities[0].timestamp.seconds + u.entities[0].timestamp.nanos * 1e-9 for u in updates[:3]
    ]
    assert stamps == pytest.approx([1.0, 1.0, 1.8])
    colors = [u.entities[0].spheres[0].color.r for u in updates[:3]]
    assert colors[0] == colors[1] < colors[2]
    assert messages["/objects"][-1][1] == {"stamp": 2.0, "objects": []}
    assert messages["/annotated/cam"][0][1].format == "png"


def test_an_interrupted_run_still_leaves_a_complete_file(tmp_path):
    def stream():
        with JsonlSource(None) as source:
            for i, item in enumerate(source):
                if i == 300:
                    raise KeyboardInterrupt
                yield item

    world = WorldModel(load_config())
    stats = run(stream(), world, [McapWriter(tmp_path / "cut.mcap")])
    assert stats.interrupted
    messages, _ = read_mcap(tmp_path / "cut.mcap")
    assert messages["/objects"][-1][1] == world.objects_document()


def test_without_foxglove_sdk_the_error_names_the_extra(tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "foxglove", None)  # as if not installed
    with pytest.raises(VizUnavailable, match=r"pip install 'victimfusion\[viz\]'"):
        McapWriter(tmp_path / "x.mcap")


def test_the_core_and_the_cli_import_neither_foxglove_nor_mcap():
    code = (
        "import sys, victimfusion.world, victimfusion.runtime, victimfusion.cli, "
        "victimfusion.runtime.mcap_out, victimfusion.runtime.foxglove_out, "
        "victimfusion.runtime.evidence\n"
        "bad = sorted(m for m in sys.modules if m.split('.')[0] in ('foxglove', 'mcap'))\n"
        "print(bad)"
    )
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert res.returncode == 0, res.stderr
    assert res.stdout.strip() == "[]"


def test_a_map_without_a_stamp_waits_for_the_streams_clock(tmp_path):
    """A recording stamped in epoch seconds: nothing may be logged at time 0."""
    from tests.helpers import batch

    epoch = 1_760_000_000.0
    stream = [
        Input("map", events=(MapUpdate(_grid()),)),
        *(
            Input(f"#{k}", message=batch(epoch + k, "face", [((2.0, 0.0, 0.3), 0.1)]))
            for k in range(5)
        ),
    ]
    run(stream, WorldModel(load_config()), [McapWriter(tmp_path / "epoch.mcap")])
    messages, _ = read_mcap(tmp_path / "epoch.mcap")
    ((log_time, grid),) = messages["/map"]
    assert log_time == stamp_ns(epoch)
    assert grid.timestamp.seconds == int(epoch)
    assert min(t for msgs in messages.values() for t, _ in msgs) == stamp_ns(epoch)


def test_each_sensors_field_of_view_is_drawn_in_its_own_frame(example_run):
    import math

    messages = example_run[4]["/markers/sensors"]
    _, update = messages[-1]
    entities = {e.id: e for e in update.entities}
    # the example: the kinect detectors see 4 m, kinect_qr 3 m, the thermal camera 6 m
    by_frame = {}
    for name, entity in entities.items():
        assert entity.frame_id == name.split(":")[0] and entity.frame_locked  # moved by /tf
        by_frame.setdefault(entity.frame_id, []).append(entity)
    assert sorted(by_frame) == ["kinect", "thermal"] and len(by_frame["kinect"]) == 2
    far_ranges = {}
    for entity in by_frame["kinect"]:
        points = {(p.x, p.y, p.z) for p in entity.lines[0].points}
        assert (0.0, 0.0, 0.0) in points
        far = max(p[0] for p in points)
        far_ranges[far] = entity.id
        corner = (far, far * math.tan(math.radians(29.0)), far * math.tan(math.radians(22.5)))
        assert any(all(abs(a - b) < 1e-9 for a, b in zip(p, corner, strict=True)) for p in points)
    assert sorted(far_ranges) == [3.0, 4.0]
    assert far_ranges[3.0] == "kinect: kinect_qr"
    # sent when a detector first appears, not with every batch
    assert len(messages) == len({d for e in entities for d in e.split(": ")[1].split(", ")})
