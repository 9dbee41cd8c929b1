"""What arrives from the bus, checked at the boundary before a node uses it.

Every message a node takes from another process (a frame's camera-info
attachment, a batch's attachment, a detector's "frame done" line, the
sensors' end line) is read here into a plain dict whose fields have the
types the node relies on. A message that does not fit raises
:class:`InboundError` naming the key, the field and the value, and what is
accepted; the node counts it (``dropped.malformed`` in its status line),
reports it with its key and drops it, and keeps running (issue 26.1: one
malformed message from any peer must not stop the world model).

Which peer may send at all is not decided here: see
``docs/reference/security.md`` (the bus has no authentication of its own).
"""

from __future__ import annotations

import json
import math
import threading
from collections.abc import Callable
from typing import Any

from ..errors import MessageError

__all__ = [
    "InboundError", "MalformedCounter", "batch_head", "checked", "done_line", "end_line",
    "frame_meta", "frame_number", "json_object",
]

IMAGE_KINDS = ("color", "depth", "thermal")
# A name on the bus (run id, sensor, node): one line of text, not a document.
MAX_NAME = 256


class InboundError(MessageError):
    """A message from the bus does not have the fields and types its topic carries."""


def json_object(key: str, raw: bytes | None, what: str) -> dict[str, Any]:
    """``raw`` parsed as one JSON object.

    Raises:
        InboundError: missing, not UTF-8 JSON, or not an object.
    """
    if raw is None:
        raise InboundError(f"{key}: no {what} (a JSON object is expected)")
    try:
        value = json.loads(raw)
    except (ValueError, RecursionError) as exc:
        raise InboundError(f"{key}: the {what} is not JSON: {str(exc)[:80]}") from None
    if not isinstance(value, dict):
        raise InboundError(f"{key}: the {what} must be a JSON object, got "
                           f"{type(value).__name__}")
    return value


def _field(key: str, obj: dict[str, Any], name: str) -> Any:
    if name not in obj:
        raise InboundError(f"{key}: field {name!r} is missing")
    return obj[name]


def _count(key: str, obj: dict[str, Any], name: str, default: Any = ...) -> int:
    """A non-negative integer (not a bool, not a float, not a string)."""
    if default is not ... and name not in obj:
        return default
    value = _field(key, obj, name)
    if isinstance(value, bool) or not isinstance(value, int) or value < 0:
        raise InboundError(f"{key}: field {name!r} must be a non-negative integer, "
                           f"got {value!r:.40}")
    return value


def _name(key: str, obj: dict[str, Any], name: str, default: Any = ...) -> str:
    """A non-empty single-line string of at most MAX_NAME characters."""
    if default is not ... and obj.get(name) is None:
        return default
    value = _field(key, obj, name)
    if not isinstance(value, str) or not value or len(value) > MAX_NAME or "\n" in value:
        raise InboundError(f"{key}: field {name!r} must be a non-empty name of at most "
                           f"{MAX_NAME} characters, got {value!r:.40}")
    return value


def _number(key: str, obj: dict[str, Any], name: str, positive: bool = False) -> float:
    value = _field(key, obj, name)
    if isinstance(value, bool) or not isinstance(value, (int, float)) \
            or not math.isfinite(value) or (positive and value <= 0):
        kind = "a positive finite number" if positive else "a finite number"
        raise InboundError(f"{key}: field {name!r} must be {kind}, got {value!r:.40}")
    return float(value)


def _run(key: str, obj: dict[str, Any]) -> str:
    value = _field(key, obj, "run")
    if isinstance(value, int) and not isinstance(value, bool):
        value = str(value)
    return _name(key, {"run": value}, "run")


def frame_number(key: str, head: dict[str, Any]) -> tuple[str, int]:
    """The (run, fseq) a message belongs to (an image's small attachment)."""
    return _run(key, head), _count(key, head, "fseq")


def frame_meta(key: str, meta: dict[str, Any], images: bool = False) -> dict[str, Any]:
    """A frame's description (the camera info's attachment, or a batch's ``meta``).

    Args:
        key: The topic it came on (for the message).
        meta: The parsed JSON object.
        images: Also check what a detector node needs to decode the images
            (``kinds``, ``pose``, ``camera``); the world model needs only the
            frame's run, number, sensor, stamp and map.

    Raises:
        InboundError: a field is missing or of the wrong type.
    """
    out = dict(meta)
    out["run"] = _run(key, meta)
    out["fseq"] = _count(key, meta, "fseq")
    out["sensor"] = _name(key, meta, "sensor")
    out["map_seq"] = _count(key, meta, "map_seq", 0)
    out["stamp"] = _number(key, meta, "stamp")
    if images:
        kinds = _field(key, meta, "kinds")
        if not isinstance(kinds, list) or not kinds or any(k not in IMAGE_KINDS for k in kinds) \
                or len(set(kinds)) != len(kinds):
            raise InboundError(f"{key}: field 'kinds' must be a non-empty list of distinct "
                               f"{list(IMAGE_KINDS)}, got {kinds!r:.60}")
        pose = _field(key, meta, "pose")
        if not isinstance(pose, list) or len(pose) != 7 or any(
                isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v)
                for v in pose):
            raise InboundError(f"{key}: field 'pose' must be 7 finite numbers "
                               f"(x y z qx qy qz qw), got {pose!r:.60}")
        camera = _field(key, meta, "camera")
        if not isinstance(camera, dict):
            raise InboundError(f"{key}: field 'camera' must be an object, got {camera!r:.40}")
        cam = {n: _number(key, camera, n, positive=n in ("fx", "fy")) for n in
               ("fx", "fy", "cx", "cy")}
        for n in ("width", "height"):
            cam[n] = _count(key, camera, n)
            if cam[n] == 0 or cam[n] > 1 << 16:
                raise InboundError(f"{key}: camera {n} must be 1..65536, got {cam[n]}")
        cam["name"] = _name(key, camera, "name", "camera")
        out["camera"] = cam
    return out


def batch_head(key: str, attachment: bytes | None) -> dict[str, Any]:
    """A FeatureBatch's attachment: its frame (run, fseq), its place in the frame (index,
    count), the node that sent it, and (from a source without camera info) the frame."""
    head = json_object(key, attachment, "attachment")
    out = dict(head)
    out["run"] = _run(key, head)
    out["fseq"] = _count(key, head, "fseq")
    out["index"] = _count(key, head, "index")
    if "count" in head:
        out["count"] = _count(key, head, "count")
        if out["index"] >= out["count"]:
            raise InboundError(f"{key}: index {out['index']} is not below count {out['count']}")
    out["node"] = _name(key, head, "node", None)
    if head.get("meta") is not None:
        if not isinstance(head["meta"], dict):
            raise InboundError(f"{key}: field 'meta' must be an object, got {head['meta']!r:.40}")
        out["meta"] = frame_meta(key, head["meta"])
        if (out["meta"]["run"], out["meta"]["fseq"]) != (out["run"], out["fseq"]):
            raise InboundError(f"{key}: the meta's run/fseq differ from the attachment's")
    return out


def done_line(key: str, payload: bytes | None) -> dict[str, Any]:
    """A detector node's "frame done" line: how many batches it sent for the frame."""
    line = json_object(key, payload, "frame-done line")
    out = dict(line)
    out["run"] = _run(key, line)
    out["fseq"] = _count(key, line, "fseq")
    out["batches"] = _count(key, line, "batches")
    out["node"] = _name(key, line, "node")
    dropped = line.get("dropped", False)
    if not isinstance(dropped, bool):
        raise InboundError(f"{key}: field 'dropped' must be true or false, got {dropped!r:.40}")
    out["dropped"] = dropped
    return out


def end_line(key: str, payload: bytes | None) -> dict[str, Any]:
    """The sensors' end line: the run and how many frames it made."""
    line = json_object(key, payload, "end line")
    return {**line, "run": _run(key, line), "frames": _count(key, line, "frames")}


class MalformedCounter:
    """Counts the malformed messages of a node and reports them with their key.

    Each one is counted in the status line (``dropped.malformed`` and the last
    error); the first ``first`` of a run are reported one by one, then one line
    per ``every`` so a flooding peer cannot flood the log.
    """

    def __init__(self, status: Any, report: Callable[[str], None] | None = None,
                 first: int = 20, every: int = 1000) -> None:
        self.status, self.report = status, report
        self.first, self.every = first, every
        self.count = 0
        self._lock = threading.Lock()  # the transport's threads call it at once

    def __call__(self, exc: Exception) -> None:
        with self._lock:
            self.count += 1
            self.status.dropped["malformed"] += 1
            n = self.count
        self.status.error(f"dropped: {exc}")
        if self.report is not None and (n <= self.first or n % self.every == 0):
            self.report(f"bus: dropped a malformed message ({n} so far): {exc}")


def checked(parse: Callable[[], Any], bad: Callable[[Exception], None]) -> Any:
    """``parse()``, or None after giving ``bad`` the :class:`InboundError` it raised."""
    try:
        return parse()
    except InboundError as exc:
        bad(exc)
        return None
