"""The depth-camera noise model: quantisation, shadows, dropouts, range; seeded and pure."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from victimfusion.geometry.camera import PinholeCamera
from victimfusion.sim.depth_noise import (
    KINECT,
    STEREO,
    add_depth_noise,
    dark_mask,
    edge_mask,
    noisy_depth_mm,
    quantise_depth,
    shadow_mask,
    speckle_mask,
    to_millimetres,
)

CAMERA = PinholeCamera.from_fov(640, 480, 58.0, name="kinect")


def _step(z: float) -> float:
    """The spacing of the depths a model can report near z."""
    values = np.unique(quantise_depth(np.linspace(z - 0.05, z + 0.05, 4001),
                                      KINECT.quantisation_per_m))
    return float(np.median(np.diff(values)))


@pytest.mark.parametrize(("z", "step_m"), [(1.0, 0.0017), (2.0, 0.0068), (4.0, 0.027)])
def test_kinect_resolution_grows_with_the_square_of_the_distance(z, step_m):
    # Kinect: ~1.5-2 mm at 1 m, ~3 cm at 4 m (Khoshelham & Elberink 2012).
    assert _step(z) == pytest.approx(step_m, rel=0.05)


def test_shadow_band_has_the_width_of_the_disparity_difference():
    depth = np.full((40, 200), 2.5)
    depth[:, 100:150] = 1.25  # a near object
    shadow = shadow_mask(depth, CAMERA.fx, 0.075, "left")
    expected = CAMERA.fx * 0.075 * (1 / 1.25 - 1 / 2.5)  # 17.3 px
    (cols,) = np.nonzero(shadow[20])
    assert cols.max() == 99  # right up to the near object, on its left
    assert len(cols) == pytest.approx(expected, abs=1.0)
    assert not shadow[:, 100:].any()  # the near object and the right side are lit
    right = shadow_mask(depth, CAMERA.fx, 0.075, "right")
    (cols,) = np.nonzero(right[20])
    assert cols.min() == 150 and len(cols) == pytest.approx(expected, abs=1.0)


def test_a_flat_or_sloped_surface_casts_no_shadow():
    rows = np.linspace(1.0, 4.0, 480)[:, None] * np.ones((1, 640))
    assert not shadow_mask(rows, CAMERA.fx, 0.075).any()
    cols = np.ones((480, 1)) * np.linspace(1.0, 4.0, 640)[None, :]
    assert not shadow_mask(cols, CAMERA.fx, 0.075).any()


def test_edges_are_the_pixels_beside_a_step():
    depth = np.full((10, 10), 2.0)
    depth[:, 5:] = 2.3
    edges = edge_mask(depth, 0.04)
    assert edges[:, 4:6].all() and edges.sum() == 20


def test_dark_and_textureless_pixels():
    colour = np.full((50, 50, 3), 120, np.uint8)
    colour[10:20, 10:20] = 10
    rng = np.random.default_rng(0)
    colour[30:, :] = rng.integers(0, 255, (20, 50, 3))
    assert dark_mask(colour, 35).sum() == 100 + int((cv2.cvtColor(colour[30:], cv2.COLOR_BGR2GRAY)
                                                      <= 35).sum())
    flat = dark_mask(colour, None, texture_threshold=2.0)
    assert flat[0:5, 30:].all() and not flat[40:, 20:30].any()


def test_speckle_gives_hundreds_of_small_dropout_areas():
    mask = speckle_mask((480, 640), np.random.default_rng(1), 700.0, 2)
    n, _, stats, _ = cv2.connectedComponentsWithStats(mask.view(np.uint8), connectivity=8)
    assert 150 <= n - 1 <= 215  # ~215 centres, some merge
    assert stats[1:, cv2.CC_STAT_AREA].max() < 60


def test_same_seed_same_frame_other_seed_other_frame():
    depth = np.full((120, 160), 2.0)
    a = noisy_depth_mm(depth, 140.0, seed=3)
    b = noisy_depth_mm(depth, 140.0, seed=3)
    c = noisy_depth_mm(depth, 140.0, seed=4)
    assert a.dtype == np.uint16 and np.array_equal(a, b) and not np.array_equal(a, c)


def test_range_dark_and_specular_pixels_have_no_reading():
    depth = np.full((100, 100), 2.0)
    depth[:, :10] = 0.3  # nearer than the Kinect's minimum
    depth[:, 90:] = 6.0  # beyond its maximum
    colour = np.full((100, 100, 3), 150, np.uint8)
    colour[40:60, 40:60] = 5  # black cloth
    glass = np.zeros((100, 100), bool)
    glass[10:20, 40:60] = True
    model = KINECT.with_(dark_dropout_probability=1.0, speckle_per_megapixel=0.0)
    out = add_depth_noise(depth, 80.0, np.random.default_rng(0), model, colour, glass)
    assert out.dtype == np.float32
    assert np.isnan(out[:, :10]).all() and np.isnan(out[:, 90:]).all()
    assert np.isnan(out[40:60, 40:60]).all() and np.isnan(out[10:20, 40:60]).all()
    assert np.isfinite(out[70:, 20:80]).all()


def test_input_in_millimetres_and_output_back():
    mm = np.full((20, 20), 2000, np.uint16)
    mm[0, 0] = 0
    out = add_depth_noise(mm, 20.0, np.random.default_rng(0), KINECT.with_(speckle_per_megapixel=0))
    assert np.isnan(out[0, 0]) and np.nanmean(out) == pytest.approx(2.0, abs=0.01)
    back = to_millimetres(out)
    assert back[0, 0] == 0 and back.dtype == np.uint16


def test_images_of_another_size_are_refused():
    with pytest.raises(ValueError, match="color_bgr has shape"):
        add_depth_noise(np.ones((10, 10)), 10.0, np.random.default_rng(0),
                        color_bgr=np.zeros((5, 5, 3), np.uint8))


@settings(max_examples=25, deadline=None)
@given(z=st.floats(0.6, 4.0), seed=st.integers(0, 2**16), stereo=st.booleans())
def test_readings_stay_near_the_truth_and_in_range(z, seed, stereo):
    model = STEREO if stereo else KINECT
    depth = np.full((30, 40), z)
    out = add_depth_noise(depth, 50.0, np.random.default_rng(seed), model)
    ok = out[np.isfinite(out)]
    # Within the quantisation step plus five standard deviations of the axial noise.
    bound = model.quantisation_per_m * z * z + 5 * model.sigma_per_m * z * z + 1e-6
    assert np.all(np.abs(ok - z) <= bound)
    assert np.all((ok >= model.min_range_m) & (ok <= model.max_range_m))
