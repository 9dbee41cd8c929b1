"""`victimfusion learn`: the rates of eq. E1 from labelled runs."""

from __future__ import annotations

import yaml
from typer.testing import CliRunner

from victimfusion.cli import app
from victimfusion.config import load_config


def test_learn_estimates_rates_from_a_run_and_writes_a_fragment_that_loads(tmp_path):
    run = tmp_path / "ideal"
    result = CliRunner().invoke(app, ["run", "ideal", "--out", str(run), "-q"])
    assert result.exit_code == 0, result.output
    fragment = tmp_path / "rates.yaml"
    result = CliRunner().invoke(app, ["learn", str(run), "--out", str(fragment)])
    assert result.exit_code == 0, result.output
    data = yaml.safe_load(fragment.read_text("utf-8"))
    # ideal (6.1): every feature of the doll in the hole is detected in every frame.
    face = data["feature_types"]["face"]
    assert 0.9 < face["detection_rate"] <= 0.995
    victim = data["object_types"]["victim"]["presence"]
    assert victim["face"] == victim["heat"] == victim["hole"] == round(2 / 3, 3)  # (1+1)/(1+2)
    assert data["object_types"]["qr_code"]["presence"]["face"] == round(1 / 3, 3)
    cfg = load_config(fragment)  # merged onto the default profile
    assert cfg.feature_types["face"].detection_rate == face["detection_rate"]


def test_learn_names_a_folder_that_is_not_a_run(tmp_path):
    result = CliRunner().invoke(app, ["learn", str(tmp_path)])
    assert result.exit_code == 2
    assert "no features.jsonl" in result.output
