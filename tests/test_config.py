"""The configuration: the built-in default reproduces the thesis; errors name file, key, value."""

from __future__ import annotations

import pytest
import yaml

from victimfusion import ConfigError, load_config


def write(tmp_path, text, name="robot.yaml"):
    path = tmp_path / name
    path.write_text(text)
    return path


def test_thesis_profile_reproduces_the_thesis():
    cfg = load_config(profile="thesis")
    assert cfg.profile == "thesis" and cfg.classify.method == "thesis"
    assert all(ft.merge is None for ft in cfg.feature_types.values())
    assert list(cfg.feature_types) == [
        "face",
        "heat",
        "hole",
        "motion",
        "qr",
        "verified_victim",
        "false_victim",
    ]
    assert all(ft.new_track_score == 1.5 for ft in cfg.feature_types.values())  # 4.3
    assert cfg.feature_types["heat"].shared and cfg.feature_types["motion"].shared
    qr = cfg.feature_types["qr"]
    assert qr.text_match and qr.exclusive and qr.max_per_object == 3
    vv = cfg.feature_types["verified_victim"]
    assert (
        vv.verification,
        vv.position_method,
        vv.probability_method,
        vv.initial_probability,
        vv.min_features,
    ) == (True, "static", "static", 1.0, 1)
    assert cfg.feature_types["face"].min_features == 3
    # Table 4.1, row by row
    table_4_1 = {
        "face": [1, -2, -2, 0, 0, -5, -5],
        "heat_source": [-2, 1, -2, 0, 0, -5, -5],
        "heated_hole": [-2, 1, 1, 0, 0, -5, -5],
        "hole": [-2, -2, 1, 0, 0, -5, -5],
        "victim": [1, 1, 0, 1, 0, -5, -5],
        "qr_code": [0, 0, 0, 0, 1, -5, -5],
        "verified_victim": [0, 0, 0, 0, 0, 1, -5],
        "false_victim": [0, 0, 0, 0, 0, -5, 1],
    }
    assert list(cfg.object_types) == list(table_4_1)
    for obj, row in table_4_1.items():
        assert [cfg.weight(obj, ft) for ft in cfg.feature_types] == row


def test_the_default_profile_is_the_thesis_with_the_improvements(tmp_path):
    thesis, default = load_config(profile="thesis"), load_config()
    assert default.profile == "default"
    # The default adds the life signs that are not images (7.1) after the thesis' types.
    life = ["co2", "sound"]
    assert list(default.feature_types) == list(thesis.feature_types) + life
    # Lone motion is a `motion` object, not a victim.
    assert "motion" in default.object_types and "motion" not in thesis.object_types
    # Table 4.1's rows stay as they are in both profiles, with weights for co2 and sound added.
    for name, obj in thesis.object_types.items():
        weights = default.object_types[name].weights
        assert {k: w for k, w in weights.items() if k not in life} == obj.weights
    assert default.object_types["victim"].weights["co2"] > 0.0
    # A file picks its profile; the argument overrides the file; the run folder's
    # stand-alone config keeps its label.
    path = write(tmp_path, "profile: thesis\nfusion: {penalty_no_feature: 0.4}\n")
    cfg = load_config(path)
    assert cfg.profile == "thesis" and "motion" not in cfg.object_types
    assert cfg.fusion.penalty_no_feature == 0.4
    assert load_config(path, profile="default").profile == "default"
    alone = write(tmp_path, yaml.safe_dump({**thesis.model_dump(mode="json"), "inherit": False}))
    assert load_config(alone) == thesis.model_copy(update={"source": str(alone)})


def test_an_unknown_profile_is_a_named_error(tmp_path):
    with pytest.raises(ConfigError, match=r"profile = \"fancy\": unknown profile; known: thesis"):
        load_config(write(tmp_path, "profile: fancy\n"))
    with pytest.raises(ConfigError, match="unknown profile"):
        load_config(profile="fancy")


def test_a_user_file_changes_only_what_it_names(tmp_path):
    path = write(tmp_path, "feature_types:\n  face:\n    new_track_score: 2.0\n  motion: null\n")
    cfg = load_config(path)
    assert cfg.feature_types["face"].new_track_score == 2.0
    assert cfg.feature_types["face"].position_method == "mean"
    # removing motion removes the default's weights and detector for it too
    assert "motion" not in cfg.feature_types
    assert all("motion" not in o.weights for o in cfg.object_types.values())
    assert "kinect_motion" not in cfg.detectors and "kinect_hole" in cfg.detectors


def test_a_removed_type_that_the_file_still_uses_is_an_error(tmp_path):
    path = write(
        tmp_path,
        "feature_types: {motion: null}\nobject_types: {victim: {weights: {motion: 2.0}}}\n",
    )
    with pytest.raises(ConfigError, match=r"object_types.victim.weights: unknown feature type"):
        load_config(path)


def test_a_standalone_file(tmp_path):
    path = write(
        tmp_path,
        """
inherit: false
feature_types:
  co2: {shared: true}
  sound: {}
object_types:
  breathing_victim: {weights: {co2: 1.0, sound: 1.0}}
""",
    )
    cfg = load_config(path)
    assert list(cfg.feature_types) == ["co2", "sound"] and cfg.detectors == {}


@pytest.mark.parametrize(
    ("text", "fragments"),
    [
        (
            "feature_types:\n  face:\n    new_track_score: -1\n",
            ["robot.yaml", "feature_types.face.new_track_score = -1", "greater than 0"],
        ),
        (
            "feature_types:\n  face:\n    new_trak_score: 1\n",
            ["feature_types.face.new_trak_score: unknown key", "accepted keys: new_track_score"],
        ),
        (
            "feature_types:\n  face:\n    position_method: median\n",
            [
                'feature_types.face.position_method = "median"',
                "accepted: static, mean, kalman, cv_kalman",
            ],
        ),
        (
            "feature_types:\n  face:\n    position: {method: cv_kalmann}\n",
            [
                'feature_types.face: position.method = "cv_kalmann"',
                "accepted: static, mean, kalman, cv_kalman",
            ],
        ),
        (
            "feature_types:\n  face:\n    position: {method: cv_kalman, acceleration_psd: true}\n",
            ["feature_types.face.position.cv_kalman.acceleration_psd = true"],
        ),
        ("fusion:\n  probability_method: product\n", ["fusion.probability_method"]),
        (
            "feature_types:\n  verified_victim:\n    position_method: mean\n",
            ['a verification type needs position.method: "static"'],
        ),
        (
            "object_types:\n  victim:\n    weights: {smell: 1.0}\n",
            ["object_types.victim.weights: unknown feature type(s) ['smell']"],
        ),
        (
            "object_types:\n  ghost:\n    weights: {face: -1.0}\n",
            ["needs at least one positive weight"],
        ),
        ("feature_types:\n  face:\n    probability_clamp: [0.9, 0.1]\n", ["probability.clamp"]),
        ("feature_types: [1, 2]\n", ["feature_types"]),
        (
            "feature_types:\n  face: {min_features: 2.5}\n",
            ["feature_types.face.min_features = 2.5"],
        ),
        (
            "detectors:\n  kinect_red: {type: color}\n",
            ["detectors.kinect_red.feature_type = 'color'", "add it under feature_types"],
        ),
        ("fusion: {penalty_no_feature: .nan}\n", ["fusion.penalty_no_feature"]),
        ("inherit: maybe\n", ['inherit = "maybe"']),
        ("key: [unclosed\n", ["invalid YAML at line"]),
    ],
)
def test_errors_name_the_file_key_and_value(tmp_path, text, fragments):
    path = write(tmp_path, text)
    with pytest.raises(ConfigError) as info:
        load_config(path)
    for fragment in fragments:
        assert fragment in str(info.value)


def test_missing_file():
    with pytest.raises(ConfigError, match="nope.yaml: config file not found"):
        load_config("nope.yaml")


def test_map_path_is_relative_to_the_config_file(tmp_path):
    path = write(tmp_path, "map:\n  file: maps/arena.yaml\n")
    assert load_config(path).map.file == str(tmp_path / "maps" / "arena.yaml")


def test_show_output_is_a_valid_standalone_config(tmp_path):
    text = load_config().to_yaml()
    data = yaml.safe_load(text)
    path = write(tmp_path, yaml.safe_dump({"inherit": False, **data}))
    assert load_config(path).model_dump() == load_config().model_dump()
