"""The generated pages of the documentation: the CLI, the configuration, the scenario schema.

Used as a MkDocs hook (``hooks:`` in ``mkdocs.yml``): a page that holds a
line ``<!-- generated: NAME -->`` gets that line replaced by the Markdown of
NAME at build time, so the reference can never drift from the code:

- ``cli``: every command of the typer app, its arguments and options with
  their help, type and default (from the click command typer builds);
- ``config``: every key of the configuration, walked from the pydantic
  models (:class:`victimfusion.config.Config`, the tracking strategies'
  settings, the detectors' settings models), with its type, bounds, the
  model's default, the value in each bundled profile and its meaning
  (``Field(description=...)``; where a field has none yet, the comment
  above it in the source);
- ``scenario``: the simulator's scenario models (:mod:`victimfusion.sim.scenario`).

Run it as a script to print one of them: ``python scripts/docgen.py config``.
"""

from __future__ import annotations

import ast
import html
import inspect
import json
import logging
import re
import sys
import textwrap
import types
import typing
from collections.abc import Iterator
from dataclasses import dataclass, field
from functools import cache
from pathlib import Path
from typing import Any, Literal, Union, get_args, get_origin

from pydantic import BaseModel
from pydantic.fields import FieldInfo
from pydantic_core import PydanticUndefined

_log = logging.getLogger("mkdocs.hooks.docgen")
MARKER = re.compile(r"^<!-- generated: ([a-z-]+) -->$", re.MULTILINE)
PROFILES = ("default", "thesis")


# ----------------------------------------------------------------------------- types


def _unwrap_annotated(tp: Any) -> tuple[Any, list[Any]]:
    """The type inside ``Annotated[...]`` and the metadata around it."""
    meta: list[Any] = []
    while get_origin(tp) is typing.Annotated:
        args = get_args(tp)
        tp, meta = args[0], [*meta, *args[1:]]
    return tp, meta


def _is_union(tp: Any) -> bool:
    return get_origin(tp) in (Union, types.UnionType)


def type_name(tp: Any) -> str:
    """A short, readable spelling of a field's type (``float | None``, ``list[str]``)."""
    tp, _ = _unwrap_annotated(tp)
    if tp is type(None):
        return "None"
    if _is_union(tp):
        return " | ".join(dict.fromkeys(type_name(a) for a in get_args(tp)))
    origin = get_origin(tp)
    if origin is Literal:
        return " | ".join(json.dumps(a) for a in get_args(tp))
    if origin in (list, tuple, dict, set, frozenset):
        args = get_args(tp)
        if origin is tuple and len(args) == 2 and args[1] is Ellipsis:
            return f"list[{type_name(args[0])}]"
        if origin is tuple:
            return f"[{', '.join(type_name(a) for a in args)}]"
        return f"{origin.__name__}[{', '.join(type_name(a) for a in args)}]"
    if isinstance(tp, type) and issubclass(tp, BaseModel):
        return "mapping"
    if tp is typing.Any:
        return "any"
    return getattr(tp, "__name__", str(tp))


_BOUND_SYMBOLS = {"ge": "≥", "gt": ">", "le": "≤", "lt": "<"}


def _bounds_of(meta: list[Any]) -> list[str]:
    out: list[str] = []
    for m in meta:
        for attr, sym in _BOUND_SYMBOLS.items():
            v = getattr(m, attr, None)
            if v is not None and type(m).__name__.lower() in (attr, "interval"):
                out.append(f"{sym} {v:g}" if isinstance(v, float) else f"{sym} {v}")
        for attr, word in (("min_length", "length ≥"), ("max_length", "length ≤")):
            v = getattr(m, attr, None)
            if v is not None and type(m).__name__ in ("MinLen", "MaxLen"):
                out.append(f"{word} {v}")
        pattern = getattr(m, "pattern", None)
        if isinstance(pattern, str):
            out.append(f"matches `{pattern}`")
    return out


def bounds(info: FieldInfo) -> str:
    """The field's accepted range, e.g. ``> 0, ≤ 1e+06``, or the empty string."""
    found = _bounds_of(list(info.metadata))
    _, inner = _unwrap_annotated(info.annotation)
    found += _bounds_of(inner)
    return ", ".join(dict.fromkeys(found))


def _model_members(tp: Any) -> list[type[BaseModel]]:
    """The models a field holds directly (a model, ``Model | None``, a union of models)."""
    tp, _ = _unwrap_annotated(tp)
    if isinstance(tp, type) and issubclass(tp, BaseModel):
        return [tp]
    if _is_union(tp):
        members = [m for a in get_args(tp) for m in _model_members(a)]
        others = [a for a in get_args(tp) if a is not type(None) and not _model_members(a)]
        return members if not others else []
    return []


def _dict_of_models(tp: Any) -> tuple[str, list[type[BaseModel]]] | None:
    """``(placeholder, models)`` for a ``dict[str, Model]`` field, else None."""
    tp, _ = _unwrap_annotated(tp)
    if _is_union(tp):
        non_none = [a for a in get_args(tp) if a is not type(None)]
        if len(non_none) != 1:
            return None
        tp, _ = _unwrap_annotated(non_none[0])
    if get_origin(tp) is not dict:
        return None
    key_type, value_type = get_args(tp)
    models = _model_members(value_type)
    if not models:
        return None
    key_type, _ = _unwrap_annotated(key_type)
    if get_origin(key_type) is Literal:
        return "<" + "|".join(str(a) for a in get_args(key_type)) + ">", models
    return "<name>", models


# ----------------------------------------------------------------------- descriptions


@cache
def _source_comments(model: type[BaseModel]) -> dict[str, str]:
    """The ``#``/``#:`` comment lines right above each field of ``model``'s class body."""
    try:
        source = textwrap.dedent(inspect.getsource(model))
    except (OSError, TypeError):
        return {}
    lines = source.splitlines()
    comments: dict[str, str] = {}
    for node in ast.parse(source).body[0].body:
        if not isinstance(node, ast.AnnAssign) or not isinstance(node.target, ast.Name):
            continue
        above: list[str] = []
        i = node.lineno - 2
        while i >= 0 and lines[i].strip().startswith("#"):
            above.insert(0, lines[i].strip().lstrip("#:").strip())
            i -= 1
        if above:
            comments[node.target.id] = " ".join(above)
    return comments


@cache
def _docstring_attributes(model: type[BaseModel]) -> dict[str, str]:
    """A Google-style ``Attributes:`` section of the class docstring, by name."""
    doc = inspect.cleandoc(vars(model).get("__doc__") or "")
    match = re.search(r"^(?:Attributes|Args):\n((?:[ \t]+.*\n?|\n)+)", doc, re.MULTILINE)
    if not match:
        return {}
    out: dict[str, str] = {}
    current = None
    for line in match.group(1).splitlines():
        item = re.match(r"^\s{2,8}(\w+)(?: \([^)]*\))?:\s*(.*)$", line)
        if item:
            current = item.group(1)
            out[current] = item.group(2).strip()
        elif current and line.strip():
            out[current] += " " + line.strip()
    return out


def _summary(model: type[BaseModel]) -> str:
    """The first paragraph of the class's own docstring (not one it inherits)."""
    doc = vars(model).get("__doc__") or ""
    return markdown_of_docstring(" ".join(inspect.cleandoc(doc).split("\n\n")[0].split()))


def description(model: type[BaseModel], name: str) -> str:
    """What a field means: its ``Field(description=...)``, else its comment or docstring entry."""
    for cls in model.__mro__:
        if not (isinstance(cls, type) and issubclass(cls, BaseModel)) or cls is BaseModel:
            continue
        info = cls.model_fields.get(name)
        if info is not None and info.description:
            return markdown_of_docstring(" ".join(info.description.split()))
        text = (_source_comments(cls).get(name) or _docstring_attributes(cls).get(name)
                or _docstring_sentence(cls, name))
        if text:
            return markdown_of_docstring(text)
    return ""


def _docstring_sentence(model: type[BaseModel], name: str) -> str:
    """The first sentence of the class docstring that names the field as ``name``."""
    doc = " ".join(inspect.cleandoc(vars(model).get("__doc__") or "").split())
    for sentence in re.split(r"(?<=[.])\s+(?=[A-Z(`])", doc):
        if f"``{name}``" in sentence:
            return sentence
    return ""


# ------------------------------------------------------------------------ config rows


@dataclass
class Row:
    """One key of a settings model: where it sits, what it takes, what it means."""

    key: str                      # dotted, with <name> for a mapping's entries
    type: str
    bounds: str
    default: str                  # the model's default ("required" when it has none)
    description: str
    when: str = ""                # "method kalman", "type face": where the key applies
    profiles: dict[str, str] = field(default_factory=dict)


def _show(value: Any) -> str:
    if isinstance(value, BaseModel):
        value = value.model_dump(mode="json")
    try:
        text = json.dumps(value, default=str)
    except (TypeError, ValueError):
        text = str(value)
    return text if len(text) <= 60 else text[:57] + "..."


def _default_of(info: FieldInfo) -> str:
    if info.default is not PydanticUndefined:
        return _show(info.default)
    if info.default_factory is not None:
        try:
            return _show(info.default_factory())  # type: ignore[call-arg]
        except TypeError:
            return "(computed)"
    return "required"


def _discriminator(info: FieldInfo) -> str | None:
    """The field that tells a union's models apart (``method``, ``kind``), if any."""
    if isinstance(info.discriminator, str):
        return info.discriminator
    _, meta = _unwrap_annotated(info.annotation)
    for m in meta:
        if isinstance(m, FieldInfo) and isinstance(m.discriminator, str):
            return m.discriminator
    members = _model_members(info.annotation)
    if len(members) > 1:  # a plain union: the Literal field every member has
        common = set.intersection(*(
            {n for n, f in m.model_fields.items()
             if get_origin(_unwrap_annotated(f.annotation)[0]) is Literal} for m in members))
        if len(common) == 1:
            return common.pop()
    return None


def _tag_of(model: type[BaseModel], discriminator: str | None) -> str:
    if discriminator is None:
        return ""
    tp, _ = _unwrap_annotated(model.model_fields[discriminator].annotation)
    values = get_args(tp) if get_origin(tp) is Literal else ()
    return f"{discriminator} {'/'.join(map(str, values))}" if values else ""


def model_rows(model: type[BaseModel], prefix: str, when: str = "") -> Iterator[Row]:
    """The rows of ``model``'s fields under ``prefix`` (recursing into nested models)."""
    for name, info in model.model_fields.items():
        if info.exclude:
            continue
        key = f"{prefix}.{name}" if prefix else name
        members = _model_members(info.annotation)
        mapping = _dict_of_models(info.annotation)
        meaning = description(model, name)
        if not meaning and len(members or (mapping or ((), []))[1]) == 1:
            inner = (members or mapping[1])[0]  # type: ignore[index]
            meaning = _summary(inner)
        yield Row(key, type_name(info.annotation), bounds(info), _default_of(info),
                  meaning, when)
        if members:
            disc = _discriminator(info) if len(members) > 1 else None
            for member in members:
                tag = _tag_of(member, disc)
                yield from model_rows(member, key, tag or when)
        elif mapping is not None:
            placeholder, models = mapping
            for member in models:
                yield from model_rows(member, f"{key}.{placeholder}", when)


def detector_rows() -> Iterator[Row]:
    """The rows of every registered detector type's settings, under ``detectors.<name>``."""
    from victimfusion.detectors import detector_types

    for type_name_, cls in sorted(detector_types().items()):
        for row in model_rows(cls.settings_model, "detectors.<name>", f"type {type_name_}"):
            if row.key != "detectors.<name>.name":
                yield row


@cache
def config_rows() -> tuple[Row, ...]:
    """Every key of the configuration, with the value of each bundled profile.

    From :func:`victimfusion.settings.reference` (the config's own list of its
    keys, with each field's ``Field(description=...)``) where the package has
    it; otherwise walked here from the models.
    """
    try:
        from victimfusion.settings import reference
    except ImportError:
        return _walked_config_rows()
    return tuple(_row_of(info) for info in reference())


def _bound_text(kind: str, value: Any) -> str:
    """One bound of a reference row: ``≥ 0``, ``each ≤ 1`` (items), ``matches `RE` ``."""
    if kind == "pattern":
        return f"matches `{value}`"  # code: a regex's [..] is no link
    if kind.startswith("each_"):
        return f"each {_BOUND_SYMBOLS.get(kind[5:], kind[5:])} {value}"
    return f"{_BOUND_SYMBOLS.get(kind, kind)} {value}"


def _row_of(info: dict[str, Any]) -> Row:
    """A :class:`Row` of one row of :func:`victimfusion.settings.reference`."""
    key = info["key"]
    bounds = info.get("bounds") or {}
    if isinstance(bounds, dict):
        bounds = ", ".join(_bound_text(k, v) for k, v in bounds.items())
    profiles = {}
    for profile, value in (info.get("profiles") or {}).items():
        if "<name>" in key and isinstance(value, dict):
            shown = {_show(v) for v in value.values()}
            profiles[profile] = (shown.pop() if len(shown) == 1 and len(value) > 1
                                 else _entries_text([(e, _show(v)) for e, v in value.items()]))
        else:
            profiles[profile] = _show(value)
    return Row(key, str(info.get("type", "")), str(bounds),
               "required" if info.get("required") else _show(info.get("default")),
               " ".join((info.get("description") or "").split()), info.get("when") or "",
               profiles)


def _walked_config_rows() -> tuple[Row, ...]:
    from victimfusion.config import Config, load_config

    rows = [r for r in model_rows(Config, "") if r.key != "detectors"]
    detectors_field = Config.model_fields["detectors"]
    rows.append(Row("detectors", "mapping", "", "{}", description(Config, "detectors")
                    or detectors_field.description or ""))
    rows.extend(detector_rows())
    values = {p: dict(concrete_values(load_config(profile=p))) for p in PROFILES}
    for row in rows:
        for profile in PROFILES:
            row.profiles[profile] = _profile_value(row, values[profile])
    return tuple(rows)


def _profile_value(row: Row, values: dict[tuple[str, str], Any]) -> str:
    """The profile's values of a row: one value, or ``name: value`` per instance."""
    found = [(inst, v) for (key, inst), v in values.items()
             if key == row.key and (not row.when or _applies(row, inst, values))]
    if not found:
        return ""
    if row.when and row.key.rsplit(".", 1)[-1] == row.when.split(" ")[0]:
        return ", ".join(inst for inst, _ in found)  # which entries chose this method/type
    if (row.type.startswith("dict[") and all(isinstance(v, dict) for _, v in found)
            and all(isinstance(x, BaseModel) for _, v in found for x in v.values())):
        return ", ".join(dict.fromkeys(k for _, v in found for k in v))  # the entries
    if all(isinstance(v, BaseModel) for _, v in found):
        return ""  # a nested model: its keys have rows of their own
    shown = {_show(v) for _, v in found}
    if len(shown) == 1 and (len(found) > 1 or not found[0][0]):
        return shown.pop()
    return _entries_text([(inst, _show(v)) for inst, v in found])


def _entries_text(entries: list[tuple[str, str]]) -> str:
    """``1.5, except co2: 0.3`` when most entries agree, else ``face: 1; heat: 2``."""
    from collections import Counter

    common, count = Counter(v for _, v in entries).most_common(1)[0]
    if count > 1 and count * 2 >= len(entries):
        others = "; ".join(f"{e}: {v}" for e, v in entries if v != common)
        return f"{common}, except {others}" if others else common
    return "; ".join(f"{e}: {v}" for e, v in entries)


def _applies(row: Row, inst: str, values: dict[tuple[str, str], Any]) -> bool:
    """Whether the instance chose the method or type the row applies to."""
    return any(key.endswith("|" + row.when) and row.key.startswith(key.split("|")[0] + ".")
               and inst.startswith(i) for key, i in values if "|" in key)


def concrete_values(config: BaseModel) -> Iterator[tuple[tuple[str, str], Any]]:
    """``((pattern key, instance), value)`` for every key of a loaded config.

    The pattern key is the row key (``feature_types.<name>.new_track_score``);
    the instance names the mapping entries it stands for (``face``). Each
    instance's strategy method or detector type is yielded as
    ``(("method kalman" | "type face"), instance)`` so a row that applies
    only there can be matched.
    """
    yield from _walk(config, "", "")
    from victimfusion.detectors.run import detector_settings

    for name, data in getattr(config, "detectors", {}).items():
        settings = detector_settings(data, name)
        inst = name
        yield (f"detectors.<name>|type {data['type']}", inst), True
        for key, value in _walk(settings, "detectors.<name>", inst):
            if key[0] != "detectors.<name>.name":
                yield key, value


def _walk(obj: BaseModel, prefix: str, inst: str) -> Iterator[tuple[tuple[str, str], Any]]:
    model = type(obj)
    for name, info in model.model_fields.items():
        if info.exclude or (not prefix and name == "detectors"):
            continue
        key = f"{prefix}.{name}" if prefix else name
        value = getattr(obj, name)
        mapping = _dict_of_models(info.annotation)
        if isinstance(value, BaseModel):
            yield (key, inst), value
            members = _model_members(info.annotation)
            disc = _discriminator(info) if len(members) > 1 else None
            if disc is not None:
                tag = _tag_of(type(value), disc)
                yield (f"{key}|{tag}", inst), True
            yield from _walk(value, key, inst)
        elif mapping is not None and isinstance(value, dict):
            yield (key, inst), value
            placeholder = mapping[0]
            for entry, sub in value.items():
                if isinstance(sub, BaseModel):
                    sub_inst = f"{inst}.{entry}" if inst else str(entry)
                    yield from _walk(sub, f"{key}.{placeholder}", sub_inst)
        else:
            yield (key, inst), value


def config_keys(config: BaseModel) -> set[str]:
    """The row keys a loaded config has values for (what the reference must list)."""
    return {key for (key, _), _ in concrete_values(config) if "|" not in key}


def _cell(text: str) -> str:
    """Text for a table cell: pipes escaped, and ``<``/``>`` outside code spans (``<robot>``
    in a description is text, not an HTML tag)."""
    parts = re.split(r"(`+[^`]*`+)", text.replace("\n", " "))
    for i in range(0, len(parts), 2):
        parts[i] = parts[i].replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;")
    return "".join(parts).replace("|", "\\|")


def _code(text: str) -> str:
    """A code cell as HTML: a pipe inside a Markdown code span would split the table."""
    if not text:
        return ""
    return "<code>" + html.escape(text).replace("|", "&#124;") + "</code>"


def _key_cell(r: Row) -> str:
    """The key, and below it where it applies (a method or a detector type)."""
    key = _code(r.key).replace(".", ".<wbr>")  # long keys break at their dots
    return key + (f"<br>({_cell(r.when)})" if r.when else "")


def _type_cell(r: Row) -> str:
    return _code(r.type) + (f"<br>{_cell(r.bounds)}" if r.bounds else "")


def _default_cell(r: Row) -> str:
    """The model's default and, for the config, each bundled profile's value."""
    lines = [_code(r.default)]
    for profile in PROFILES:
        value = r.profiles.get(profile, "")
        if value:
            lines.append(f"{profile}: {_code(value)}")
    return "<br>".join(x for x in lines if x)


#: The columns of every generated key table.
KEY_TABLE = ["| key | type, range | default (model; bundled profiles) | meaning |",
             "|---|---|---|---|"]


def _key_row(r: Row) -> str:
    return _row(_key_cell(r), _type_cell(r), _default_cell(r), _cell(r.description))


def _row(*cells: str) -> str:
    """A table row of cells made by :func:`_code` or :func:`_cell`."""
    return "| " + " | ".join(cells) + " |"


def config_markdown() -> str:
    """The configuration reference: one table per top-level section."""
    rows = config_rows()
    sections: dict[str, list[Row]] = {}
    for row in rows:
        sections.setdefault(row.key.split(".")[0], []).append(row)
    out = [f"{len(rows)} keys. Columns: the key (`<name>` stands for any entry of a mapping), "
           "with where it applies (a strategy's `method`, a detector's `type`); its type and "
           "accepted range; the model's default, then the value in each bundled profile "
           "(`name: value` per entry where the entries differ); what it means.", ""]
    for section, section_rows in sections.items():
        out += [f"## `{section}`", ""]
        head = section_rows[0]
        if head.description:
            out += [head.description, ""]
        out += KEY_TABLE
        out += [_key_row(r) for r in section_rows]
        out.append("")
    return "\n".join(out)


# ---------------------------------------------------------------------------- scenario


def scenario_markdown() -> str:
    """The scenario schema, from :class:`victimfusion.sim.scenario.Scenario`."""
    from victimfusion.sim.scenario import Scenario

    rows = list(model_rows(Scenario, ""))
    out = [f"{len(rows)} keys (`<name>` stands for any entry of a mapping; a list's "
           "entries are described under the list's key).", "",
           *KEY_TABLE]
    out += [_key_row(r) for r in rows]
    out.append("")
    return "\n".join(out) + "\n" + _list_models(Scenario)


def _list_models(root: type[BaseModel], level: str = "###") -> str:
    """The models held in lists (robots, objects, walls...), each with its own table."""
    seen: dict[str, type[BaseModel]] = {}

    def visit(model: type[BaseModel], key: str) -> None:
        for name, info in model.model_fields.items():
            if info.exclude:
                continue
            sub = f"{key}.{name}" if key else name
            tp, _ = _unwrap_annotated(info.annotation)
            if _is_union(tp):
                non_none = [a for a in get_args(tp) if a is not type(None)]
                tp = non_none[0] if len(non_none) == 1 else tp
                tp, _ = _unwrap_annotated(tp)
            if get_origin(tp) in (list, tuple):
                for arg in get_args(tp):
                    for member in _model_members(arg):
                        if f"{sub}[]" not in seen:
                            seen[f"{sub}[]"] = member
                            visit(member, f"{sub}[]")
            for member in _model_members(info.annotation):
                visit(member, sub)
            mapping = _dict_of_models(info.annotation)
            if mapping:
                for member in mapping[1]:
                    visit(member, f"{sub}.{mapping[0]}")

    visit(root, "")
    out: list[str] = []
    for key, model in seen.items():
        out += [f"{level} `{key}`", ""]
        doc = _summary(model)
        if doc:
            out += [doc, ""]
        out += KEY_TABLE
        out += [_key_row(r) for r in model_rows(model, key)]
        out.append("")
    return "\n".join(out)


# --------------------------------------------------------------------------------- CLI


def cli_markdown() -> str:
    """Every command of ``victimfusion``, from the click command that typer builds."""
    import typer.main

    from victimfusion.cli import app

    root = typer.main.get_command(app)
    context_class = type(root).context_class  # typer's (vendored) click Context
    out: list[str] = []

    def visit(cmd: Any, path: list[str]) -> None:
        name = " ".join(path)
        if path[1:]:
            out.extend([f"## `{name}`", ""])
        ctx = context_class(cmd, info_name=path[-1])
        help_text = inspect.cleandoc(cmd.help or "")
        usage = " ".join([name, *cmd.collect_usage_pieces(ctx)])
        out.extend(["```text", usage, "```", ""])
        if help_text:
            out.extend([_help_markdown(help_text), ""])
        params = [p for p in cmd.params if not getattr(p, "hidden", False)]
        if params:
            out.extend(["| argument / option | type | default | meaning |", "|---|---|---|---|"])
            for p in params:
                out.append(_param_row(p, ctx))
            out.append("")
        if hasattr(cmd, "list_commands"):
            for sub_name in cmd.list_commands(ctx):
                sub = cmd.get_command(ctx, sub_name)
                if sub is not None and not sub.hidden:
                    visit(sub, [*path, sub_name])

    visit(root, ["victimfusion"])
    return "\n".join(out)


def _help_markdown(text: str) -> str:
    # typer keeps click's \b paragraphs (no rewrapping): show those as text blocks
    paragraphs = text.split("\n\n")
    shown = []
    for para in paragraphs:
        if para.startswith("\b"):
            shown.append("```text\n" + para.lstrip("\b\n") + "\n```")
        else:
            shown.append(para)
    return "\n\n".join(shown)


def _param_row(p: Any, ctx: Any) -> str:
    if p.param_type_name == "argument":
        names = (p.metavar or p.name.upper()).strip("[]")
    else:
        names = ", ".join(p.opts + p.secondary_opts)
    if getattr(p, "is_flag", False):
        type_text = "flag"
    else:
        try:
            type_text = p.display_type(ctx)
        except (AttributeError, TypeError):
            type_text = getattr(getattr(p, "type", None), "name", "")
    default = p.default if p.default is not None else ""
    if callable(default):
        default = ""
    if isinstance(default, (list, tuple)):
        default = ", ".join(map(str, default))
    help_text = getattr(p, "help", None) or ""
    if getattr(p, "required", False):
        help_text = f"(required) {help_text}".strip()
    return _row(_code(names), _code(type_text.strip("<>")),
                _code(str(default)) if default != "" else "", _cell(" ".join(help_text.split())))


# ----------------------------------------------------------------------------- messages


def _model_table(model: type[BaseModel], prefix: str = "") -> list[str]:
    return [*KEY_TABLE, *(_key_row(r) for r in model_rows(model, prefix)), ""]


def messages_markdown() -> str:
    """The input messages and the output documents, field by field, from their models."""
    from victimfusion.documents import ObjectsDocument, TracksDocument
    from victimfusion.messages import FeatureBatch, Verification

    out: list[str] = []
    for title, model in (("FeatureBatch", FeatureBatch), ("Verification", Verification),
                         ("tracks.json", TracksDocument), ("objects.json", ObjectsDocument)):
        out += [f"### {title}", ""]
        summary = _summary(model)
        if summary:
            out += [markdown_of_docstring(summary), ""]
        out += _model_table(model)
        lists = _list_models(model, "####")
        if lists:
            out += [lists]
    return "\n".join(out)


# ---------------------------------------------------------------------------- docstrings


def markdown_of_docstring(doc: str) -> str:
    """A reStructuredText-flavoured docstring as Markdown: roles and double backticks."""
    doc = re.sub(r":(?:mod|func|class|meth|attr|data):`~?([\w.]+)`",
                 lambda m: f"`{m.group(1).rsplit('.', 1)[-1]}`", doc)
    return re.sub(r"``([^`]+)``", r"`\1`", doc)


def track_life_cycle_markdown() -> str:
    """The track life cycle as the tracker's module docstring states it (4.3)."""
    from victimfusion.tracking import tracker

    doc = inspect.cleandoc(tracker.__doc__ or "")
    body = doc.split("\n\n", 1)[1] if "\n\n" in doc else doc  # without its title line
    return markdown_of_docstring(body)


# ------------------------------------------------------------------------------- hooks

GENERATORS = {"cli": cli_markdown, "config": config_markdown, "scenario": scenario_markdown,
              "track-life-cycle": track_life_cycle_markdown, "messages": messages_markdown}


def expand(markdown: str) -> str:
    """Replace every ``<!-- generated: NAME -->`` line with NAME's Markdown."""
    def one(match: re.Match[str]) -> str:
        name = match.group(1)
        if name not in GENERATORS:
            raise KeyError(f"<!-- generated: {name} -->: unknown; known: {', '.join(GENERATORS)}")
        return GENERATORS[name]()

    return MARKER.sub(one, markdown)


def on_config(config: Any) -> Any:
    """MkDocs hook: leave out of the nav the pages that do not exist (yet).

    Pages that others write may land after the nav names them; a missing one
    is dropped with a note instead of failing the build, while links to it
    from a page still fail ``--strict``.
    """
    docs = Path(config["docs_dir"])

    def keep(entries: list[Any]) -> list[Any]:
        kept = []
        for entry in entries:
            if isinstance(entry, dict):
                (title, target), = entry.items()
                if isinstance(target, list):
                    target = keep(target)
                    if not target:
                        continue
                elif (isinstance(target, str) and "://" not in target
                      and not (docs / target).is_file()):
                    _log.info("nav: %s (%s) is not written yet; left out", title, target)
                    continue
                kept.append({title: target})
            else:
                kept.append(entry)
        return kept

    if config.get("nav"):
        config["nav"] = keep(config["nav"])
    return config


def on_page_markdown(markdown: str, **_: Any) -> str:
    """MkDocs hook: expand the generated sections of a page."""
    return expand(markdown)


if __name__ == "__main__":  # pragma: no cover - a developer's look at one page
    src = Path(__file__).resolve().parents[1] / "src"
    sys.path.insert(0, str(src))
    print(GENERATORS[sys.argv[1]]())
