"""Scenario files of the victim simulator (thesis 5.6): one YAML file, validated on load.

The thesis' ``victim_simulation`` node takes its world from an occupancy
grid, its robots (position, orientation, radius, view distance and view
angle), its ``SimFeatureType``/``SimObjectType`` definitions and its objects
from a launch file. Here that launch file is a scenario: a YAML mapping
validated with pydantic. Any problem raises
:class:`~victimfusion.errors.ScenarioError` naming the file, the key and the
value, e.g. ``arena.yaml: robots.0.waypoints.1.speed = -1: Input should be
greater than 0``.

The built-in scenarios (``ideal``, ``long-distance``, ``moving-robot``)
reproduce the tests of thesis chapter 6 (6.1, 6.2, 6.3) and ship as package
data in ``victimfusion/sim/scenarios/``.
"""

from __future__ import annotations

import math
from importlib import resources
from pathlib import Path
from typing import Annotated, Any, Literal

import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from ..errors import ScenarioError
from ..messages import TYPE_NAME_PATTERN
from ..settings.types import Integer, Number, load_yaml
from ..validation import describe_validation_error
from .arena import ArenaSpec
from .life_signs import LifeSensorSpec, LifeSignsSpec
from .motion import MotionSpec

__all__ = [
    "BUILTIN_SCENARIOS",
    "FalseFeatureSpec",
    "MapSpec",
    "ObjectSpec",
    "RobotSpec",
    "Scenario",
    "SensorSpec",
    "builtin_path",
    "load_scenario",
    "scenario_from_mapping",
]

#: Names of the built-in scenarios and the thesis test each reproduces.
BUILTIN_SCENARIOS: dict[str, str] = {
    "ideal": "6.1 Test Under Ideal Conditions",
    "long-distance": "6.2 Long Distance Test",
    "moving-robot": "6.3 Moving Robot Test",
    "hidden-victim": "7.1 A victim behind a wall, heard and smelled (CO2, microphones)",
    "walking-victim": "7.1 Moving victims (a victim walking past the robot)",
}

#: Every number of a scenario is bounded before the simulation starts, so a
#: valid scenario can neither crash the simulator nor run for hours.
MAX_COORD_M = 1.0e4  # a building, not a continent
MAX_SIZE_M = 1.0e3  # radii, ranges, noise
MIN_RADIUS_M = 1.0e-3
MAX_DURATION_S = 1.0e5  # 28 hours of mission
MIN_SPEED_M_S = 1.0e-3
MAX_SPEED_M_S = 100.0
MAX_CLUTTER_RATE = 1000.0  # false features per frame
#: Frames (sensor ticks) and clutter features a whole scenario may simulate.
MAX_FRAMES = 1_000_000
MAX_CLUTTER_FEATURES = 5_000_000
MAX_AUDIO_SAMPLES = 2.0e8  # about 3.5 h of one 16 kHz microphone

Coord = Annotated[Number, Field(ge=-MAX_COORD_M, le=MAX_COORD_M)]
Size = Annotated[Number, Field(ge=0.0, le=MAX_SIZE_M)]
Radius = Annotated[Number, Field(ge=MIN_RADIUS_M, le=MAX_SIZE_M)]
Angle = Annotated[Number, Field(ge=-36000.0, le=36000.0)]
Vec2 = tuple[Coord, Coord]
Vec3 = tuple[Coord, Coord, Coord]
Sigma3 = tuple[Size, Size, Size]  # standard deviations per axis (x, y, z) in metres, each >= 0
Rate = Annotated[Number, Field(ge=0.0, le=1.0)]  # a factor on a detection probability


class _Spec(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False)


def _check_sigma(value: tuple[float, ...], name: str) -> None:
    if any(s < 0.0 for s in value):
        raise ValueError(f"{name} must be >= 0 per axis")


# ------------------------------------------------------------------------------ world


class WallSpec(_Spec):
    """A wall: a segment of ``thickness`` metres from ``start`` to ``end`` (x, y in ``map``)."""

    start: Vec2
    end: Vec2
    thickness: Number = Field(default=0.1, gt=0.0, le=MAX_SIZE_M)


class MapSpec(_Spec):
    """The 2D world (5.6: "uses [the OccupancyGrid] as the 2d world of the simulation").

    Either ``file`` (a ROS ``map_server`` YAML, relative to the scenario file)
    or ``walls`` rasterised into a grid of ``resolution`` metres covering
    ``bounds`` (x_min, y_min, x_max, y_max). ``floor``/``ceiling`` are the
    planes of the 2D ray casting (4.1.2).
    """

    file: str | None = None
    resolution: Number = Field(default=0.05, gt=0.0, le=1.0)
    bounds: tuple[Coord, Coord, Coord, Coord] | None = None
    walls: tuple[WallSpec, ...] = ()
    floor: Coord = -0.05
    ceiling: Coord = 2.5

    @model_validator(mode="after")
    def _one_source(self) -> MapSpec:
        if self.file is not None and self.walls:
            raise ValueError("give either file or walls, not both")
        if self.file is None and self.bounds is None:
            raise ValueError("a map of walls needs bounds [x_min, y_min, x_max, y_max]")
        if self.bounds is not None:
            x0, y0, x1, y1 = self.bounds
            if not (x1 > x0 and y1 > y0):
                raise ValueError("bounds must be [x_min, y_min, x_max, y_max] with max > min")
            if (x1 - x0) * (y1 - y0) / self.resolution**2 > 4e7:
                raise ValueError("the grid would have more than 40 million cells")
        if not self.floor < self.ceiling:
            raise ValueError("floor must be below ceiling")
        return self


# ------------------------------------------------------------------------------ types


class SimFeatureTypeSpec(_Spec):
    """A ``SimFeatureType`` (5.6): a name for the tables, mapped to a config feature type.

    Several simulated types may map to one config type (the big and the small
    QR code of Table 6.1 are both found by the one QR detector).
    """

    type: str = Field(pattern=TYPE_NAME_PATTERN)
    label: str | None = None


class ObjectFeatureSpec(_Spec):
    """One feature of a ``SimObjectType`` (5.6): detection probability, radius and noise.

    ``offset`` is the feature's place relative to the object (rotated by the
    object's ``yaw_deg``). ``sigma`` is the position noise per axis and
    ``radius_sigma`` the radius noise (Tables 6.2, 6.6, 6.11), in metres.

    Harder, optional (not in the thesis' scenarios): ``angle_rates`` maps the
    view angle in degrees (between the surface and the view direction, 90 =
    frontal; Table 6.15) to a factor on ``probability``, used when the
    object (or false feature) has a ``facing_deg``; ``range_rates`` maps the
    distance from the sensor in metres to a factor. Both interpolate
    linearly and hold their end values.
    """

    feature: str
    probability: Number = Field(ge=0.0, le=1.0)
    radius: Radius
    sigma: Sigma3 = (0.0, 0.0, 0.0)
    radius_sigma: Size = 0.0
    offset: Vec3 = (0.0, 0.0, 0.0)
    text: str | None = None
    angle_rates: dict[Number, Rate] = Field(default_factory=dict)
    range_rates: dict[Number, Rate] = Field(default_factory=dict)
    # Physical attributes the sensor measures (optional, not in the thesis): the
    # blob's mean temperature in C (a body 28-38, a radiator 60) and the metric
    # size in metres (a face 0.15-0.22; a poster's print or a wood-grain face
    # another), each with its per-detection noise.
    temperature_c: Number | None = Field(default=None, ge=-100.0, le=1000.0)
    temperature_sigma: Number = Field(default=0.0, ge=0.0, le=100.0)
    size_m: Number | None = Field(default=None, gt=0.0, le=MAX_SIZE_M)
    size_sigma: Size = 0.0

    @model_validator(mode="after")
    def _sigmas(self) -> ObjectFeatureSpec:
        _check_sigma(self.sigma, "sigma")
        return self


class SimObjectTypeSpec(_Spec):
    """A ``SimObjectType`` (5.6): its features and the config object type it should be found as."""

    type: str = Field(pattern=TYPE_NAME_PATTERN)
    features: tuple[ObjectFeatureSpec, ...] = Field(min_length=1)
    #: CO2 and a voice for the robots' life sensors (thesis 7.1; sim/life_signs.py).
    life_signs: LifeSignsSpec | None = None


class ObjectSpec(_Spec):
    """A ``SimObject`` placed in the world; ``position`` z is its height above the floor.

    ``probability`` overrides the detection probability of some of its
    features by simulated type (e.g. the heating pad that switched itself off
    in 6.3), ``texts`` the decoded text of its QR-like features.
    """

    name: str | None = None
    type: str
    position: Vec3
    yaw_deg: Angle = 0.0
    # The direction (map yaw, degrees) the object's surface faces, for angle_rates.
    facing_deg: Number | None = None
    probability: dict[str, Number] = Field(default_factory=dict)
    texts: dict[str, str] = Field(default_factory=dict)
    # A moving victim (7.1): walking/crawling along a path, or waving a limb in place.
    motion: MotionSpec | None = None

    @model_validator(mode="after")
    def _probabilities(self) -> ObjectSpec:
        for key, p in self.probability.items():
            if not 0.0 <= p <= 1.0:
                raise ValueError(f"probability.{key} = {p}: must be in [0, 1]")
        return self


# ------------------------------------------------------------------------------ robots


class SensorSpec(_Spec):
    """A sensor of a ``SimRobot`` (5.6: view distance and view angle) and its detectors.

    The sensor ticks ``rate_hz`` times per second; each tick every detector
    (a config feature type) emits one FeatureBatch, empty ones included.
    ``p_seen``/``p_unseen`` (4.3.2) travel in its batches; ``p_seen_by`` and
    ``p_unseen_by`` override them per detector. ``bias`` (metres, map
    frame) is added to every feature the sensor's detectors report: a
    calibration error that noise does not average away.
    """

    name: str = Field(min_length=1)
    rate_hz: Number = Field(gt=0.0, le=1000.0)
    view_distance: Number = Field(gt=0.0, le=MAX_SIZE_M)
    view_angle_deg: Number = Field(gt=0.0, lt=180.0)
    v_fov_deg: Number = Field(default=45.0, gt=0.0, lt=180.0)
    min_range: Size = 0.0
    height: Coord = 0.5
    mount: Vec2 = (0.0, 0.0)
    yaw_deg: Angle = 0.0
    p_seen: Number = Field(default=0.7, gt=0.0, lt=1.0)
    p_unseen: Number = Field(default=0.4, gt=0.0, lt=1.0)
    p_seen_by: dict[str, Number] = Field(default_factory=dict)
    p_unseen_by: dict[str, Number] = Field(default_factory=dict)
    detectors: tuple[str, ...] = Field(min_length=1)
    bias: Vec3 = (0.0, 0.0, 0.0)
    # The sensor-level run (``--sensor-level``) renders images for this sensor:
    images: Literal["rgbd", "thermal"] | None = None
    camera_info: str | None = None
    resolution: tuple[Integer, Integer] | None = None
    pitch_deg: Number = Field(default=0.0, ge=-90.0, le=90.0)
    depth_noise: dict[str, Any] = Field(default_factory=lambda: {"model": "kinect"})

    @property
    def image_kind(self) -> str:
        """``thermal`` or ``rgbd``: the images the sensor-level run renders for this sensor.

        Default: ``thermal`` when the sensor's only detector is ``heat``.
        """
        if self.images is not None:
            return self.images
        return "thermal" if set(self.detectors) == {"heat"} else "rgbd"

    @model_validator(mode="after")
    def _ranges(self) -> SensorSpec:
        if self.min_range >= self.view_distance:
            raise ValueError("min_range must be below view_distance")
        if self.resolution is not None and not all(1 <= n <= 8192 for n in self.resolution):
            raise ValueError(f"resolution = {list(self.resolution)}: width and height in 1..8192")
        if not isinstance(self.depth_noise.get("model", "kinect"), str):
            raise ValueError(
                "depth_noise.model must be a name (kinect, stereo, basic, ideal or module:function)"
            )
        for name, table in (("p_seen_by", self.p_seen_by), ("p_unseen_by", self.p_unseen_by)):
            for key, p in table.items():
                if not 0.0 < p < 1.0:
                    raise ValueError(f"{name}.{key} = {p}: must be in (0, 1)")
                if key not in self.detectors:
                    raise ValueError(f"{name}.{key}: not one of this sensor's detectors")
        for detector in self.detectors:
            p_seen, p_unseen = self.probabilities(detector)
            if not p_seen > p_unseen:
                raise ValueError(
                    f"detector {detector!r}: p_seen ({p_seen}) must be above p_unseen "
                    f"({p_unseen}) (eq. 4.19)"
                )
        return self

    def probabilities(self, feature_type: str) -> tuple[float, float]:
        """(P_seen, P_unseen) of this sensor's detector of ``feature_type`` (eq. 4.20)."""
        return (
            self.p_seen_by.get(feature_type, self.p_seen),
            self.p_unseen_by.get(feature_type, self.p_unseen),
        )


class WaypointSpec(_Spec):
    """Drive to ``position`` at ``speed`` m/s, then stand for ``dwell`` s facing ``yaw_deg``."""

    position: Vec2
    speed: Number = Field(default=0.3, ge=MIN_SPEED_M_S, le=MAX_SPEED_M_S)
    dwell: Number = Field(default=0.0, ge=0.0, le=MAX_DURATION_S)
    yaw_deg: Angle | None = None


def _path_seconds(robot: RobotSpec) -> float:
    """How long a robot's waypoints take: driving at their speeds plus dwelling."""
    total, here = 0.0, robot.position
    for wp in robot.waypoints:
        total += math.dist(here, wp.position) / wp.speed + wp.dwell
        here = wp.position
    return total


class RobotSpec(_Spec):
    """A ``SimRobot`` (5.6): start pose, radius, sensors and an optional path."""

    name: str = "robot"
    position: Vec2
    yaw_deg: Angle = 0.0
    radius: Number = Field(default=0.3, gt=0.0, le=MAX_SIZE_M)
    sensors: tuple[SensorSpec, ...] = Field(min_length=1)
    waypoints: tuple[WaypointSpec, ...] = ()
    #: CO2 sensors and microphones, read by the real detectors (sim/life_run.py).
    life_sensors: tuple[LifeSensorSpec, ...] = ()


# ------------------------------------------------------------------------------ false features


class ClutterSpec(_Spec):
    """Random false features inside a sensor's field of view, ``rate`` per frame (Poisson).

    Heights are uniform in ``z_range``; radii are ``radius`` with
    ``radius_sigma`` noise.
    """

    feature: str
    rate: Number = Field(ge=0.0, le=MAX_CLUTTER_RATE)
    radius: Radius
    radius_sigma: Size = 0.0
    z_range: tuple[Coord, Coord] = (0.0, 1.0)
    sensor: str | None = None

    @model_validator(mode="after")
    def _z_range(self) -> ClutterSpec:
        lo, hi = self.z_range
        if not lo <= hi:
            raise ValueError(f"z_range must be [min, max] with min <= max, got [{lo}, {hi}]")
        return self


class FalseFeatureSpec(_Spec):
    """A persistent false feature at a fixed place, found again and again.

    Faces in the wood grain (Figure 6.4) or heat projected onto a wall
    through a hole (Figure 4.5(a)). Detected with ``probability`` per frame
    while in view and not occluded, with ``sigma`` noise.
    """

    name: str | None = None
    feature: str
    position: Vec3
    probability: Number = Field(ge=0.0, le=1.0)
    radius: Radius
    sigma: Sigma3 = (0.0, 0.0, 0.0)
    radius_sigma: Size = 0.0
    text: str | None = None
    facing_deg: Number | None = None
    angle_rates: dict[Number, Rate] = Field(default_factory=dict)
    range_rates: dict[Number, Rate] = Field(default_factory=dict)
    # Physical attributes the sensor measures (optional, not in the thesis): the
    # blob's mean temperature in C (a body 28-38, a radiator 60) and the metric
    # size in metres (a face 0.15-0.22; a poster's print or a wood-grain face
    # another), each with its per-detection noise.
    temperature_c: Number | None = Field(default=None, ge=-100.0, le=1000.0)
    temperature_sigma: Number = Field(default=0.0, ge=0.0, le=100.0)
    size_m: Number | None = Field(default=None, gt=0.0, le=MAX_SIZE_M)
    size_sigma: Size = 0.0

    @model_validator(mode="after")
    def _sigmas(self) -> FalseFeatureSpec:
        _check_sigma(self.sigma, "sigma")
        return self


class FalseFeaturesSpec(_Spec):
    clutter: tuple[ClutterSpec, ...] = ()
    persistent: tuple[FalseFeatureSpec, ...] = ()


# ------------------------------------------------------------------------------ scenario


class Scenario(_Spec):
    """A whole simulator scenario (thesis 5.6)."""

    name: str = Field(min_length=1)
    description: str = ""
    seed: Integer = Field(default=0, ge=0, lt=2**63)
    duration: Number | None = Field(default=None, gt=0.0, le=MAX_DURATION_S)
    map: MapSpec
    feature_types: dict[str, SimFeatureTypeSpec] = Field(min_length=1)
    object_types: dict[str, SimObjectTypeSpec] = Field(min_length=1)
    objects: tuple[ObjectSpec, ...] = ()
    robots: tuple[RobotSpec, ...] = Field(min_length=1)
    false_features: FalseFeaturesSpec = FalseFeaturesSpec()
    #: The 3D arena of the sensor-level run (``victimfusion run --sensor-level``).
    arena: ArenaSpec | None = None
    #: Where the scenario came from (file path or built-in name), for messages.
    source: str = Field(default="<scenario>", exclude=True)
    #: Directory relative paths (``map.file``) are resolved against.
    base_dir: str = Field(default=".", exclude=True)

    @model_validator(mode="after")
    def _cross_checks(self) -> Scenario:
        ft = self.feature_types
        for tname, otype in self.object_types.items():
            for i, f in enumerate(otype.features):
                if f.feature not in ft:
                    raise ValueError(
                        f"object_types.{tname}.features.{i}.feature = {f.feature!r}: "
                        f"unknown; feature_types are {', '.join(ft)}"
                    )
        for i, obj in enumerate(self.objects):
            if obj.type not in self.object_types:
                raise ValueError(
                    f"objects.{i}.type = {obj.type!r}: unknown; object_types are "
                    f"{', '.join(self.object_types)}"
                )
            own = {f.feature for f in self.object_types[obj.type].features}
            waving = obj.motion is not None and obj.motion.kind == "waving"
            if waving and not any(ft[f].type == "motion" for f in own):
                raise ValueError(
                    f"objects.{i}.motion.kind = waving: object type {obj.type!r} has no "
                    "feature of config type motion (a waving limb is seen as motion)"
                )
            for key in (*obj.probability, *obj.texts):
                if key not in own:
                    raise ValueError(
                        f"objects.{i}: {key!r} is not a feature of object type {obj.type!r} "
                        f"({', '.join(sorted(own))})"
                    )
        sensors = {s.name for r in self.robots for s in r.sensors}
        for kind, specs in (
            ("clutter", self.false_features.clutter),
            ("persistent", self.false_features.persistent),
        ):
            for i, spec in enumerate(specs):
                if spec.feature not in ft:
                    raise ValueError(
                        f"false_features.{kind}.{i}.feature = {spec.feature!r}: unknown; "
                        f"feature_types are {', '.join(ft)}"
                    )
                sensor = getattr(spec, "sensor", None)
                if sensor is not None and sensor not in sensors:
                    raise ValueError(
                        f"false_features.{kind}.{i}.sensor = {sensor!r}: unknown; "
                        f"sensors are {', '.join(sorted(sensors))}"
                    )
        for r, robot in enumerate(self.robots):
            for k, sensor in enumerate(robot.sensors):
                if not self.map.floor <= sensor.height <= self.map.ceiling:
                    raise ValueError(
                        f"robots.{r}.sensors.{k}.height = {sensor.height}: must lie between "
                        f"map.floor ({self.map.floor}) and map.ceiling ({self.map.ceiling}), "
                        "or no ray from it can be cast"
                    )
        names = [s.name for r in self.robots for s in (*r.sensors, *r.life_sensors)]
        if len(set(names)) != len(names):
            raise ValueError(f"sensor names must be unique across robots, got {names}")
        path_seconds = max(_path_seconds(r) for r in self.robots)
        if self.duration is None and path_seconds <= 0.0:
            raise ValueError(
                "duration is required when no robot's waypoints take any time "
                "(no distance to drive, no dwell)"
            )
        self._check_work(self.duration if self.duration is not None else path_seconds)
        return self

    def _check_work(self, seconds: float) -> None:
        """Bound what the simulation would do: the frames and clutter features it makes."""
        if seconds > MAX_DURATION_S:
            raise ValueError(
                f"the robots' waypoints take {seconds:.6g} s; at most {MAX_DURATION_S:g} s "
                "are simulated (set a duration or faster/shorter paths)"
            )
        sensors = [s for r in self.robots for s in r.sensors]
        hz = sum(s.rate_hz for s in sensors)
        if seconds * hz > MAX_FRAMES:
            raise ValueError(
                f"{seconds * hz:.6g} sensor frames ({seconds:.6g} s at {hz:g} Hz in all); "
                f"at most {MAX_FRAMES} are simulated"
            )
        audio = sum(
            seconds * s.rate_hz * s.block_s * s.sample_rate_hz * len(s.mics)
            for r in self.robots for s in r.life_sensors if s.kind == "microphone"
        )
        if audio > MAX_AUDIO_SAMPLES:
            raise ValueError(
                f"the microphones would make {audio:.6g} audio samples; at most "
                f"{MAX_AUDIO_SAMPLES:g} are simulated (lower rate_hz, block_s or the duration)"
            )
        clutter = 0.0
        for spec in self.false_features.clutter:
            hz = sum(s.rate_hz for s in sensors if spec.sensor in (None, s.name))
            clutter += spec.rate * seconds * hz
        if clutter > MAX_CLUTTER_FEATURES:
            raise ValueError(
                f"false_features.clutter would make about {clutter:.6g} features; at most "
                f"{MAX_CLUTTER_FEATURES} are simulated (lower the rates or the duration)"
            )

    def feature_label(self, sim_type: str) -> str:
        """The name of a simulated feature type in the tables."""
        spec = self.feature_types[sim_type]
        return spec.label or sim_type

    def check_config_types(self, feature_types: Any, source: str = "the config") -> None:
        """Check that every config type the scenario uses exists in ``feature_types``.

        Raises:
            ScenarioError: naming the scenario key and the types the config knows.
        """
        known = set(feature_types)
        for name, spec in self.feature_types.items():
            if spec.type not in known:
                raise ScenarioError(
                    f"{self.source}: feature_types.{name}.type = {spec.type!r}: not a feature "
                    f"type of {source} ({', '.join(sorted(known))})"
                )
        for r, robot in enumerate(self.robots):
            for s, sensor in enumerate(robot.sensors):
                for d, det in enumerate(sensor.detectors):
                    if det not in known:
                        raise ScenarioError(
                            f"{self.source}: robots.{r}.sensors.{s}.detectors.{d} = {det!r}: "
                            f"not a feature type of {source} ({', '.join(sorted(known))})"
                        )
            for s, life in enumerate(robot.life_sensors):
                ftype = life.detector.get("feature_type", life.detector_type)
                if ftype not in known:
                    raise ScenarioError(
                        f"{self.source}: robots.{r}.life_sensors.{s}: feature type {ftype!r} is "
                        f"not in {source} (the default profile has co2 and sound; the thesis "
                        "profile has neither)"
                    )


def scenario_from_mapping(
    data: Any, source: str = "<scenario>", base_dir: str | Path = "."
) -> Scenario:
    """Validate a scenario mapping.

    Raises:
        ScenarioError: naming ``source``, the key and the value.
    """
    if not isinstance(data, dict):
        raise ScenarioError(
            f"{source}: a scenario must be a YAML mapping, got {type(data).__name__}"
        )
    try:
        return Scenario.model_validate({**data, "source": source, "base_dir": str(base_dir)})
    except ValidationError as exc:
        raise ScenarioError(f"{source}: {describe_validation_error(exc, root=Scenario)}") from None


def builtin_path(name: str) -> Path:
    """The package-data file of a built-in scenario."""
    return Path(str(resources.files("victimfusion.sim").joinpath(f"scenarios/{name}.yaml")))


def load_scenario(name_or_path: str | Path) -> Scenario:
    """Load a built-in scenario by name (``ideal``, ``long-distance``, ``moving-robot``) or a file.

    Raises:
        ScenarioError: an unknown name, a missing or unreadable file, invalid
            YAML or an invalid scenario.
    """
    text_name = str(name_or_path)
    if text_name in BUILTIN_SCENARIOS:
        path = builtin_path(text_name)
        source = path.name
    else:
        path = Path(name_or_path)
        source = path.name
        if not path.is_file():
            raise ScenarioError(
                f"{text_name}: no such scenario file; built-in scenarios: "
                f"{', '.join(BUILTIN_SCENARIOS)}"
            )
    try:
        data = load_yaml(path.read_text("utf-8"))
    except OSError as exc:
        raise ScenarioError(f"{source}: cannot read: {exc}") from None
    except UnicodeDecodeError as exc:
        raise ScenarioError(f"{source}: not a YAML text (UTF-8): {exc}") from None
    except yaml.YAMLError as exc:
        raise ScenarioError(f"{source}: invalid YAML: {exc}") from None
    return scenario_from_mapping(data, source=source, base_dir=path.parent)


def deg(angle_deg: float) -> float:
    """Degrees to radians."""
    return math.radians(angle_deg)
