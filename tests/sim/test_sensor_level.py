"""The sensor-level simulator: rendered frames with known values, the real detectors on them,
the arena's ground truth and `victimfusion run --sensor-level` end to end."""

from __future__ import annotations

import json
import math
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from victimfusion.detectors.run import run_detections
from victimfusion.errors import ScenarioError
from victimfusion.geometry.camera import PinholeCamera
from victimfusion.geometry.thermal import celsius_to_raw
from victimfusion.geometry.transforms import OPTICAL_TO_BODY, Transform
from victimfusion.sim import load_scenario
from victimfusion.sim.render import THERMAL, VISIBLE, PackedScene, Surface, render
from victimfusion.sim.scenario import scenario_from_mapping
from victimfusion.sim.sensor_level import SensorLevelSim
from victimfusion.sim.sensors import color_image, depth_image, ideal_depth, thermal_image

MINI = Path(__file__).parent / "data" / "sensor-mini.yaml"
CMD = [sys.executable, "-m", "victimfusion"]
CAMERA = PinholeCamera.from_fov(64, 48, 60.0, name="cam")
BACKENDS = ["numpy"]
try:  # the compiled path, when numba is installed (a dependency of victimfusion)
    import numba  # noqa: F401

    BACKENDS.append("numba")
except ImportError:  # pragma: no cover
    pass


def _wall(x: float, half: float = 5.0, **kw) -> Surface:
    """A wall facing -x at distance x, from y = -half..half and z = -half..half."""
    return Surface(
        corner=np.array([x, half, half]), a=np.array([0.0, -2 * half, 0.0]),
        b=np.array([0.0, 0.0, -2 * half]), **kw,
    )


def _optical() -> Transform:
    return Transform.identity().compose(OPTICAL_TO_BODY)  # body at the origin, looking +x


# ------------------------------------------------------------------------- rendering


@pytest.mark.parametrize("backend", BACKENDS)
def test_a_frontal_wall_has_its_distance_colour_and_temperature(backend):
    scene = PackedScene.pack([_wall(2.0, color=(10, 100, 200), temperature_c=35.0, owner=3)])
    hits = render(scene, CAMERA, _optical(), VISIBLE, backend)
    rng = np.random.default_rng(0)
    # The ray of every pixel has z = 1 (eq. 4.6): the hit distance is the depth along the
    # optical axis, 2 m everywhere on a frontal wall; 16UC1 holds millimetres (eq. 4.1).
    depth = depth_image(hits, rng, ideal_depth)
    assert depth.dtype == np.uint16 and (depth == 2000).all()
    # The centre pixel looks straight at the wall: |cos| = 1, full lamp light.
    colour = color_image(hits, rng, noise_sigma=0.0)
    v, u = 24, 32
    assert hits.cos[v, u] == pytest.approx(1.0, abs=2e-3)
    assert np.abs(colour[v, u].astype(int) - (10, 100, 200)).max() <= 1
    assert hits.owner[v, u] == 3
    thermal_hits = render(scene, CAMERA, _optical(), THERMAL, backend)
    thermal = thermal_image(thermal_hits, rng, blur_sigma_px=0.0, noise_c=0.0)
    assert (thermal == 1350).all()  # eq. 4.4: 35 °C * 10 + 1000


@pytest.mark.parametrize("backend", BACKENDS)
def test_an_opening_shows_what_is_behind_it_and_is_recorded(backend):
    mask = np.zeros((100, 100), np.int32)
    mask[40:60, 40:60] = 7  # a 2 m x 2 m hole in the middle of the 10 m wall
    front = _wall(2.0, mask=mask, temperature_c=20.0)
    back = _wall(3.0, temperature_c=40.0, owner=1)
    hits = render(PackedScene.pack([front, back]), CAMERA, _optical(), VISIBLE, backend)
    assert hits.depth_m[24, 32] == pytest.approx(3.0)
    assert hits.through[24, 32] == 7
    assert hits.depth_m[0, 0] == pytest.approx(2.0) and hits.through[0, 0] == 0
    # Outside the image nothing: a camera turned away sees nothing at all.
    away = Transform(np.zeros(3), np.array([0.0, 0.0, 1.0, 0.0])).compose(OPTICAL_TO_BODY)
    assert (render(PackedScene.pack([front]), CAMERA, away).surface == -1).all()


def test_numpy_culled_uncalled_and_numba_agree():
    sim = SensorLevelSim(load_scenario(str(MINI)))
    rendered = sim.render_frame(0.0, 0, 0)
    scene, cam = sim.scene(0.0), rendered.frame.camera
    optical = rendered.frame.optical_to_map
    ref = render(scene, cam, optical, VISIBLE, "numpy", cull=False)
    for backend in BACKENDS:
        got = render(scene, cam, optical, VISIBLE, backend)
        assert (got.surface == ref.surface).all()
        np.testing.assert_allclose(got.depth_m, ref.depth_m, equal_nan=True)
        assert (got.texels() == ref.texels()).all()


def test_depth_noise_quantises_limits_and_drops_dark_surfaces():
    dark = _wall(2.0, half=0.2, depth_valid=False, color=(5, 5, 5))
    far = _wall(7.0)
    hits = render(PackedScene.pack([dark, far]), CAMERA, _optical())
    depth = depth_image(hits, np.random.default_rng(1))  # the built-in basic model
    assert depth[24, 32] == 0  # a dark surface gives no reading
    assert depth[0, 0] == 0  # 7 m is beyond the 6 m range
    near = render(PackedScene.pack([_wall(1.0)]), CAMERA, _optical())
    mm = depth_image(near, np.random.default_rng(1)).astype(float)
    assert np.abs(mm - 1000).max() < 10  # ~3 mm disparity steps at 1 m
    assert len(np.unique(mm)) <= 8


# ------------------------------------------------------------------------- the detectors


@pytest.fixture(scope="module")
def mini() -> SensorLevelSim:
    return SensorLevelSim(load_scenario(str(MINI)))


def _truth(sim: SensorLevelSim, name: str, ftype: str) -> np.ndarray:
    thing = next(t for t in sim.arena.things if t.name == name)
    return np.array(next(f.position for f in thing.features if f.feature_type == ftype))


def test_the_real_detectors_find_face_hole_qr_and_heat_on_rendered_frames(mini):
    kinect = mini.render_frame(0.0, 0, 0)
    found = {d.batch.feature_type: d for d in run_detections(mini.detectors["kinect"],
                                                             kinect.frame)
             if d.batch.features}
    faces = [np.array(f.position) for f in found["face"].batch.features]
    assert min(np.linalg.norm(p - _truth(mini, "Person 1", "face")) for p in faces) < 0.1
    holes = [np.array(f.position) for f in found["hole"].batch.features]
    assert min(np.linalg.norm(p - _truth(mini, "Hole 1", "hole")) for p in holes) < 0.05
    assert [f.text for f in found["qr"].batch.features] == ["mini-qr"]
    thermal = mini.render_frame(0.0, 0, 1)
    (heat,) = run_detections(mini.detectors["thermal"], thermal.frame)
    labels = {mini._label(thermal, "heat", b, None)["id"] for b in heat.blobs}
    assert {"Person 1/heat/1", "Hole 1/heat/1"} <= labels
    # The default profile's heat detector segments everything warmer than ambient: the
    # radiator is one blob at its 60 °C (the thesis' 25-50 °C would not see it at all).
    radiator = [f for b, f in zip(heat.blobs, heat.batch.features, strict=True)
                if "Radiator" in mini._label(thermal, "heat", b, None)["id"]]
    assert len(radiator) == 1 and radiator[0].temperature_max_c == pytest.approx(60.0, abs=1.5)


def test_ground_truth_frames_count_what_was_visible_and_found(mini):
    kinect = mini.render_frame(0.0, 0, 0)
    visible = {f.id for f in mini.visible(kinect, "face")}
    assert visible == {"Person 1/face/0"}
    # Turned away from the arena, the robot sees none of them.
    turned = mini.scenario.model_copy(
        update={"robots": (mini.scenario.robots[0].model_copy(update={"yaw_deg": 180.0}),)}
    )
    away = SensorLevelSim(turned)
    assert away.visible(away.render_frame(0.0, 0, 0), "face") == []


def test_ideal_sensor_level_finds_the_hole_and_the_big_qr_code():
    sc = load_scenario("ideal").model_copy(update={"duration": 0.7})
    sim = SensorLevelSim(sc)
    messages = [i.message for i in sim.inputs() if i.message is not None]
    assert {m["feature_type"] for m in messages} == {"face", "hole", "qr", "heat"}
    truth = sim.ground_truth
    labels = [lab for fr in truth["frames"] for lab in fr["labels"]]
    assert {"id": "Person 1/hole/1", "feature": "hole", "source": "object"} in labels
    assert {"id": "QR Code Sheet 1/qr/0", "feature": "qr_big", "source": "object"} in labels
    assert [o["type"] for o in truth["objects"]] == ["victim", "qr_code"]


# ------------------------------------------------------------------------- scenario files


def _mini_data() -> dict:
    import yaml

    return yaml.safe_load(MINI.read_text())


def test_arena_errors_name_the_file_and_the_key():
    data = _mini_data()
    data["arena"]["walls"][0]["openings"][0]["at"] = 9.0
    with pytest.raises(ScenarioError, match=r"mini\.yaml: arena\.walls\.0.*openings\.0\.at = 9"):
        scenario_from_mapping(data, source="mini.yaml")
    data = _mini_data()
    data["arena"]["victims"][0]["hole"] = "Hole 9"
    with pytest.raises(ScenarioError, match=r"victims\.0\.hole = 'Hole 9': no opening"):
        scenario_from_mapping(data, source="mini.yaml")
    data = _mini_data()
    data["arena"]["decoys"][0]["kind"] = "lamp"
    with pytest.raises(ScenarioError, match=r"arena\.decoys\.0\.kind"):
        scenario_from_mapping(data, source="mini.yaml")
    data = _mini_data()
    data["arena"]["qr_sheets"][0]["codes"][0]["feature"] = "qr_tiny"
    with pytest.raises(ScenarioError, match=r"qr_sheets\.0\.codes\.0.*'qr_tiny' is not in"):
        SensorLevelSim(scenario_from_mapping(data, source="mini.yaml"))


def test_a_scenario_without_an_arena_cannot_run_at_sensor_level():
    with pytest.raises(ScenarioError, match="no arena"):
        SensorLevelSim(load_scenario("ideal").model_copy(update={"arena": None}))


def test_moving_parts_move():
    data = _mini_data()
    data["arena"]["victims"][0]["limb_motion"] = {"amplitude_m": 0.1, "frequency_hz": 1.0}
    data["arena"]["decoys"].append({"name": "Curtain", "kind": "curtain",
                                    "position": [1.7, 1.0, 0.6]})
    sim = SensorLevelSim(scenario_from_mapping(data, source="mini.yaml"))
    arm0, curtain0 = sim.arena.surfaces(0.0)[-2:]
    arm1 = sim.arena.surfaces(0.25)[-2]  # a quarter period of 1 Hz: the arm is up
    curtain1 = sim.arena.surfaces(0.5)[-1]  # ... of the curtain's default 0.5 Hz
    assert arm1.corner[2] - arm0.corner[2] == pytest.approx(0.1)
    assert math.dist(curtain0.corner, curtain1.corner) == pytest.approx(0.05)


# ------------------------------------------------------------------------- end to end


def test_run_sensor_level_end_to_end_with_a_bag(tmp_path):
    out, bag = tmp_path / "run", tmp_path / "bag"
    proc = subprocess.run(
        # the thesis' rules (the default profile: the next test)
        [*CMD, "run", str(MINI), "--sensor-level", "--out", str(out), "--write-bag", str(bag),
         "--profile", "thesis"],
        capture_output=True, text=True, timeout=300, cwd=tmp_path,
    )
    assert proc.returncode == 0, proc.stderr
    assert "Objects found vs ground truth" in proc.stdout
    objects = json.loads((out / "objects.json").read_text())["objects"]
    assert {o["type"] for o in objects} >= {"victim", "heated_hole", "qr_code"}
    evaluation = json.loads((out / "evaluation.json").read_text())
    assert evaluation["sensor_level"]["frames_rendered"] == 4 + 8
    rates = {r["feature"]: r for r in evaluation["detection_rates"]}
    assert rates["face"]["TP"] == 4 and rates["qr"]["TP"] == 4
    truth = json.loads((out / "ground_truth.json").read_text())
    assert truth["level"] == "sensor" and truth["false_features"][0]["name"] == "Radiator"

    from rosbags.highlevel import AnyReader

    with AnyReader([bag]) as reader:
        topics = {c.topic: c for c in reader.connections}
        assert {"/tf", "/tf_static", "/kinect/color/image_raw", "/kinect/depth/image_raw",
                "/kinect/color/camera_info", "/thermal/thermal/image_raw"} <= set(topics)
        static_qos = topics["/tf_static"].ext.offered_qos_profiles  # ros2 bag play latches it
        assert [q.durability.name for q in static_qos] == ["TRANSIENT_LOCAL"]
        counts = {t: c.msgcount for t, c in topics.items()}
        assert counts["/kinect/depth/image_raw"] == 4 and counts["/thermal/thermal/image_raw"] == 8
        conn = topics["/kinect/depth/image_raw"]
        _, _, raw = next(reader.messages(connections=[conn]))
        msg = reader.deserialize(raw, conn.msgtype)
        assert (msg.width, msg.height, msg.encoding) == (640, 480, "16UC1")
        depth = np.frombuffer(msg.data, np.uint16).reshape(480, 640)
        assert 1200 < np.median(depth[depth > 0]) < 2000

    # the simulator's own bag replays with the default config (its topics are defaults),
    # and its stream, which starts at stamp 0, shows progress from 0 to its end
    replayed = subprocess.run([*CMD, "replay", str(bag), "--out", str(tmp_path / "replay"),
                               "--no-mcap"], capture_output=True, text=True, timeout=300)
    assert replayed.returncode == 0, replayed.stderr
    assert re.search(r"\b4 rgbd, 8 thermal frames\b", replayed.stdout), replayed.stdout
    from victimfusion import load_config
    from victimfusion.runtime.events import Progress
    from victimfusion.runtime.recording import Recording, RecordingSource

    with Recording(bag) as rec:
        done = [p.done for item in RecordingSource(rec, load_config())
                if (p := item.event(Progress)) is not None]
    assert done[0] < 0.5 and done == sorted(done) and done[-1] > 1.0


def test_run_sensor_level_with_the_default_profile_keeps_the_victim_whole(tmp_path):
    # Regression: the thermal camera puts the person's heat on the wall 0.45 m behind
    # the face (ray casting, 4.1.2). With one metre value the two were split into a face
    # and a heat source; the Mahalanobis cost takes the blob's large radius (its
    # placement's uncertainty) into account and fuses them. The QR sheet is a QR code,
    # not a heat source: the heat seen at its place belongs to the person's blob.
    out = tmp_path / "run"
    proc = subprocess.run(
        [*CMD, "run", str(MINI), "--sensor-level", "--out", str(out), "-q"],
        capture_output=True, text=True, timeout=300, cwd=tmp_path,
    )
    assert proc.returncode == 0, proc.stderr
    objects = json.loads((out / "objects.json").read_text())["objects"]
    types = sorted(o["type"] for o in objects)
    # the radiator (60 C, found whole by the default profile's warm segmentation) is a
    # heat source, no person
    assert types == ["heat_source", "heated_hole", "qr_code", "victim"], objects
    (radiator,) = [o for o in objects if o["type"] == "heat_source"]
    assert math.dist(radiator["position"][:2], (1.78, -1.2)) < 0.4
    (victim,) = [o for o in objects if o["type"] == "victim"]
    assert {t.rpartition("/")[0] for t in victim["tracks"]} == {"face", "heat"}
    assert math.dist(victim["position"], (1.3, 0.0, 0.55)) < 0.2
    (sheet,) = [o for o in objects if o["type"] == "qr_code"]
    assert sheet["scores"]["qr_code"] > 0.8
    evaluation = json.loads((out / "evaluation.json").read_text())
    assert evaluation["victims"]["false_victims"] == 0
    assert evaluation["victims"]["missed_victims"] == 0


def test_run_sensor_level_of_a_scenario_without_arena_fails_cleanly(tmp_path):
    import yaml

    data = _mini_data()
    del data["arena"]
    no_arena = tmp_path / "no-arena.yaml"
    no_arena.write_text(yaml.safe_dump(data))
    proc = subprocess.run(
        [*CMD, "run", str(no_arena), "--sensor-level", "--out", str(tmp_path / "o")],
        capture_output=True, text=True, timeout=120,
    )
    assert proc.returncode == 2
    assert "no arena" in proc.stderr


def test_celsius_of_the_heated_hole_is_in_the_thermal_image(mini):
    thermal = mini.render_frame(0.0, 0, 1).frame.thermal
    assert thermal.max() >= celsius_to_raw(39.0)  # the 40 °C pad, slightly blurred


def test_camera_info_yaml_and_a_plugged_in_depth_noise(tmp_path):
    calib = tmp_path / "kinect.yaml"
    calib.write_text(
        "image_width: 320\nimage_height: 240\ncamera_name: kinect\n"
        "camera_matrix: {rows: 3, cols: 3, data: [290, 0, 159.5, 0, 290, 119.5, 0, 0, 1]}\n"
    )
    data = _mini_data()
    kinect = data["robots"][0]["sensors"][0]
    kinect["camera_info"] = str(calib)
    kinect["depth_noise"] = {"model": "victimfusion.sim.sensors:ideal_depth"}
    sim = SensorLevelSim(scenario_from_mapping(data, source="mini.yaml"))
    frame = sim.render_frame(0.0, 0, 0).frame
    assert frame.color.shape == (240, 320, 3) and frame.camera.fx == 290
    # The person's face plane is 1.3 m ahead of the camera: exact millimetres, no noise.
    assert frame.depth[100:140, 150:170].min() == 1300
    data["robots"][0]["sensors"][0]["depth_noise"] = {"model": "nowhere:noise"}
    with pytest.raises(ScenarioError, match=r"robots\.0\.sensors\.0\.depth_noise\.model"):
        SensorLevelSim(scenario_from_mapping(data, source="mini.yaml"))


def test_boxes_leave_out_their_open_sides_and_ramps_rise():
    from victimfusion.sim.arena import Arena, ArenaSpec

    spec = ArenaSpec.model_validate({
        "boxes": [{"min": [1, 1, 0], "max": [2, 2, 1], "open": ["top", "-x"]}],
        "ramps": [{"start": [3, 0], "end": [5, 0], "width": 1.0, "rise": 0.5}],
    })
    arena = Arena(spec, (0, -2, 6, 3))
    parts = [s.part for s in arena.surfaces(0.0)]
    assert sorted(p for p in parts if p.startswith("box")) == [
        "box +x", "box +y", "box -y", "box bottom"]
    (ramp,) = [s for s in arena.surfaces(0.0) if s.part == "ramp"]
    z = sorted(c[2] for c in ramp.corners())
    assert z == pytest.approx([0.0, 0.0, 0.5, 0.5])
    # A camera 1 m above the ramp's middle, looking straight down, sees it at 0.75 m.
    down = Transform(np.array([4.0, 0.0, 1.0]),
                     np.array([0.0, math.sin(math.pi / 4), 0.0, math.cos(math.pi / 4)]))
    hits = render(PackedScene.pack(arena.surfaces(0.0)), CAMERA, down.compose(OPTICAL_TO_BODY))
    assert hits.depth_m[24, 32] == pytest.approx(1.0 - 0.25, abs=0.02)


def test_a_face_on_a_poster_is_a_persistent_false_face():
    data = _mini_data()
    data["arena"]["decoys"].append({"name": "Poster", "kind": "poster", "size": [1.3, 1.3],
                                    "position": [1.79, 0.75, 0.7], "yaw_deg": 180})
    sim = SensorLevelSim(scenario_from_mapping(data, source="mini.yaml"))
    kinect = sim.render_frame(0.0, 0, 0)
    labels = [sim._label(kinect, "face", b, None)
              for d in run_detections(sim.detectors["kinect"], kinect.frame)
              if d.batch.feature_type == "face" for b in d.blobs]
    assert {"source": "persistent", "id": "Poster/face/0", "feature": "face"} in labels
    assert {"source": "object", "id": "Person 1/face/0", "feature": "face"} in labels
