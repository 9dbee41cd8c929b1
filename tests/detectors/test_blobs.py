"""The shared mask → blobs step (4.2.1): opening, closing, segmentation, minimum area."""

from __future__ import annotations

import numpy as np
import pytest

from victimfusion.detectors import Blob, mask_to_blobs
from victimfusion.detectors.blobs import rescale_blobs


def test_blob_centre_size_and_area():
    mask = np.zeros((100, 120), np.uint8)
    mask[20:40, 30:70] = 255  # 40 wide, 20 high
    (blob,) = mask_to_blobs(mask, min_area_px=10)
    assert blob.u == pytest.approx(49.5)
    assert blob.v == pytest.approx(29.5)
    assert (blob.width_px, blob.height_px, blob.area_px) == (40, 20, 800)


def test_min_area_drops_small_areas_and_largest_comes_first():
    mask = np.zeros((100, 100), np.uint8)
    mask[10:20, 10:20] = 255  # 100 px
    mask[50:80, 50:80] = 255  # 900 px
    mask[5:8, 90:93] = 255  # 9 px
    blobs = mask_to_blobs(mask, min_area_px=50)
    assert [b.area_px for b in blobs] == [900, 100]


def test_opening_removes_speckle_and_closing_merges_nearby_areas():
    rng = np.random.default_rng(1)
    mask = np.zeros((100, 100), np.uint8)
    mask[rng.integers(0, 30, 60), rng.integers(0, 100, 60)] = 255  # speckle above the areas
    mask[40:60, 20:39] = 255
    mask[40:60, 41:60] = 255  # a 2 px gap
    assert len(mask_to_blobs(mask, min_area_px=1)) > 2
    blobs = mask_to_blobs(mask, min_area_px=1, opening_px=3, closing_px=5)
    assert len(blobs) == 1
    assert blobs[0].width_px == 40


def test_rescale_maps_pixel_centres_back_to_full_resolution():
    (blob,) = rescale_blobs([Blob(u=9.5, v=4.5, width_px=10, height_px=6, area_px=60)], 0.5, 0.5)
    assert (blob.u, blob.v) == (19.5, 9.5)
    assert (blob.width_px, blob.height_px, blob.area_px) == (20, 12, 240)


@pytest.mark.parametrize("size_px", [2, 3, 4, 5])
def test_morphology_does_not_shift_areas(size_px):
    mask = np.zeros((60, 60), np.uint8)
    mask[20:40, 10:30] = 255
    (blob,) = mask_to_blobs(mask, min_area_px=1, opening_px=size_px, closing_px=size_px)
    assert (blob.u, blob.v) == pytest.approx((19.5, 29.5), abs=0.05)
