"""Malformed bus messages, as a buggy detector or any peer on the network would send them.

Every case is malformed *at the boundary* by construction (a required field
missing, of a type it never has, or the whole attachment not a JSON object),
so the world node must count each one in ``dropped.malformed``: one not counted
was taken silently.
"""

from __future__ import annotations

import json
import random
from typing import Any

ROBOT = "robot"

# values a field of each kind never takes
BAD_COUNT = ["x", "1", -1, 1.5, True, False, None, [], {}, [1], float("nan"), "1e3", -10**20]
BAD_NAME = ["", None, [], {}, 1.5, True, "a" * 300, "a\nb", ["run"], {"run": 1}]
BAD_NUMBER = ["x", None, True, [], {}, float("nan"), float("inf"), float("-inf"), "0.5"]
NOT_OBJECT = [b"", b"{", b"[]", b"{}"[:1], b"null", b"1", b'"x"', b"\xff\xfe", b"[" * 100_000,
              b'{"a":' * 50_000, b"true", b"[{}]", b"NaN"]


def _meta(fseq: int = 0) -> dict[str, Any]:
    return {"run": "fuzz", "fseq": fseq, "stamp": 1.0, "sensor": "kinect", "map_seq": 0}


def _templates() -> list[tuple[str, str, dict[str, Any], dict[str, str]]]:
    """(topic, where the JSON goes, a valid object, the kind of each required field)."""
    meta = _meta()
    return [
        (f"{ROBOT}/features/face", "attachment",
         {"run": "fuzz", "fseq": 0, "index": 0, "count": 1, "node": "d"},
         {"run": "name", "fseq": "count", "index": "count"}),
        (f"{ROBOT}/features/face", "attachment",
         {"run": "fuzz", "fseq": 0, "index": 0, "count": 1, "node": "d", "meta": meta},
         {"meta": "object_optional", "meta.sensor": "name", "meta.fseq": "count",
          "meta.stamp": "number", "meta.run": "name"}),
        (f"{ROBOT}/sensors/kinect/camera_info", "attachment", meta,
         {"run": "name", "fseq": "count", "sensor": "name", "stamp": "number",
          "map_seq": "count_optional"}),
        (f"{ROBOT}/detections/kinect", "payload", {**meta, "batches": 1, "node": "d"},
         {"run": "name", "fseq": "count", "batches": "count", "node": "name",
          "dropped": "bool_optional"}),
        (f"{ROBOT}/sensors/end", "payload", {"run": "fuzz", "frames": 3},
         {"run": "name", "frames": "count"}),
    ]


def _bad_value(rng: random.Random, kind: str) -> Any:
    if kind.startswith("count"):
        return rng.choice(BAD_COUNT)
    if kind == "name":
        return rng.choice(BAD_NAME)
    if kind == "number":
        return rng.choice(BAD_NUMBER)
    if kind.startswith("object"):
        return rng.choice(["x", 1, [], [{}], True])
    return rng.choice(["x", 1, [], {}, None])  # bool


def _set(obj: dict[str, Any], path: str, value: Any, delete: bool = False) -> None:
    *outer, last = path.split(".")
    for part in outer:
        obj = obj[part]
    if delete:
        del obj[last]
    else:
        obj[last] = value


def bus_case(rng: random.Random) -> tuple[str, bytes, bytes | None, str]:
    """One malformed message: (key, payload, attachment, what was done to it)."""
    topic, where, valid, fields = rng.choice(_templates())
    roll = rng.random()
    if roll < 0.2:
        raw: bytes | None = rng.choice(NOT_OBJECT + [None] * 2)
        what = f"{where} = {raw[:20] if raw else raw!r}"
    else:
        obj = json.loads(json.dumps(valid))
        required = [f for f, k in fields.items() if not k.endswith("optional")]
        name = rng.choice(list(fields))
        if roll < 0.45 and name in required:
            _set(obj, name, None, delete=True)
            what = f"without {name}"
        else:
            value = _bad_value(rng, fields[name])
            if fields[name] == "count_optional" and value is None:
                value = "x"  # an optional count may be absent, not null
            _set(obj, name, value)
            what = f"{name} = {value!r:.40}"
        for _ in range(rng.randrange(3)):  # junk beside it changes nothing
            obj[f"junk{rng.randrange(99)}"] = rng.choice([None, 1, "x", [], {}])
        raw = json.dumps(obj).encode()
    payload, attachment = (b"{}", raw) if where == "attachment" else (raw or b"", None)
    if where == "payload" and raw is None:
        payload = b""
    return topic, payload, attachment, what


def good_frame(run: str, fseq: int, stamp: float, position: tuple[float, float, float]
               ) -> list[tuple[str, bytes, bytes | None]]:
    """A valid face batch and its frame-done line (a detector without camera info)."""
    from tests.helpers import batch

    meta = {"run": run, "fseq": fseq, "stamp": stamp, "sensor": "kinect", "map_seq": 0}
    att = {"run": run, "fseq": fseq, "index": 0, "count": 1, "node": "good", "meta": meta}
    b = batch(stamp, "face", [(position, 0.1)])
    return [(f"{ROBOT}/features/face", json.dumps(b).encode(), json.dumps(att).encode()),
            (f"{ROBOT}/detections/kinect", json.dumps({**meta, "batches": 1, "node": "good"}
                                                      ).encode(), None)]
