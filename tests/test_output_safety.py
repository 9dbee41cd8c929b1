"""Outputs are never lost and never half-written: signals, kills and a full disk."""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import random
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from tests.helpers import batch

SRC = Path(__file__).resolve().parents[1] / "src"


def start_track(out: Path, *args: str) -> subprocess.Popen:
    env = {**os.environ, "PYTHONPATH": str(SRC)}
    return subprocess.Popen(
        [sys.executable, "-m", "victimfusion", "track", "-", "--out", str(out), "-q", *args],
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        env=env,
        text=True,
    )


def lines(t0: int, t1: int) -> str:
    """Batches at stamps t0..t1-1 (0.5 s apart), each with a face and a hole."""
    out = []
    for i in range(t0, t1):
        out.append(json.dumps(batch(0.5 * i, "face", [((2.0, 0.0, 0.4), 0.1)])))
        out.append(json.dumps(batch(0.5 * i, "hole", [((3.0, 1.0, 0.2), 0.15)])))
    return "\n".join(out) + "\n"


def consistent(out: Path) -> dict:
    """The manifest of the current set, after checking that the set is whole and not mixed.

    ``current`` is resolved once (as a reader does); both files of that set are
    strict JSON and match its manifest's hashes, and the top-level names lead
    into the same set.
    """
    folder = out / os.readlink(out / "current")
    manifest = json.loads((folder / "manifest.json").read_text())
    for name in ("tracks.json", "objects.json"):
        data = (folder / name).read_bytes()
        assert hashlib.sha256(data).hexdigest() == manifest["sha256"][name], name
        json.loads(data, parse_constant=lambda c: pytest.fail(f"{c} in a result file"))
        assert os.readlink(out / name) == f"current/{name}"
    assert manifest["checkpoint"] == folder.name
    return manifest


def wait_for(predicate, timeout: float = 60.0) -> None:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        with contextlib.suppress(OSError, ValueError, KeyError, AssertionError):
            if predicate():
                return
        time.sleep(0.05)
    pytest.fail("timed out")


def checkpoint_at_least(out: Path, stamp: float):
    return lambda: consistent(out)["stamp"] >= stamp


@pytest.mark.parametrize("sig, code", [(signal.SIGTERM, 143), (signal.SIGINT, 130)])
def test_sigterm_and_sigint_write_the_final_outputs(tmp_path, sig, code):
    out = tmp_path / "out"
    proc = start_track(out, "--checkpoint", "0")  # a set after every message
    proc.stdin.write(lines(0, 10))
    proc.stdin.flush()
    # all 20 messages taken: the replay is running and waiting for input
    wait_for(lambda: consistent(out)["messages"] == 20)
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == code, err  # 128 + the signal, as a shell reports it
    assert "interrupted: the results so far are in" in err
    manifest = consistent(out)
    assert manifest["stamp"] == 4.5 and manifest["messages"] == 20
    tracks = json.loads((out / "tracks.json").read_text())["tracks"]
    assert {t["feature_type"] for t in tracks} == {"face", "hole"}
    assert json.loads((out / "objects.json").read_text())["objects"]  # fused at the end


def test_sigkill_leaves_the_files_of_the_last_checkpoint(tmp_path):
    out = tmp_path / "out"
    proc = start_track(out, "--checkpoint", "1")
    proc.stdin.write(lines(0, 8))
    proc.stdin.flush()
    wait_for(checkpoint_at_least(out, 3.0))
    before = consistent(out)
    proc.kill()
    proc.wait(timeout=30)
    assert consistent(out) == before  # valid, consistent, of the last checkpoint
    assert before["stamp"] >= 3.0


def test_sigkill_at_any_time_during_a_long_track_leaves_the_last_checkpoint(tmp_path):
    stream = tmp_path / "long.jsonl"
    stream.write_text(lines(0, 4000))
    env = {**os.environ, "PYTHONPATH": str(SRC)}
    rng = random.Random(9)
    for k in range(6):
        out = tmp_path / f"out{k}"
        proc = subprocess.Popen(
            [sys.executable, "-m", "victimfusion", "track", str(stream), "--out", str(out),
             "-q", "--checkpoint", "0"],  # a set after every message: kills land mid-write
            env=env,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
        wait_for(lambda out=out: (out / "current").is_symlink())  # checkpoints under way
        time.sleep(rng.uniform(0.0, 0.4))
        proc.kill()
        proc.wait(timeout=30)
        newest = max(int(p.name) for p in (out / "checkpoints").iterdir()
                     if not p.name.startswith("."))
        manifest = consistent(out)
        # the last complete set is current: a newer folder exists only as a whole set
        # that the kill kept from being swapped in
        assert int(manifest["checkpoint"]) in (newest, newest - 1)
        assert manifest["messages"] >= 1


def _write_sets_until_killed(out: Path, seed: int, write_result_set) -> None:  # a fork's child
    rng = random.Random(seed)
    n = 0
    while True:
        n += 1
        tracks = {"stamp": float(n), "tracks": [{"id": f"face/{i}"} for i in range(n % 50)]}
        objects = {"stamp": float(n), "objects": [{"id": f"object/{rng.random()}"}] * (n % 7)}
        write_result_set(out, tracks, objects, n)


@pytest.mark.skipif(not hasattr(os, "fork"), reason="needs fork")
def test_sigkill_at_hundreds_of_random_moments_never_leaves_a_mixed_set(tmp_path):
    from victimfusion.runtime.files import read_result_set, write_result_set

    rng = random.Random(5)
    out = tmp_path / "out"
    kills, seen = 0, set()
    deadline = time.monotonic() + 20.0
    while kills < 150 and time.monotonic() < deadline:
        pid = os.fork()
        if pid == 0:  # pragma: no cover - the child never returns
            try:
                _write_sets_until_killed(out, kills, write_result_set)  # imported before
            finally:
                os._exit(1)
        time.sleep(rng.uniform(0.0, 0.08))  # a set takes ~20 ms (three fsyncs)
        os.kill(pid, signal.SIGKILL)
        os.waitpid(pid, 0)
        kills += 1
        if not (out / "current").is_symlink():
            continue  # killed before the first set
        manifest = consistent(out)
        result = read_result_set(out)
        n = manifest["messages"]
        assert result["tracks"]["stamp"] == result["objects"]["stamp"] == float(n)
        assert len(result["tracks"]["tracks"]) == n % 50
        seen.add(int(manifest["checkpoint"]))
        leftovers = [p for p in (out / "checkpoints").iterdir() if not p.name.startswith(".")]
        assert len(leftovers) <= 3  # old sets are pruned
    assert kills >= 50 and len(seen) >= 10


def test_a_folder_of_plain_files_and_a_mixed_one_are_read_or_refused(tmp_path):
    from victimfusion.errors import VictimFusionError
    from victimfusion.runtime.files import read_result_set

    (tmp_path / "tracks.json").write_text('{"stamp": 1.0, "tracks": []}')
    (tmp_path / "objects.json").write_text('{"stamp": 1.0, "objects": []}')
    assert read_result_set(tmp_path)["manifest"] is None  # the layout before result sets
    digest = hashlib.sha256(b'{"stamp": 2.0, "tracks": []}').hexdigest()
    (tmp_path / "manifest.json").write_text(json.dumps(
        {"sha256": {"tracks.json": digest, "objects.json": digest}}))
    with pytest.raises(VictimFusionError, match="a set mixed from two writes"):
        read_result_set(tmp_path)
    with pytest.raises(VictimFusionError, match="no tracks.json"):
        read_result_set(tmp_path / "nothing")


@pytest.fixture
def tiny_disk(tmp_path):
    mnt = tmp_path / "disk"
    mnt.mkdir()
    res = subprocess.run(
        ["mount", "-t", "tmpfs", "-o", "size=64k", "tmpfs", str(mnt)], capture_output=True
    )
    if res.returncode != 0:
        pytest.skip(f"cannot mount a small tmpfs here: {res.stderr.decode().strip()}")
    try:
        yield mnt
    finally:
        subprocess.run(["umount", str(mnt)], check=False)


def test_a_full_disk_leaves_the_previous_good_files_and_says_so(tmp_path, tiny_disk):
    config = tmp_path / "c.yaml"
    config.write_text("feature_types:\n  hole: {min_features: 1}\n")
    # every batch adds 10 holes far apart: tracks.json grows until the 64 kB disk is full
    stream = []
    for i in range(60):
        feats = [((float(i), float(k), 0.2), 0.1) for k in range(10)]
        stream.append(json.dumps(batch(float(i), "hole", feats, fov=None)))
    path = tmp_path / "s.jsonl"
    path.write_text("\n".join(stream) + "\n")
    out = tiny_disk / "out"
    env = {**os.environ, "PYTHONPATH": str(SRC)}
    res = subprocess.run(
        [sys.executable, "-m", "victimfusion", "track", str(path), "--out", str(out), "-q",
         "--checkpoint", "1", "--config", str(config)],
        capture_output=True,
        text=True,
        env=env,
        timeout=120,
    )
    assert res.returncode == 2, res.stderr
    assert "No space left on device" in res.stderr
    assert "the files of the last complete write (if any) are intact" in res.stderr
    manifest = consistent(out)
    assert 0 < manifest["messages"] < 60
    assert not [p.name for p in (out / "checkpoints").iterdir() if p.name.endswith(".tmp")]
    assert not [p.name for p in out.iterdir() if p.name.endswith(".tmp")]
