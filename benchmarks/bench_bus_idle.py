"""The world node with nothing to do: how often it wakes and what that costs (issue 12).

A world node on an in-process bus, no message arriving, for ``--seconds``:
the blocking waits of its inbox per second (each one a wake-up of its loop)
and the process' CPU as % of one core. The world node sleeps until a
message arrives and wakes without one only for its periodic duties
(``IDLE_WAKE_S``); ``--baseline-src`` measures another tree's sources (an
older commit's, e.g. one whose loop polled every 50 ms) in the same run.

Run:  python3 benchmarks/bench_bus_idle.py [--baseline-src DIR] [--seconds 5]
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

CHILD = r'''
import sys, threading, time
from victimfusion.bus import nodes
from victimfusion.bus.transport import LocalBus
from victimfusion.config import load_config

waits = [0]
original = nodes._Inbox.get

def get(self, timeout):
    if timeout > 0:
        waits[0] += 1
    return original(self, timeout)

nodes._Inbox.get = get
world = nodes.WorldNode(LocalBus(), load_config())
thread = threading.Thread(target=world.run)
thread.start()
time.sleep(1.0)  # started
seconds = float(sys.argv[1])
waits[0] = 0
c0 = time.process_time()
time.sleep(seconds)
n, cpu = waits[0], time.process_time() - c0
world.stop.set()
thread.join()
print(f"{n / seconds:.1f} {100 * cpu / seconds:.2f}")
'''


def measure(src: Path, seconds: float) -> tuple[float, float]:
    env = {**os.environ, "PYTHONPATH": str(src)}
    out = subprocess.run([sys.executable, "-c", CHILD, str(seconds)], env=env, check=True,
                         capture_output=True, text=True).stdout.split()
    return float(out[0]), float(out[1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--baseline-src", type=Path, default=None)
    parser.add_argument("--seconds", type=float, default=5.0)
    args = parser.parse_args()
    runs = [("this tree", ROOT / "src")]
    if args.baseline_src is not None:
        runs.insert(0, ("baseline", args.baseline_src.resolve()))
    print(f"{'sources':<12} {'wake-ups/s':>10} {'CPU % core':>10}   (idle world node, "
          f"{args.seconds:g} s)")
    for name, src in runs:
        wakes, cpu = measure(src, args.seconds)
        print(f"{name:<12} {wakes:>10.1f} {cpu:>10.2f}   {src}")


if __name__ == "__main__":
    main()
