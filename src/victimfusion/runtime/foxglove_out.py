"""The live view: the run's scene served over the Foxglove WebSocket protocol (thesis 5.5.4).

    server = FoxgloveServer(host="127.0.0.1", port=8765)
    run(source, world, [server])   # open Foxglove, "Open connection", ws://127.0.0.1:8765

The channels are those of :class:`~victimfusion.runtime.scene.SceneSink`, the
same as in ``run.mcap``. The server is foxglove-sdk's (``start_server``); it
listens from :meth:`~FoxgloveServer.start` until the run finishes (or, with
``keep_open``, until :meth:`~FoxgloveServer.close`). The state is latched: a
viewer that subscribes late gets the last map, tf, markers, tables and images
at once instead of waiting for the next fusion cycle (the viewers subscribed before
get it once more: the SDK's Python API cannot address one viewer).
Only the last message per topic is kept. Needs ``pip install 'victimfusion[viz]'``.

foxglove-sdk's server speaks the WebSocket subprotocol ``foxglove.sdk.v1``
(also ``foxglove.sdk.v1.1``) and refuses, with HTTP 400, a client that offers
only ``foxglove.websocket.v1`` (the SDK has no option for it; the two protocols
differ only in name). docs/guide/ros2.md lists the viewers that connect.
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from typing import Any

from ..errors import VictimFusionError
from ..geometry.grid import OccupancyGrid
from ..world import WorldModel
from .loop import RunStats
from .scene import SceneSink

__all__ = ["DEFAULT_HOST", "DEFAULT_PORT", "FoxgloveServer", "ServerError"]

DEFAULT_HOST = "127.0.0.1"
DEFAULT_PORT = 8765


class ServerError(VictimFusionError, OSError):
    """The Foxglove WebSocket server cannot start (the port is taken, the host is not local...)."""


class FoxgloveServer(SceneSink):
    """Serves the run's scene live to Foxglove.

    Args:
        host: The address to listen on (loopback by default; ``0.0.0.0`` serves
            the network: anyone who can reach it sees the run).
        port: The TCP port; 0 picks a free one (see :attr:`port`).
        grid: A map to publish at the start (see :class:`SceneSink`).
        keep_open: Keep serving the final state after the run finishes until
            :meth:`close` (``victimfusion run --foxglove-keep``).
        name: The server's name shown in Foxglove.
        image_format: ``jpeg`` or ``png`` for the annotated images.
        announce: Called with :attr:`url` once the server listens.

    Raises:
        VizUnavailable: foxglove-sdk is not installed.
    """

    what = "the live Foxglove view (--foxglove)"

    def __init__(
        self,
        host: str = DEFAULT_HOST,
        port: int = DEFAULT_PORT,
        grid: OccupancyGrid | None = None,
        keep_open: bool = False,
        name: str = "victimfusion",
        image_format: str = "jpeg",
        announce: Callable[[str], None] | None = None,
    ) -> None:
        super().__init__(grid=grid, image_format=image_format)
        if not 0 <= int(port) <= 65535:
            raise ServerError(f"Foxglove port {port}: accepted: 0-65535 (0 picks a free one)")
        self.host = host
        self.requested_port = int(port)
        self.keep_open = keep_open
        self.name = name
        self.announce = announce
        self._server: Any = None
        self._latched: dict[str, tuple[Any, int]] = {}
        self._lock = threading.Lock()
        self.n_subscriptions = 0

    @property
    def port(self) -> int:
        """The port the server listens on (the picked one when asked for 0)."""
        return self._server.port if self._server is not None else self.requested_port

    @property
    def url(self) -> str:
        """``ws://host:port`` to open in Foxglove."""
        return f"ws://{self.host}:{self.port}"

    def open(self, context: Any) -> None:
        fg = self._fg
        listener = _latch(fg, self)
        try:
            self._server = fg.start_server(
                name=self.name,
                host=self.host,
                port=self.requested_port,
                context=context,
                server_listener=listener,
            )
        except Exception as exc:  # foxglove raises its own error type for bind failures
            raise ServerError(
                f"cannot serve Foxglove on {self.host}:{self.requested_port}: {exc} "
                "(is the port taken? pick another with --foxglove-port)"
            ) from None
        if self.announce is not None:
            self.announce(self.url)

    def finish(self, world: WorldModel, stats: RunStats) -> None:
        if not self.keep_open:
            self.close()

    def close(self) -> None:
        """Stop the server (idempotent)."""
        if self._server is not None:
            server, self._server = self._server, None
            server.stop()

    def published(self, topic: str, message: Any, log_time: int) -> None:
        if topic == "/tf":
            return  # rebuilt from every frame's last transform on subscription
        with self._lock:
            self._latched[topic] = (message, log_time)

    def resend(self, topic: str, client_id: int) -> None:
        """Send the last state of ``topic`` again, for the viewer ``client_id`` that just
        subscribed.

        It goes to every viewer of the topic: foxglove-sdk (0.30) delivers to one viewer only
        by its sink id, which its Python API does not give (``client.id`` is another
        number: it equals the sink id only while no other sink, such as run.mcap's writer,
        was opened in the process before). So a viewer subscribed earlier gets the state
        once more; a late one always gets it."""
        if topic == "/tf":
            message = self.tf_snapshot()
            latched = None if message is None else (message, self.last_tf_time())
        else:
            with self._lock:
                latched = self._latched.get(topic)
        channel = self._channels.get(topic)
        if latched is not None and channel is not None:
            channel.log(latched[0], log_time=latched[1])


def _latch(fg: Any, sink: FoxgloveServer) -> Any:
    """A foxglove-sdk server listener: a new subscription gets the topic's last state."""
    import foxglove.websocket

    class Latch(foxglove.websocket.ServerListener):
        def on_subscribe(self, client: Any, channel: Any) -> None:
            sink.n_subscriptions += 1
            sink.resend(channel.topic, client.id)

    return Latch()
