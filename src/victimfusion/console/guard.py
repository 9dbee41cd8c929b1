"""What the console refuses before a route sees a request (issue 26.3).

* :class:`RequestGuard` (ASGI middleware): a path with a NUL byte or a
  control character is 400, a path over :data:`MAX_PATH` characters 414, a
  body over :data:`MAX_BODY` bytes 413 (whether or not it says its length).
* :func:`cross_origin`: why a request comes from another web origin (a page
  on another port of the same host is another origin: SameSite cookies do
  not separate ports, Origin and Sec-Fetch-Site do).
* :func:`is_json`: the exact media type ``application/json`` (a CORS-safelisted
  ``text/plain; charset=application/json`` is not).
"""

from __future__ import annotations

import json
from collections.abc import Awaitable, Callable, Mapping
from typing import Any

__all__ = ["MAX_BODY", "MAX_PATH", "RequestGuard", "cross_origin", "is_json"]

#: The largest body a request may have (bytes); a verification is a few hundred.
MAX_BODY = 64 * 1024
#: The longest path (characters, percent-decoded).
MAX_PATH = 1024

Scope = dict[str, Any]
Receive = Callable[[], Awaitable[dict[str, Any]]]
Send = Callable[[dict[str, Any]], Awaitable[None]]


async def _answer(send: Send, status: int, text: str) -> None:
    body = json.dumps({"error": f"{status}: {text}"}).encode()
    await send({"type": "http.response.start", "status": status,
                "headers": [(b"content-type", b"application/json"),
                            (b"content-length", str(len(body)).encode())]})
    await send({"type": "http.response.body", "body": body})


class RequestGuard:
    """ASGI middleware: bounds on the path and the body (see the module docstring)."""

    def __init__(self, app: Any, max_body: int = MAX_BODY, max_path: int = MAX_PATH) -> None:
        self.app, self.max_body, self.max_path = app, max_body, max_path

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        path = scope.get("path", "")
        if len(path) > self.max_path or len(scope.get("query_string", b"")) > self.max_path:
            await _answer(send, 414, f"the path or query is over {self.max_path} characters")
            return
        if any(ord(c) < 32 or ord(c) == 127 for c in path):
            await _answer(send, 400, "the path has a control character")
            return
        length = dict(scope.get("headers", [])).get(b"content-length")
        if length is not None and (not length.isdigit() or int(length) > self.max_body):
            await _answer(send, 413, f"the body is over {self.max_body} bytes")
            return
        if scope.get("method") in ("POST", "PUT", "PATCH", "DELETE"):
            chunks, size = [], 0
            while True:
                message = await receive()
                if message["type"] == "http.disconnect":
                    return
                chunk = message.get("body", b"")
                size += len(chunk)
                if size > self.max_body:
                    await _answer(send, 413, f"the body is over {self.max_body} bytes")
                    return
                chunks.append(chunk)
                if not message.get("more_body", False):
                    break
            body = b"".join(chunks)
            sent = False

            async def replay() -> dict[str, Any]:
                nonlocal sent
                if not sent:
                    sent = True
                    return {"type": "http.request", "body": body, "more_body": False}
                return await receive()

            await self.app(scope, replay, send)
            return
        await self.app(scope, receive, send)


def is_json(content_type: str | None) -> bool:
    """Whether the Content-Type is exactly ``application/json`` (charset utf-8 at most)."""
    if not content_type:
        return False
    media, *params = (p.strip().lower() for p in content_type.split(";"))
    if media != "application/json":
        return False
    for param in params:
        name, _, value = param.partition("=")
        if name.strip() != "charset" or value.strip().strip('"') not in ("utf-8", "utf8"):
            return False
    return True


def cross_origin(headers: Mapping[str, str], scheme: str = "http") -> str | None:
    """Why the request comes from another origin than the console's own; None: it does not.

    A browser names the page that sent a request: ``Sec-Fetch-Site`` (``same-origin``
    or ``none`` for the operator's own page and typed URLs) and ``Origin`` (the page's
    scheme, host and port). A client that is not a browser (curl, a script) sends
    neither and is judged by its token alone.
    """
    site = headers.get("sec-fetch-site")
    if site is not None and site not in ("same-origin", "none"):
        return f"Sec-Fetch-Site is {site!r}: the request comes from another web page"
    origin = headers.get("origin")
    if origin is not None:
        host = headers.get("host", "")
        if origin.lower() != f"{scheme}://{host}".lower():
            return (f"Origin {origin[:80]!r} is not this console's ({scheme}://{host}): the "
                    "request comes from another web page")
    return None
