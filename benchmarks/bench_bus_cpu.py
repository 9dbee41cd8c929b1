"""CPU per node of the graph as three processes on Zenoh (loopback), at a camera's rate.

The synthetic recording of ``tests/runtime/bagdata.py`` (RGB-D at 10 Hz, the
thermal camera at ``--thermal-hz / --rate``) is played at ``--rate`` x its
speed; the defaults give the thesis' rates: RGB-D at the Kinect's 30 Hz and
the thermal camera at 120 Hz (``--thermal-hz 30`` gives the old figure, both
at 30 Hz). Each node runs as its own process (``victimfusion node``); the
figure is each process's CPU seconds (user + system, from
``/proc/<pid>/stat``) over the recording's wall time, start-up excluded, as
% of one core, with the frames each detector node took and dropped. The
in-process replay of the same recording (``victimfusion replay``, as fast as
it goes) is the baseline: its CPU seconds per stream second. Before the
sensors start, each node's CPU in the quietest second of ``--idle`` with nothing
to do is measured too (a node that polls shows here; ``--src`` runs another tree's
code, e.g. an older commit's, with this same harness).

Run:  python3 benchmarks/bench_bus_cpu.py [--rate 3] [--thermal-hz 120] [--src DIR]
"""

from __future__ import annotations

import argparse
import json
import os
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
ENV = {**os.environ, "PYTHONPATH": str(ROOT / "src")}
TICK = os.sysconf("SC_CLK_TCK")


def _cpu(pid: int) -> float:
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / TICK


def _port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def main() -> None:
    from tests.runtime.bagdata import write_recording

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rate", type=float, default=3.0)
    parser.add_argument("--thermal-hz", type=float, default=120.0,
                        help="the thermal camera's rate as played (the thesis': 120 Hz)")
    parser.add_argument("--idle", type=float, default=5.0,
                        help="seconds before the sensors start; the quietest one is the idle "
                        "CPU")
    parser.add_argument("--src", type=Path, default=ROOT / "src",
                        help="the victimfusion sources to run (default: this tree's)")
    args = parser.parse_args()
    ENV["PYTHONPATH"] = str(args.src.resolve())
    tmp = Path(tempfile.mkdtemp(prefix="bench-bus-"))
    bag = tmp / "run_sqlite3"
    truth = write_recording(bag, "sqlite3", thermal_rate_hz=args.thermal_hz / args.rate)
    config = tmp / "robot.yaml"
    config.write_text("bus:\n  image_queue: 8\n")
    ports = [_port() for _ in range(3)]

    def start(slot: int, *a: str) -> subprocess.Popen:
        connect = [x for i, p in enumerate(ports) if i != slot
                   for x in ("--connect", f"tcp/127.0.0.1:{p}")]
        return subprocess.Popen([sys.executable, "-m", "victimfusion", "node", *a, "-c",
                                 str(config), "--listen", f"tcp/127.0.0.1:{ports[slot]}",
                                 *connect], env=ENV,
                                # a file, not a pipe nobody reads: a full pipe would stall a node
                                stdout=open(tmp / f"{a[0]}.log", "w"),  # noqa: SIM115
                                stderr=subprocess.STDOUT, text=True)

    procs = {}
    try:
        procs["world"] = start(0, "world", "--until-end")
        procs["detectors"] = start(1, "detectors")
        time.sleep(3.0)  # imports done
        idle = {n: 1.0 for n in procs}  # the quietest second of --idle (start-up settles)
        for _ in range(max(int(args.idle), 1)):
            c0 = {n: _cpu(p.pid) for n, p in procs.items()}
            time.sleep(1.0)
            idle = {n: min(idle[n], _cpu(p.pid) - c0[n]) for n, p in procs.items()}
        procs["sensors"] = start(2, "sensors", "--recording", str(bag), "--rate",
                                 str(args.rate), "--wait-for", "world", "--wait-for",
                                 "detectors")
        before = {n: _cpu(p.pid) for n, p in procs.items() if n != "sensors"}
        t0 = time.monotonic()
        procs["sensors"].wait(timeout=600)
        status = subprocess.run(
            [sys.executable, "-m", "victimfusion", "nodes", "--json", "--wait", "0.8", "-c",
             str(config), *[x for p in ports for x in ("--connect", f"tcp/127.0.0.1:{p}")]],
            env=ENV, capture_output=True, text=True, timeout=60)
        lines = json.loads(status.stdout) if status.returncode == 0 else {}
        after = {n: _cpu(p.pid) for n, p in procs.items() if n != "sensors"}
        wall = time.monotonic() - t0
        procs["world"].wait(timeout=120)
    finally:
        for p in procs.values():
            if p.poll() is None:
                p.kill()
            p.wait()
    stream_s = truth.frames / 10.0
    n_thermal = int(round(stream_s * args.thermal_hz / args.rate))
    print(f"recording: {truth.frames} RGB-D + {n_thermal} thermal frames, {stream_s:.1f} s, "
          f"played at {args.rate}x: RGB-D at {10 * args.rate:.0f} Hz, thermal at "
          f"{args.thermal_hz:.0f} Hz")
    det = lines.get("detectors", {})
    wl = lines.get("world", {})
    frames = max(det.get("frames_out") or 1, 1)
    print(f"detector node: frames in {det.get('frames_in')}, out {det.get('frames_out')}, "
          f"dropped {det.get('dropped')}")
    if wl:
        print(f"world node: frames {wl.get('frames_out')}, dropped {wl.get('dropped')}")
    print(f"{'node':<10} {'idle % core':>11} {'CPU s':>6} {'% core':>7} {'ms/frame':>9}   "
          f"(from the sensors' start to their end, {wall:.1f} s wall; sources {args.src})")
    for name in ("world", "detectors"):
        cpu = after[name] - before[name]
        print(f"{name:<10} {100 * idle[name]:>11.1f} {cpu:>6.2f} {100 * cpu / wall:>7.0f} "
              f"{1000 * cpu / frames:>9.1f}")
    r0 = os.times()
    subprocess.run([sys.executable, "-m", "victimfusion", "replay", str(bag), "--out",
                    str(tmp / "replay"), "-q", "--no-mcap"], env=ENV, check=True)
    r1 = os.times()
    cpu = (r1.children_user - r0.children_user) + (r1.children_system - r0.children_system)
    print(f"baseline, in-process replay: {cpu:.1f} CPU s for {stream_s:.1f} stream s "
          f"({100 * cpu / stream_s:.0f} % of a core at 1x, start-up included)")


if __name__ == "__main__":
    main()
