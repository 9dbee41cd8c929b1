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


class Viewer:
    """A Foxglove client that subscribes on demand (from the test's thread) and counts what
    it receives per topic; its own asyncio loop in a thread."""

    def __init__(self, url: str, subprotocols: list[str]) -> None:
        self.url, self.subprotocols = url, subprotocols
        self.channels: dict[str, dict] = {}
        self.by_sub: dict[int, str] = {}
        self.received: dict[str, list[bytes]] = {}
        self.ready = threading.Event()
        self.error: BaseException | None = None
        self.subprotocol: str | None = None
        self.closing = False
        self.loop = asyncio.new_event_loop()
        self.thread = threading.Thread(target=self._main, daemon=True)
        self.thread.start()

    def _main(self) -> None:
        try:
            self.loop.run_until_complete(self._talk())
        except websockets.ConnectionClosed as exc:
            if not self.closing:  # the test closed it: not an error
                self.error = exc
        except BaseException as exc:  # reported by the test
            self.error = exc
        finally:
            self.ready.set()

    async def _talk(self) -> None:
        async with websockets.connect(self.url, subprotocols=self.subprotocols,
                                      proxy=None, close_timeout=1) as ws:
            self.ws, self.subprotocol = ws, ws.subprotocol
            self.ready.set()
            async for data in ws:
                if isinstance(data, str):
                    msg = json.loads(data)
                    if msg["op"] == "advertise":
                        self.channels.update({c["topic"]: c for c in msg["channels"]})
                elif data[0] == MESSAGE_DATA:
                    (sub,) = struct.unpack_from("<I", data, 1)
                    self.received.setdefault(self.by_sub[sub], []).append(data[13:])

    def subscribe(self, topic: str) -> None:
        sub = len(self.by_sub) + 1
        self.by_sub[sub] = topic
        message = {"op": "subscribe", "subscriptions": [
            {"id": sub, "channelId": self.channels[topic]["id"]}]}
        asyncio.run_coroutine_threadsafe(self.ws.send(json.dumps(message)), self.loop).result(5)

    def count(self, topic: str) -> int:
        return len(self.received.get(topic, []))

    def close(self) -> None:
        self.closing = True
        if self.thread.is_alive() and hasattr(self, "ws"):  # the loop ends with the socket
            asyncio.run_coroutine_threadsafe(self.ws.close(), self.loop)
        self.thread.join(10)
        assert not self.thread.is_alive()


def _wait(predicate, what: str, timeout: float = 20.0):
    from tests.helpers import wait_until

    return wait_until(predicate, timeout, what)


def test_a_late_subscriber_gets_the_latched_state_after_an_mcap_writer_in_the_process(
        tmp_path):
    # replay --foxglove writes run.mcap in the same process: a sink opened before the
    # server; the late viewer still gets the latched state (foxglove-sdk's Python API has no
    # viewer's sink id, so the re-send goes to every viewer of the topic)
    import foxglove
    import numpy as np

    from victimfusion.geometry.grid import OccupancyGrid

    foxglove.open_mcap(tmp_path / "before.mcap", allow_overwrite=True,
                       context=foxglove.Context()).close()
    grid = OccupancyGrid(np.zeros((20, 30), np.int8), resolution=0.1, origin=(0.0, 0.0, 0.0))
    server = FoxgloveServer(host="127.0.0.1", port=0, keep_open=True, grid=grid)
    world = WorldModel(load_config())
    with JsonlSource(None) as source:
        run(source, world, [server])
    viewers = []
    try:
        early = Viewer(server.url, ["foxglove.sdk.v1"])
        viewers.append(early)
        assert early.ready.wait(10) and early.error is None, early.error
        _wait(lambda: {"/objects", "/map"} <= set(early.channels), "the channels")
        early.subscribe("/objects")
        _wait(lambda: early.count("/objects") >= 1, "the early viewer's latched objects")
        late = Viewer(server.url, ["foxglove.sdk.v1"])
        viewers.append(late)
        assert late.ready.wait(10) and late.error is None, late.error
        _wait(lambda: "/objects" in late.channels, "the late viewer's channels")
        late.subscribe("/objects")
        _wait(lambda: late.count("/objects") == 1, "the late viewer's latched objects")
        late.subscribe("/map")
        _wait(lambda: late.count("/map") == 1, "the late viewer's latched map")
        assert json.loads(late.received["/objects"][0]) == json.loads(
            early.received["/objects"][0])
    finally:
        for v in viewers:
            v.close()
        server.close()


def test_the_servers_subprotocol_is_foxglove_sdk_v1_and_websocket_v1_alone_is_refused():
    """foxglove-sdk's server takes foxglove.sdk.v1 (and .v1.1); a client offering only the
    older foxglove.websocket.v1 gets HTTP 400 (docs/guide/ros2.md names the viewers that
    connect). Should a later SDK take it too, this fails: then say so in the guide."""
    server = FoxgloveServer(host="127.0.0.1", port=0, keep_open=True)
    world = WorldModel(load_config())
    with JsonlSource(None) as source:
        run(source, world, [server])
    try:
        for offered, chosen in ((["foxglove.sdk.v1"], "foxglove.sdk.v1"),
                                (["foxglove.websocket.v1", "foxglove.sdk.v1"],
                                 "foxglove.sdk.v1")):
            viewer = Viewer(server.url, offered)
            assert viewer.ready.wait(10)
            viewer.close()
            assert viewer.error is None and viewer.subprotocol == chosen
        refused = Viewer(server.url, ["foxglove.websocket.v1"])
        assert refused.ready.wait(10)
        refused.close()
        assert isinstance(refused.error, websockets.InvalidStatus)
        assert refused.error.response.status_code == 400
    finally:
        server.close()


def test_each_image_detectors_channel_is_advertised_before_any_image():
    server = FoxgloveServer(host="127.0.0.1", port=0, keep_open=True)
    world = WorldModel(load_config())
    with JsonlSource(None) as source:  # no frame: no image was ever logged
        run(source, world, [server])
    try:
        viewer = Viewer(server.url, ["foxglove.sdk.v1"])
        assert viewer.ready.wait(10) and viewer.error is None, viewer.error
        wanted = {"/annotated/kinect_face_person", "/annotated/kinect_hole",
                  "/annotated/thermal_heat"}
        _wait(lambda: wanted <= set(viewer.channels), "the annotated channels")
        assert viewer.channels["/annotated/kinect_hole"]["schemaName"] == \
            "foxglove.CompressedImage"
        assert "/annotated/co2" not in viewer.channels  # not an image detector
        viewer.close()
    finally:
        server.close()
