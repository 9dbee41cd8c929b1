"""The world model's explicit, versioned state: a restored model is the original and goes on
the same (``WorldModel.state`` / ``WorldModel.from_state``, victimfusion.world_state)."""

from __future__ import annotations

import contextlib
import json
import os

import numpy as np
import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from tests.helpers import batch
from victimfusion.config import config_from_mapping, load_config, profile_mapping
from victimfusion.errors import MessageError
from victimfusion.runtime.statecodec import decode_state, encode_state
from victimfusion.world import WorldModel
from victimfusion.world_state import SCHEMA, VERSION, WorldStateError


def _cv_kalman_config():
    data = profile_mapping("default")
    data["feature_types"]["face"]["position"] = {"method": "cv_kalman"}
    return config_from_mapping(data, "<cv_kalman>")


CONFIGS = {
    "thesis": load_config(profile="thesis"),
    "default": load_config(profile="default"),  # evidence, attributes, merging
    "cv_kalman": _cv_kalman_config(),
}

#: One step of a stream: a batch of a type with features on a small grid, or a
#: verification by position; the stamps rise by the step's ``dt``.
_places = st.tuples(st.integers(0, 4), st.integers(-2, 2))
_step = st.one_of(
    st.tuples(
        st.just("batch"),
        st.sampled_from(["face", "heat", "hole", "qr"]),
        st.lists(st.tuples(_places, st.sampled_from([0.08, 0.1, 0.15])), max_size=3),
        st.sampled_from([0.1, 0.3, 1.0]),
    ),
    st.tuples(
        st.just("verification"),
        st.sampled_from(["verified_victim", "false_victim"]),
        st.lists(st.tuples(_places, st.just(0.3)), min_size=1, max_size=1),
        st.just(0.1),
    ),
)


def _messages(steps):
    t = 0.0
    for kind, ftype, feats, dt in steps:
        t += dt
        if kind == "verification":
            (gx, gy), r = feats[0]
            yield {"stamp": t, "verification": {
                "action": "add", "type": ftype, "position": [1.0 + gx, 0.5 * gy, 0.3],
                "radius": r}}
        else:
            points = [((1.0 + gx + 0.02 * k, 0.5 * gy, 0.3), r, f"qr-{gx}{gy}")
                      if ftype == "qr" else ((1.0 + gx + 0.02 * k, 0.5 * gy, 0.3), r)
                      for k, ((gx, gy), r) in enumerate(feats)]
            yield batch(t, ftype, points)


def _feed(world, messages):
    for m in messages:
        with contextlib.suppress(MessageError):  # the same refusals for both
            world.handle(m)


def _same(a, b, where="state"):
    """Deep equality of two states (arrays compared by value, dtype kind and shape)."""
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        assert isinstance(a, np.ndarray) and isinstance(b, np.ndarray), where
        assert a.shape == b.shape and a.dtype.kind == b.dtype.kind, where
        assert np.array_equal(a, b), where
    elif isinstance(a, dict):
        assert isinstance(b, dict) and list(a) == list(b), where
        for k in a:
            _same(a[k], b[k], f"{where}.{k}")
    elif isinstance(a, (list, tuple)):
        assert len(a) == len(b), where
        for i, (x, y) in enumerate(zip(a, b, strict=True)):
            _same(x, y, f"{where}[{i}]")
    else:
        assert a == b, f"{where}: {a!r} != {b!r}"


def _through_a_snapshot(state):
    doc, arrays = encode_state({"world": state})
    return decode_state(doc, arrays)["world"]


#: VICTIMFUSION_FUZZ_LONG=1: many more streams (the default stays short).
LONG = os.environ.get("VICTIMFUSION_FUZZ_LONG", "") not in ("", "0")


@settings(max_examples=2000 if LONG else 25, deadline=None,
          suppress_health_check=[HealthCheck.too_slow])
@given(
    name=st.sampled_from(sorted(CONFIGS)),
    steps=st.lists(_step, min_size=1, max_size=40),
    cut=st.floats(0.0, 1.0),
)
# two faces side by side (merging, evidence of the heat camera), a verification, a QR code
@example(name="default", cut=0.5, steps=[
    ("batch", "face", [((1, 0), 0.1), ((1, 0), 0.1)], 0.3),
    ("batch", "heat", [((1, 0), 0.15)], 0.1),
    ("verification", "verified_victim", [((1, 0), 0.3)], 0.1),
    ("batch", "qr", [((3, 1), 0.08)], 0.3),
] * 3)
@example(name="cv_kalman", cut=0.5, steps=[("batch", "face", [((1, 0), 0.1)], 0.3)] * 8)
def test_a_restored_world_is_the_original_and_has_the_same_future(name, steps, cut):
    config = CONFIGS[name]
    messages = list(_messages(steps))
    k = int(cut * len(messages))
    original = WorldModel(config)
    _feed(original, messages[:k])
    saved = _through_a_snapshot(original.state())
    restored = WorldModel.from_state(saved, config)
    _same(restored.state(), original.state())
    assert restored.tracks(include_tentative=True) == original.tracks(include_tentative=True)
    assert restored.objects() == original.objects()
    _feed(original, messages[k:])
    _feed(restored, messages[k:])
    assert restored.flush().objects == original.flush().objects
    assert restored.tracks_document() == original.tracks_document()
    assert restored.objects_document() == original.objects_document()
    _same(restored.state(), original.state())


def test_the_state_is_plain_data_that_json_and_arrays_carry():
    world = WorldModel(CONFIGS["default"])
    _feed(world, _messages([("batch", "face", [((1, 0), 0.1)], 0.3)] * 5))
    state = world.state()
    assert state["schema"] == SCHEMA and state["version"] == VERSION

    def walk(value):
        if isinstance(value, np.ndarray):
            assert value.dtype.kind in "iuf"
        elif isinstance(value, dict):
            assert all(isinstance(k, str) for k in value)
            for v in value.values():
                walk(v)
        elif isinstance(value, list):
            for v in value:
                walk(v)
        else:
            assert value is None or isinstance(value, (bool, int, float, str)), type(value)

    walk(state)
    assert state["trackers"]["face"]["columns"]["number"].tolist() == [1]


@pytest.mark.parametrize(("change", "match"), [
    (lambda s: s.update(version=0), "version 0: this victimfusion reads"),
    (lambda s: s.update(version=2), "version 2"),
    (lambda s: s.update(schema="something-else"), "schema 'something-else'"),
    (lambda s: s.update(feature_types=["face"]), "another config"),
    (lambda s: s["trackers"]["face"]["columns"].update(radius=np.zeros(7)), "columns.radius"),
    (lambda s: s["trackers"]["face"].update(text="x"), "text: expected a list"),
    (lambda s: s["trackers"]["face"].update(next_number=1), "next_number = 1"),
    (lambda s: s.update(n_handled="many"), "n_handled = 'many'"),
    (lambda s: s.update(objects=[{"id": "object/1"}]), r"objects\[0\]"),
    (lambda s: s.update(dirty=1), "dirty"),
])
def test_a_state_of_another_version_or_damaged_is_a_named_error_and_changes_nothing(change, match):
    config = CONFIGS["default"]
    world = WorldModel(config)
    _feed(world, _messages([("batch", "face", [((1, 0), 0.1)], 0.3)] * 5))
    state = world.state()
    change(state)
    target = WorldModel(config)
    _feed(target, _messages([("batch", "hole", [((2, 1), 0.1)], 0.3)] * 4))
    before = json.dumps(target.tracks_document())
    with pytest.raises(WorldStateError, match=match):
        target.restore(state)
    assert json.dumps(target.tracks_document()) == before
