"""The fuzz suite: messages, configs and scenarios as an adversary would write them.

Every case ends as accepted-and-valid or as the named error (MessageError,
ConfigError, ScenarioError), never as another exception; accepted cases keep
the invariants (strict JSON outputs, no NaN or infinity anywhere), and a
rejected message changes nothing, neither now nor in later results.

The CI profile runs a few thousand cases in total (well within a minute);
``pytest --fuzz-long tests/test_fuzz.py`` (or ``VICTIMFUSION_FUZZ_LONG=1``)
runs at least 10 000 per test.
"""

from __future__ import annotations

import contextlib
import copy
import json
import math
import os
import tempfile
from pathlib import Path
from typing import Any

import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from tests.helpers import batch
from victimfusion import MessageError, WorldModel
from victimfusion.config import load_config
from victimfusion.errors import ConfigError, ScenarioError
from victimfusion.messages import parse_line
from victimfusion.sim import load_scenario, simulate
from victimfusion.sim.scenario import scenario_from_mapping

LONG = os.environ.get("VICTIMFUSION_FUZZ_LONG", "") not in ("", "0")


def fuzz_settings(ci: int):
    return settings(
        max_examples=max(10_000, ci) if LONG else ci,
        deadline=None,
        derandomize=not LONG,  # CI: the same cases every run
        suppress_health_check=list(HealthCheck),
        database=None,
    )


CONFIG = load_config()

# ----------------------------------------------------------------------------- values

#: Values an adversary puts anywhere: extremes, wrong types, nesting.
leaf = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(min_value=-(10**30), max_value=10**30),
    st.sampled_from([0, -1, 1, 2**63, 10**25, 0.0, -0.0, 1e-300, 5e-324, 1e308, -1e308,
                     1e11, 1e12, 3e38, 0.5, 0.999999, 1.0, 1e-6, 1e-7]),
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=12),
    st.sampled_from(["0.7", "1_000", "nan", "inf", "[/bold]", ":100:", "face", "frustum",
                     "sphere", "object/1", "verified_victim/1", "add", "delete"]),
)
values = st.recursive(
    leaf,
    lambda inner: st.one_of(
        st.lists(inner, max_size=4), st.dictionaries(st.text(max_size=6), inner, max_size=3)
    ),
    max_leaves=8,
)


def paths(node: Any, prefix: tuple = ()) -> list[tuple]:
    """Every path to a value in a JSON-like tree."""
    out = [prefix] if prefix else []
    if isinstance(node, dict):
        for k, v in node.items():
            out.extend(paths(v, (*prefix, k)))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            out.extend(paths(v, (*prefix, i)))
    return out


def parent(node: Any, path: tuple) -> Any:
    for p in path[:-1]:
        node = node[p]
    return node


@st.composite
def mutated(draw, template: Any, max_mutations: int = 3):
    """``template`` with up to ``max_mutations`` random edits."""
    data = copy.deepcopy(template)
    for _ in range(draw(st.integers(0, max_mutations))):
        every = paths(data)
        if not every:
            break
        path = draw(st.sampled_from(every))
        holder = parent(data, path)
        action = draw(st.sampled_from(["replace", "replace", "delete", "add_key", "typo"]))
        if action == "replace":
            holder[path[-1]] = draw(values)
        elif action == "delete":
            del holder[path[-1]]
        elif isinstance(holder, dict) and action == "add_key":
            holder[draw(st.sampled_from(["featurs", "extra", "fov", "verification", "id"]))] = (
                draw(values)
            )
        elif isinstance(holder, dict) and action == "typo" and isinstance(path[-1], str):
            holder[path[-1] + "x"] = holder.pop(path[-1])
    return data


def assert_finite_json(document: Any) -> None:
    """Strict JSON (no NaN/inf) and every number finite."""
    text = json.dumps(document, allow_nan=False)
    json.loads(text, parse_constant=lambda c: (_ for _ in ()).throw(AssertionError(c)))


def state(wm: WorldModel) -> str:
    return json.dumps(
        [
            wm.tracks_document(),
            wm.objects_document(),
            [t.to_dict() for t in wm.tracks(include_tentative=True)],
            wm.n_handled,
        ],
        sort_keys=True,
    )


# ----------------------------------------------------------------------------- messages

PREFIX = [batch(0.2 * i, "face", [((2.0, 0.0, 0.4), 0.1)]) for i in range(3)] + [
    batch(0.2 * i, "heat", [((2.05, 0.0, 0.4), 0.2)]) for i in range(3)
]
SUFFIX = [
    batch(1.0, "face", [((2.0, 0.0, 0.4), 0.1)]),
    batch(1.2, "hole", [], fov={"kind": "sphere", "radius": 5.0}),
    {"stamp": 2.0, "verification": {"action": "add", "type": "verified_victim",
                                    "object": "object/1"}},
]
TEMPLATES = [
    batch(0.9, "face", [((2.0, 0.0, 0.4), 0.1), ((1.0, 1.0, 0.2), 0.05)]),
    batch(0.9, "qr", [((3.0, 0.0, 0.5), 0.05, "sheet")], fov=None),
    batch(0.9, "heat", [], fov={"kind": "sphere", "radius": 2.0}),
    {"stamp": 0.9, "verification": {"action": "add", "type": "false_victim",
                                    "position": [2.0, 0.0, 0.4], "radius": 0.3}},
    {"stamp": 0.9, "verification": {"action": "add", "type": "verified_victim",
                                    "object": "object/1"}},
    {"stamp": 0.9, "verification": {"action": "delete", "id": "verified_victim/1"}},
]


def _prepared() -> WorldModel:
    wm = WorldModel(CONFIG)
    for m in PREFIX:
        wm.handle(m)
    return wm


PREPARED = _prepared()


def prepared() -> WorldModel:
    return copy.deepcopy(PREPARED)


def _reference_state() -> str:
    wm = prepared()
    for m in SUFFIX:
        wm.handle(m)
    wm.flush()
    return state(wm)


#: The state after PREFIX + SUFFIX: what every rejected message must leave.
REFERENCE = _reference_state()


@fuzz_settings(2000)
@given(st.sampled_from(TEMPLATES).flatmap(mutated), st.booleans())
def test_fuzzed_messages_are_accepted_and_valid_or_message_errors(message, as_line):
    wm = prepared()
    before = state(wm)
    try:
        if as_line:
            wm.handle(parse_line(json.dumps(message, allow_nan=True)))
        else:
            wm.handle(message)
    except MessageError:
        assert state(wm) == before  # a rejected message changes nothing ...
        for m in SUFFIX:
            wm.handle(m)
        wm.flush()
        assert state(wm) == REFERENCE  # ... and no later result
        return
    for m in SUFFIX:
        with contextlib.suppress(MessageError):
            wm.handle(m)
    wm.flush()
    assert_finite_json(wm.tracks_document())
    assert_finite_json(wm.objects_document())
    for o in wm.objects():
        assert 0.0 <= o.probability <= 1.0 and o.radius > 0.0
        assert all(math.isfinite(s) for s in o.scores.values())


# ----------------------------------------------------------------------------- configs

USER_CONFIG = {
    "feature_types": {
        "face": {"new_track_score": 1.5, "min_features": 3, "deletion_threshold": 0.1,
                 "probability_clamp": None, "tentative_timeout": 60.0, "fusion_weight": 2.0},
        "qr": {"max_per_object": 3, "text_match": True},
    },
    "object_types": {"victim": {"weights": {"face": 1.0, "heat": 1.0}}},
    "fusion": {"penalty_no_feature": 0.5, "interval": 1.0, "position_method": "weighted"},
    "messages": {"probability_band": [0.01, 0.99], "max_stamp_jump": 3600.0},
}
YAML_TRICKS = [
    "a: &a [*a]\n",
    "x: &x {y: *x}\n",
    "fusion: " + "[" * 40 + "]" * 40 + "\n",
    "? [1, 2]\n: 3\n",
    "fusion: {interval: !!python/name:os.system}\n",
    "feature_types: {face: {min_features: 1e400}}\n",
    "inherit: false\n",
    "\t- tab\n",
    "feature_types:\n  face: &f {min_features: 2}\n  hole: *f\n",
    "a: &a [x, x, x, x, x, x, x, x]\nb: &b [*a, *a, *a, *a, *a, *a, *a, *a]\n"
    "c: [*b, *b, *b, *b, *b, *b, *b, *b]\n",
]
TMP = Path(tempfile.mkdtemp(prefix="victimfusion-fuzz-"))
STREAM = PREFIX + SUFFIX


def check_config_text(text: str | bytes) -> None:
    path = TMP / "config.yaml"
    path.write_bytes(text if isinstance(text, bytes) else text.encode("utf-8", "surrogatepass"))
    try:
        cfg = load_config(path)
    except ConfigError as exc:
        assert len(str(exc)) < 2000  # never the offending value whole
        return
    try:
        wm = WorldModel(cfg)
    except ConfigError:
        return  # a map.file: the world model needs its occlusion test
    for m in STREAM:
        with contextlib.suppress(MessageError):
            wm.handle(m)
    wm.flush()
    assert_finite_json(wm.tracks_document())
    assert_finite_json(wm.objects_document())


@fuzz_settings(300)
@given(mutated(USER_CONFIG, max_mutations=4))
def test_fuzzed_configs_are_valid_or_config_errors(data):
    check_config_text(yaml.safe_dump(data, allow_unicode=True))


@fuzz_settings(150)
@given(
    st.one_of(
        st.sampled_from(YAML_TRICKS),
        st.binary(max_size=60),
        st.text(max_size=80),
        st.lists(st.sampled_from(YAML_TRICKS), min_size=2, max_size=3).map("".join),
    )
)
def test_fuzzed_yaml_texts_are_valid_or_config_errors(text):
    check_config_text(text)


# ----------------------------------------------------------------------------- scenarios

IDEAL = load_scenario("ideal").model_dump(mode="json")
IDEAL_DIR = Path(load_scenario("ideal").base_dir)


@fuzz_settings(200)
@given(mutated(IDEAL, max_mutations=2))
def test_fuzzed_scenarios_are_valid_or_scenario_errors(data):
    try:
        scenario = scenario_from_mapping(data, "fuzz.yaml", IDEAL_DIR)
    except ScenarioError:
        return
    # accepted: the first simulated second runs, and the world model accepts all of it
    short = scenario.model_copy(update={"duration": 1.0})
    try:
        scenario.check_config_types(CONFIG.feature_types)
    except ScenarioError:
        return
    result = simulate(short, seed=0, config=CONFIG)
    wm = WorldModel(CONFIG)
    lo, hi = CONFIG.messages.probability_band
    for m in result.messages:
        if not (lo <= m["p_seen"] <= hi and lo <= m["p_unseen"] <= hi):
            continue  # `victimfusion run` refuses these before simulating
        wm.handle(m)  # a MessageError here is a simulator bug
    wm.flush()
    assert_finite_json(wm.objects_document())
