"""Config files that used to crash, hang or pass: ConfigError, exit 2, never a traceback."""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import pytest

from victimfusion import WorldModel
from victimfusion.config import (
    MAX_CONFIG_NODES,
    config_from_mapping,
    config_warnings,
    load_config,
)
from victimfusion.errors import ConfigError

SRC = Path(__file__).resolve().parents[1] / "src"

BOMB = "\n".join(
    ['a: &a ["x","x","x","x","x","x","x","x","x"]']
    + [
        f"{c}: &{c} [{', '.join([f'*{p}'] * 9)}]"
        for p, c in zip("abcdefgh", "bcdefghi", strict=True)
    ]
)


def cli(*args: str) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": str(SRC)}
    return subprocess.run(
        [sys.executable, "-m", "victimfusion", *args],
        capture_output=True,
        text=True,
        env=env,
        timeout=120,
    )


def write(tmp_path: Path, text: str | bytes, name: str = "c.yaml") -> Path:
    path = tmp_path / name
    if isinstance(text, bytes):
        path.write_bytes(text)
    else:
        path.write_text(text)
    return path


@pytest.mark.parametrize(
    ("text", "fragment"),
    [
        (
            b"fusion:\n  interval: 1\n# \xff\xfe\n",
            "not UTF-8 text (invalid start byte at byte 24, line 3)",
        ),
        ("a: &a [*a]\n", "a circular alias at line 1"),
        ("x: &x {y: *x}\n", "circular alias"),
        (BOMB, f"expand to more than {MAX_CONFIG_NODES} values"),
        ("fusion: " + "[" * 100 + "]" * 100 + "\n", "nested deeper than 32 levels"),
        ("fusion: " + "[" * 3000 + "]" * 3000 + "\n", "nested deeper than"),
        ("? [1, 2]\n: 3\n", "unhashable key"),
        ("detectors: {x: {feature_type: [a]}}\n", "detectors.x.feature_type = [\"a\"]"),
        ("detectors: {x: {type: {a: 1}}}\n", "detectors.x.feature_type"),
        ("object_types: {face: {weights: {face: 1e300}}}\n", "object_types.face.weights.face"),
        ("object_types: {face: {weights: {face: 1e-300}}}\n", "must be 0 or at least"),
        ("feature_types: {face: {fusion_weight: 1e300}}\n", "fusion_weight"),
        ("messages: {probability_band: [0.9, 0.1]}\n", "probability_band must be"),
    ],
)
def test_bad_config_files_are_config_errors(tmp_path, text, fragment):
    path = write(tmp_path, text)
    with pytest.raises(ConfigError) as info:
        load_config(path)
    assert fragment in str(info.value)
    assert len(str(info.value)) < 600  # never the offending value whole


def test_the_alias_bomb_is_an_error_on_the_command_line_too(tmp_path):
    res = cli("config", "check", str(write(tmp_path, BOMB)))
    assert res.returncode == 2 and "alias bomb" in res.stderr
    assert "Traceback" not in res.stderr and len(res.stderr) < 600


def test_a_fifo_or_a_device_is_not_read(tmp_path):
    fifo = tmp_path / "c.yaml"
    os.mkfifo(fifo)  # opening it would block for ever
    with pytest.raises(ConfigError, match="not a regular file"):
        load_config(fifo)
    with pytest.raises(ConfigError, match="not a regular file"):
        load_config("/dev/zero")
    with pytest.raises(ConfigError, match="is a directory"):
        load_config(tmp_path)


def test_config_check_loads_the_cascades_and_checks_the_map(tmp_path):
    face = "detectors:\n  kinect_face_person:\n    method: haar\n    cascade: "
    not_a_cascade = write(tmp_path, face + "/etc/hostname\n")
    res = cli("config", "check", str(not_a_cascade))
    assert res.returncode == 2 and "not a Haar cascade" in res.stderr, res.stderr
    assert "Traceback" not in res.stderr
    empty_xml = write(tmp_path, '<?xml version="1.0"?>\n<opencv_storage/>\n', "x.xml")
    fake = write(tmp_path, f"{face}{empty_xml}\n", "f.yaml")
    res = cli("config", "check", str(fake))
    assert res.returncode == 2 and "OpenCV" in res.stderr
    no_map = write(tmp_path, "map: {file: nothere.yaml}\n", "m.yaml")
    res = cli("config", "check", str(no_map))
    assert res.returncode == 2 and "nothere.yaml'" in res.stderr and "no such file" in res.stderr


def test_config_check_warns_about_settings_that_never_report_or_never_delete(tmp_path):
    path = write(
        tmp_path,
        "feature_types:\n"
        "  face: {min_features: 100000}\n"
        "  hole: {deletion_threshold: 0}\n"
        "  heat: {probability_clamp: [0.2, 0.9]}\n"
        "  motion: {initial_probability: 0.05}\n",
    )
    res = cli("config", "check", str(path))
    assert res.returncode == 0, res.stderr
    warnings = [line for line in res.stderr.splitlines() if line.startswith("warning:")]
    text = "\n".join(warnings)
    assert "feature_types.face.min_features = 100000" in text
    assert "feature_types.hole.deletion_threshold = 0" in text
    assert "feature_types.heat.probability.clamp = [0.2, 0.9]" in text
    # the old key is read, with one message naming the new form
    deprecated = [w for w in warnings if "probability_clamp is deprecated" in w]
    assert len(deprecated) == 1
    assert "write probability: {method: sensor, clamp: [0.2, 0.9]}" in deprecated[0]
    assert "feature_types.motion: initial_probability 0.05 is below deletion_threshold" in text
    assert "object_types.face: none of its positively weighted" in text
    assert config_warnings(load_config()) == []  # the default is fine


def test_extreme_valid_weights_give_finite_scores_and_strict_json():
    data = load_config().model_dump(mode="json")
    for obj in data["object_types"].values():
        weights = {k: math.copysign(1e6, w) if w else 0.0 for k, w in obj["weights"].items()}
        if weights.get("face", 0) > 0:
            weights["face"] = 1e-6  # the smallest positive weight beside the largest
        obj["weights"] = weights
    data["fusion"]["penalty_no_feature"] = 1e6
    data["fusion"]["position_method"] = "weighted"
    for ft in data["feature_types"].values():
        ft["fusion_weight"] = 1e6
    wm = WorldModel(config_from_mapping(data, "<test>"))
    from tests.helpers import batch

    for i in range(5):
        wm.handle(batch(0.1 * i, "face", [((1e6, -1e6, 0.4), 1e-6)]))
        wm.handle(batch(0.1 * i, "heat", [((1e6, -1e6, 0.4), 1e4)]))
    wm.flush()
    text = json.dumps(wm.objects_document(), allow_nan=False)
    for obj in json.loads(text)["objects"]:
        assert all(math.isfinite(s) for s in obj["scores"].values())


def test_a_character_yaml_does_not_allow_is_a_config_error(tmp_path):
    # found by the fuzz suite: yaml's ReaderError escaped as a traceback
    with pytest.raises(ConfigError, match="invalid YAML: unacceptable character #x001f"):
        load_config(write(tmp_path, "\x1f"))


def test_an_error_names_at_most_eight_problems(tmp_path):
    # found by the fuzz suite: every unknown key repeated the accepted keys
    text = "feature_types:\n" + "".join(f"  face: {{k{i}: 1}}\n" for i in range(1)) + "".join(
        f"  t{i}: {{bad{i}: 1, worse{i}: 2}}\n" for i in range(20)
    )
    with pytest.raises(ConfigError) as info:
        load_config(write(tmp_path, text))
    assert "more problems" in str(info.value) and len(str(info.value)) < 2000
