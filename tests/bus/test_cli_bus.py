"""``victimfusion live`` as a user runs it, and the core without Zenoh."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

SRC = Path(__file__).resolve().parents[2] / "src"
ENV = {**os.environ, "PYTHONPATH": str(SRC)}


def _cli(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "victimfusion", *map(str, args)],
                          capture_output=True, text=True, env=ENV, cwd=cwd, timeout=300)


def test_live_runs_the_whole_graph_in_one_process_and_writes_the_objects(bag, reference,
                                                                         tmp_path):
    config = tmp_path / "robot.yaml"
    config.write_text("bus:\n  image_queue: 500\n")
    out = tmp_path / "live"
    result = _cli("live", "--config", config, "--recording", bag, "--rate", "4", "--out", out)
    assert result.returncode == 0, result.stderr
    assert "victim" in result.stdout and "dropped: nothing" in result.stdout
    assert "the detectors took all 80 camera frames (none dropped at --rate 4)" in result.stdout
    # nothing dropped: the objects of the replay
    assert json.loads((out / "objects.json").read_text()) == reference
    # without --console too, every accepted input is in the run folder's journal
    from victimfusion.runtime.journal import check_journal
    from victimfusion.runtime.pipeline import read_meta

    assert check_journal(out) > 0 and read_meta(out).command == "live"
    assert not (out / "journal.sqlite-running").exists()  # a clean stop


def test_live_on_a_recording_says_how_many_frames_it_dropped_and_what_that_costs(bag, tmp_path):
    # at 1000x the recording's speed no detector keeps up (the bus keeps the newest frame)
    config = tmp_path / "robot.yaml"
    config.write_text("bus:\n  image_queue: 1\n")
    result = _cli("live", "--config", config, "--recording", bag, "--rate", "1000", "--out",
                  tmp_path / "live")
    assert result.returncode == 0, result.stderr
    import re

    said = re.search(r"the detectors took (\d+) of (\d+) camera frames: (\d+) \(\d+ %\) were "
                     r"dropped because they could not keep up at --rate 1000", result.stdout)
    assert said, result.stdout
    taken, received, dropped = map(int, said.groups())
    assert taken + dropped == received and dropped > 0
    assert f"dropped: {dropped} images" in result.stdout
    assert "`victimfusion replay` takes every frame" in result.stdout


def test_live_without_a_source_and_node_with_an_unknown_name_exit_2(tmp_path):
    result = _cli("live")
    assert result.returncode == 2 and "--recording" in result.stderr
    result = _cli("node", "planner")
    assert result.returncode == 2 and "accepted: world" in result.stderr


def test_the_core_does_not_import_zenoh():
    code = ("import sys, victimfusion, victimfusion.world, victimfusion.runtime, "
            "victimfusion.cli, victimfusion.bus.nodes; print('zenoh' in sys.modules)")
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                            env=ENV, timeout=60)
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip() == "False"
