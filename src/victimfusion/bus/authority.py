"""Who may decide over the bus: a verification request must carry the decision token.

A Zenoh peer that reaches the world model's ``world/verification`` could confirm
or reject victims. The world node (and the team station's merge node) therefore
takes a verification from the bus only when its request carries the run's token,
the same secret the operator console asks for::

    {"token": "...", "stamp": 12.0, "verification": {"action": "add", ...}}

The token is taken from ``--token`` or the environment variable
``VICTIMFUSION_TOKEN``; without either, a new random one is made and printed
at the start, as the console's is. With ``--console`` the console uses the same
token. A request without it, or with another, is refused at the boundary (it
never reaches the loop or the journal), answered with the reason, counted
(``verifications_refused`` in the node's status) and logged. The token is taken
out of the message before the world model or the journal see it.

The token protects decisions, not the stream of features or the published
objects: lock the bus itself down with Zenoh's access control and TLS
(``docs/guide/verification.md``).
"""

from __future__ import annotations

import hmac
import json
import os
import secrets
from collections.abc import Callable
from typing import Any

from .transport import Bus, Request

__all__ = ["TOKEN_ENV", "DecisionAuthority", "decision_token", "request_verification"]

#: The environment variable that gives the token.
TOKEN_ENV = "VICTIMFUSION_TOKEN"


def decision_token(given: str | None = None) -> tuple[str, bool]:
    """(the token, whether it was made now): ``given``, else ``$VICTIMFUSION_TOKEN``, else a
    new random one (128 bits)."""
    token = given or os.environ.get(TOKEN_ENV) or ""
    if token:
        return token, False
    return secrets.token_urlsafe(16), True


class DecisionAuthority:
    """Checks the token of the verification requests that come over the bus.

    Args:
        token: The run's decision token.
        refused: Called with the reason of each refusal (count and log it).
    """

    def __init__(self, token: str, refused: Callable[[str], None] | None = None) -> None:
        if not token:
            raise ValueError("a decision token must not be empty")
        self.token = token
        self.refused = refused or (lambda reason: None)
        self.n_refused = 0

    def check(self, request: Request) -> Request | None:
        """The request with the token taken out of its message, or None: refused (it has
        been answered with the reason and finished)."""
        reason = None
        try:
            body = json.loads(request.payload)
        except (ValueError, RecursionError):  # not JSON, or nested past the parser's depth
            body = None
        if not isinstance(body, dict):
            reason = "the request is not a JSON object with the token"
        else:
            given = body.pop("token", None)
            if not isinstance(given, str) or not given:
                reason = "no token: decisions over the bus need the run's token"
            elif not hmac.compare_digest(given.encode(), self.token.encode()):
                reason = "wrong token"
        if reason is not None:
            self.n_refused += 1
            self.refused(f"{request.key}: refused: {reason}")
            request.reply(json.dumps({"ok": False, "error": f"{request.key}: refused: {reason} "
                                      f"(the token printed at the world node's start, or "
                                      f"${TOKEN_ENV})"}).encode())
            request.finish()
            return None
        payload = json.dumps(body, separators=(",", ":")).encode()
        return Request(request.key, payload, request.reply, request.finish)


def request_verification(bus: Bus, message: dict[str, Any], token: str,
                         key: str = "world/verification",
                         timeout_s: float = 5.0) -> list[dict[str, Any]]:
    """Send one verification with the token; the answers (``{"ok": ..., "id": ...}``)."""
    payload = json.dumps({**message, "token": token}).encode()
    return [json.loads(answer) for answer in bus.request(key, payload, timeout_s=timeout_s)]
