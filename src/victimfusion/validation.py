"""One way to say what is wrong with validated input (messages, config, detectors, scenarios).

pydantic finds the problems; this module words them the way every error of
victimfusion is worded: ``key = value: what is accepted``, and for a key that
does not exist, the keys that do.
"""

from __future__ import annotations

import json
import re
from collections.abc import Sequence
from typing import Annotated, Any, get_args, get_origin

from pydantic import BaseModel, ValidationError

#: A message names at most this many problems (the rest are counted), so a file
#: with thousands of wrong entries gives a readable, bounded error.
MAX_ERRORS_SHOWN = 8


def _union_by_tag(annotation: Any) -> dict[str, type[BaseModel]]:
    """The members of a union of models discriminated by ``method``, by their tag."""
    out: dict[str, type[BaseModel]] = {}
    while get_origin(annotation) is Annotated:
        annotation = get_args(annotation)[0]
    for member in get_args(annotation):
        if isinstance(member, type) and issubclass(member, BaseModel):
            field = member.model_fields.get("method")
            tags = get_args(field.annotation) if field is not None else ()
            if len(tags) == 1 and isinstance(tags[0], str):
                out[tags[0]] = member
    return out


def accepted_keys(root: type[BaseModel], loc: Sequence[Any]) -> list[str] | None:
    """The keys of the mapping that holds ``loc[-1]``, walking ``loc`` from ``root``.

    Steps through nested models and through ``dict[str, Model]`` / ``list[Model]``
    fields (whose next part of ``loc`` is an entry's name or index). None when
    the path leaves the models.
    """
    model: type[BaseModel] = root
    skip_entry = False
    parts = list(loc[:-1])
    for i, part in enumerate(parts):
        if skip_entry:
            skip_entry = False
            continue
        field = model.model_fields.get(str(part))
        if field is None:
            return None
        annotation = field.annotation
        args = [a for a in getattr(annotation, "__args__", ()) if isinstance(a, type)]
        members = _union_by_tag(annotation)
        if members and i + 1 < len(parts) and parts[i + 1] in members:
            # a discriminated union: the next part is the member's tag ({method: mean})
            model, skip_entry = members[parts[i + 1]], True
        elif isinstance(annotation, type) and issubclass(annotation, BaseModel):
            model = annotation
        elif args and issubclass(args[-1], BaseModel):
            model, skip_entry = args[-1], True
        else:
            return None
    if skip_entry:
        return None
    return [name for name, f in model.model_fields.items() if not f.exclude]


#: The names pydantic gives the members of a union in an error's location
#: (``fusion.interval.constrained-float``); they are not keys and are left out.
_UNION_TAG = re.compile(
    r"^(?:constrained-\w+|literal\[.*\]|function-(?:after|before|wrap|plain)\[.*\]"
    r"|int|float|str|bool|list\[.*\]|tuple\[.*\]|dict\[.*\])$"
)


def _key_parts(loc: Sequence[Any]) -> tuple[Any, ...]:
    return tuple(p for p in loc if not (isinstance(p, str) and _UNION_TAG.match(p)))


def _shown(value: Any) -> str:
    text = json.dumps(value, default=str)
    return text if len(text) <= 80 else text[:77] + "..."


def describe_validation_error(
    exc: ValidationError, prefix: str = "", root: type[BaseModel] | None = None
) -> str:
    """Every error of ``exc`` as ``prefix.key = value: message``, joined by ``; ``.

    Args:
        exc: what pydantic raised.
        prefix: put before every key (e.g. ``detectors.kinect_face``).
        root: the validated model, to list the accepted keys of an unknown one.
    """
    parts = []
    hints_shown: set[str] = set()
    errors = exc.errors(include_url=False)
    for err in errors[:MAX_ERRORS_SHOWN]:
        loc = tuple(err["loc"])
        key = ".".join(str(p) for p in (prefix, *_key_parts(loc)) if p != "")
        msg = err["msg"].removeprefix("Value error, ")
        if err["type"] == "extra_forbidden":
            keys = accepted_keys(root, loc) if root is not None else None
            hint = f"; accepted keys: {', '.join(keys)}" if keys else ""
            if hint and hint in hints_shown:
                hint = " (accepted keys as above)"
            else:
                hints_shown.add(hint)
            parts.append(f"{key}: unknown key{hint}")
        elif err["type"] == "missing":
            parts.append(f"{key}: missing (required)")
        elif not loc or (err["type"] == "value_error" and isinstance(err.get("input"), dict)):
            # a check of a whole mapping: its message names what is wrong
            parts.append(f"{key}: {msg}" if key else msg)
        else:
            parts.append(f"{key} = {_shown(err.get('input'))}: {msg}")
    if len(errors) > MAX_ERRORS_SHOWN:
        parts.append(f"and {len(errors) - MAX_ERRORS_SHOWN} more problems")
    return "; ".join(parts)
