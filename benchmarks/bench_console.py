"""Benchmark of the operator console: memory after a long mission, replay time, page figures.

    python benchmarks/bench_console.py [--minutes 60] [--no-browser] [--only-page]

1. **Memory after a simulated mission** (default one hour): the built-in
   ``moving-robot`` scenario with its search path driven again and again until
   the mission lasts ``--minutes``, run as fast as possible in a fresh
   process (a) through the loop alone (baseline) and (b) through the loop
   with the console (server running, one browser-like event-stream client
   reading every event, journal, page state). Peak and final resident
   memory of each process.
2. **Replay of the journal** of that mission from its start, against the
   original run's time, and a **resume** as ``--resume`` does it: the latest
   snapshot and the journal entries after it.
3. **Page load and update latency** in headless chromium (Debian's, through
   playwright): the ``moving-robot`` mission at 10x real time; latency is the
   time from the loop's fusion cycle that produced an object to the page
   drawing it (both clocks are this machine's); load is navigation to the
   first state drawn, with the map, path and all objects, over reloads at the
   end of the run. Baseline: the same state fetched by a plain HTTP client.
4. The same page figures for ``live --console``: the graph on the in-process
   bus (``SimulatorNode`` -> ``WorldNode``, as ``victimfusion live --scenario
   moving-robot --console`` runs it), the console on the world node, the page
   also showing the nodes' status lines.
"""

from __future__ import annotations

import argparse
import http.client
import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import threading
import time
import urllib.request
from pathlib import Path

CHROMIUM = "/usr/bin/chromium"
CHROMIUM_ARGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
]


def long_mission(minutes: float):
    """moving-robot with its path repeated until the mission lasts ``minutes``."""
    from victimfusion.sim import load_scenario
    from victimfusion.sim.world import RobotPath

    sc = load_scenario("moving-robot")
    robot = sc.robots[0]
    lap = RobotPath(robot).duration
    laps = max(1, int(minutes * 60.0 / lap) + 1)
    robot = robot.model_copy(update={"waypoints": tuple(robot.waypoints) * laps})
    return sc.model_copy(update={"robots": (robot,), "duration": minutes * 60.0}), lap


def _rss_mb() -> float:
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024.0
    return float("nan")


def child(mode: str, minutes: float, run_dir: str) -> None:
    """One measured process: simulate, then run the loop (with the console when asked)."""
    from victimfusion.config import load_config
    from victimfusion.console import ConsoleOptions, ConsoleSession
    from victimfusion.console.export import config_from_meta
    from victimfusion.runtime import run
    from victimfusion.sim.runs import replay_config, simulator_inputs
    from victimfusion.sim.simulator import simulate
    from victimfusion.world import WorldModel

    sc, _ = long_mission(minutes)
    cfg = load_config()
    t0 = time.perf_counter()
    sim = simulate(sc, seed=1, config=cfg)
    t_sim = time.perf_counter() - t0
    out = Path(run_dir)
    out.mkdir(parents=True, exist_ok=True)
    sim.grid.save(out / "map.yaml")
    document = replay_config(cfg, sc)
    run_cfg = config_from_meta({"config": document}, out)
    world = WorldModel.from_config(run_cfg)
    rss_before = _rss_mb()
    t0 = time.perf_counter()
    events = [0]
    if mode == "plain":
        stats = run(simulator_inputs(sim), world, [])
    else:
        session = ConsoleSession(
            out,
            run_cfg,
            ConsoleOptions(port=0, rate=None),
            {"source": {"kind": "scenario", "name": "bench"}, "config": document},
            sim.grid,
        )
        with session:
            host, port = session.server.host, session.server.port

            def reader() -> None:  # a browser's event stream, read to the end
                conn = http.client.HTTPConnection(host, port, timeout=600)
                conn.request("GET", "/api/events", headers={"X-Token": session.token})
                resp = conn.getresponse()
                for line in resp:
                    if line.startswith(b"event: state"):
                        events[0] += 1

            threading.Thread(target=reader, daemon=True).start()
            source = session.source(simulator_inputs(sim), total=len(sim.messages))
            session.close()  # end when the source does (nobody verifies here)
            stats = run(source, world, session.sinks())
            time.sleep(0.5)
    t_run = time.perf_counter() - t0
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    print(
        json.dumps(
            {
                "mode": mode,
                "messages": stats.accepted,
                "sim_seconds": t_sim,
                "run_seconds": t_run,
                "rss_before_run_mb": rss_before,
                "rss_end_mb": _rss_mb(),
                "peak_rss_mb": peak,
                "objects": len(world.objects()),
                "tracks": len(world.tracks()),
                "events": events[0],
            }
        )
    )


def resume_seconds(run_dir: Path) -> tuple[float, int, int]:
    """What a resume does: load the latest snapshot, replay the journal after it."""
    from victimfusion.config import load_config
    from victimfusion.console.state import ConsoleState
    from victimfusion.runtime import run
    from victimfusion.runtime.journal import (
        journal_inputs,
        latest_snapshot,
        restore_world,
    )
    from victimfusion.runtime.pipeline import run_config
    from victimfusion.world import WorldModel

    cfg = run_config(run_dir)
    world = WorldModel.from_config(cfg)
    state = ConsoleState(load_config())
    t0 = time.perf_counter()
    snapshot = latest_snapshot(run_dir)
    after = 0
    if snapshot is not None:
        after, saved, extra = snapshot
        restore_world(world, saved)
        state.load(extra)
    stats = run(journal_inputs(run_dir, after=after), world, [state])
    return time.perf_counter() - t0, after, stats.accepted


def replay_seconds(run_dir: Path) -> tuple[float, int]:
    from victimfusion.runtime import run
    from victimfusion.runtime.journal import journal_inputs
    from victimfusion.runtime.pipeline import run_config
    from victimfusion.world import WorldModel

    cfg = run_config(run_dir)
    world = WorldModel.from_config(cfg)
    t0 = time.perf_counter()
    stats = run(journal_inputs(run_dir), world, [])
    return time.perf_counter() - t0, stats.accepted


def browser_figures(rate: float, reloads: int) -> None:
    from playwright.sync_api import sync_playwright

    from victimfusion.config import load_config
    from victimfusion.console import ConsoleOptions, ConsoleSession
    from victimfusion.console.export import config_from_meta
    from victimfusion.runtime import run
    from victimfusion.sim import load_scenario
    from victimfusion.sim.runs import replay_config, simulator_inputs
    from victimfusion.sim.simulator import simulate
    from victimfusion.world import WorldModel

    sc = load_scenario("moving-robot")
    cfg = load_config()
    sim = simulate(sc, seed=1, config=cfg)
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp)
        sim.grid.save(out / "map.yaml")
        document = replay_config(cfg, sc)
        run_cfg = config_from_meta({"config": document}, out)
        world = WorldModel.from_config(run_cfg)
        session = ConsoleSession(out, run_cfg, ConsoleOptions(port=0, rate=rate), {}, sim.grid)
        with session, sync_playwright() as pw:
            browser = pw.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS)
            page = browser.new_page(viewport={"width": 1400, "height": 900})
            page.goto(session.url)
            page.wait_for_function("window.vfStats.firstState !== null")
            source = session.source(simulator_inputs(sim), total=len(sim.messages))
            loop = threading.Thread(target=lambda: run(source, world, session.sinks()))
            loop.start()
            duration = sim.ground_truth["duration"]
            print(f"page figures: moving-robot, {duration:.0f} s at {rate:g}x real time ...")
            deadline = time.monotonic() + duration / rate + 60
            while not (session.merged and session.merged.source_done):
                if time.monotonic() > deadline:
                    break
                time.sleep(0.2)
            time.sleep(1.0)
            _page_figures(page, session, reloads)
            browser.close()
            session.close()
            loop.join(30)


def _page_figures(page, session, reloads: int) -> None:
    """Latency of the objects drawn so far, then page loads and the plain-client baseline."""
    seen = page.evaluate("window.vfStats.seen")
    latencies = [
        v["page"] - 1000.0 * v["server"] for v in seen.values() if v["server"] is not None
    ]
    loads = []
    for _ in range(reloads):
        page.reload()
        page.wait_for_function("window.vfStats.firstState !== null")
        page.wait_for_function("document.querySelectorAll('#objects li').length > 0")
        loads.append(page.evaluate("window.vfStats.firstState - performance.timeOrigin"))
    plain = []
    url = session.url.split("/?")[0] + "/api/state"
    for _ in range(reloads):
        req = urllib.request.Request(url, headers={"X-Token": session.token})
        t0 = time.perf_counter()
        with urllib.request.urlopen(req) as r:
            size = len(r.read())
        plain.append(1000.0 * (time.perf_counter() - t0))
    print(f"  objects drawn: {len(latencies)}")
    if latencies:
        print(
            f"  update latency (fusion -> drawn): mean {statistics.mean(latencies):6.1f} ms, "
            f"median {statistics.median(latencies):6.1f} ms, worst {max(latencies):6.1f} ms"
        )
    print(
        f"  page load (navigation -> state drawn, {reloads} reloads): "
        f"mean {statistics.mean(loads):6.1f} ms, worst {max(loads):6.1f} ms"
    )
    print(
        f"  baseline: GET /api/state by a plain client ({size / 1024:.0f} KiB): "
        f"mean {statistics.mean(plain):6.1f} ms, worst {max(plain):6.1f} ms"
    )


def live_browser_figures(rate: float, reloads: int) -> None:
    """Page figures of ``live --console``: the bus graph in one process, the console on its
    world node (its operator inputs through ``WorldNode.submit``, the status lines shown)."""
    from playwright.sync_api import sync_playwright

    from victimfusion.bus.nodes import SimulatorNode, WorldNode
    from victimfusion.bus.transport import LocalBus
    from victimfusion.config import load_config
    from victimfusion.console import ConsoleOptions, ConsoleSession

    cfg = load_config()
    bus = LocalBus()
    with tempfile.TemporaryDirectory() as tmp:
        session = ConsoleSession(tmp, cfg, ConsoleOptions(port=0, rate=None), {})
        world = WorldNode(bus, cfg, session.sinks(), until_end=False)
        sim = SimulatorNode(bus, cfg, "moving-robot", rate=rate, seed=1)
        with session, sync_playwright() as pw:
            browser = pw.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS)
            page = browser.new_page(viewport={"width": 1400, "height": 900})
            page.goto(session.url)
            page.wait_for_function("window.vfStats.firstState !== null")
            session.feed(world.submit, world.stop, nodes=world.board.snapshot)
            loop = threading.Thread(target=world.run)
            loop.start()
            print(f"page figures, live --console: moving-robot on the in-process bus at "
                  f"{rate:g}x real time ...")
            sim.run(world.stop, wait_for=["world"])  # until the simulator's last frame
            time.sleep(1.0)
            page.wait_for_selector('#detectors .node[data-node="world"]')
            _page_figures(page, session, reloads)
            browser.close()
            world.stop.set()
            loop.join(30)
            session.close()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--minutes", type=float, default=60.0, help="mission length")
    parser.add_argument("--rate", type=float, default=10.0, help="pace of the page figures")
    parser.add_argument("--reloads", type=int, default=5)
    parser.add_argument("--no-browser", action="store_true")
    parser.add_argument("--only-page", action="store_true", help="only the page figures")
    parser.add_argument("--child", nargs=3, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        child(args.child[0], float(args.child[1]), args.child[2])
        return
    if args.only_page:
        browser_figures(args.rate, args.reloads)
        live_browser_figures(args.rate, args.reloads)
        return
    sc, lap = long_mission(args.minutes)
    print(f"mission: moving-robot path ({lap:.0f} s a lap) driven for {args.minutes:g} min")
    results = {}
    with tempfile.TemporaryDirectory() as tmp:
        for mode in ("plain", "console"):
            run_dir = Path(tmp) / mode
            proc = subprocess.run(
                [sys.executable, __file__, "--child", mode, str(args.minutes), str(run_dir)],
                capture_output=True,
                text=True,
                env=os.environ,
                check=True,
            )
            results[mode] = json.loads(proc.stdout.strip().splitlines()[-1])
        for mode, label in (("plain", "loop alone (baseline)"), ("console", "with the console")):
            r = results[mode]
            print(
                f"  {label:24s} {r['messages']:6d} msgs in {r['run_seconds']:6.1f} s; RSS before "
                f"run {r['rss_before_run_mb']:6.1f} MB, at end {r['rss_end_mb']:6.1f} MB, peak "
                f"{r['peak_rss_mb']:6.1f} MB; {r['objects']} objects, {r['tracks']} tracks"
                + (f", {r['events']} events streamed" if mode == "console" else "")
            )
        journal = Path(tmp) / "console" / "journal.sqlite"
        seconds, n = replay_seconds(Path(tmp) / "console")
        print(
            f"  journal: {journal.stat().st_size / 1e6:.1f} MB; replay of {n} messages "
            f"{seconds:.1f} s (the original run through the loop alone: "
            f"{results['plain']['run_seconds']:.1f} s)"
        )
        seconds, after, n = resume_seconds(Path(tmp) / "console")
        print(
            f"  resume: snapshot at entry {after} (every 5000) + replay of the {n} after it: "
            f"{seconds:.2f} s"
        )
    if not args.no_browser:
        if not Path(CHROMIUM).exists():
            print("page figures skipped: no /usr/bin/chromium (apt-get install chromium)")
        else:
            browser_figures(args.rate, args.reloads)
            live_browser_figures(args.rate, args.reloads)


if __name__ == "__main__":
    main()
