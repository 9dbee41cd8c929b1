"""The console's web server: FastAPI on uvicorn in a background thread.

Routes (every one needs the token unless said otherwise):

========================  ====================================================
``GET /?token=…``         the page; sets the token as a cookie (SameSite=Strict)
``GET /static/…``         the page's script and style (no token: no data in them)
``GET /api/state``        everything the page draws (JSON)
``GET /api/events``       server-sent events: ``state`` (deltas of paths and coverage)
``GET /api/map.png``      the map
``GET /api/crop/{track}`` an evidence crop (JPEG)
``POST /api/verification`` a Verification action (JSON) through the loop; the result
``POST /api/export``      write victims.csv/.json/.png; their links
``GET /api/export/{name}`` download one of them
========================  ====================================================

Security (the operator's laptop may sit on a shared network; see
docs/reference/security.md): a random token is made at start and printed with
the URL; a request that changes something without it gets 401 and changes
nothing, and so does a read unless ``public_read``. A change takes the token
from the ``X-Token`` header, an ``Authorization: Bearer`` header or the cookie
the page's URL set (never from the query string, which lands in logs and
histories); a read also from ``?token=``. Changes must be bodies of the exact
media type ``application/json`` with only the known keys, at most
``guard.MAX_BODY`` bytes, from the console's own page (``Origin`` /
``Sec-Fetch-Site``: a page on another port of the same host is refused with
403, since SameSite cookies do not separate ports). The server stamps every
operator decision with the stream's time; a client's stamp is refused.
"""

# No `from __future__ import annotations`: FastAPI reads the route annotations at run time.

import asyncio
import collections
import contextlib
import hmac
import json
import logging
import secrets
import threading
from collections.abc import Callable
from concurrent.futures import TimeoutError as FutureTimeout
from importlib import resources
from pathlib import Path
from typing import Any

from ..errors import MessageError
from ..runtime.merge import InboxClosed, OperatorInbox, decision_reply
from .guard import RequestGuard, cross_origin, is_json
from .state import ConsoleState

__all__ = ["ConsoleServer", "create_app", "new_token"]

_log = logging.getLogger("victimfusion.console")

COOKIE = "vf_token"
#: How long a change waits for the loop's answer (seconds).
REPLY_TIMEOUT_S = 15.0
#: Server-sent events are sent at most this often (seconds): changes in between coalesce.
EVENT_INTERVAL_S = 0.05


def new_token() -> str:
    """A random URL-safe token (128 bits)."""
    return secrets.token_urlsafe(16)


def _static(name: str) -> bytes:
    return resources.files("victimfusion.console").joinpath("static", name).read_bytes()


def _static_names() -> set[str]:
    """The files the page may load: exactly those shipped (no name is ever built from input)."""
    folder = resources.files("victimfusion.console").joinpath("static")
    return {p.name for p in folder.iterdir() if p.name.endswith((".js", ".css"))}


#: The keys a verification body may have at its top level (the rest is 422).
BODY_KEYS = frozenset({"verification"})
#: The keys of a bare action (``{"action": "add", ...}`` without ``verification``).
ACTION_KEYS = frozenset({"action", "type", "position", "radius", "object", "id"})


class _Hub:
    """Wakes the event streams when the state changed (thread-safe signal from the loop)."""

    def __init__(self, state: ConsoleState) -> None:
        self.state = state
        self.loop: asyncio.AbstractEventLoop | None = None
        self.event: asyncio.Event | None = None

    def attach(self) -> None:
        self.loop = asyncio.get_running_loop()
        self.event = asyncio.Event()
        self.state.on_change = self.signal

    def signal(self) -> None:  # any thread
        loop = self.loop
        if loop is not None and not loop.is_closed():
            loop.call_soon_threadsafe(self._wake)

    def _wake(self) -> None:
        # the streams call state.signal_taken() when they read the state: until then
        # further changes do not signal again (at most one wake-up per event interval)
        assert self.event is not None
        event, self.event = self.event, asyncio.Event()
        event.set()


def create_app(
    state: ConsoleState,
    inbox: OperatorInbox,
    token: str,
    public_read: bool = False,
    export: Callable[[], dict[str, Path]] | None = None,
    allowed_hosts: list[str] | None = None,
) -> Any:
    """The FastAPI application of the console (see the module docstring).

    Args:
        state: What the page shows.
        inbox: Where the operator's verifications go.
        token: The access token.
        public_read: Reads without the token.
        export: Writes the export; None disables the export route.
        allowed_hosts: Host names the requests may name (``Host`` header); a
            loopback server allows only its own names, so a web page whose
            name was re-pointed at 127.0.0.1 (DNS rebinding) gets 400. None
            allows any.
    """
    from fastapi import FastAPI, Request
    from fastapi.responses import HTMLResponse, JSONResponse, Response, StreamingResponse

    hub = _Hub(state)
    exported: dict[str, Path] = {}

    @contextlib.asynccontextmanager
    async def lifespan(app: Any):
        hub.attach()
        yield

    app = FastAPI(
        title="victimfusion console",
        docs_url=None,
        redoc_url=None,
        openapi_url=None,
        lifespan=lifespan,
    )
    if allowed_hosts is not None:
        from starlette.middleware.trustedhost import TrustedHostMiddleware

        app.add_middleware(TrustedHostMiddleware, allowed_hosts=list(allowed_hosts))
    app.add_middleware(RequestGuard)  # outermost: path and body bounds first
    app.state.refusals = collections.deque(maxlen=100)  # the latest cross-origin refusals
    static_names = _static_names()

    def authorised(request: Request, change: bool = False) -> bool:
        """The token from a header or the cookie; for a read also from ``?token=``."""
        given = request.headers.get("x-token") or ""
        auth = request.headers.get("authorization") or ""
        if not given and auth.lower().startswith("bearer "):
            given = auth[7:].strip()
        given = given or request.cookies.get(COOKIE, "")
        if not change:
            given = given or request.query_params.get("token", "")
        return bool(given) and hmac.compare_digest(given.encode(), token.encode())

    def refused_origin(request: Request) -> Response | None:
        why = cross_origin(request.headers, request.url.scheme)
        if why is None:
            return None
        # kept for the operator (and the tests): a refusal that carried the token came
        # from a page in the operator's own browser
        carried = authorised(request, change=True)
        app.state.refusals.append({"path": request.url.path, "reason": why,
                                   "token_sent": carried})
        _log.warning("console: refused %s %s: %s%s", request.method, request.url.path, why,
                     " (it carried the operator's token)" if carried else "")
        return JSONResponse({"error": f"403: {why}"}, 403)

    def may_change(request: Request) -> Response | None:
        """None, or the answer to a change that is refused (origin, token, media type)."""
        refused = refused_origin(request)
        if refused is not None:
            return refused
        if not authorised(request, change=True):
            return denied()
        if not is_json(request.headers.get("content-type")):
            return JSONResponse({"error": "415: send the body as application/json"}, 415)
        return None

    def denied() -> Response:
        return JSONResponse(
            {
                "error": "401: missing or wrong token; open the URL printed when the console "
                "started (http://HOST:PORT/?token=...)"
            },
            status_code=401,
        )

    def may_read(request: Request) -> bool:
        return public_read or authorised(request)

    def read_refused(request: Request) -> Response | None:
        """None, or the answer to a read of the API that is refused (origin, token)."""
        refused = refused_origin(request)
        if refused is not None:
            return refused
        return None if may_read(request) else denied()

    @app.get("/")
    async def index(request: Request) -> Response:
        if not may_read(request):
            return HTMLResponse(
                "<!DOCTYPE html><title>victimfusion console</title><h1>401: token needed</h1>"
                "<p>Open the URL that <code>victimfusion console</code> printed "
                "(<code>http://HOST:PORT/?token=...</code>).</p>",
                status_code=401,
            )
        response = HTMLResponse(_static("index.html").decode("utf-8"))
        response.headers["Cache-Control"] = "no-store"
        response.headers["Referrer-Policy"] = "no-referrer"
        if authorised(request):
            response.set_cookie(COOKIE, token, httponly=True, samesite="strict")
        return response

    @app.get("/static/{name}")
    async def static(name: str) -> Response:
        types = {".js": "text/javascript", ".css": "text/css"}
        if name not in static_names:
            return JSONResponse({"error": "not found"}, status_code=404)
        return Response(_static(name), media_type=types[Path(name).suffix])

    @app.get("/api/state")
    async def get_state(request: Request) -> Response:
        refused = read_refused(request)
        if refused is not None:
            return refused
        return JSONResponse(state.snapshot(), headers={"Cache-Control": "no-store"})

    @app.get("/api/events")
    async def events(request: Request) -> Response:
        refused = read_refused(request)
        if refused is not None:
            return refused

        async def stream():
            paths: dict[str, int] = {}
            cover = 0
            sent = -1
            while True:
                if await request.is_disconnected():
                    return
                assert hub.event is not None
                waiter = hub.event
                if state.version != sent:
                    state.signal_taken()
                    snap = state.snapshot(paths, cover)
                    sent = snap["version"]
                    paths = dict(snap["path_lengths"])
                    cover = snap["coverage_length"]
                    yield f"event: state\ndata: {json.dumps(snap, allow_nan=False)}\n\n"
                    await asyncio.sleep(EVENT_INTERVAL_S)
                    continue
                try:
                    await asyncio.wait_for(waiter.wait(), timeout=10.0)
                except asyncio.TimeoutError:
                    yield ": keep-alive\n\n"

        return StreamingResponse(
            stream(),
            media_type="text/event-stream",
            headers={"Cache-Control": "no-store", "X-Accel-Buffering": "no"},
        )

    @app.get("/api/map.png")
    async def map_png(request: Request) -> Response:
        refused = read_refused(request)
        if refused is not None:
            return refused
        png = state.map_png
        if png is None:
            return JSONResponse({"error": "no map"}, status_code=404)
        return Response(png, media_type="image/png")

    @app.get("/api/crop/{track_id:path}")
    async def crop(track_id: str, request: Request) -> Response:
        refused = read_refused(request)
        if refused is not None:
            return refused
        jpeg = state.crop(track_id)
        if jpeg is None:
            return JSONResponse({"error": f"no crop of {track_id}"}, status_code=404)
        return Response(jpeg, media_type="image/jpeg")

    @app.post("/api/verification")
    async def verification(request: Request) -> Response:
        refused = may_change(request)
        if refused is not None:
            return refused
        try:
            body = json.loads(await request.body())
        except (ValueError, RecursionError):
            return JSONResponse({"error": "MessageError: the body is not JSON"}, 422)
        if not isinstance(body, dict):
            return JSONResponse({"error": "MessageError: expected a JSON object"}, 422)
        bare = "verification" not in body
        action = body if bare else body["verification"]
        if not isinstance(action, dict):
            return JSONResponse({"error": "MessageError: verification must be an object"}, 422)
        unknown = sorted(set(body) - (ACTION_KEYS if bare else BODY_KEYS))
        if unknown:
            said = ", ".join(repr(k)[:40] for k in unknown[:5])
            why = ("the console stamps each decision with the stream's time"
                   if "stamp" in unknown else
                   f"accepted: {', '.join(sorted(BODY_KEYS))} (or a bare action: "
                   f"{', '.join(sorted(ACTION_KEYS))})")
            return JSONResponse({"error": f"MessageError: unknown key(s) {said}"
                                          f"{' ...' if len(unknown) > 5 else ''}; {why}"}, 422)
        if "stamp" in action:
            return JSONResponse({"error": "MessageError: verification.stamp: the console "
                                          "stamps each decision with the stream's time"}, 422)
        action = dict(action)
        with state.lock:
            # the stream's time, never the client's: a stamp ahead would move the world's
            # clock and hold periodic fusion until the stream caught up (issue 26.3)
            stamp = state.stamp or 0.0
        # what the operator clicked (an object id, a point of the map) as it was sent: the
        # run turns it into the Verification (ConsoleState.operator_message)
        try:
            future = inbox.submit({"stamp": stamp, "verification": action})
        except InboxClosed as exc:
            return JSONResponse({"error": f"InboxClosed: {exc}"}, 409)
        try:  # shielded: a timeout must not cancel what the loop will still handle
            update = await asyncio.wait_for(
                asyncio.shield(asyncio.wrap_future(future)), REPLY_TIMEOUT_S
            )
        except MessageError as exc:
            return JSONResponse({"error": f"MessageError: {exc}"}, 422)
        except InboxClosed as exc:
            return JSONResponse({"error": f"InboxClosed: {exc}"}, 409)
        except (asyncio.TimeoutError, FutureTimeout):
            return JSONResponse(
                {
                    "error": f"the loop has not answered in {REPLY_TIMEOUT_S:g} s (busy "
                    "replaying?); the verification is queued and will still be handled"
                },
                504,
            )
        return JSONResponse(decision_reply(update))

    @app.post("/api/export")
    async def do_export(request: Request) -> Response:
        refused = may_change(request)
        if refused is not None:
            return refused
        if export is None:
            return JSONResponse({"error": "this console has no run folder to export to"}, 409)
        files = await asyncio.to_thread(export)
        exported.clear()
        exported.update({p.name: p for p in files.values()})
        return JSONResponse(
            {
                "ok": True,
                "files": {n: f"/api/export/{n}" for n in exported},
                "folder": str(next(iter(files.values())).parent),
            }
        )

    @app.get("/api/export/{name}")
    async def get_export(name: str, request: Request) -> Response:
        refused = read_refused(request)
        if refused is not None:
            return refused
        path = exported.get(name)
        if path is None or not path.is_file():
            return JSONResponse({"error": f"{name}: not exported yet"}, status_code=404)
        media = {".csv": "text/csv", ".json": "application/json", ".png": "image/png"}
        return Response(
            path.read_bytes(),
            media_type=media.get(path.suffix, "application/octet-stream"),
            headers={"Content-Disposition": f'attachment; filename="{name}"'},
        )

    return app


class ConsoleServer:
    """Runs the app with uvicorn in a daemon thread.

    Args:
        app: The ASGI application.
        host: Address to bind (``127.0.0.1``).
        port: TCP port; 0 picks a free one (see :attr:`port` after :meth:`start`).

    Raises:
        OSError: on :meth:`start`, when the address cannot be bound.
    """

    def __init__(self, app: Any, host: str = "127.0.0.1", port: int = 8080) -> None:
        import socket

        import uvicorn

        self.host = host
        family = socket.AF_INET6 if ":" in host else socket.AF_INET
        self._socket = socket.socket(family, socket.SOCK_STREAM)
        self._socket.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        self._socket.bind((host, port))  # here, so a busy port fails before the run starts
        self.port = int(self._socket.getsockname()[1])
        config = uvicorn.Config(
            app,
            log_level="warning",
            access_log=False,
            timeout_graceful_shutdown=1,
            lifespan="on",
        )
        self._server = uvicorn.Server(config)
        self._thread = threading.Thread(target=self._serve, name="console-server", daemon=True)

    def _serve(self) -> None:
        self._server.run(sockets=[self._socket])

    def start(self, timeout: float = 10.0) -> None:
        """Start serving; returns when the server accepts connections."""
        import time

        self._thread.start()
        deadline = time.monotonic() + timeout
        while not self._server.started:
            if not self._thread.is_alive() or time.monotonic() > deadline:
                raise OSError(f"the console server did not start on {self.host}:{self.port}")
            time.sleep(0.02)

    def stop(self) -> None:
        """Stop serving (open event streams are closed)."""
        self._server.should_exit = True
        self._thread.join(timeout=5.0)
        self._socket.close()
