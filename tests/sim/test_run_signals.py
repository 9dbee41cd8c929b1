"""`victimfusion run` stopped by SIGINT/SIGTERM: what was done is written, exit 130/143."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import threading
from pathlib import Path

import pytest

from victimfusion.config import load_config
from victimfusion.sim import simulate
from victimfusion.sim.runs import run_scenario, stopped_at
from victimfusion.sim.scenario import load_scenario

SRC = Path(__file__).resolve().parents[2] / "src"


def test_a_stop_during_the_simulation_ends_the_stream_there():
    scenario = load_scenario("moving-robot")
    full = simulate(scenario, seed=1)
    polls = []
    part = simulate(scenario, seed=1, should_stop=lambda: polls.append(1) or len(polls) > 40)
    assert 0 < len(part.messages) < len(full.messages)
    assert part.messages == full.messages[: len(part.messages)]  # the same stream, cut
    assert part.ground_truth["duration"] < full.ground_truth["duration"]
    assert all(m["stamp"] < part.ground_truth["duration"] for m in part.messages)


def test_a_run_stopped_in_the_loop_describes_the_stream_the_world_model_took():
    scenario = load_scenario("moving-robot")
    config = load_config()
    ticks = []
    full = simulate(scenario, seed=1, should_stop=lambda: ticks.append(1) and False)
    seen = []  # the simulation polls once per tick, then the loop once per input
    run = run_scenario(scenario, config, seed=1,
                       should_stop=lambda: seen.append(1) or len(seen) > len(ticks) + 200)
    assert run.interrupted
    n = len(run.sim.messages)
    assert n == 200 < len(full.messages)  # 201 inputs: the map, then 200 messages
    truth = run.sim.ground_truth
    assert truth["interrupted"] and truth["duration"] == run.sim.messages[-1]["stamp"]
    assert all(f["line"] < n for f in truth["frames"]) and len(truth["frames"]) == n
    assert run.tracks["stamp"] == run.sim.messages[-1]["stamp"]  # the world model's last one
    assert run.evaluation["duration"] == truth["duration"]


def test_stopped_at_zero_messages_is_an_empty_stream():
    sim = simulate(load_scenario("ideal"), seed=1)
    empty = stopped_at(sim, 0)
    assert empty.messages == [] and empty.ground_truth["frames"] == []
    assert empty.ground_truth["duration"] == 0.0


@pytest.mark.parametrize("sig, code", [(signal.SIGTERM, 143), (signal.SIGINT, 130)])
def test_a_signal_while_the_run_plays_writes_the_run_folder_and_exits(tmp_path, sig, code):
    out = tmp_path / "run"
    env = {**os.environ, "PYTHONPATH": str(SRC)}
    proc = subprocess.Popen(
        [sys.executable, "-m", "victimfusion", "run", "moving-robot", "--out", str(out),
         "--rate", "1", "--no-mcap", "--seed", "1"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env,
    )
    said: list[str] = []
    watchdog = threading.Timer(120, proc.kill)  # a run that never says it: no endless wait
    watchdog.start()
    try:
        # the real-time loop has taken its first 200 batches (it says "world model" in a
        # log): the signal lands while the stream plays, never before any output exists
        for line in proc.stderr:
            said.append(line)
            if line.startswith("world model"):
                break
        assert proc.poll() is None, "".join(said)  # still playing when the signal comes
        proc.send_signal(sig)
        _, rest = proc.communicate(timeout=120)
        stderr = "".join(said) + rest
    finally:
        watchdog.cancel()
        proc.kill()
    assert proc.returncode == code, stderr
    assert "interrupted: the run up to" in stderr and "Traceback" not in stderr
    lines = (out / "features.jsonl").read_text().splitlines()
    truth = json.loads((out / "ground_truth.json").read_text())
    full = simulate(load_scenario("moving-robot"), seed=1)
    assert 0 < len(lines) < len(full.messages)
    assert [json.loads(line) for line in lines] == full.messages[: len(lines)]
    assert truth["interrupted"] and truth["duration"] < full.ground_truth["duration"]
    evaluation = json.loads((out / "evaluation.json").read_text())
    assert evaluation["duration"] == truth["duration"]
    for name in ("tracks.json", "objects.json", "report.html", "config.yaml"):
        assert (out / name).is_file(), name


def test_the_run_folder_gets_its_map_by_rename_and_no_temporary_is_left(tmp_path):
    from victimfusion.geometry.grid import OccupancyGrid
    from victimfusion.sim.runs import write_run

    run = run_scenario(load_scenario("ideal"), load_config(), seed=1)
    write_run(run, tmp_path)
    assert not [p.name for p in tmp_path.iterdir() if p.name.startswith(".")]
    grid = OccupancyGrid.load(tmp_path / "map.yaml")
    assert (grid.data == run.sim.grid.data).all()
