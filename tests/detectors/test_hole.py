"""Hole detection (4.2.3): a recessed box is a hole at the right place, a protruding one is not.

Every test runs on ideal depth and on Kinect-like and stereo-like depth
(dropouts at edges, shadow bands, speckle, quantisation): missing readings are
unknown, never a hole.
"""

from __future__ import annotations

import cv2
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from victimfusion.detectors import Frame, build_detector
from victimfusion.detectors.hole import downscale_depth, find_holes
from victimfusion.geometry.camera import PinholeCamera
from victimfusion.geometry.transforms import Transform
from victimfusion.sim.depth_noise import KINECT, STEREO, add_depth_noise, to_millimetres
from victimfusion.sim.rgbd_scenes import HOLE_FREE, holed_wall, render, scene

from .conftest import noisy


def _hole_detector(**extra):
    return build_detector({"type": "hole", "name": "hole", **extra})


def _tolerance_px(kind: str) -> float:
    # A real camera's shadow band eats ~2 px of one side of a hole at 2 m.
    return 0.6 if kind == "clean" else 2.0


def test_recessed_box_is_a_hole_at_its_place(kinect, box_on_wall, depth_kind):
    # A wall 2 m ahead with a 0.3 m recess, 40x40 px around pixel (400, 200).
    depth = box_on_wall(kinect, wall_m=2.0, box_m=2.3, center_px=(400, 200), half_px=20)
    pose = Transform([1.0, -1.0, 0.4])
    frame = Frame(stamp=0.0, camera=kinect, pose=pose, depth=noisy(depth, kinect, depth_kind))
    result = _hole_detector().process(frame)
    (blob,) = result.blobs
    tol = _tolerance_px(depth_kind)
    assert (blob.u, blob.v) == pytest.approx((399.5, 199.5), abs=tol)
    (feature,) = result.batch.features
    # At the opening (the wall's depth, 2 m), eq. 4.2 then the pose.
    x = 2.0
    y = -(399.5 - kinect.cx) / kinect.fx * 2.0
    z = -(199.5 - kinect.cy) / kinect.fy * 2.0
    assert feature.position == pytest.approx((1.0 + x, -1.0 + y, 0.4 + z), abs=0.01 + tol / 290)
    opening_m = 40 / kinect.fx * 2.0  # 0.139 m
    assert feature.radius == pytest.approx(opening_m / 2, rel=0.1)


def test_inside_position_uses_the_depth_seen_through_the_hole(kinect, box_on_wall, depth_kind):
    depth = box_on_wall(kinect, wall_m=2.0, box_m=2.3, center_px=(320, 240), half_px=20)
    frame = Frame(stamp=0.0, camera=kinect, depth=noisy(depth, kinect, depth_kind))
    (feature,) = _hole_detector(hole_position="inside").detect(frame).features
    assert feature.position[0] == pytest.approx(2.3, abs=0.015)


def test_protruding_box_is_not_a_hole(kinect, box_on_wall, depth_kind):
    depth = box_on_wall(kinect, wall_m=2.0, box_m=1.7, center_px=(400, 200), half_px=20)
    frame = Frame(stamp=0.0, camera=kinect, depth=noisy(depth, kinect, depth_kind))
    assert _hole_detector().detect(frame).features == ()


def test_a_recess_touching_the_border_is_not_enclosed(kinect, box_on_wall, depth_kind):
    depth = box_on_wall(kinect, wall_m=2.0, box_m=2.3, center_px=(20, 240), half_px=20)
    frame = Frame(stamp=0.0, camera=kinect, depth=noisy(depth, kinect, depth_kind))
    assert _hole_detector().detect(frame).features == ()


@pytest.mark.parametrize(("half_px", "found"), [(3, False), (20, True), (150, False)])
def test_metric_size_range(kinect, box_on_wall, half_px, found, depth_kind):
    # 6 px = 0.02 m (too small), 40 px = 0.14 m, 300 px = 1.04 m (too big) at 2 m.
    depth = box_on_wall(kinect, wall_m=2.0, box_m=2.3, center_px=(320, 240), half_px=half_px)
    det = _hole_detector(hole_size_min_m=0.05, hole_size_max_m=0.8, min_area_px=1)
    frame = Frame(stamp=0.0, camera=kinect, depth=noisy(depth, kinect, depth_kind))
    assert bool(det.detect(frame).features) is found


def test_sloped_floor_is_not_a_step(kinect, depth_kind):
    # A plane tilted away from the camera: smooth depth gradient, no enclosed area.
    rows = np.linspace(1.0, 3.0, 480)[:, None] * np.ones((1, 640))
    depth = noisy(np.round(rows * 1000).astype(np.uint16), kinect, depth_kind)
    assert _hole_detector().detect(Frame(stamp=0.0, camera=kinect, depth=depth)).features == ()


def test_invalid_depth_is_never_a_hole(kinect, box_on_wall, depth_kind):
    depth = box_on_wall(kinect, wall_m=2.0, box_m=0.0, center_px=(320, 240), half_px=20)
    depth = noisy(depth, kinect, depth_kind)
    depth[220:260, 300:340] = 0  # the noise model leaves no-reading as no-reading
    assert _hole_detector().detect(Frame(stamp=0.0, camera=kinect, depth=depth)).features == ()


def test_a_patch_enclosed_by_missing_readings_is_not_a_hole(kinect):
    # The thesis' rule "enclosed by strong gradient" with no reading as a step made
    # a hole of this: a valid patch of wall inside a ring of dropouts (a black frame).
    depth = np.full((480, 640), 2000, np.uint16)
    depth[180:300, 260:380] = 0
    depth[200:280, 280:360] = 2000
    assert _hole_detector().detect(Frame(stamp=0.0, camera=kinect, depth=depth)).features == ()
    depth[200:280, 280:360] = 2300  # ...even when it reads deeper: there is no rim to see
    assert _hole_detector().detect(Frame(stamp=0.0, camera=kinect, depth=depth)).features == ()


def test_use_scaling_finds_the_same_hole_in_full_resolution_pixels(kinect, box_on_wall,
                                                                     depth_kind):
    depth = box_on_wall(kinect, wall_m=2.0, box_m=2.3, center_px=(400, 200), half_px=20)
    frame = Frame(stamp=0.0, camera=kinect, depth=noisy(depth, kinect, depth_kind))
    (full,) = _hole_detector().process(frame).blobs
    (half,) = _hole_detector(use_scaling=True).process(frame).blobs
    assert half.u == pytest.approx(full.u, abs=2.0) and half.v == pytest.approx(full.v, abs=2.0)
    assert half.width_px == pytest.approx(full.width_px, abs=4)


CAMERA = PinholeCamera.from_fov(640, 480, 58.0, name="kinect")
SEEDS = range(4)


_NOISY: dict = {}


def _noisy_frames(name: str, model) -> list[Frame]:
    """Frames of a rendered scene as ``model``'s camera measures it, one per seed (cached)."""
    key = (name, model.name)
    if key not in _NOISY:
        sc = holed_wall(CAMERA, wall_m=float(name[5:])) if name.startswith("wall_") else scene(name)
        ideal, colour = render(sc, CAMERA)
        _NOISY[key] = [
            Frame(stamp=float(seed), camera=CAMERA, depth=to_millimetres(add_depth_noise(
                ideal, CAMERA.fx, np.random.default_rng(seed), model, colour)))
            for seed in SEEDS
        ]
    return _NOISY[key]


@pytest.mark.parametrize("use_scaling", [False, True], ids=["full", "half"])
@pytest.mark.parametrize("model", [KINECT, STEREO], ids=["kinect", "stereo"])
@pytest.mark.parametrize("name", HOLE_FREE)
def test_at_most_one_false_hole_per_noisy_frame_of_a_scene_without_holes(name, model,
                                                                        use_scaling):
    det = _hole_detector(use_scaling=use_scaling)
    counts = []
    for frame in _noisy_frames(name, model):
        det.reset()
        counts.append(len(det.detect(frame).features))
    assert max(counts) <= 1, counts


@pytest.mark.parametrize("use_scaling", [False, True], ids=["full", "half"])
@pytest.mark.parametrize("model", [None, KINECT, STEREO], ids=["clean", "kinect", "stereo"])
@pytest.mark.parametrize("wall_m", [2.0, 3.0, 3.8])
def test_the_recesses_of_a_wall_are_found_on_noisy_depth(wall_m, model, use_scaling):
    sc = holed_wall(CAMERA, wall_m=wall_m)
    if model is None:
        ideal = render(sc, CAMERA)[0]
        frames = [Frame(stamp=0.0, camera=CAMERA, depth=to_millimetres(ideal))]
    else:
        frames = _noisy_frames(f"wall_{wall_m}", model)
    det = _hole_detector(use_scaling=use_scaling)
    found = total = 0
    for frame in frames:
        det.reset()
        blobs = det.process(frame).blobs
        for u0, v0, u1, v1 in sc.holes_px:
            found += len([b for b in blobs if u0 <= b.u <= u1 and v0 <= b.v <= v1]) == 1
            total += 1
        assert len(blobs) <= len(sc.holes_px)  # nothing else on the wall is a hole
    # Clean and Kinect: all; stereo at 3 m and beyond (1.4 cm steps, 2 cm noise): most.
    minimum = total if model is not STEREO or wall_m < 2.5 else 0.6 * total
    assert found >= minimum, (found, total)


def test_holes_carry_their_rim_evidence(kinect, box_on_wall):
    depth = box_on_wall(kinect, wall_m=2.0, box_m=2.3, center_px=(320, 240), half_px=20)
    frame = Frame(stamp=0.0, camera=kinect, depth=noisy(depth, kinect, "kinect"))
    (hole,) = find_holes(frame.depth_m, kinect.fx, kinect.fy, 0.03, 0.05, 0.05, 0.8)
    assert hole.inside_m == pytest.approx(2.3, abs=0.01)
    assert hole.surround_m == pytest.approx(2.0, abs=0.01)
    assert hole.rim_fraction > 0.8 and hole.step_fraction > 0.8 and hole.contrast > 10


def test_noisy_frames_have_the_dropouts_of_a_real_camera():
    # The real frames had 190-250 enclosed dropout areas; ours have more.
    for frame in _noisy_frames("office", KINECT):
        n, _ = cv2.connectedComponents((frame.depth == 0).view(np.uint8), connectivity=8)
        assert n - 1 >= 250


def test_downscaling_averages_the_valid_readings():
    depth = np.array([[1.0, 3.0, 2.0, np.nan],
                      [np.nan, 2.0, np.nan, np.nan]], np.float32)
    small = downscale_depth(depth, 2, 1)
    assert small[0, 0] == pytest.approx(2.0)  # mean of 1, 3, 2: the missing one ignored
    assert np.isnan(small[0, 1])  # 1 reading of 4: no reading


@settings(max_examples=20, deadline=None)
@given(z0=st.floats(1.0, 3.5), tilt_u=st.floats(-0.002, 0.002), tilt_v=st.floats(-0.004, 0.004),
       n_dropouts=st.integers(0, 400), seed=st.integers(0, 2**16))
def test_dropouts_on_a_plane_never_make_a_hole(z0, tilt_u, tilt_v, n_dropouts, seed):
    # Whatever the pattern of missing readings, a plane has no hole: no reading is unknown.
    rng = np.random.default_rng(seed)
    vv, uu = np.mgrid[0:240, 0:320]
    depth = (z0 + tilt_u * uu + tilt_v * vv).astype(np.float32)
    mask = np.zeros(depth.shape, np.uint8)
    for u, v, r in zip(rng.integers(0, 320, n_dropouts), rng.integers(0, 240, n_dropouts),
                       rng.integers(0, 12, n_dropouts), strict=True):
        cv2.circle(mask, (int(u), int(v)), int(r), 1, -1)
    depth[mask > 0] = np.nan
    assert find_holes(depth, 288.0, 288.0, 0.03, 0.05, 0.05, 0.8, min_area_px=8) == []


def test_a_recess_near_the_border_but_not_touching_it_is_found_with_its_box(kinect, box_on_wall):
    # Columns 11-50: the wall between it and the image border is a separate area
    # (which touches the border); the recess's own box and centre are exact.
    depth = box_on_wall(kinect, wall_m=2.0, box_m=2.3, center_px=(31, 240), half_px=20)
    (blob,) = _hole_detector().process(Frame(stamp=0.0, camera=kinect, depth=depth)).blobs
    assert (blob.u, blob.v) == pytest.approx((30.5, 239.5))
    assert (blob.width_px, blob.height_px) == (40.0, 40.0)
    assert blob.area_px == 38 * 38  # inside the one-pixel Sobel band of its edge


def _all_candidates(depth: np.ndarray, backend: str, scale: float = 1.0):
    """Every area with a valid rim pixel below it, whatever its evidence (all sums compared)."""
    return find_holes(depth, CAMERA.fx * scale, CAMERA.fy * scale, 0.03, 0.05, 1e-6, 1e6,
                      min_area_px=max(1, round(30 * scale * scale)),
                      surround_width_px=max(1, round(6 * scale)), pixel_scale=scale,
                      min_rim_fraction=1e-9, min_step_fraction=0.0, min_contrast=-1e9,
                      backend=backend)


@pytest.mark.parametrize("model", [KINECT, STEREO], ids=["kinect", "stereo"])
@pytest.mark.parametrize("name", [*HOLE_FREE, "wall_2.0"])
def test_the_compiled_hole_sums_equal_the_numpy_ones(name, model):
    pytest.importorskip("numba")
    for frame in _noisy_frames(name, model)[:2]:
        for scale in (1.0, 0.5):
            depth = frame.depth_m if scale == 1.0 else downscale_depth(frame.depth_m, 320, 240)
            numpy_holes = _all_candidates(depth, "numpy", scale)
            assert len(numpy_holes) > 0
            assert _all_candidates(depth, "numba", scale) == numpy_holes


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), dropout=st.floats(0.0, 0.5))
def test_the_compiled_hole_sums_equal_the_numpy_ones_on_random_depth(seed, dropout):
    pytest.importorskip("numba")
    rng = np.random.default_rng(seed)
    depth = rng.choice([1.0, 1.5, 2.0, 3.0], size=(6, 8)).repeat(10, 0).repeat(10, 1)
    depth = (depth + rng.normal(0.0, 0.002, depth.shape)).astype(np.float32)
    depth[rng.random(depth.shape) < dropout * 0.2] = np.nan
    assert _all_candidates(depth, "numba") == _all_candidates(depth, "numpy")


def test_an_unknown_hole_backend_is_named():
    with pytest.raises(ValueError, match="accepted: auto, numpy, numba"):
        find_holes(np.ones((10, 10), np.float32), 500.0, 500.0, 0.03, 0.05, 0.05, 0.8,
                   backend="cuda")
