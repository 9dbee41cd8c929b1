"""The bus under the nodes: in-process (the default) or Zenoh (thesis 1.2, 5).

A :class:`Bus` has four operations, the ones ROS gives its nodes:
``publish`` (a topic), ``subscribe`` (a key expression with ``*`` for one
chunk and ``**`` for any), ``serve`` (answer requests on a key, as a ROS
service or a latched topic) and ``request``. :class:`LocalBus` wires the
nodes of one process directly (nothing to start); :class:`ZenohBus` puts the
same calls on Zenoh (``victimfusion[bus]``), so the same node code runs as
its own process. Payloads are bytes; an attachment (bytes) travels beside
them, as Zenoh's attachments do.
"""

from __future__ import annotations

import contextlib
import json
import re
import threading
from collections.abc import Callable
from typing import Any

from ..config import BusConfig
from ..errors import ConfigError

__all__ = ["Bus", "LocalBus", "Request", "ZenohBus", "key_matches", "open_bus"]

Handler = Callable[[str, bytes, bytes | None], None]


def key_matches(pattern: str, key: str) -> bool:
    """Whether ``key`` matches the key expression ``pattern`` (``*`` one chunk, ``**`` any)."""
    parts = []
    for chunk in pattern.split("/"):
        if chunk == "**":
            parts.append(r"(?:[^/]+(?:/[^/]+)*)?")
        elif chunk == "*":
            parts.append(r"[^/]+")
        else:
            parts.append(re.escape(chunk))
    regex = "/".join(parts).replace("/(?:[^/]+(?:/[^/]+)*)?", "(?:/[^/]+)*")
    return re.fullmatch(regex, key) is not None


class Request:
    """One request to a served key: its payload, and how to answer (once or more).

    Attributes:
        key: The key the request was sent to.
        payload: The request's bytes (empty for a plain query).
    """

    def __init__(self, key: str, payload: bytes, reply: Callable[[bytes], None],
                 done: Callable[[], None]) -> None:
        self.key = key
        self.payload = payload
        self._reply = reply
        self._done = done

    def reply(self, payload: bytes) -> None:
        """Answer with ``payload``."""
        self._reply(payload)

    def finish(self) -> None:
        """No more answers (the requester stops waiting)."""
        self._done()


class Bus:
    """The operations the nodes use; see :class:`LocalBus` and :class:`ZenohBus`."""

    def publish(self, key: str, payload: bytes, attachment: bytes | None = None,
                droppable: bool = False) -> None:
        """Send ``payload`` on ``key``. ``droppable``: the transport may drop it when
        congested (images: a newer one follows); otherwise it blocks rather than drop."""
        raise NotImplementedError

    def subscribe(self, pattern: str, handler: Handler) -> Any:
        """Call ``handler(key, payload, attachment)`` for every message on ``pattern``."""
        raise NotImplementedError

    def serve(self, key: str, handler: Callable[[Request], None]) -> Any:
        """Call ``handler(request)`` for every request on ``key``; it answers by
        ``request.reply`` and then ``request.finish()`` (now or later, from any thread)."""
        raise NotImplementedError

    def request(self, key: str, payload: bytes = b"", timeout_s: float = 5.0) -> list[bytes]:
        """The answers of every server of ``key`` (an empty list: nobody answered)."""
        raise NotImplementedError

    def close(self) -> None:
        """Leave the bus."""


class LocalBus(Bus):
    """The nodes of one process, wired directly: a publish calls the handlers at once."""

    def __init__(self) -> None:
        self._subs: list[tuple[str, Handler]] = []
        self._servers: list[tuple[str, Callable[[Request], None]]] = []
        self._lock = threading.Lock()

    def publish(self, key: str, payload: bytes, attachment: bytes | None = None,
                droppable: bool = False) -> None:
        with self._lock:
            subs = [h for p, h in self._subs if key_matches(p, key)]
        for handler in subs:
            handler(key, payload, attachment)

    def subscribe(self, pattern: str, handler: Handler) -> Any:
        with self._lock:
            self._subs.append((pattern, handler))
        return handler

    def serve(self, key: str, handler: Callable[[Request], None]) -> Any:
        with self._lock:
            self._servers.append((key, handler))
        return handler

    def request(self, key: str, payload: bytes = b"", timeout_s: float = 5.0) -> list[bytes]:
        with self._lock:
            servers = [h for k, h in self._servers if key_matches(key, k) or key_matches(k, key)]
        answers: list[bytes] = []
        for handler in servers:
            done = threading.Event()
            handler(Request(key, payload, answers.append, done.set))
            done.wait(timeout_s)
        return answers


class ZenohBus(Bus):
    """The bus on Zenoh (``eclipse-zenoh`` >= 1.0; the core never imports it).

    Args:
        config: The ``bus:`` section: mode, endpoints, multicast scouting.

    Raises:
        ConfigError: Zenoh is not installed, or it refuses the endpoints.
    """

    def __init__(self, config: BusConfig) -> None:
        try:
            import zenoh
        except ImportError:  # pragma: no cover - depends on the install
            raise ConfigError(
                "the message bus needs Zenoh: pip install 'victimfusion[bus]'"
            ) from None
        self._zenoh = zenoh
        cfg = zenoh.Config()
        cfg.insert_json5("mode", json.dumps(config.mode))
        cfg.insert_json5("scouting/multicast/enabled", json.dumps(config.multicast_scouting))
        # loopback unless told otherwise: Zenoh's own default listens on every interface
        listen = config.listen or (["tcp/127.0.0.1:0"] if config.mode == "peer" else [])
        if listen:
            cfg.insert_json5("listen/endpoints", json.dumps(listen))
        if config.connect:
            cfg.insert_json5("connect/endpoints", json.dumps(config.connect))
        try:
            self.session = zenoh.open(cfg)
        except Exception as exc:  # zenoh.ZError
            raise ConfigError(
                f"bus: cannot open a Zenoh session (mode {config.mode}, listen "
                f"{config.listen}, connect {config.connect}): {exc}"
            ) from None
        self._entities: list[Any] = []

    def publish(self, key: str, payload: bytes, attachment: bytes | None = None,
                droppable: bool = False) -> None:
        cc = self._zenoh.CongestionControl
        self.session.put(key, payload, attachment=attachment,
                         congestion_control=cc.DROP if droppable else cc.BLOCK)

    def subscribe(self, pattern: str, handler: Handler) -> Any:
        def on_sample(sample: Any) -> None:
            att = sample.attachment
            handler(str(sample.key_expr), sample.payload.to_bytes(),
                    att.to_bytes() if att is not None else None)

        sub = self.session.declare_subscriber(pattern, on_sample)
        self._entities.append(sub)
        return sub

    def serve(self, key: str, handler: Callable[[Request], None]) -> Any:
        def on_query(query: Any) -> None:
            payload = query.payload.to_bytes() if query.payload is not None else b""
            handler(Request(str(query.key_expr), payload,
                            lambda data: query.reply(key, data), query.drop))

        queryable = self.session.declare_queryable(key, on_query)
        self._entities.append(queryable)
        return queryable

    def request(self, key: str, payload: bytes = b"", timeout_s: float = 5.0) -> list[bytes]:
        answers = []
        for reply in self.session.get(key, payload=payload or None, timeout=timeout_s):
            if reply.ok is not None:
                answers.append(reply.ok.payload.to_bytes())
        return answers

    def close(self) -> None:
        for entity in self._entities:
            with contextlib.suppress(Exception):  # already gone with the session
                entity.undeclare()
        self._entities.clear()
        self.session.close()


def open_bus(config: BusConfig | None) -> Bus:
    """A :class:`ZenohBus` for ``config``, or a :class:`LocalBus` for None (in-process)."""
    return LocalBus() if config is None else ZenohBus(config)
