"""Heat detection (4.2.6): a 35 °C blob is found and placed by ray casting, an 80 °C one is not."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from victimfusion.detectors import Frame, build_detector
from victimfusion.detectors.heat import temperature_mask
from victimfusion.geometry.grid import OccupancyGrid
from victimfusion.geometry.raycast import GridRayCaster
from victimfusion.geometry.thermal import celsius_to_raw
from victimfusion.geometry.transforms import Transform

POSE = Transform([0.0, 0.0, 0.5])  # 0.5 m above the floor, looking along map x


def _thermal(blobs: list[tuple[float, int, int, int]], blur: bool = True) -> np.ndarray:
    """A 20 °C scene with square blobs (°C, u, v, half size), slightly blurred like optics."""
    celsius = np.full((120, 160), 20.0)
    for temp, u, v, half in blobs:
        celsius[v - half : v + half, u - half : u + half] = temp
    if blur:
        celsius = cv2.GaussianBlur(celsius, (5, 5), 0.8)
    return celsius_to_raw(celsius)  # eq. 4.4


@pytest.fixture
def wall_map() -> GridRayCaster:
    """A free 10x10 m room around the robot with a wall at x = 3 m."""
    data = np.zeros((200, 200), np.int8)  # 5 cm cells, origin (-5, -5)
    data[:, 160] = 100  # x = -5 + 160 * 0.05 = 3.0 m
    return GridRayCaster(OccupancyGrid(data, 0.05, (-5.0, -5.0, 0.0)), floor=0.0, ceiling=2.5)


def test_range_is_compared_in_raw_units():
    raw = celsius_to_raw(np.array([[24.9, 25.0, 35.0, 50.0, 50.1, 80.0]]))
    assert temperature_mask(raw, 25.0, 50.0).tolist() == [[0, 255, 255, 255, 0, 0]]


def test_warm_blob_found_hot_blob_not(thermal_camera):
    image = _thermal([(35.0, 50, 60, 8), (80.0, 120, 60, 8)])
    frame = Frame(stamp=0.0, camera=thermal_camera, pose=POSE, thermal=image)
    result = build_detector({"type": "heat", "name": "heat"}).process(frame)
    (blob,) = result.blobs
    assert (blob.u, blob.v) == pytest.approx((49.5, 59.5), abs=0.6)


def test_warm_blob_is_placed_on_the_wall_by_ray_casting(thermal_camera, wall_map):
    image = _thermal([(35.0, 110, 40, 6)])
    frame = Frame(stamp=0.0, camera=thermal_camera, pose=POSE, thermal=image,
                  raycaster=wall_map, sensor="thermal")
    batch = build_detector({"type": "heat", "name": "heat"}).detect(frame)
    (feature,) = batch.features
    u, v = 109.5, 39.5
    # The ray of eq. 4.6 meets the wall plane x = 3 m (eq. 4.8).
    y = -(u - thermal_camera.cx) / thermal_camera.fx * 3.0
    z = 0.5 - (v - thermal_camera.cy) / thermal_camera.fy * 3.0
    assert feature.position == pytest.approx((3.0, y, z), abs=0.03)
    assert feature.radius == pytest.approx(0.5 * 12 / thermal_camera.fx * 3.0, rel=0.25)
    assert batch.sensor.frame == "thermal"


def test_without_a_map_features_lie_at_the_default_distance(thermal_camera):
    frame = Frame(stamp=0.0, camera=thermal_camera, pose=POSE,
                  thermal=_thermal([(35.0, 80, 60, 6)]))
    det = build_detector({"type": "heat", "name": "heat", "default_distance_m": 1.5})
    (feature,) = det.detect(frame).features
    assert feature.position == pytest.approx((1.5, 0.0, 0.5), abs=0.01)


def test_failed_cast_drops_the_feature_when_asked(thermal_camera):
    unknown = GridRayCaster(OccupancyGrid(np.full((200, 200), -1, np.int8), 0.05, (-5, -5, 0)))
    frame = Frame(stamp=0.0, camera=thermal_camera, pose=POSE,
                  thermal=_thermal([(35.0, 80, 60, 6)]), raycaster=unknown)
    det = build_detector({"type": "heat", "name": "heat", "default_distance_m": None})
    assert det.detect(frame).features == ()


def test_thermal_image_must_be_16_bit(thermal_camera):
    from victimfusion.errors import DetectorError

    with pytest.raises(DetectorError, match=r"thermal image: dtype uint8 with shape \(120, 160\)"):
        Frame(stamp=0.0, camera=thermal_camera, thermal=np.zeros((120, 160), np.uint8))


class _OneRayAtATime:
    """A map that only answers single casts (any RayCaster of the protocol)."""

    def __init__(self, caster: GridRayCaster) -> None:
        self._caster = caster

    def cast(self, start, direction, max_range):
        return self._caster.cast(start, direction, max_range)


def _room_with_gaps() -> GridRayCaster:
    """A wall at x = 3 m with a gap into unexplored space and a low box in front."""
    data = np.zeros((200, 200), np.int8)
    data[:, 160] = 100
    data[90:100, 160] = -1  # a stretch of the wall never mapped
    data[90:100, 161:] = -1
    data[115:120, 130:134] = 100  # a box at x = 1.5..1.7 m, y = 0.75..1.0 m
    return GridRayCaster(OccupancyGrid(data, 0.05, (-5.0, -5.0, 0.0)), floor=0.0, ceiling=2.5)


@pytest.mark.parametrize("default_distance_m", [2.0, None])
@pytest.mark.parametrize("pose", [POSE, Transform([0.0, 0.0, 0.5], [0, 0, 0.2588, 0.9659]),
                                  Transform([0.0, 0.0, 3.0])],  # above the ceiling: casts fail
                         ids=["ahead", "turned", "above-ceiling"])
def test_batched_cast_places_every_blob_as_single_casts_do(thermal_camera, pose,
                                                           default_distance_m):
    blobs = [(35.0, u, v, 4) for u, v in ((15, 20), (60, 60), (80, 95), (110, 40), (145, 100),
                                          (40, 100), (125, 15))]
    image = _thermal(blobs, blur=False)
    caster = _room_with_gaps()
    det = build_detector({"type": "heat", "name": "heat", "default_distance_m": default_distance_m})
    batched = det.process(Frame(stamp=0.0, camera=thermal_camera, pose=pose, thermal=image,
                                raycaster=caster))
    det.reset()
    single = det.process(Frame(stamp=0.0, camera=thermal_camera, pose=pose, thermal=image,
                               raycaster=_OneRayAtATime(caster)))
    above_ceiling = pose.position[2] > 2.5
    least = 7 if default_distance_m else (0 if above_ceiling else 1)
    assert len(batched.blobs) == len(single.blobs) >= least
    assert batched.blobs == single.blobs
    for a, b in zip(batched.batch.features, single.batch.features, strict=True):
        assert a.position == pytest.approx(b.position, abs=1e-12)
        assert a.radius == pytest.approx(b.radius, abs=1e-12)


def test_a_blob_carries_its_mean_and_maximum_temperature_eq_4_5(thermal_camera):
    # A 60 C radiator and a 34 C body: eq. 4.5 over each blob's pixels in the range
    image = _thermal([(34.0, 40, 60, 8), (45.0, 120, 60, 8)], blur=False)
    image[60, 121] = celsius_to_raw(47.5)
    frame = Frame(stamp=0.0, camera=thermal_camera, pose=POSE, thermal=image)
    batch = build_detector({"type": "heat", "name": "heat"}).detect(frame)
    body, warm = sorted(batch.features, key=lambda f: f.position[1], reverse=True)
    assert body.temperature_c == pytest.approx(34.0) and body.temperature_max_c == 34.0
    assert warm.temperature_max_c == pytest.approx(47.5)
    assert warm.temperature_c == pytest.approx((45.0 * 255 + 47.5) / 256, abs=0.01)
    radiator = _thermal([(60.0, 80, 60, 8)], blur=False)
    hot = {"type": "heat", "name": "hot", "temperature_max_c": 80.0}
    (feature,) = build_detector(hot).detect(
        Frame(stamp=0.0, camera=thermal_camera, pose=POSE, thermal=radiator)
    ).features
    assert feature.temperature_c == pytest.approx(60.0)
