"""Latency and throughput of feature batches through the world-model node: in-process vs Zenoh.

Latency: the time from a FeatureBatch published (with its frame's camera-info
line and "frame done" line, as a detector node sends them) to the
``world/objects`` message that includes it, one batch at a time, with
``fusion.interval: 0`` (every batch fuses, thesis 4.4). Median, 99th
percentile and worst of ``--batches`` batches; the in-process bus
(``victimfusion live``) is the baseline, measured in the same run.

Throughput: ``--flood`` batches published as fast as possible (default
fusion interval), until the world model has handled all of them.

Over Zenoh the publisher and the world model are two sessions of this
process on loopback TCP (peer mode, multicast off), so the figure is the
wire, Zenoh's threads and the JSON, not another process's start-up.

Run:  python3 benchmarks/bench_bus.py [--batches N] [--flood N]
"""

from __future__ import annotations

import argparse
import json
import socket
import statistics
import threading
import time

from victimfusion.bus.nodes import WorldNode
from victimfusion.bus.transport import LocalBus, ZenohBus
from victimfusion.config import BusConfig, load_config

BATCH = {
    "detector": "kinect_face", "feature_type": "face",
    "sensor": {"frame": "kinect", "position": [0.06, 0.0, 0.5],
               "orientation": [0.0, 0.0, 0.707107, 0.707107],
               "fov": {"kind": "frustum", "h_fov_deg": 58.0, "v_fov_deg": 45.0,
                       "min_range": 0.3, "max_range": 4.0}},
    "p_seen": 0.7, "p_unseen": 0.4,
    "features": [{"position": [0.27, 1.67, 1.18], "radius": 0.1, "text": None}],
}


def _port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _send(bus, k: int, run: str = "bench") -> float:
    stamp = 1000.0 + 0.1 * k
    meta = {"run": run, "fseq": k, "stamp": stamp, "sensor": "kinect", "kinds": ["color"],
            "map_seq": 0}
    batch = {**BATCH, "stamp": stamp}
    att = {"run": run, "fseq": k, "index": 0, "count": 1, "node": "bench"}
    t0 = time.perf_counter()
    bus.publish("robot/sensors/kinect/camera_info", b"", json.dumps(meta).encode())
    bus.publish("robot/features/face", json.dumps(batch).encode(), json.dumps(att).encode())
    bus.publish("robot/detections/kinect", json.dumps(
        {"run": run, "fseq": k, "stamp": stamp, "sensor": "kinect", "batches": 1,
         "node": "bench"}).encode())
    return t0


def _graph(kind: str, interval: float):
    cfg = load_config()
    cfg = cfg.model_copy(update={"fusion": cfg.fusion.model_copy(update={"interval": interval})})
    if kind == "in-process":
        bus = LocalBus()
        return cfg, bus, bus, []
    a, b = _port(), _port()
    world_bus = ZenohBus(BusConfig(listen=[f"tcp/127.0.0.1:{a}"]))
    pub_bus = ZenohBus(BusConfig(listen=[f"tcp/127.0.0.1:{b}"],
                                 connect=[f"tcp/127.0.0.1:{a}"]))
    time.sleep(1.0)  # the two sessions meet
    return cfg, world_bus, pub_bus, [world_bus, pub_bus]


def latency(kind: str, n: int) -> list[float]:
    cfg, world_bus, pub_bus, closing = _graph(kind, 0.0)
    # the bench's "detector" counts as a live detector node of camera kinect
    world = WorldNode(world_bus, cfg)
    arrived: dict[float, float] = {}
    got = threading.Condition()

    def on_objects(key, payload, attachment):
        stamp = json.loads(payload).get("stamp")
        with got:
            arrived.setdefault(stamp, time.perf_counter())
            got.notify_all()

    pub_bus.subscribe("world/objects", on_objects)
    pub_bus.publish("nodes/bench/status", json.dumps(
        {"name": "bench", "kind": "detector", "cameras": ["kinect"], "state": "running",
         "rate_hz": 0, "frames_in": 0, "frames_out": 0}).encode())
    thread = threading.Thread(target=world.run, daemon=True)
    thread.start()
    time.sleep(0.3)
    out = []
    try:
        for k in range(n):
            t0 = _send(pub_bus, k)
            stamp = 1000.0 + 0.1 * k
            with got:
                got.wait_for(lambda s=stamp: s in arrived, timeout=10.0)
            if stamp in arrived:
                out.append((arrived[stamp] - t0) * 1e3)
    finally:
        world.stop.set()
        thread.join(timeout=10)
        for bus in closing:
            bus.close()
    return out


def throughput(kind: str, n: int) -> tuple[float, int]:
    cfg, world_bus, pub_bus, closing = _graph(kind, 1.0)
    world = WorldNode(world_bus, cfg)
    pub_bus.publish("nodes/bench/status", json.dumps(
        {"name": "bench", "kind": "detector", "cameras": ["kinect"], "state": "running",
         "rate_hz": 0, "frames_in": 0, "frames_out": 0}).encode())
    thread = threading.Thread(target=world.run, daemon=True)
    thread.start()
    time.sleep(0.3)
    try:
        t0 = time.perf_counter()
        for k in range(n):
            _send(pub_bus, k)
        deadline = time.monotonic() + 120
        while world.status.counts["handled"] < n and time.monotonic() < deadline:
            time.sleep(0.005)
        seconds = time.perf_counter() - t0
        handled = world.status.counts["handled"]
    finally:
        world.stop.set()
        thread.join(timeout=10)
        for bus in closing:
            bus.close()
    return handled / seconds, handled


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--batches", type=int, default=300)
    parser.add_argument("--flood", type=int, default=3000)
    args = parser.parse_args()
    print(f"{'bus':<11} {'latency median':>15} {'p99':>8} {'worst':>8}   "
          f"{'throughput':>12} {'handled':>9}")
    for kind in ("in-process", "zenoh"):
        ms = sorted(latency(kind, args.batches))
        p99 = ms[min(len(ms) - 1, int(round(0.99 * (len(ms) - 1))))]
        rate, handled = throughput(kind, args.flood)
        print(f"{kind:<11} {statistics.median(ms):>12.2f} ms {p99:>5.2f} ms {ms[-1]:>5.2f} ms"
              f"   {rate:>7.0f} b/s {handled:>5}/{args.flood}")


if __name__ == "__main__":
    main()
