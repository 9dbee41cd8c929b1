"""``victimfusion console STREAM.jsonl`` and ``victimfusion run --console`` as a user runs them."""

from __future__ import annotations

import json
import signal

from tests.helpers import wait_until
from victimfusion.runtime import EXAMPLE_STREAM


def _wait(predicate):
    return wait_until(predicate, 30.0, every=0.1)


def test_console_on_a_jsonl_stream_then_ctrl_c_writes_the_results(start_console, tmp_path):
    from importlib import resources

    stream = tmp_path / "arena.jsonl"
    stream.write_bytes(resources.files("victimfusion").joinpath(EXAMPLE_STREAM).read_bytes())
    server = start_console(str(stream), "--rate", "0", "--out", str(tmp_path / "run"))
    _wait(lambda: server.state()["source_done"])
    types = sorted(o["type"] for o in server.state()["objects"])
    assert "verified_victim" in types  # the example stream verifies a victim itself
    assert server.stop() == 0
    objects = json.loads((tmp_path / "run" / "objects.json").read_text())
    assert sorted(o["type"] for o in objects["objects"]) == types
    assert any("the stream has ended" in line for line in server.stderr)


def test_run_with_console_writes_the_run_folder_with_the_operators_decisions(
    start_console, tmp_path
):
    out = tmp_path / "run"
    server = start_console("ideal", "--console", "--rate", "1000", "--out", str(out), command="run")
    _wait(lambda: server.state()["source_done"])
    victim = next(o["id"] for o in server.state()["objects"] if o["type"] == "victim")
    status, body = server.request(
        "POST",
        "/api/verification",
        {"verification": {"action": "add", "type": "verified_victim", "object": victim}},
    )
    assert status == 200, body
    server.proc.send_signal(signal.SIGTERM)  # as a service manager stops it
    assert server.proc.wait(timeout=60) == 0
    for name in ("evaluation.json", "report.html", "features.jsonl", "journal.sqlite"):
        assert (out / name).is_file(), name
    objects = json.loads((out / "objects.json").read_text())["objects"]
    assert {o["id"]: o["type"] for o in objects}[victim] == "verified_victim"


def test_a_new_run_into_a_folder_with_a_journal_is_refused(tmp_path):
    import subprocess
    import sys

    from tests.console.conftest import SRC

    (tmp_path / "journal.sqlite").write_bytes(b"")
    env = {"PYTHONPATH": str(SRC), "PATH": "/usr/bin:/bin"}
    res = subprocess.run(
        [
            sys.executable,
            "-m",
            "victimfusion",
            "console",
            "ideal",
            "--port",
            "0",
            "--out",
            str(tmp_path),
        ],
        capture_output=True,
        text=True,
        env=env,
        timeout=120,
    )
    assert res.returncode == 2 and "has a journal of another run already" in res.stderr
    res = subprocess.run(
        [sys.executable, "-m", "victimfusion", "console", "--resume", str(tmp_path / "none")],
        capture_output=True,
        text=True,
        env=env,
        timeout=120,
    )
    assert res.returncode == 2 and "no journal.sqlite" in res.stderr


def test_replay_with_console_shows_the_recordings_objects_and_takes_a_verification(
    start_console, tmp_path
):
    from tests.runtime.bagdata import write_recording

    bag = tmp_path / "run.bag"
    truth = write_recording(bag, "ros1")
    out = tmp_path / "replayed"
    server = start_console(str(bag), "--console", "--rate", "1000", "--no-mcap", "--out",
                           str(out), command="replay")
    _wait(lambda: server.state()["source_done"])
    victims = [o for o in server.state()["objects"] if o["type"] == "victim"]
    near = [o for o in victims
            if sum((a - b) ** 2 for a, b in zip(o["position"], truth.face, strict=True)) < 0.01]
    assert near, victims
    status, reply = server.request("POST", "/api/verification", {"action": "add",
                                   "type": "verified_victim", "object": near[0]["id"]})
    assert status == 200, reply
    _wait(lambda: any(o["type"] == "verified_victim" for o in server.state()["objects"]))
    assert server.stop() == 0
    objects = json.loads((out / "objects.json").read_text())["objects"]
    assert any(o["type"] == "verified_victim" and o["id"] == near[0]["id"] for o in objects)
    assert (out / "journal.sqlite").is_file()  # the decision is journaled


def test_console_options_on_the_wrong_command_or_journal_exit_2_naming_the_problem(tmp_path):
    import os
    import subprocess
    import sys

    from tests.console.conftest import SRC
    from victimfusion.runtime.journal import Journal

    env = dict(os.environ, PYTHONPATH=str(SRC))

    def cli(*args):
        return subprocess.run([sys.executable, "-m", "victimfusion", *args],
                              capture_output=True, text=True, env=env, timeout=120)

    res = cli("node", "detectors", "--console")
    assert res.returncode == 2 and "--console and --resume are for the world node" in res.stderr
    res = cli("replay")
    assert res.returncode == 2
    assert "replay needs a RECORDING (or --example, or --resume RUN_DIR)" in res.stderr
    journal = Journal(tmp_path, {"source": {"kind": "scenario", "name": "ideal"}})
    journal.start(None)
    journal.finish(None, None)
    res = cli("replay", "--resume", str(tmp_path))
    assert res.returncode == 2 and "not the journal of a replay" in res.stderr
    for meta, said in (({"command": "replay", "recording": "x.bag"}, "replay --console --resume"),
                       ({"command": "live", "source": {"kind": "bus"}}, "cannot be resumed")):
        folder = tmp_path / meta["command"]
        journal = Journal(folder, meta)
        journal.start(None)
        journal.finish(None, None)
        res = cli("console", "--resume", str(folder))
        assert res.returncode == 2 and said in res.stderr, res.stderr
