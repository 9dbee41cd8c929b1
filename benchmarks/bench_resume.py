"""How soon a resumed console shows the run's state: ``replay --console``, a decision,
SIGKILL, ``replay --console --resume``; the seconds from the restart until the console's
state has the decision and until the replay has caught up (default profile).

    python benchmarks/bench_resume.py [--rounds 3] [--kill-after 3.0]

Prints per round: start-up of the first run, seconds to the resumed state (the page's
``/api/state`` holds the verified victim), to the end of catching up, and the snapshot
the resume started from.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import signal
import sqlite3
import statistics
import subprocess
import sys
import tempfile
import time
import urllib.request
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

from victimfusion.sim.recordings import write_recording  # noqa: E402


def _start(args: list[str]) -> tuple[subprocess.Popen, str, str, float]:
    env = dict(os.environ, PYTHONPATH=str(ROOT / "src"))
    t0 = time.monotonic()
    proc = subprocess.Popen([sys.executable, "-m", "victimfusion", "replay", "--port", "0", *args],
                            stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True, env=env)
    while True:
        line = proc.stdout.readline()
        if not line:
            raise RuntimeError("the console did not start")
        m = re.search(r"(http://[^/]+)/\?token=(\S+)", line)
        if m:
            return proc, m.group(1), m.group(2), time.monotonic() - t0


def _state(base: str, token: str) -> dict:
    req = urllib.request.Request(base + "/api/state", headers={"X-Token": token})
    with urllib.request.urlopen(req, timeout=20) as r:
        return json.loads(r.read())


def _post(base: str, token: str, body: dict) -> dict:
    req = urllib.request.Request(base + "/api/verification", data=json.dumps(body).encode(),
                                 method="POST", headers={"X-Token": token,
                                                         "Content-Type": "application/json"})
    with urllib.request.urlopen(req, timeout=20) as r:
        return json.loads(r.read())


def _wait(pred, timeout=300.0, every=0.05):
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        v = pred()
        if v:
            return v, time.monotonic() - t0
        time.sleep(every)
    raise RuntimeError("timed out")


def one_round(bag: Path, work: Path, kill_after: float) -> dict:
    out = work / f"run-{time.monotonic_ns()}"
    proc, base, token, startup = _start([str(bag), "--console", "--rate", "0.5", "--no-mcap",
                                         "--out", str(out)])
    victim, _ = _wait(lambda: next((o["id"] for o in _state(base, token)["objects"]
                                    if o["type"] == "victim"), None))
    _post(base, token, {"action": "add", "type": "verified_victim", "object": victim})
    time.sleep(kill_after)  # the replay goes on a while after the decision
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    with sqlite3.connect(out / "journal.sqlite") as db:
        entries = db.execute("SELECT count(*) FROM inputs").fetchone()[0]
        snaps = db.execute("SELECT max(seq) FROM state_snapshots").fetchone()[0]
    t0 = time.monotonic()
    proc, base, token, _ = _start(["--resume", str(out), "--rate", "1000", "--no-mcap"])
    served = time.monotonic() - t0

    def has_decision():
        s = _state(base, token)
        return any(o["id"] == victim and o["type"] == "verified_victim" for o in s["objects"])

    _wait(has_decision)
    shown = time.monotonic() - t0
    _wait(lambda: _state(base, token)["source_done"])
    caught_up = time.monotonic() - t0
    proc.send_signal(signal.SIGINT)
    proc.wait(timeout=60)
    return {"startup": startup, "served": served, "shown": shown, "caught_up": caught_up,
            "entries": entries, "snapshot_seq": snaps}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--kill-after", type=float, default=3.0)
    a = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        bag = work / "robot.bag"
        write_recording(bag, "ros1")
        rows = [one_round(bag, work, a.kill_after) for _ in range(a.rounds)]
    print("profile: default; recording: the demo recording (ROS 1 bag, 4 s, 80 frames)")
    print(f"{'round':>5} {'first start s':>13} {'served s':>9} {'state shown s':>13} "
          f"{'caught up s':>11} {'journal rows':>12} {'snapshot at':>11}")
    for i, r in enumerate(rows, 1):
        print(f"{i:>5} {r['startup']:>13.2f} {r['served']:>9.2f} {r['shown']:>13.2f} "
              f"{r['caught_up']:>11.2f} {r['entries']:>12} {str(r['snapshot_seq']):>11}")
    for key in ("served", "shown", "caught_up"):
        vals = [r[key] for r in rows]
        print(f"{key}: median {statistics.median(vals):.2f} s, worst {max(vals):.2f} s")


if __name__ == "__main__":
    main()
