"""The config's sections, each a pydantic model whose every field is documented.

``victimfusion.config.Config`` composes them:

=====================  ==========================================  ============================
config key             model                                       module
=====================  ==========================================  ============================
``feature_types.*``    :class:`~.tracking.FeatureTypeConfig`       ``settings/tracking.py``
``object_types.*``     :class:`~.classify.ObjectTypeConfig`        ``settings/classify.py``
``classify``           :class:`~.classify.ClassifyConfig`          ``settings/classify.py``
``fusion``             :class:`~.fusion.FusionConfig`              ``settings/fusion.py``
``messages``           :class:`~.messages.MessagesConfig`          ``settings/messages.py``
``map``, ``sensors``   :class:`~.sensors.MapConfig`, ``SensorsConfig``  ``settings/sensors.py``
``bus``                :class:`~.bus.BusConfig`                    ``settings/bus.py``
``operator``           :class:`~.operator.OperatorConfig`          ``settings/operator.py``
``detectors.*``        each detector type's settings model         ``detectors/<type>.py``
=====================  ==========================================  ============================

A strategy's parameters (``feature_types.*.position: {method: kalman,
measurement_variance: 0.01}``) live beside the strategy, in its registry
(:mod:`victimfusion.registry`). Scalars are strict (:mod:`.types`). The
checks of a loaded config (``victimfusion config check``) are in :mod:`.checks`.

**The reference as data**: :func:`reference` lists every key of the config,
both bundled profiles, as rows (dotted key, type, default, each profile's
value, bounds, description); the documentation's configuration reference is
generated from it. :func:`config_models` lists every model reachable from
``Config``, for tests that check each field is described.
"""

from __future__ import annotations

import functools
import json
import types as _pytypes
import typing
from collections.abc import Iterator
from typing import Annotated, Any, Literal, Union, get_args, get_origin

import annotated_types
from pydantic import BaseModel
from pydantic.fields import FieldInfo
from pydantic_core import PydanticUndefined

__all__ = ["KeyInfo", "config_models", "rebuild", "reference", "reference_markdown"]

#: The placeholder of an entry's name in a dotted key (``feature_types.<name>.min_features``).
ENTRY = "<name>"

KeyInfo = dict[str, Any]
"""One row of :func:`reference`:

* ``key``: the dotted key path, ``<name>`` for an entry of a mapping
  (``feature_types.<name>.position.measurement_variance``).
* ``type``: the accepted type, in words (``number``, ``integer``, ``boolean``,
  ``string``, ``one of: a, b``, ``list of string``, ``[number, number]``,
  ``mapping of name to ...``, ``section``; ``| null`` when null is accepted).
* ``required``: whether the key must be given (no default).
* ``default``: the schema's default (JSON), None when required or null.
* ``profiles``: ``{profile: value}`` of the bundled profiles (``thesis``,
  ``default``); for a key under ``<name>``, ``{entry: value}`` per entry that
  has the key. Keys a profile does not have are left out.
* ``bounds``: ``{"ge"|"gt"|"le"|"lt"|"min_length"|"max_length"|"pattern": v}``.
* ``when``: the condition under which the key exists (``method: kalman``,
  ``type: face``), else None.
* ``description``: what the key means, with its unit.
* ``model``: the name of the model the key belongs to.
"""


def _unwrap(annotation: Any) -> tuple[Any, list[Any]]:
    """(the bare type, metadata) of an ``Annotated`` type."""
    meta: list[Any] = []
    while get_origin(annotation) is Annotated:
        args = get_args(annotation)
        annotation, meta = args[0], [*meta, *args[1:]]
    return annotation, meta


def _members(annotation: Any) -> list[Any]:
    """The members of a union (or the type itself)."""
    bare, _ = _unwrap(annotation)
    if get_origin(bare) in (Union, _pytypes.UnionType):
        return list(get_args(bare))
    return [annotation]


def _models_in(annotation: Any) -> list[type[BaseModel]]:
    """The models a field's value may be (through unions, mappings and lists)."""
    out: list[type[BaseModel]] = []
    bare, _ = _unwrap(annotation)
    if isinstance(bare, type) and issubclass(bare, BaseModel):
        return [bare]
    for arg in get_args(bare):
        if arg is type(None) or isinstance(arg, str | int | float):
            continue
        out.extend(m for m in _models_in(arg) if m not in out)
    return out


def _type_words(annotation: Any) -> str:
    """The accepted type in words (see :data:`KeyInfo`)."""
    bare, meta = _unwrap(annotation)
    origin = get_origin(bare)
    if bare is type(None):
        return "null"
    if origin in (Union, _pytypes.UnionType):
        parts = [_type_words(a) for a in get_args(bare)]
        return " | ".join(dict.fromkeys(parts))
    if origin is Literal:
        return "one of: " + ", ".join(str(v) for v in get_args(bare))
    if origin in (list, tuple) and origin is tuple and get_args(bare)[-1:] != (Ellipsis,):
        return "[" + ", ".join(_type_words(a) for a in get_args(bare)) + "]"
    if origin in (list, tuple, set, frozenset):
        return f"list of {_type_words(get_args(bare)[0])}"
    if origin is dict:
        return f"mapping of name to {_type_words(get_args(bare)[1])}"
    if isinstance(bare, type) and issubclass(bare, BaseModel):
        return "section"
    names = {bool: "boolean", int: "integer", float: "number", str: "string"}
    if bare in names:
        return names[bare]
    if bare is Any:
        return "any"
    return getattr(bare, "__name__", str(bare))


def _bounds(field: FieldInfo) -> dict[str, Any]:
    out: dict[str, Any] = {}
    metadata = list(field.metadata)
    _, meta = _unwrap(field.annotation)
    for m in [*metadata, *meta]:
        for name in ("ge", "gt", "le", "lt", "min_length", "max_length", "pattern"):
            value = getattr(m, name, None)
            if value is not None and not isinstance(m, type):
                out[name] = value
        if isinstance(m, FieldInfo):
            out.update(_bounds(m))
    # bounds of the items of a list / tuple / mapping (weights, presence, colours)
    bare, _ = _unwrap(field.annotation)
    for arg in get_args(bare):
        inner, inner_meta = _unwrap(arg)
        for m in inner_meta:
            if isinstance(m, annotated_types.BaseMetadata | FieldInfo):
                for name in ("ge", "gt", "le", "lt"):
                    value = getattr(m, name, None)
                    if value is not None:
                        out.setdefault(f"each_{name}", value)
            if isinstance(m, FieldInfo):
                for mm in m.metadata:
                    for name in ("ge", "gt", "le", "lt"):
                        value = getattr(mm, name, None)
                        if value is not None:
                            out.setdefault(f"each_{name}", value)
    return out


def _json(value: Any) -> Any:
    if isinstance(value, BaseModel):
        return value.model_dump(mode="json")
    try:
        return json.loads(json.dumps(value, default=str))
    except (TypeError, ValueError):
        return str(value)


def _default(field: FieldInfo) -> Any:
    if field.default is not PydanticUndefined:
        return _json(field.default)
    if field.default_factory is not None:
        return _json(field.default_factory())  # type: ignore[call-arg]
    return None


def _discriminator_value(model: type[BaseModel], key: str) -> str | None:
    field = model.model_fields.get(key)
    if field is None:
        return None
    bare, _ = _unwrap(field.annotation)
    if get_origin(bare) is Literal and len(get_args(bare)) == 1:
        return str(get_args(bare)[0])
    return None


def _walk(
    model: type[BaseModel], prefix: str, when: str | None, seen: tuple[type, ...]
) -> Iterator[KeyInfo]:
    for name, field in model.model_fields.items():
        if field.exclude:
            continue
        key = f"{prefix}{name}"
        yield {
            "key": key,
            "type": _type_words(field.annotation),
            "required": field.is_required(),
            "default": None if field.is_required() else _default(field),
            "bounds": _bounds(field),
            "when": when,
            "description": field.description,
            "model": model.__name__,
        }
        nested = [m for m in _models_in(field.annotation) if m not in seen]
        bare, _ = _unwrap(field.annotation)
        entry = ""
        for member in _members(field.annotation):
            mb, _ = _unwrap(member)
            if get_origin(mb) is dict:
                entry = f".{ENTRY}"
        for sub in nested:
            sub_when = when
            if len(nested) > 1:
                tag = _discriminator_value(sub, "method")
                sub_when = f"method: {tag}" if tag else sub.__name__
                if when:
                    sub_when = f"{when}; {sub_when}"
            yield from _walk(sub, f"{key}{entry}.", sub_when, (*seen, sub))


def _detector_rows() -> Iterator[KeyInfo]:
    """The keys of ``detectors.<name>``: each registered type's settings."""
    from ..detectors import base as detector_base  # imports the detectors (OpenCV)

    for type_name, cls in sorted(detector_base.DETECTORS.classes().items()):
        for row in _walk(cls.settings_model, f"detectors.{ENTRY}.", f"type: {type_name}",
                         (cls.settings_model,)):
            if row["key"] == f"detectors.{ENTRY}.name":
                continue  # the key is the name
            yield row


def _profile_values(data: Any, parts: list[str], when: str | None = None) -> Any:
    """The value at ``parts`` (``<name>`` fans out over entries) of a dumped config.

    ``when`` (``method: kalman``, ``type: face``; the last condition of a
    nested one) must hold in the mapping that holds the key.
    """
    missing = object()
    cond = None
    if when:
        k, _, v = when.rpartition("; ")[2].partition(": ")
        cond = (k, v)

    def get(node: Any, rest: list[str]) -> Any:
        if not rest:
            return node
        if len(rest) == 1 and cond is not None and (
            not isinstance(node, dict) or node.get(cond[0]) != cond[1]
        ):
            return missing
        head, tail = rest[0], rest[1:]
        if head == ENTRY:
            if not isinstance(node, dict):
                return missing
            found = {k: get(v, tail) for k, v in node.items()}
            found = {k: v for k, v in found.items() if v is not missing}
            return found if found else missing
        if isinstance(node, dict) and head in node:
            return get(node[head], tail)
        return missing

    value = get(data, parts)
    return None if value is missing else ("value", value)


@functools.cache
def _profile_dumps() -> dict[str, Any]:
    from ..config import PROFILES, load_config

    return {name: load_config(profile=name).model_dump(mode="json") for name in PROFILES}


def reference(*, detectors: bool = True) -> list[KeyInfo]:
    """Every key of the config as data: one :data:`KeyInfo` row per key, in schema order.

    Args:
        detectors: include the keys of each registered detector type
            (``detectors.<name>.*``, ``when: type: NAME``; imports OpenCV).

    Returns:
        Rows for the keys of ``Config`` (the sections and everything under
        them, every strategy's parameters with ``when: method: NAME``), each
        with the bundled profiles' values.
    """
    from ..config import Config

    rows = list(_walk(Config, "", None, (Config,)))
    if detectors:
        rows.extend(_detector_rows())
    dumps = _profile_dumps()
    for row in rows:
        profiles: dict[str, Any] = {}
        row["profiles"] = profiles
        if row["type"] == "section" or row["type"].endswith("to section"):
            continue  # its keys carry the values
        for name, data in dumps.items():
            found = _profile_values(data, row["key"].split("."), row["when"])
            if found is not None:
                profiles[name] = found[1]
    return rows


def config_models(*, detectors: bool = True) -> list[type[BaseModel]]:
    """Every pydantic model reachable from ``Config`` (and the detector types' settings)."""
    from ..config import Config

    out: list[type[BaseModel]] = []
    todo: list[type[BaseModel]] = [Config]
    if detectors:
        from ..detectors import base as detector_base

        todo.extend(cls.settings_model for cls in detector_base.DETECTORS.classes().values())
    while todo:
        model = todo.pop(0)
        if model in out:
            continue
        out.append(model)
        for field in model.model_fields.values():
            todo.extend(m for m in _models_in(field.annotation) if m not in out)
    return out


def reference_markdown(rows: list[KeyInfo] | None = None) -> str:
    """The reference as one Markdown table (key, type, default, bounds, profiles, meaning)."""
    rows = reference() if rows is None else rows

    def cell(value: Any) -> str:
        text = json.dumps(value, ensure_ascii=False) if not isinstance(value, str) else value
        return text.replace("|", "\\|").replace("\n", " ")

    lines = [
        "| key | type | default | bounds | thesis | default profile | meaning |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        when = f" (when {r['when']})" if r["when"] else ""
        bounds = ", ".join(f"{k} {v}" for k, v in r["bounds"].items())
        lines.append(
            "| " + " | ".join(
                [
                    f"`{r['key']}`{when}",
                    cell(r["type"]),
                    "required" if r["required"] else cell(r["default"]),
                    cell(bounds),
                    cell(r["profiles"].get("thesis", "")),
                    cell(r["profiles"].get("default", "")),
                    cell(r["description"] or ""),
                ]
            ) + " |"
        )
    return "\n".join(lines) + "\n"


def rebuild() -> None:
    """Re-derive the config's registry-typed keys after a class was registered at run time.

    The config's schema is built when :mod:`victimfusion.config` is imported,
    from the classes registered then (every class of victimfusion's own
    modules). A variant registered later (in a script, a plugin) is accepted
    by ``Config`` after this call.
    """
    from ..classify import CLASSIFY
    from ..config import Config
    from ..fusion.cost import FUSION_COST
    from ..fusion.objects import OBJECT_POSITION, OBJECT_PROBABILITY
    from ..tracking.assignment import ASSIGNMENT
    from ..tracking.position import POSITION
    from ..tracking.probability import PROBABILITY
    from .classify import ClassifyConfig
    from .fusion import FusionConfig
    from .tracking import FeatureTypeConfig

    fields = (
        (FeatureTypeConfig, "position", POSITION.settings_type),
        (FeatureTypeConfig, "probability", PROBABILITY.settings_type),
        (FeatureTypeConfig, "assignment", ASSIGNMENT.settings_type),
        (FusionConfig, "position_method", OBJECT_POSITION.literal),
        (FusionConfig, "probability_method", OBJECT_PROBABILITY.literal),
        (FusionConfig, "cost", FUSION_COST.settings_type),
        (ClassifyConfig, "method", CLASSIFY.literal),
    )
    for model, name, annotation in fields:
        model.model_fields[name].annotation = annotation()
    for model in (FeatureTypeConfig, FusionConfig, ClassifyConfig, Config):
        model.model_rebuild(force=True)
    _profile_dumps.cache_clear()


del typing  # only for annotations above
