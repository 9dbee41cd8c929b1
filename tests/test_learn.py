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
    assert f"learn: reading run 1/1: {run}" in result.output  # progress, run by run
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


def test_learn_from_operator_verifications_in_the_stream(tmp_path):
    import json
    import shutil

    run = tmp_path / "ideal"
    result = CliRunner().invoke(app, ["run", "ideal", "--out", str(run), "-q"])
    assert result.exit_code == 0, result.output
    truth = json.loads((run / "ground_truth.json").read_text("utf-8"))
    (run / "ground_truth.json").unlink()  # no simulator: only the operator labels
    victim = next(o for o in truth["objects"] if o["type"] == "victim")
    lines = (run / "features.jsonl").read_text("utf-8").splitlines()
    last = max(json.loads(line)["stamp"] for line in lines)
    runs = {}
    for kind in ("verified_victim", "false_victim"):
        runs[kind] = folder = tmp_path / kind
        shutil.copytree(run, folder)
        verification = {"stamp": last + 1, "verification": {
            "action": "add", "type": kind, "position": victim["position"], "radius": 0.2}}
        text = "\n".join([*lines, json.dumps(verification)]) + "\n"
        (folder / "features.jsonl").write_text(text, "utf-8")

    def learned(folder):
        fragment = tmp_path / f"{folder.name}.yaml"
        result = CliRunner().invoke(app, ["learn", str(folder), "--out", str(fragment)])
        assert result.exit_code == 0, result.output
        load_config(fragment)
        return yaml.safe_load(fragment.read_text("utf-8"))["object_types"]

    # the operator's victim is a victim: the same case as the simulator's ground truth
    verified = learned(runs["verified_victim"])
    assert set(verified) == {"victim"}
    assert verified["victim"]["presence"]["face"] == round(2 / 3, 3)
    # a "false victim" is booked as the evidence's best type other than victim: the
    # doll's face, warm pad and hole make a heated hole
    false = learned(runs["false_victim"])
    assert set(false) == {"heated_hole"}
    assert false["heated_hole"]["presence"]["hole"] == round(2 / 3, 3)


def test_learn_names_a_run_without_ground_truth_or_verifications(tmp_path):
    run = tmp_path / "ideal"
    assert CliRunner().invoke(app, ["run", "ideal", "--out", str(run), "-q"]).exit_code == 0
    (run / "ground_truth.json").unlink()
    result = CliRunner().invoke(app, ["learn", str(run)])
    assert result.exit_code == 2
    assert "no ground_truth.json and no operator verification" in result.output
