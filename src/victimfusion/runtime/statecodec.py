"""A safe file format for a snapshot of the state: JSON for the structure, ``.npz`` for arrays.

:func:`encode_state` turns an object graph (the world model, the console's
state) into two blobs: a JSON document and a NumPy ``.npz`` archive of the
arrays it refers to. :func:`decode_state` rebuilds it. Unlike a pickle,
decoding runs no code the file names: the JSON can only ask for

* JSON values, tuples, lists, dicts (any hashable keys), sets, frozensets,
  ``deque``, ``OrderedDict``, ``Counter``, ``defaultdict`` of a container type,
  bytes (base64), non-finite floats;
* NumPy arrays (``np.load(allow_pickle=False)``: numbers only; an array of
  objects is stored element by element in the JSON) and scalars;
* instances of the classes defined in ``victimfusion`` itself, rebuilt
  without calling their ``__init__``: the object is made with
  ``object.__new__`` and given its saved attributes (a pydantic model gets
  its fields the way pydantic's own ``__setstate__`` does); enumerations by
  value; the methods a config chooses by name (``position_method`` and the
  like: the values of those tables only), looked up, never called while loading.

Anything else (a function, a class of another package, a lock) is refused
when saving (:class:`StateCodecError` names where it sits), so a snapshot
that does not load is a foreign or damaged file, never a way in.
Shared and cyclic references are kept: an object met twice is stored once.
"""

from __future__ import annotations

import base64
import collections
import enum
import functools
import importlib
import io
import json
import math
import types
import zipfile
import zlib
from typing import Any

import numpy as np
from pydantic import BaseModel

from ..errors import VictimFusionError

__all__ = ["FORMAT", "StateCodecError", "decode_state", "encode_state"]

#: The ``format`` field of the JSON document.
FORMAT = "victimfusion-state/1"
#: Only classes from these packages are rebuilt.
ALLOWED_PACKAGES = ("victimfusion",)

_CONTAINERS: dict[str, type] = {
    "deque": collections.deque,
    "OrderedDict": collections.OrderedDict,
    "Counter": collections.Counter,
    "list": list,
    "dict": dict,
    "set": set,
    "int": int,
    "float": float,
}


class StateCodecError(VictimFusionError):
    """A state that cannot be saved (names the attribute), or a snapshot that cannot be loaded."""


def _allowed_module(module: str) -> bool:
    return any(module == p or module.startswith(p + ".") for p in ALLOWED_PACKAGES)


@functools.cache
def _methods() -> frozenset[Any]:
    """The functions a state may refer to: the methods a config chooses by name
    (the object's ``position_method`` and ``probability_method``; the tracks'
    position and probability methods are strategy objects, rebuilt as data)."""
    from ..fusion.objects import OBJECT_POSITION_METHODS, OBJECT_PROBABILITY_METHODS

    return frozenset(f for table in (OBJECT_POSITION_METHODS, OBJECT_PROBABILITY_METHODS)
                     for f in table.values())


def _resolve(module: str, qualname: str) -> Any:
    value: Any = importlib.import_module(module)
    for part in qualname.split("."):
        value = getattr(value, part)
    return value


def _path(where: Any) -> str:
    """The readable place of a value; ``where`` is a name or (parent, format, value),
    formatted only for an error message (saving stays fast)."""
    parts: list[str] = []
    while isinstance(where, tuple):
        where, form, value = where
        parts.append(form.format(value))
    return str(where) + "".join(reversed(parts))


class _Encoder:
    def __init__(self) -> None:
        self.arrays: dict[str, np.ndarray] = {}
        self.memo: dict[int, int] = {}
        self.keep: list[Any] = []  # keeps the ids of memoised objects unique

    def ref(self, obj: Any) -> dict[str, Any] | None:
        n = self.memo.get(id(obj))
        return None if n is None else {"ref": n}

    def remember(self, obj: Any) -> int:
        n = len(self.memo)
        self.memo[id(obj)] = n
        self.keep.append(obj)
        return n

    def enc(self, obj: Any, where: Any) -> Any:
        if obj is None or isinstance(obj, (bool, str)):
            return obj
        if isinstance(obj, int) and type(obj) is int:
            return obj
        if type(obj) is float:
            return obj if math.isfinite(obj) else {"float": repr(obj)}
        if isinstance(obj, enum.Enum):
            cls = type(obj)
            self._check_class(cls, where)
            return {"enum": f"{cls.__module__}:{cls.__qualname__}", "value": self.enc(
                obj.value, where)}
        if isinstance(obj, np.generic):
            if obj.dtype.kind not in "biufc":
                raise StateCodecError(f"{_path(where)}: a numpy {obj.dtype} cannot be saved")
            return {"np": obj.dtype.str, "value": self.enc(obj.item(), where)}
        if isinstance(obj, (bytes, bytearray)):
            return {"bytes": base64.b64encode(bytes(obj)).decode("ascii")}
        if isinstance(obj, types.FunctionType):  # a method chosen by the config: its name
            name = f"{obj.__module__}:{obj.__qualname__}"
            if obj not in _methods() or _resolve(obj.__module__, obj.__qualname__) is not obj:
                raise StateCodecError(f"{_path(where)}: function {name} cannot be saved (only the "
                                      "methods a config chooses by name)")
            return {"function": name}
        found = self.ref(obj)
        if found is not None:
            return found
        if isinstance(obj, np.ndarray) and obj.dtype == object:  # e.g. decoded QR texts
            n = self.remember(obj)
            return {"id": n, "objects": [self.enc(v, (where, "[]", None)) for v in obj.ravel()],
                    "shape": list(obj.shape)}
        if isinstance(obj, np.ndarray):
            if obj.dtype.kind not in "biufc":
                raise StateCodecError(f"{_path(where)}: an array of {obj.dtype} cannot be saved")
            n = self.remember(obj)
            name = f"a{len(self.arrays)}"
            self.arrays[name] = obj
            return {"id": n, "array": name}
        if type(obj) is tuple:
            return {"tuple": [self.enc(v, (where, "[{!r}]", i)) for i, v in enumerate(obj)]}
        if type(obj) is frozenset:
            return {"frozenset": [self.enc(v, (where, "{{}}", None)) for v in obj]}
        if type(obj) is list:
            n = self.remember(obj)
            return {"id": n, "list": [self.enc(v, (where, "[{!r}]", i)) for i, v in enumerate(obj)]}
        if type(obj) is set:
            n = self.remember(obj)
            return {"id": n, "set": [self.enc(v, (where, "{{}}", None)) for v in obj]}
        if type(obj) is collections.deque:
            n = self.remember(obj)
            return {"id": n, "deque": [self.enc(v, (where, "[]", None)) for v in obj],
                    "maxlen": obj.maxlen}
        if type(obj) in (dict, collections.OrderedDict, collections.Counter,
                         collections.defaultdict):
            n = self.remember(obj)
            out: dict[str, Any] = {"id": n, "items": [
                [self.enc(k, (where, " key", None)), self.enc(v, (where, "[{!r}]", k))]
                for k, v in obj.items()
            ]}
            if type(obj) is not dict:
                out["kind"] = type(obj).__name__
            if type(obj) is collections.defaultdict:
                factory = obj.default_factory
                names = {v: k for k, v in _CONTAINERS.items()}
                if factory is not None and factory not in names:
                    raise StateCodecError(
                        f"{_path(where)}: defaultdict of {factory!r} cannot be saved")
                out["factory"] = None if factory is None else names[factory]
            return out
        return self.instance(obj, where)

    def _check_class(self, cls: type, where: Any) -> None:
        if not _allowed_module(cls.__module__) or "<locals>" in cls.__qualname__:
            raise StateCodecError(
                f"{_path(where)}: a {cls.__module__}.{cls.__qualname__} cannot be saved "
                "(only plain data and victimfusion's own classes)"
            )

    def instance(self, obj: Any, where: Any) -> Any:
        cls = type(obj)
        self._check_class(cls, where)
        if callable(obj) and not hasattr(obj, "__dict__"):
            raise StateCodecError(f"{_path(where)}: a callable cannot be saved")
        n = self.remember(obj)
        out: dict[str, Any] = {"id": n, "class": f"{cls.__module__}:{cls.__qualname__}"}
        if isinstance(obj, BaseModel):
            out["model"] = self.enc(dict(obj.__dict__), (where, ".__dict__", None))
            out["fields_set"] = sorted(obj.__pydantic_fields_set__)
            out["extra"] = self.enc(obj.__pydantic_extra__, (where, " extra", None))
            out["private"] = self.enc(obj.__pydantic_private__, (where, " private", None))
            return out
        attrs: dict[str, Any] = {}
        if hasattr(obj, "__dict__"):
            attrs.update(obj.__dict__)
        for klass in cls.__mro__:
            for slot in getattr(klass, "__slots__", ()):
                if slot in ("__dict__", "__weakref__") or slot in attrs:
                    continue
                if hasattr(obj, slot):
                    attrs[slot] = getattr(obj, slot)
        out["attrs"] = {k: self.enc(v, (where, ".{}", k)) for k, v in attrs.items()}
        return out


def encode_state(obj: Any, where: str = "state") -> tuple[bytes, bytes]:
    """Encode ``obj`` as (JSON document, ``.npz`` archive of its arrays).

    Args:
        obj: Plain data, NumPy arrays and instances of victimfusion's classes.
        where: The name of ``obj`` in error messages.

    Raises:
        StateCodecError: something in it cannot be saved (the message names where).
    """
    enc = _Encoder()
    tree = enc.enc(obj, where)
    doc = json.dumps({"format": FORMAT, "state": tree}, separators=(",", ":"),
                     allow_nan=False).encode("utf-8")
    buffer = io.BytesIO()
    np.savez(buffer, **enc.arrays)
    return doc, buffer.getvalue()


class _Decoder:
    def __init__(self, arrays: Any) -> None:
        self.arrays = arrays
        self.objects: dict[int, Any] = {}
        self.classes: dict[str, type] = {}

    def cls(self, name: Any, function: bool = False) -> Any:
        if not isinstance(name, str) or ":" not in name:
            raise StateCodecError(f"class name {name!r} is not module:qualname")
        found = self.classes.get(name)
        if found is not None and not function:
            return found
        module, _, qualname = name.partition(":")
        if not _allowed_module(module) or "<" in qualname:
            raise StateCodecError(f"class {name} is not one of victimfusion's: refused")
        try:
            value = _resolve(module, qualname)
        except (ImportError, AttributeError) as exc:
            raise StateCodecError(f"{name} does not exist in this version: {exc}") from None
        if function:
            if not isinstance(value, types.FunctionType) or value not in _methods():
                raise StateCodecError(f"{name} is not one of the methods a config chooses: "
                                      "refused")
            return value
        if not isinstance(value, type):
            raise StateCodecError(f"{name} is not a class: refused")
        self.classes[name] = value
        return value

    def keep(self, node: dict[str, Any], obj: Any) -> Any:
        if "id" in node:
            self.objects[int(node["id"])] = obj
        return obj

    def dec(self, node: Any) -> Any:
        if node is None or isinstance(node, (bool, int, float, str)):
            return node
        if isinstance(node, list):
            raise StateCodecError("a bare JSON list in a state document")
        if not isinstance(node, dict):
            raise StateCodecError(f"unexpected {type(node).__name__} in a state document")
        if "ref" in node:
            try:
                return self.objects[int(node["ref"])]
            except (KeyError, ValueError, TypeError):
                raise StateCodecError(f"reference {node['ref']!r} to nothing") from None
        if "float" in node:
            text = node["float"]
            if text not in ("inf", "-inf", "nan"):
                raise StateCodecError(f"float {text!r}: only inf, -inf, nan are stored as text")
            return float(text)
        if "bytes" in node:
            return base64.b64decode(node["bytes"], validate=True)
        if "np" in node:
            return np.dtype(str(node["np"])).type(self.dec(node["value"]))
        if "function" in node:  # a reference, never called here
            return self.cls(node["function"], function=True)
        if "enum" in node:
            return self.cls(node["enum"])(self.dec(node["value"]))
        if "array" in node:
            try:
                return self.keep(node, self.arrays[str(node["array"])])
            except KeyError:
                raise StateCodecError(f"array {node['array']!r} missing from the archive") from None
        if "objects" in node:
            values = [self.dec(v) for v in node["objects"]]
            out_array = np.empty(len(values), dtype=object)
            out_array[:] = values
            return self.keep(node, out_array.reshape([int(d) for d in node["shape"]]))
        if "tuple" in node:
            return tuple(self.dec(v) for v in node["tuple"])
        if "frozenset" in node:
            return frozenset(self.dec(v) for v in node["frozenset"])
        if "list" in node:
            out_list: list[Any] = self.keep(node, [])
            out_list.extend(self.dec(v) for v in node["list"])
            return out_list
        if "set" in node:
            out_set: set[Any] = self.keep(node, set())
            out_set.update(self.dec(v) for v in node["set"])
            return out_set
        if "deque" in node:
            maxlen = node.get("maxlen")
            out_deque: collections.deque[Any] = self.keep(
                node, collections.deque(maxlen=None if maxlen is None else int(maxlen)))
            out_deque.extend(self.dec(v) for v in node["deque"])
            return out_deque
        if "items" in node:
            kind = node.get("kind", "dict")
            if kind == "defaultdict":
                factory = node.get("factory")
                if factory is not None and factory not in _CONTAINERS:
                    raise StateCodecError(f"defaultdict factory {factory!r}: refused")
                mapping: Any = collections.defaultdict(
                    None if factory is None else _CONTAINERS[factory])
            elif kind in ("dict", "OrderedDict", "Counter"):
                mapping = _CONTAINERS[kind]()
            else:
                raise StateCodecError(f"mapping kind {kind!r}: refused")
            self.keep(node, mapping)
            for pair in node["items"]:
                key, value = pair
                mapping[self.dec(key)] = self.dec(value)
            return mapping
        if "class" in node:
            return self.instance(node)
        raise StateCodecError(f"unknown node {sorted(node)[:4]} in a state document")

    def instance(self, node: dict[str, Any]) -> Any:
        cls = self.cls(node["class"])
        obj = object.__new__(cls)
        self.keep(node, obj)
        if "model" in node:
            fields = self.dec(node["model"])
            if not isinstance(fields, dict):
                raise StateCodecError(f"{node['class']}: model fields are not a mapping")
            object.__setattr__(obj, "__dict__", fields)
            object.__setattr__(obj, "__pydantic_fields_set__", set(node.get("fields_set", ())))
            object.__setattr__(obj, "__pydantic_extra__", self.dec(node.get("extra")))
            object.__setattr__(obj, "__pydantic_private__", self.dec(node.get("private")))
            return obj
        attrs = node.get("attrs", {})
        if not isinstance(attrs, dict):
            raise StateCodecError(f"{node['class']}: attributes are not a mapping")
        for name, value in attrs.items():
            object.__setattr__(obj, str(name), self.dec(value))
        return obj


def decode_state(doc: bytes, arrays: bytes | None) -> Any:
    """Rebuild what :func:`encode_state` encoded.

    Raises:
        StateCodecError: not such a document, a class that is not victimfusion's,
            a damaged archive: the message says which.
    """
    try:
        parsed = json.loads(doc)
    except (ValueError, UnicodeDecodeError) as exc:
        raise StateCodecError(f"not a state document (JSON): {exc}") from None
    if not isinstance(parsed, dict) or parsed.get("format") != FORMAT:
        got = parsed.get("format") if isinstance(parsed, dict) else type(parsed).__name__
        raise StateCodecError(f"not a state document: format {got!r}, expected {FORMAT!r}")
    try:
        npz = np.load(io.BytesIO(arrays or b""), allow_pickle=False) if arrays else {}
        loaded = {name: npz[name] for name in (npz.files if arrays else ())}
    except (ValueError, OSError, EOFError, KeyError, NotImplementedError, zipfile.BadZipFile,
            zlib.error) as exc:
        # (a flipped byte in an array member fails its CRC-32: BadZipFile; in its header:
        # NotImplementedError, "zip file version 21.7")
        raise StateCodecError(f"the arrays archive cannot be read: {exc}") from None
    try:
        return _Decoder(loaded).dec(parsed["state"])
    except StateCodecError:
        raise
    except (TypeError, ValueError, KeyError, AttributeError, RecursionError) as exc:
        raise StateCodecError(f"a damaged state document: {type(exc).__name__}: {exc}") from None

