"""The config's schema: every key documented, the reference as data, one registry per family."""

from __future__ import annotations

from typing import Literal

import pytest
from pydantic import Field

from victimfusion.classify import CLASSIFY, classifier
from victimfusion.config import config_from_mapping, load_config
from victimfusion.detectors.base import DETECTORS
from victimfusion.errors import ConfigError
from victimfusion.fusion.cost import FUSION_COST
from victimfusion.fusion.objects import OBJECT_POSITION, OBJECT_PROBABILITY, track_weight
from victimfusion.registry import ComponentSettings, Registry
from victimfusion.settings import config_models, rebuild, reference, reference_markdown
from victimfusion.settings.types import Number
from victimfusion.tracking.assignment import ASSIGNMENT
from victimfusion.tracking.position import POSITION, Mean, PositionEstimator
from victimfusion.tracking.probability import PROBABILITY


def test_every_config_field_has_a_description():
    """Every key of Config and of every registered detector type's settings."""
    models = config_models()
    assert len(models) > 30
    missing = [
        f"{model.__name__}.{name}"
        for model in models
        for name, field in model.model_fields.items()
        if not (field.description or "").strip()
    ]
    assert missing == []


def test_every_strategy_settings_field_has_a_description():
    registries = (POSITION, PROBABILITY, ASSIGNMENT, OBJECT_POSITION, OBJECT_PROBABILITY,
                  FUSION_COST, CLASSIFY)
    missing = [
        f"{reg.kind}.{name}.{field}"
        for reg in registries
        for name in reg.names()
        for field, info in reg.settings_model(name).model_fields.items()
        if not (info.description or "").strip()
    ]
    assert missing == []


def test_reference_lists_every_key_with_both_profiles():
    rows = {(r["key"], r["when"]): r for r in reference(detectors=False)}
    method = rows[("classify.method", None)]
    assert method["profiles"] == {"thesis": "thesis", "default": "evidence"}
    assert method["type"] == "one of: thesis, evidence"
    kalman = rows[("feature_types.<name>.position.measurement_variance", "method: kalman")]
    assert kalman["default"] == 0.01 and kalman["bounds"]["gt"] == 0.0
    assert "m^2" in kalman["description"]
    gate = rows[("fusion.cost.gate", "method: mahalanobis")]
    assert gate["profiles"] == {"default": 2.0}  # the thesis' cost is distance
    score = rows[("feature_types.<name>.new_track_score", None)]
    assert score["profiles"]["default"]["co2"] == 0.3
    assert "co2" not in score["profiles"]["thesis"]
    assert all(r["description"] for r in rows.values())
    assert ("source", None) not in rows  # not a key of the file
    table = reference_markdown(list(rows.values()))
    assert table.count("\n") == len(rows) + 2


def test_reference_includes_the_detector_types():
    rows = [r for r in reference() if r["key"] == "detectors.<name>.use_scaling"]
    assert {r["when"] for r in rows} >= {"type: face", "type: hole"}
    face = next(r for r in rows if r["when"] == "type: face")
    assert face["profiles"]["thesis"] == {"kinect_face_person": True, "kinect_face_doll": True}


def test_accepted_names_come_from_the_registries():
    assert set(OBJECT_POSITION.names()) == {"sphere", "weighted", "inverse_radius"}
    assert set(OBJECT_PROBABILITY.names()) == {"mean", "max", "combination"}
    assert set(CLASSIFY.names()) == {"thesis", "evidence"}
    assert {"face", "color", "heat", "hole", "motion", "qr", "co2", "sound"} <= set(
        DETECTORS.names()
    )
    data = load_config().model_dump(mode="json")
    data["fusion"]["position_method"] = "median"
    with pytest.raises(ConfigError, match="fusion.position_method") as info:
        config_from_mapping(data)
    assert "inverse_radius" in str(info.value)


def test_object_position_weights_are_the_thesis_equations():
    assert track_weight("sphere", 3.0, 0.5) == 1.0
    assert track_weight("weighted", 3.0, 0.5) == 3.0  # eq. 4.24
    assert track_weight("inverse_radius", 3.0, 0.5) == 2.0  # eq. 4.26
    with pytest.raises(ValueError, match="unknown object position method"):
        track_weight("median", 1.0, 1.0)


def test_classifier_by_name():
    assert not classifier(load_config(profile="thesis")).counts_evidence
    assert classifier(load_config(profile="default")).counts_evidence


def test_a_registry_refuses_a_second_class_of_one_name():
    reg: Registry = Registry("thing", default="a")

    class A:
        name = "a"

    class B:
        name = "a"

    reg.register(A)
    reg.register(A)  # the same class again is fine (a module reloaded)
    with pytest.raises(ValueError, match="registered already"):
        reg.register(B)
    with pytest.raises(KeyError, match="known: a"):
        reg["b"]


def test_a_new_variant_is_one_class():
    class DoubleMeanSettings(ComponentSettings):
        """``test_double_mean``: the mean, radius doubled (a test variant)."""

        method: Literal["test_double_mean"] = Field(
            default="test_double_mean", description="The method's name."
        )
        factor: Number = Field(default=2.0, gt=0.0, description="Radius factor (> 0).")

    class DoubleMean(Mean):
        name = "test_double_mean"
        Settings = DoubleMeanSettings

    POSITION.register(DoubleMean)
    try:
        rebuild()
        data = load_config(profile="thesis").model_dump(mode="json")
        data["feature_types"]["face"]["position"] = {"method": "test_double_mean", "factor": 3}
        config = config_from_mapping(data)
        assert config.feature_types["face"].position.factor == 3.0
        keys = {(r["key"], r["when"]) for r in reference(detectors=False)}
        assert ("feature_types.<name>.position.factor", "method: test_double_mean") in keys
        data["feature_types"]["face"]["position"] = {"method": "test_double_mean", "factor": True}
        with pytest.raises(ConfigError, match="factor = true"):
            config_from_mapping(data)
    finally:
        POSITION._classes.pop("test_double_mean")
        rebuild()
    with pytest.raises(ConfigError, match="accepted: static, mean, kalman, cv_kalman"):
        config_from_mapping(data)
    assert issubclass(DoubleMean, PositionEstimator)
