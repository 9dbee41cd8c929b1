"""Config and scenario faults (issue 26.6): every wrong value is a named error naming its key.

Both profiles' configs and every built-in scenario, changed at one random place:
a boolean for a number, a number or a string for a boolean, a string for a number,
NaN and infinities, huge integers, an unknown key; and whole documents that are
not mappings or not YAML. The configs go through ``victimfusion.load_config`` (a
user file merged onto the profile) or ``config_from_mapping``; the scenarios
through the scenario loader (``load_scenario`` on a file, ``scenario_from_mapping``).
Each must be refused with ``ConfigError`` / ``ScenarioError`` whose message names
the key (a crash is any other exception, a silent acceptance one that loads).
"""

from __future__ import annotations

import math
import random
import re
from pathlib import Path
from typing import Any

import yaml

from tests.fuzz.conftest import cases
from tests.test_strict_types import (
    ALSO_BOOLEAN,
    CONFIG_LEAVES,
    SCENARIO_LEAVES,
    SCENARIOS,
    profile_data,
    scenario_data,
    set_at,
)
from victimfusion.config import config_from_mapping, load_config
from victimfusion.errors import ConfigError, ScenarioError
from victimfusion.sim.scenario import builtin_path, load_scenario, scenario_from_mapping

HUGE = [10**30, -(10**30), 2**63, 10**400]
NON_FINITE = [math.nan, math.inf, -math.inf]
NOT_MAPPING = [[], [1, 2], "text", 3, 2.5, True]
NOT_YAML = [b"a: [1, 2\n", b"\xff\xfe\x00bad", b"a: b: c\n", b"{unclosed: 1\n", b"- a\nb: 1\n",
            b"key: 'open\n", b"\t- tab\n", b"@at: 1\n"]

PROFILES = {name: profile_data(name) for name in ("thesis", "default")}
SCENARIO_DATA = {name: scenario_data(name) for name in SCENARIOS}


def _wrong(rng: random.Random, value: Any) -> tuple[str, Any]:
    """A value ``value``'s key never takes: (what kind of wrong, the value)."""
    if isinstance(value, bool):
        return "number for bool", rng.choice([0, 1, 0.0, 1.0, "true", "yes", "1", []])
    kind = rng.choice(["bool", "string", "non-finite", "huge"])
    if kind == "bool":
        return "bool for number", rng.choice([True, False])
    if kind == "string":
        return "string for number", rng.choice([str(value), "1", "0.5", "1e-3", "x", ""])
    if kind == "non-finite":
        return "non-finite", rng.choice(NON_FINITE)
    return "huge int", rng.choice(HUGE)


def _names_near(message: str, path: tuple) -> bool:
    """The message names a key on ``path`` and the path's last name (``mics: positions
    ...`` for ``mics.0.0``, ``objects.0: 'junk' is not a feature ...``)."""
    last = next((str(p) for p in reversed(path) if isinstance(p, str)), None)
    return last is not None and last in message and any(
        _names_key(message, path[:k]) for k in range(1, len(path)))


def bad_value(doc: Any, path: tuple | None) -> Any:
    """The value at ``path`` (None when there is none)."""
    try:
        for part in path or ():
            doc = doc[part]
    except (KeyError, IndexError, TypeError):
        return None
    return doc if path else None


def _dict_paths(node: Any, path: tuple = ()) -> list[tuple]:
    """Paths of every mapping in a tree (where an unknown key can go)."""
    out = [path] if isinstance(node, dict) else []
    if isinstance(node, dict):
        for k, v in node.items():
            out += _dict_paths(v, (*path, k))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            out += _dict_paths(v, (*path, i))
    return out


DICT_PATHS = {**{("config", n): [p for p in _dict_paths(d) if p and p[0] != "profile"
                                  # a presence of a feature type the config no longer has
                                  # (a user file that drops one) is ignored by design
                                  and p[-1] != "presence"]
                 for n, d in PROFILES.items()},
              # (a sensor's depth_noise holds its model's parameters, free-form: a
              # module:function model takes its own; an unknown one there is not refused)
              **{("scenario", n): [p for p in _dict_paths(d) if p[-1:] != ("depth_noise",)]
                 for n, d in SCENARIO_DATA.items()}}


def _names_key(message: str, path: tuple) -> bool:
    """The message names ``path`` (``a.b.0 = value`` or ``a.b.junk: unknown key``; a
    discriminated union's tag may sit between its parts, as in test_strict_types)."""
    parts = [re.escape(str(p)) for p in path]
    after = r"(?: = |: |\.\[key\] = |\.[a-z_]+: )"  # a value, a complaint, a mapping's
    # key, or a complaint about a key inside it (``detectors.junk.type: missing``)
    return re.search(r"(?:\.|: )(?:[a-z_]+\.)?".join(parts) + after, message) is not None


def _case(rng: random.Random) -> tuple[str, str, Any, tuple | None, str]:
    """(config|scenario, its name, the document, the key to be named or None, what)."""
    family = rng.choice(["config", "scenario"])
    name = rng.choice(list(PROFILES) if family == "config" else list(SCENARIOS))
    base = PROFILES[name] if family == "config" else SCENARIO_DATA[name]
    roll = rng.random()
    if roll < 0.08:
        doc = rng.choice(NOT_MAPPING)
        return family, name, doc, None, f"document {doc!r}"
    if roll < 0.16:
        raw = rng.choice(NOT_YAML)
        return family, name, raw, None, f"not YAML {raw[:20]!r}"
    if roll < 0.28:
        where = rng.choice(DICT_PATHS[(family, name)])
        key = f"junk_{rng.randrange(1000)}"
        # (not null: a null entry in a collection of named ones removes it, by design)
        doc = set_at(base, (*where, key), rng.choice([1, "x", [], {}, 0.5]))
        return family, name, doc, (*where, key), f"unknown key {'.'.join(map(str, where))}.{key}"
    leaves = CONFIG_LEAVES[name] if family == "config" else SCENARIO_LEAVES[name]
    path, value = rng.choice(leaves)
    what, bad = _wrong(rng, value)
    if path in ALSO_BOOLEAN and bad is False:
        bad = "false"  # `interval: false` means never, by design; its string is not
    shown = ".".join(map(str, path))
    return family, name, set_at(base, path, bad), path, f"{what}: {shown} = {bad!r}"


def _write(folder: Path, doc: Any, family: str, name: str, via_file: bool) -> Path:
    path = folder / ("robot.yaml" if family == "config" else "arena.yaml")
    if isinstance(doc, bytes):
        path.write_bytes(doc)
        return path
    if family == "config" and isinstance(doc, dict):
        doc = {"profile": name, **{k: v for k, v in doc.items() if k != "profile"}}
    # YAML has .nan/.inf; a huge int is written as digits; every string is quoted (the
    # loader reads YAML 1.2, where a bare 1e-3 is a number)
    path.write_text(yaml.dump(doc, Dumper=_Quoting, allow_unicode=True))
    return path


class _Quoting(yaml.SafeDumper):
    pass


_Quoting.add_representer(
    str, lambda d, s: d.represent_scalar("tag:yaml.org,2002:str", s, style="'"))


def _load(family: str, name: str, doc: Any, folder: Path, via_file: bool) -> None:
    if family == "config":
        if via_file or isinstance(doc, bytes):
            load_config(_write(folder, doc, family, name, True))
        else:
            config_from_mapping(doc, "robot.yaml")
    elif via_file or isinstance(doc, bytes):
        load_scenario(_write(folder, doc, family, name, True))
    else:
        scenario_from_mapping(doc, "arena.yaml", builtin_path(name).parent)


def test_wrong_configs_and_scenarios_are_named_errors(tally, tmp_path):
    rng = random.Random(266)
    for _ in range(cases(400, 10_000)):
        family, name, doc, key, what = _case(rng)
        via_file = isinstance(doc, bytes) or rng.random() < 0.3
        named = ConfigError if family == "config" else ScenarioError
        example = f"{family} {name} ({'file' if via_file else 'mapping'}): {what}"
        try:
            _load(family, name, doc, tmp_path, via_file)
        except named as exc:
            message = str(exc)
            if key is not None and not _names_key(message, key) and not _names_near(message, key):
                tally.add("silent_acceptances", f"{example}: the error does not name the key: "
                          f"{message}")
            else:
                tally.add("rejected")
        except Exception as exc:  # noqa: BLE001 - any other exception is a crash
            tally.add("crashes", f"{example}: {exc!r}")
        else:
            # a huge but finite integer is a number: keys without an upper bound take it
            value = bad_value(doc, key)
            finite_int = isinstance(value, int) and value.bit_length() < 1000
            tally.add("accepted" if what.startswith("huge int") and finite_int
                      else "silent_acceptances", example)
    tally.check()


# ----------------------------------------------------------------------------- what it found
def test_a_scenario_file_that_is_not_utf8_is_a_scenario_error(tmp_path):
    """It raised UnicodeDecodeError (a config file was already a ConfigError)."""
    path = tmp_path / "arena.yaml"
    path.write_bytes(b"\xff\xfe\x00bad")
    try:
        load_scenario(path)
    except ScenarioError as exc:
        assert "arena.yaml" in str(exc) and "UTF-8" in str(exc)
    else:
        raise AssertionError("a scenario file that is not text loaded")
