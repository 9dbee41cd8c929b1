"""The live view: a real WebSocket client talks the Foxglove protocol to the real server on
127.0.0.1 (a free port), lists the channels, subscribes to the objects and receives them."""

from __future__ import annotations

import asyncio
import json
import socket
import struct
import threading
import time

import pytest

from victimfusion import load_config
from victimfusion.runtime import JsonlSource, run
from victimfusion.world import WorldModel

pytest.importorskip("foxglove", reason="needs the viz extra")
websockets = pytest.importorskip("websockets")

from victimfusion.runtime.foxglove_out import FoxgloveServer, ServerError  # noqa: E402

# foxglove-sdk 0.30 speaks "foxglove.sdk.v1"; older servers "foxglove.websocket.v1"
SUBPROTOCOLS = ["foxglove.websocket.v1", "foxglove.sdk.v1"]
MESSAGE_DATA = 0x01  # server -> client binary opcode


class Client:
    """A Foxglove WebSocket client in its own thread (asyncio + websockets)."""

    def __init__(self, url: str, topics: list[str], wanted: int | None = None) -> None:
        self.url, self.topics, self.wanted = url, topics, wanted
        self.channels: dict[str, dict] = {}
        self.received: dict[str, list[tuple[int, bytes]]] = {t: [] for t in topics}
        self.subscribed = threading.Event()
        self.done = threading.Event()
        self.error: BaseException | None = None
        self.subprotocol: str | None = None
        self._stop = threading.Event()
        self.thread = threading.Thread(target=self._main, daemon=True)
        self.thread.start()

    def _main(self) -> None:
        try:
            asyncio.run(self._talk())
        except BaseException as exc:  # reported by the test
            self.error = exc
        finally:
            self.subscribed.set()
            self.done.set()

    async def _talk(self) -> None:
        async with websockets.connect(self.url, subprotocols=SUBPROTOCOLS, proxy=None) as ws:
            self.subprotocol = ws.subprotocol
            while not set(self.topics) <= set(self.channels):
                msg = json.loads(await asyncio.wait_for(ws.recv(), 10))
                if msg["op"] == "advertise":
                    self.channels.update({c["topic"]: c for c in msg["channels"]})
            by_sub = {}
            subs = []
            for i, topic in enumerate(self.topics, start=1):
                by_sub[i] = topic
                subs.append({"id": i, "channelId": self.channels[topic]["id"]})
            await ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))
            self.subscribed.set()
            deadline = time.monotonic() + 30
            while not self._stop.is_set() and time.monotonic() < deadline:
                try:
                    data = await asyncio.wait_for(ws.recv(), 0.2)
                except asyncio.TimeoutError:
                    continue
                except websockets.ConnectionClosed:
                    return  # the server stopped
                if isinstance(data, str) or data[0] != MESSAGE_DATA:
                    continue
                sub, log_time = struct.unpack_from("<IQ", data, 1)
                self.received[by_sub[sub]].append((log_time, data[13:]))
                if self.wanted is not None and all(
                    len(v) >= self.wanted for v in self.received.values()
                ):
                    return

    def stop(self) -> None:
        self._stop.set()
        self.thread.join(15)


def _objects(client: Client) -> list[dict]:
    return [json.loads(payload) for _, payload in client.received["/objects"]]


def test_a_client_lists_the_channels_subscribes_and_receives_the_objects_of_a_run():
    server = FoxgloveServer(host="127.0.0.1", port=0, keep_open=True)
    world = WorldModel(load_config())
    clients: list[Client] = []

    def source():
        # the server listens once the loop started its sinks: connect, wait for the subscription
        clients.append(Client(server.url, ["/objects", "/markers/objects/victim"]))
        assert clients[0].subscribed.wait(20)
        deadline = time.monotonic() + 20  # the server has registered both subscriptions
        while server.n_subscriptions < 2 and time.monotonic() < deadline:
            time.sleep(0.01)
        with JsonlSource(None) as src:
            yield from src

    try:
        run(source(), world, [server])
        client = clients[0]
        final = world.objects_document()
        deadline = time.monotonic() + 20  # the messages are in flight: wait for the last one
        while time.monotonic() < deadline and _objects(client)[-1:] != [final]:
            time.sleep(0.05)
    finally:
        server.close()
    client.stop()
    assert client.error is None, client.error
    assert client.subprotocol in SUBPROTOCOLS
    topics = set(client.channels)
    assert {"/map", "/tf", "/objects", "/markers/objects/victim"} <= topics
    assert {"/markers/tracks/face", "/markers/objects/qr_code"} <= topics
    assert client.channels["/objects"]["encoding"] == "json"
    assert json.loads(client.channels["/objects"]["schema"])["title"] == "victimfusion.Objects"
    assert client.channels["/markers/objects/victim"]["schemaName"] == "foxglove.SceneUpdate"
    received = _objects(client)
    assert len(received) == world.n_fusions  # every cycle: subscribed before the first
    assert received[-1] == world.objects_document()
    assert client.received["/markers/objects/victim"]
    assert server.n_subscriptions >= 2


def test_a_late_viewer_gets_the_final_state_at_once(tmp_path):
    server = FoxgloveServer(host="127.0.0.1", port=0, keep_open=True)
    world = WorldModel(load_config())
    with JsonlSource(None) as source:
        run(source, world, [server])
    try:
        client = Client(server.url, ["/objects", "/tf"], wanted=1)
        assert client.done.wait(20)
    finally:
        server.close()
    assert client.error is None, client.error
    assert _objects(client) == [world.objects_document()]
    assert client.received["/tf"]


def test_a_taken_port_is_a_clear_error():
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        server = FoxgloveServer(host="127.0.0.1", port=port)
        with pytest.raises(ServerError, match=f"127.0.0.1:{port}.*--foxglove-port"):
            run([], WorldModel(load_config()), [server])
    with pytest.raises(ServerError, match="0-65535"):
        FoxgloveServer(port=70000)
