"""Scenarios bounded before they run, user text printed as it is, outputs checked first."""

from __future__ import annotations

import copy
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from tests.helpers import batch
from victimfusion.errors import ScenarioError
from victimfusion.sim.scenario import scenario_from_mapping

SRC = Path(__file__).resolve().parents[1] / "src"
SCENARIOS = SRC / "victimfusion" / "sim" / "scenarios"


def cli(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": str(SRC), "COLUMNS": "200"}
    return subprocess.run(
        [sys.executable, "-m", "victimfusion", *args],
        capture_output=True,
        text=True,
        env=env,
        cwd=cwd,
        timeout=300,
    )


def moving_robot() -> dict:
    return yaml.safe_load((SCENARIOS / "moving-robot.yaml").read_text())


def changed(path: str, value, **also) -> dict:
    """The moving-robot scenario with ``path`` (and ``also``, ``__`` for dots) set."""
    data = copy.deepcopy(moving_robot())
    for key, v in {path: value, **{k.replace("__", "."): x for k, x in also.items()}}.items():
        *parents, last = key.split(".")
        node = data
        for p in parents:
            node = node[int(p)] if isinstance(node, list) else node[p]
        if isinstance(node, list):
            node[int(last)] = v
        else:
            node[last] = v
    return data


@pytest.mark.parametrize(
    ("path", "value", "fragment", "also"),
    [
        # these passed validation and then crashed the simulator or ran for minutes
        ("duration", 1e9, "duration = 1000000000.0", {}),
        ("robots.0.waypoints.0.speed", 1e-300, "speed = 1e-300", {}),
        ("false_features.clutter.0.rate", 1e12, "rate = 1000000000000.0", {}),
        ("false_features.clutter.0.z_range", [1, 0], "z_range must be [min, max]", {}),
        (
            "false_features.clutter.0.rate",
            900.0,
            "false_features.clutter would make about",
            {"duration": 3000.0},
        ),
        ("duration", 90000.0, "sensor frames", {}),
        ("false_features.clutter.0.radius", 1e-9, "radius = 1e-09", {}),
        ("objects.0.position", [1e300, 0, 0], "objects.0.position.0", {}),
        ("robots.0.sensors.0.p_unseen", 0.9, "must be above p_unseen", {}),
    ],
)
def test_scenario_numbers_are_bounded_before_the_simulation(path, value, fragment, also):
    with pytest.raises(ScenarioError) as info:
        scenario_from_mapping(changed(path, value, **also), "moving-robot.yaml")
    assert fragment in str(info.value)


def test_the_built_in_scenarios_are_within_the_bounds():
    files = sorted(SCENARIOS.glob("*.yaml"))
    # the five of the thesis (6.1) at least: an empty folder must not pass
    names = {f.stem for f in files}
    assert {"ideal", "moving-robot", "walking-victim", "hidden-victim",
            "long-distance"} <= names, names
    for f in files:
        scenario = scenario_from_mapping(yaml.safe_load(f.read_text()), str(f), SCENARIOS)
        # loaded within every bound (a ScenarioError fails the test) and of real content
        assert scenario.name and scenario.objects and scenario.robots, f
        assert scenario.duration is None or scenario.duration > 0, f  # None: the paths


def test_user_text_is_never_markup_or_emoji(tmp_path):
    # rich used to crash on "[/bold]" and turn "file.jsonl:100:" into an emoji
    (tmp_path / "[").mkdir()
    stream = tmp_path / "[" / "bold]x:100:.jsonl"  # the path holds "[/bold]" and ":100:"
    lines = [json.dumps(batch(float(i), "face", [((2, 0, 0.4), 0.1)])) for i in range(3)]
    stream.write_text("\n".join(lines + ['{"stamp": [/red]}']) + "\n")
    res = cli("track", str(stream), "--out", str(tmp_path / "out"))
    assert res.returncode == 0, res.stderr
    assert f"{stream}:4: skipped: invalid JSON" in res.stderr
    assert "Objects after" in res.stdout and f"{stream}" in res.stdout
    assert "\N{HUNDRED POINTS SYMBOL}" not in res.stdout + res.stderr
    bad = tmp_path / "[" / "bold]s:smile:.yaml"
    bad.write_text("name: x\n")
    res = cli("run", str(bad), "--out", str(tmp_path / "run"))
    assert res.returncode == 2 and "Traceback" not in res.stderr
    assert "bold]s:smile:.yaml: map: missing" in res.stderr  # printed as it is


def test_annotate_with_a_bad_path_is_checked_before_any_output(tmp_path):
    import cv2
    import numpy as np

    png = tmp_path / "color.png"
    cv2.imwrite(str(png), np.full((120, 160, 3), 128, np.uint8))
    for target in (tmp_path / "no" / "such" / "a.png", tmp_path, tmp_path / "a.txt"):
        res = cli("detect", "--color", str(png), "--annotate", str(target))
        assert res.returncode == 2, (target, res.stderr)
        assert res.stdout == "" and "--annotate" in res.stderr


@pytest.mark.parametrize("command", ["track", "run"])
def test_out_is_checked_before_the_work_starts(tmp_path, command):
    a_file = tmp_path / "file"
    a_file.write_text("x")
    for out, fragment in ((a_file, "is a file"), (a_file / "sub", "which is a file")):
        res = cli(command, "--out", str(out))
        assert res.returncode == 2 and fragment in res.stderr, res.stderr
        assert "simulation" not in res.stderr  # the simulator never started
    # an unwritable place (a read-only file system even for root)
    res = cli(command, "--out", "/proc/victimfusion-out")
    assert res.returncode == 2 and "cannot write results there" in res.stderr


def test_runs_that_read_no_message_exit_non_zero(tmp_path):
    empty = tmp_path / "empty.jsonl"
    empty.write_text("")
    res = cli("track", str(empty), "--out", str(tmp_path / "o"))
    assert res.returncode == 2 and "0 of 0 lines" in res.stderr
    junk = tmp_path / "junk.jsonl"
    junk.write_text("{}\n[1]\nnot json\n")
    res = cli("track", str(junk), "--out", str(tmp_path / "o2"))
    assert res.returncode == 2 and "0 of 3 lines" in res.stderr
    run_dir = tmp_path / "run"
    run_dir.mkdir()
    for name in ("features.jsonl", "tracks.json", "objects.json"):
        (run_dir / name).write_text("" if name.endswith("l") else '{"tracks": [], "objects": []}')
    (run_dir / "ground_truth.json").write_text('{"feature_types": {}, "objects": []}')
    res = cli("evaluate", "--run", str(run_dir))
    assert res.returncode == 2 and "holds no message" in res.stderr


def test_run_refuses_sensor_probabilities_the_world_model_would_reject(tmp_path):
    data = changed("robots.0.sensors.0.p_unseen", 0.005)
    path = tmp_path / "scenario.yaml"
    path.write_text(yaml.safe_dump(data))
    res = cli("run", str(path), "--out", str(tmp_path / "out"))
    assert res.returncode == 2
    assert "p_unseen of hole = 0.005: outside the band [0.01, 0.99]" in res.stderr
    assert "simulation" not in res.stderr  # refused before simulating
