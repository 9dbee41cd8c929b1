"""`victimfusion run` and `evaluate`: in-process (CliRunner) and as a user runs them."""

from __future__ import annotations

import json
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import typer
from typer.testing import CliRunner

from victimfusion.cli import app as victimfusion_app

EXE = Path(sys.executable).with_name("victimfusion")
CMD = [str(EXE)] if EXE.exists() else [sys.executable, "-m", "victimfusion"]
RUN_FILES = (
    "features.jsonl",
    "tracks.json",
    "objects.json",
    "coverage.json",
    "evaluation.json",
    "evaluation.md",
    "ground_truth.json",
    "report.html",
    "map.yaml",
    "config.yaml",
)


def _app() -> typer.Typer:
    return victimfusion_app


@pytest.fixture(scope="module")
def ideal_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("runs") / "ideal"
    result = CliRunner().invoke(_app(), ["run", "ideal", "--out", str(out), "--seed", "3"])
    assert result.exit_code == 0, result.output
    return out, result.output


def test_run_writes_the_run_folder_and_prints_the_objects(ideal_dir):
    out, output = ideal_dir
    for name in RUN_FILES:
        assert (out / name).is_file(), name
    assert "Person 1" in output and "QR Code Sheet 1" in output and "victim" in output
    evaluation = json.loads((out / "evaluation.json").read_text())
    assert evaluation["seed"] == 3 and evaluation["scenario"] == "ideal"
    rows = {r["type"]: r for r in evaluation["objects"]}
    assert rows["victim"]["correct"] == 1 and rows["qr_code"]["correct"] == 1
    assert "## Detection Rates" in (out / "evaluation.md").read_text()


def test_report_is_one_self_contained_file(ideal_dir):
    html = (ideal_dir[0] / "report.html").read_text()
    assert "<svg" in html and html.count("<table") >= 5
    assert not re.search(r"""(src|href)\s*=\s*["']?(https?:)?//""", html)
    assert "url(http" not in html and "<link" not in html and "<script src" not in html


def test_evaluate_reproduces_the_evaluation_from_the_stored_files(ideal_dir, tmp_path):
    out, _ = ideal_dir
    stored = json.loads((out / "evaluation.json").read_text())
    copy = tmp_path / "copy"
    shutil.copytree(out, copy)
    result = CliRunner().invoke(_app(), ["evaluate", "--run", str(copy)])
    assert result.exit_code == 0, result.output
    assert "## Feature Tracks" in result.output
    assert json.loads((copy / "evaluation.json").read_text()) == stored
    # Without ground_truth.json the scenario is re-simulated with the stored seed.
    (copy / "ground_truth.json").unlink()
    result = CliRunner().invoke(_app(), ["evaluate", "--run", str(copy), "--scenario", "ideal"])
    assert result.exit_code == 0, result.output
    assert json.loads((copy / "evaluation.json").read_text()) == stored
    result = CliRunner().invoke(_app(), ["evaluate", "--run", str(copy)])
    assert result.exit_code == 2 and "name the scenario" in result.output


def test_bad_scenario_exits_2_naming_the_key(tmp_path):
    bad = tmp_path / "arena.yaml"
    bad.write_text("name: arena\nmap: {bounds: [0, 0, 1, 1]}\nfeature_types: {}\n")
    result = CliRunner().invoke(_app(), ["run", str(bad), "--out", str(tmp_path / "o")])
    assert result.exit_code == 2
    assert "arena.yaml: feature_types" in result.output
    assert not (tmp_path / "o").exists()


def test_victimfusion_run_end_to_end_and_replay_with_track(tmp_path):
    out = tmp_path / "run"
    proc = subprocess.run(
        [*CMD, "run", "--out", str(out), "--seed", "4"],
        capture_output=True,
        text=True,
        timeout=120,
        cwd=tmp_path,
    )
    assert proc.returncode == 0, proc.stderr
    assert "Objects found vs ground truth" in proc.stdout
    for name in RUN_FILES:
        assert (out / name).is_file(), name
    assert json.loads((out / "ground_truth.json").read_text())["scenario"] == "moving-robot"
    lines = (out / "features.jsonl").read_text().splitlines()
    assert all(json.loads(line)["feature_type"] in ("face", "heat", "hole", "qr") for line in lines)
    # The stream replays through `victimfusion track` to the same tracks and objects.
    replay = tmp_path / "replay"
    proc = subprocess.run(
        [
            *CMD,
            "track",
            str(out / "features.jsonl"),
            "--config",
            str(out / "config.yaml"),
            "--out",
            str(replay),
            "--quiet",
        ],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 0, proc.stderr
    for name in ("tracks.json", "objects.json"):
        assert json.loads((replay / name).read_text()) == json.loads((out / name).read_text())
    # Same seed, same stream; the default folder is runs/<scenario>-<time>.
    proc = subprocess.run(
        [*CMD, "run", "--seed", "4", "-q"],
        capture_output=True,
        text=True,
        timeout=120,
        cwd=tmp_path,
    )
    assert proc.returncode == 0, proc.stderr
    (default,) = (tmp_path / "runs").iterdir()
    assert re.fullmatch(r"moving-robot-\d{8}-\d{6}", default.name)
    assert (default / "features.jsonl").read_bytes() == (out / "features.jsonl").read_bytes()


CHROMIUM = next(
    (p for p in map(shutil.which, ("chromium", "chromium-browser", "google-chrome")) if p), None
)


@pytest.mark.skipif(CHROMIUM is None, reason="no chromium binary (apt-get install chromium)")
def test_report_renders_in_headless_chromium(ideal_dir, tmp_path):
    report = (ideal_dir[0] / "report.html").resolve()
    flags = [
        CHROMIUM,
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        "--disable-quic",
        "--no-first-run",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
        f"--user-data-dir={tmp_path / 'profile'}",
        "--window-size=1280,2000",
    ]
    dom = subprocess.run(
        [*flags, "--dump-dom", report.as_uri()], capture_output=True, text=True, timeout=90
    )
    assert dom.returncode == 0, dom.stderr[-2000:]
    assert dom.stdout.count("<table") >= 5 and "<svg" in dom.stdout
    assert "Detection Rates" in dom.stdout and "Person 1" in dom.stdout
    shot = tmp_path / "report.png"
    proc = subprocess.run(
        [*flags, f"--screenshot={shot}", report.as_uri()],
        capture_output=True,
        text=True,
        timeout=90,
    )
    assert proc.returncode == 0 and shot.is_file(), proc.stderr[-2000:]
    import cv2

    image = cv2.imread(str(shot))
    assert image.shape[:2] == (2000, 1280)
    assert image.std() > 20  # not a blank page
    # The map is drawn: the SVG's dark walls and coloured markers are on screen.
    assert (image.max(axis=2) - image.min(axis=2) > 80).sum() > 200  # coloured pixels
    assert (image.max(axis=2) < 60).sum() > 1000  # black walls and text


def test_evaluate_a_run_whose_ground_truth_has_no_frames(tmp_path):
    import json

    from victimfusion.sim.runs import evaluate_folder, run_scenario, write_run
    from victimfusion.sim.scenario import load_scenario

    run_dir = tmp_path / "run"
    write_run(run_scenario(load_scenario("ideal")), run_dir)
    truth = json.loads((run_dir / "ground_truth.json").read_text())
    truth.pop("frames")
    truth["duration"] = None
    for obj in truth["objects"]:  # as a person would write it for a real test
        obj.pop("features")
        obj.pop("index")
    (run_dir / "ground_truth.json").write_text(json.dumps(truth))
    evaluation, _, _ = evaluate_folder(run_dir)
    assert evaluation["objects"]  # objects are still matched against the ground truth
    (run_dir / "tracks.json").write_text("{broken")  # into the current set
    from victimfusion import VictimFusionError

    with pytest.raises(VictimFusionError, match=r"tracks.json: does not match .*manifest"):
        evaluate_folder(run_dir)
    objects = (run_dir / "objects.json").read_text()
    for name in ("current", "tracks.json", "objects.json", "manifest.json"):
        (run_dir / name).unlink()
    (run_dir / "objects.json").write_text(objects)  # the layout of plain files
    (run_dir / "tracks.json").write_text("{broken")
    with pytest.raises(VictimFusionError, match=r"tracks.json: cannot be read as JSON"):
        evaluate_folder(run_dir)
