"""``victimfusion config migrate``: old flat tracking keys -> the new form, same results."""

from __future__ import annotations

import os
import subprocess
import sys
import warnings
from pathlib import Path

import yaml

from victimfusion.config import ConfigDeprecationWarning, load_config
from victimfusion.sim import load_scenario
from victimfusion.sim.runs import run_scenario

SRC = Path(__file__).resolve().parents[1] / "src"
OLD = """\
# a config of an earlier release
profile: thesis
feature_types:
  face:
    assignment: global
    position_method: kalman
    kalman_measurement_variance: 0.02
    probability_method: sensor
    probability_clamp: [0.02, 0.995]
  heat:
    position_method: mean
    kalman_measurement_variance: 0.5   # never used by mean
  qr:
    probability_method: detection_rate
"""


def cli(*args: str) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": str(SRC)}
    return subprocess.run(
        [sys.executable, "-m", "victimfusion", *args],
        capture_output=True, text=True, env=env, timeout=120,
    )


def test_migrate_round_trip_gives_the_same_config_and_results(tmp_path):
    old = tmp_path / "robot.yaml"
    old.write_text(OLD)
    res = cli("config", "migrate", str(old))
    assert res.returncode == 0, res.stderr
    assert "migrated: feature_types.face.position_method -> position: {method: kalman, " \
           "measurement_variance: 0.02}" in res.stderr
    assert "kalman_measurement_variance (unused by mean, dropped)" in res.stderr
    assert (tmp_path / "robot.yaml.bak").read_text() == OLD  # the original is kept
    new = yaml.safe_load(old.read_text())
    face = new["feature_types"]["face"]
    assert face["position"] == {"method": "kalman", "measurement_variance": 0.02}
    assert face["probability"] == {"method": "sensor", "clamp": [0.02, 0.995]}
    assert new["feature_types"]["qr"] == {"probability": {"method": "detection_rate"}}
    assert not any(k in face for k in ("position_method", "probability_clamp"))

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        cfg_new = load_config(old)
    assert not [w for w in caught if w.category is ConfigDeprecationWarning]
    (tmp_path / "again.yaml").write_text(OLD)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConfigDeprecationWarning)
        cfg_old = load_config(tmp_path / "again.yaml")
    assert cfg_old.model_dump() == cfg_new.model_dump()

    scenario = load_scenario("ideal")
    a, b = run_scenario(scenario, cfg_old), run_scenario(scenario, cfg_new)
    assert a.objects == b.objects and a.tracks == b.tracks

    # migrating again changes nothing
    res = cli("config", "migrate", str(old))
    assert res.returncode == 0 and "nothing to migrate" in res.stderr


def test_migrate_names_a_wrong_old_method(tmp_path):
    old = tmp_path / "bad.yaml"
    old.write_text("feature_types:\n  face:\n    position_method: median\n")
    res = cli("config", "migrate", str(old))
    assert res.returncode == 2
    assert 'feature_types.face.position_method = "median": unknown position method; ' \
           "accepted: static, mean, kalman, cv_kalman" in res.stderr
    assert old.read_text() == "feature_types:\n  face:\n    position_method: median\n"


def test_an_old_key_prints_one_warning_naming_the_new_form(tmp_path):
    old = tmp_path / "old.yaml"
    old.write_text("feature_types:\n  face:\n    position_method: kalman\n")
    res = cli("config", "show", "--config", str(old))
    assert res.returncode == 0
    lines = [line for line in res.stderr.splitlines() if "deprecated" in line]
    assert lines == [
        "warning: feature_types.face.position_method is deprecated; write position: "
        "{method: kalman} (victimfusion config migrate FILE rewrites a file)"
    ]
