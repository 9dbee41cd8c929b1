"""``track`` and ``replay`` checkpoint by default (issue 26.7): a SIGKILL keeps the results.

Each test kills the process only after the first result set exists and while
the process is still running (it is checked before and after the kill).
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
from pathlib import Path

from tests.helpers import batch, wait_until
from victimfusion.runtime.files import read_result_set

SRC = Path(__file__).resolve().parents[2] / "src"
ENV = {**os.environ, "PYTHONPATH": str(SRC)}


def _lines(t0: int, t1: int) -> str:
    return "".join(json.dumps(batch(0.5 * i, "face", [((2.0, 0.0, 0.4), 0.1)])) + "\n"
                   for i in range(t0, t1))


def _newest_set(out: Path) -> int:
    """The number of the newest result set written (older ones are pruned)."""
    folder = out / "checkpoints"
    numbers = [int(p.name) for p in folder.iterdir() if p.name.isdigit()] if folder.is_dir() else []
    return max(numbers, default=0)


def _kill_running(proc: subprocess.Popen) -> None:
    assert proc.poll() is None, "the process ended before the kill"
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=30)
    assert proc.returncode == -signal.SIGKILL  # the kill, not an end of its own, stopped it


def test_a_killed_track_keeps_its_tracks_and_objects_without_asking(tmp_path):
    out = tmp_path / "run"
    proc = subprocess.Popen(
        [sys.executable, "-m", "victimfusion", "track", "-", "--out", str(out), "-q"],
        stdin=subprocess.PIPE, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, env=ENV,
        text=True,
    )
    try:
        proc.stdin.write(_lines(0, 80))  # 40 s of stream; stdin stays open: it keeps running
        proc.stdin.flush()
        # the default period (15 s of stream): a set at the start, at 15 s and at 30 s
        wait_until(lambda: _newest_set(out) >= 3, timeout=120, what="the default checkpoints")
        _kill_running(proc)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    result = read_result_set(out)
    assert result["objects"]["objects"] and result["tracks"]["tracks"]
    assert result["objects"]["stamp"] >= 30.0


def test_checkpoint_off_writes_only_at_the_end(tmp_path):
    out = tmp_path / "run"
    done = subprocess.run(
        [sys.executable, "-m", "victimfusion", "track", "-", "--out", str(out), "-q",
         "--checkpoint", "off"], input=_lines(0, 80), capture_output=True, text=True, env=ENV,
        timeout=120)
    assert done.returncode == 0, done.stderr
    assert _newest_set(out) == 1
    bad = subprocess.run(
        [sys.executable, "-m", "victimfusion", "track", "-", "--out", str(tmp_path / "x"),
         "--checkpoint", "often"], input="", capture_output=True, text=True, env=ENV, timeout=120)
    assert bad.returncode == 2 and "'off'" in bad.stderr


def test_a_killed_replay_keeps_its_tracks_and_objects_without_asking(bags, tmp_path):
    out = tmp_path / "run"
    proc = subprocess.Popen(
        [sys.executable, "-m", "victimfusion", "replay", str(bags["ros1"][0]), "--out",
         str(out), "--rate", "0.25", "--no-mcap"],  # 4 s of recording in 16 s
        stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, env=ENV, text=True,
    )
    try:
        wait_until(lambda: (out / "objects.json").is_file(), timeout=120,
                   what="the first checkpoint")
        _kill_running(proc)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    result = read_result_set(out)
    assert "objects" in result["objects"] and "tracks" in result["tracks"]
