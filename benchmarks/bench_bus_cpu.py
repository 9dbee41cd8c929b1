"""CPU per node of the graph as three processes on Zenoh (loopback), at a camera's rate.

The synthetic recording of ``tests/runtime/bagdata.py`` (RGB-D at 10 Hz, the
thermal camera at ``--thermal-hz / --rate``) is played at ``--rate`` x its
speed; the defaults give the thesis' rates: RGB-D at the Kinect's 30 Hz and
the thermal camera at 120 Hz (``--thermal-hz 30`` gives the old figure, both
at 30 Hz). Each node runs as its own process (``victimfusion node``); the
figure is each process's CPU seconds (user + system, from
``/proc/<pid>/stat``) over the recording's wall time, as % of one core, with
the frames each detector node took and dropped. The recording is played
``--warmup`` times first (default 1) and then once more, measured: the
detector node builds its detectors on its first frames (the face model is
read and checked, the compiled kernels loaded), which in a 1.3 s play would
be most of it; a robot's nodes run for hours. The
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


def _delta(now: dict, then: dict) -> dict:
    """A node's status counters of one play: ``now`` less ``then`` (counts and drops)."""
    out = dict(now)
    for key in ("frames_in", "frames_out", "batches_in", "batches_out"):
        if isinstance(now.get(key), int):
            out[key] = now[key] - int(then.get(key) or 0)
    if isinstance(now.get("dropped"), dict):
        old = then.get("dropped") or {}
        out["dropped"] = {k: v - int(old.get(k, 0)) for k, v in now["dropped"].items()
                          if v - int(old.get(k, 0))}
    return out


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
    parser.add_argument("--warmup", type=int, default=1,
                        help="plays of the recording before the measured one (the detector "
                        "node builds its detectors and loads the face model on its first "
                        "frames)")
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

    def status() -> dict:
        done = subprocess.run(
            [sys.executable, "-m", "victimfusion", "nodes", "--json", "--wait", "0.8", "-c",
             str(config), *[x for p in ports for x in ("--connect", f"tcp/127.0.0.1:{p}")]],
            env=ENV, capture_output=True, text=True, timeout=60)
        return json.loads(done.stdout) if done.returncode == 0 else {}

    def play() -> None:
        sensors = start(2, "sensors", "--recording", str(bag), "--rate", str(args.rate),
                        "--wait-for", "world", "--wait-for", "detectors")
        procs["sensors"] = sensors
        sensors.wait(timeout=600)
        time.sleep(1.0)  # the last frames through the detectors and the world model

    procs = {}
    try:
        procs["world"] = start(0, "world")
        procs["detectors"] = start(1, "detectors")
        time.sleep(3.0)  # imports done
        idle = {n: 1.0 for n in procs}  # the quietest second of --idle (start-up settles)
        for _ in range(max(int(args.idle), 1)):
            c0 = {n: _cpu(p.pid) for n, p in procs.items()}
            time.sleep(1.0)
            idle = {n: min(idle[n], _cpu(p.pid) - c0[n]) for n, p in procs.items()}
        for _ in range(args.warmup):
            play()  # the detectors are built, the model and the compiled kernels loaded
        first = status()
        before = {n: _cpu(procs[n].pid) for n in ("world", "detectors")}
        t0 = time.monotonic()
        play()
        wall = time.monotonic() - t0
        after = {n: _cpu(procs[n].pid) for n in ("world", "detectors")}
        last = status()
    finally:
        for p in procs.values():
            if p.poll() is None:
                p.kill()
            p.wait()
    lines = {name: _delta(last.get(name, {}), first.get(name, {})) for name in last}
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
    played = stream_s / args.rate
    print(f"{'node':<10} {'idle % core':>11} {'CPU s':>6} {'% core':>7} {'playing':>8} "
          f"{'ms/frame':>9}   (% core: over {wall:.1f} s wall from the sensors' start, their "
          f"start-up included; playing: over the {played:.2f} s the frames came in; sources "
          f"{args.src})")
    for name in ("world", "detectors"):
        cpu = after[name] - before[name]
        print(f"{name:<10} {100 * idle[name]:>11.1f} {cpu:>6.2f} {100 * cpu / wall:>7.0f} "
              f"{100 * cpu / played:>8.0f} {1000 * cpu / frames:>9.1f}")
    r0 = os.times()
    subprocess.run([sys.executable, "-m", "victimfusion", "replay", str(bag), "--out",
                    str(tmp / "replay"), "-q", "--no-mcap"], env=ENV, check=True)
    r1 = os.times()
    cpu = (r1.children_user - r0.children_user) + (r1.children_system - r0.children_system)
    print(f"baseline, in-process replay: {cpu:.1f} CPU s for {stream_s:.1f} stream s "
          f"({100 * cpu / stream_s:.0f} % of a core at 1x, start-up included)")


if __name__ == "__main__":
    main()
