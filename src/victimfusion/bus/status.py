"""``nodes/<name>/status``: every node says it is alive, what it did and what it dropped.

A node publishes its status line every ``period_s`` (alive, rate, frames in
and out, dropped by topic, errors, the last error). A :class:`StatusBoard`
listens to all of them; a node that has been silent for ``stale_after_s``
(killed, hung, its machine gone) is *stale* until its next line.
"""

from __future__ import annotations

import contextlib
import json
import os
import threading
import time
from collections import Counter
from typing import Any

from .transport import Bus

__all__ = ["NodeStatus", "StatusBoard", "status_key"]


def status_key(name: str) -> str:
    """The status topic of node ``name``."""
    return f"nodes/{name}/status"


class NodeStatus:
    """The counters of one node and the thread that publishes them.

    Args:
        bus: Where to publish.
        name: The node's name (``detectors``, ``world``, ``sensors``).
        kind: What it is (``sensor``, ``detector``, ``world``).
        period_s: Seconds between status lines.

    Attributes:
        counts: Frames in/out and other counters.
        dropped: Dropped messages by topic kind (``images``, ``features``, ...).
        extra: Node-specific fields of the status line.
    """

    def __init__(self, bus: Bus, name: str, kind: str, period_s: float = 0.5) -> None:
        self.bus, self.name, self.kind, self.period_s = bus, name, kind, period_s
        self.counts: Counter[str] = Counter()
        self.dropped: Counter[str] = Counter()
        self.extra: dict[str, Any] = {}
        self.last_error: str | None = None
        self.state = "running"
        self._t0 = time.monotonic()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._lock = threading.Lock()

    def error(self, text: str) -> None:
        """Count an error and keep it as the last one."""
        with self._lock:
            self.counts["errors"] += 1
            self.last_error = text

    def line(self) -> dict[str, Any]:
        """The status line as a JSON-able dict."""
        with self._lock:
            elapsed = max(time.monotonic() - self._t0, 1e-9)
            return {
                "name": self.name, "kind": self.kind, "pid": os.getpid(), "state": self.state,
                "alive": self.state != "stopped", "time": time.time(),
                "rate_hz": round(self.counts["frames_out"] / elapsed, 3),
                "frames_in": self.counts["frames_in"], "frames_out": self.counts["frames_out"],
                "counts": dict(self.counts), "dropped": dict(self.dropped),
                "last_error": self.last_error, **self.extra,
            }

    def publish(self) -> None:
        """Publish the status line now."""
        self.bus.publish(status_key(self.name), json.dumps(self.line()).encode())

    def start(self) -> None:
        """Publish every ``period_s`` from a thread until :meth:`stop`."""
        def beat() -> None:
            while not self._stop.wait(self.period_s):
                try:
                    self.publish()
                except Exception:  # the bus is closing
                    return

        self.publish()
        self._thread = threading.Thread(target=beat, name=f"status-{self.name}", daemon=True)
        self._thread.start()

    def stop(self) -> None:
        """A last line with state ``stopped``, and no more."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=2.0)
        self.state = "stopped"
        with contextlib.suppress(Exception):  # the bus is closing
            self.publish()


class StatusBoard:
    """The last status line of every node heard, and which are stale.

    Args:
        bus: Where to listen.
        stale_after_s: Silence after which a node is stale.
    """

    def __init__(self, bus: Bus, stale_after_s: float = 2.0) -> None:
        self.stale_after_s = stale_after_s
        self.lines: dict[str, dict[str, Any]] = {}
        self.heard: dict[str, float] = {}
        self._lock = threading.Lock()
        bus.subscribe("nodes/*/status", self._on_status)

    def _on_status(self, key: str, payload: bytes, attachment: bytes | None) -> None:
        try:
            line = json.loads(payload)
        except ValueError:
            return
        with self._lock:
            self.lines[str(line.get("name", key.split("/")[1]))] = line
            self.heard[str(line.get("name", key.split("/")[1]))] = time.monotonic()

    def stale(self, name: str) -> bool:
        """Whether ``name`` was heard and has been silent (or said it stopped) since."""
        with self._lock:
            if name not in self.heard:
                return False
            silent = time.monotonic() - self.heard[name] > self.stale_after_s
            return silent or self.lines[name].get("state") == "stopped"

    def live(self, name: str) -> bool:
        """Whether ``name`` was heard recently and is running."""
        with self._lock:
            known = name in self.heard
        return known and not self.stale(name)

    def snapshot(self) -> dict[str, dict[str, Any]]:
        """Every node's last line, with ``stale`` added."""
        with self._lock:
            names = list(self.lines)
        out = {}
        for name in names:
            out[name] = {**self.lines[name], "stale": self.stale(name)}
        return out
