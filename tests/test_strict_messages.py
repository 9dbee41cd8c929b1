"""Wrong input is an error, never a default (issue "Nothing lost, nothing silently wrong").

Each test holds the reproducer of a case that was accepted-and-wrong before.
"""

from __future__ import annotations

import copy
import json

import pytest

from tests.helpers import FRUSTUM, batch, config_with
from victimfusion import MessageError, WorldModel
from victimfusion.config import config_from_mapping, load_config
from victimfusion.messages import MAX_INT_DIGITS, parse_line, parse_message

GOOD = batch(1.0, "face", [((2.0, 0.0, 0.4), 0.1)])


def with_change(path: str, value, base: dict = GOOD) -> dict:
    """``base`` with the key at ``path`` (``sensor.fov.min_range``) set; ``...`` deletes it."""
    data = copy.deepcopy(base)
    *parents, last = path.split(".")
    node = data
    for p in parents:
        node = node[int(p)] if isinstance(node, list) else node[p]
    if value is ...:
        del node[last]
    elif isinstance(node, list):
        node[int(last)] = value
    else:
        node[last] = value
    return data


def state(wm: WorldModel) -> tuple:
    return (
        json.dumps(wm.tracks_document(), sort_keys=True),
        json.dumps(wm.objects_document(), sort_keys=True),
        json.dumps([t.to_dict() for t in wm.tracks(include_tentative=True)]),
        wm.n_handled,
    )


@pytest.mark.parametrize(
    ("path", "value", "fragment"),
    [
        # a typo'd key used to be ignored: the batch "looked and saw nothing"
        ("featurs", [], "featurs: unknown key"),
        ("sensor.orientaton", [0, 0, 0, 1], "sensor.orientaton: unknown key"),
        ("sensor.fov.max_rnage", 3.0, "sensor.fov.frustum.max_rnage: unknown key"),
        ("features.0.radus", 0.1, "features.0.radus: unknown key"),
        # a missing features list is not "saw nothing": that needs "features": []
        ("features", ..., "features: missing"),
        # a missing pose used to default to the origin
        ("sensor.position", ..., "sensor.position: missing"),
        ("sensor.orientation", ..., "sensor.orientation: missing"),
        ("sensor.fov", ..., "sensor.fov: missing"),
        ("sensor", ..., "sensor: missing"),
        # booleans and strings are not numbers
        ("features.0.position", [True, False, 0.3], "features.0.position.0 = true"),
        ("p_seen", "0.7", 'p_seen = "0.7"'),
        ("stamp", "1_000", 'stamp = "1_000"'),
        ("stamp", True, "stamp = true"),
        ("features.0.radius", "0.1", "features.0.radius"),
        ("sensor.orientation", [0, 0, 0, "1"], "sensor.orientation.3"),
        # ranges that see nothing
        ("sensor.fov.min_range", 6.0, "min_range (6.0) must be below max_range (6.0)"),
        ("sensor.fov.min_range", 7.0, "must be below max_range"),
        # a detection must raise what a miss lowers
        ("p_unseen", 0.7, "p_seen (0.7) must be above p_unseen (0.7)"),
        ("p_unseen", 0.8, "must be above p_unseen"),
        # nanosecond stamps are not seconds
        ("stamp", 1.7e18, "stamp = 1.7e+18"),
    ],
)
def test_wrong_fields_are_named_errors(path, value, fragment):
    with pytest.raises(MessageError) as info:
        parse_message(with_change(path, value))
    assert fragment in str(info.value)


def test_no_fov_is_said_explicitly_with_null():
    msg = parse_message(batch(1.0, "face", [], fov=None))
    assert msg.sensor.fov is None
    assert "fov" in json.loads(json.dumps(GOOD))["sensor"]


def test_a_message_with_both_features_and_verification_is_rejected():
    both = {**GOOD, "verification": {"action": "delete", "id": "verified_victim/1"}}
    with pytest.raises(MessageError, match="either a FeatureBatch or a Verification, not both"):
        parse_message(both)


@pytest.mark.parametrize(
    ("verification", "fragment"),
    [
        ({"action": "delete", "id": "verified_victim/1", "type": "false_victim"}, "takes only id"),
        ({"action": "add", "type": "verified_victim", "object": "object/1", "id": "x/1"}, "no id"),
        ({"action": "add", "type": "verified_victim", "object": "object/1", "why": 1}, "why"),
    ],
)
def test_verifications_take_only_their_fields(verification, fragment):
    with pytest.raises(MessageError, match=fragment):
        parse_message({"stamp": 1.0, "verification": verification})


def test_a_quaternion_that_overflows_when_normalised_is_still_a_direction():
    # [1e308] * 4 used to reach scipy as zeros and raise its ValueError
    msg = parse_message(with_change("sensor.orientation", [1e308] * 4))
    assert msg.sensor.orientation == pytest.approx((0.5, 0.5, 0.5, 0.5))
    WorldModel().handle(msg)  # and the tracker can use it
    with pytest.raises(MessageError, match="non-zero length"):
        parse_message(with_change("sensor.orientation", [0, 0, 0, 0]))
    with pytest.raises(MessageError, match="non-zero length"):
        parse_message(with_change("sensor.orientation", [1e-300, 0, 0, 0]))


def test_nesting_and_integer_length_are_limited():
    deep = with_change("features.0.text", [[[[[[[[["x"]]]]]]]]])
    with pytest.raises(MessageError, match="nested deeper than 8"):
        parse_message(deep)
    with pytest.raises(MessageError, match="nested deeper than"):
        parse_line(json.dumps(deep))
    # 5000 digits: Python's int() refuses with a ValueError that is not a MessageError
    huge = json.dumps(GOOD).replace('"stamp": 1.0', '"stamp": ' + "1" * 5000)
    with pytest.raises(MessageError, match=f"more than {MAX_INT_DIGITS} digits"):
        parse_line(huge)
    with pytest.raises(MessageError, match=f"more than {MAX_INT_DIGITS} digits"):
        parse_message(with_change("stamp", 10**400))


def test_p_unseen_outside_the_sane_band_is_rejected_and_the_victim_stays():
    # p_unseen = 1e-300 used to delete a long-confirmed track in one message
    wm = WorldModel()
    for i in range(20):
        wm.handle(batch(0.1 * i, "face", [((2.0, 0.0, 0.4), 0.1)]))
    before = state(wm)
    with pytest.raises(MessageError, match=r"p_unseen = 1e-300: outside the accepted band"):
        wm.handle(batch(3.0, "face", [], p_seen=0.7, p_unseen=1e-300))
    with pytest.raises(MessageError, match=r"p_seen = 0.999"):
        wm.handle(batch(3.0, "face", [], p_seen=0.999, p_unseen=0.4))
    assert state(wm) == before
    # the band is configurable
    data = load_config().model_dump(mode="json")
    data["messages"]["probability_band"] = [1e-9, 0.999]
    wide = WorldModel(config_from_mapping(data, "<test>"))
    wide.handle(batch(3.0, "face", [], p_seen=0.999, p_unseen=1e-6))


def test_a_stamp_far_from_the_stream_is_rejected_and_periodic_fusion_goes_on():
    # one nanosecond-scale stamp used to stop the periodic fusion for the rest of the run
    wm = WorldModel()
    wm.handle(batch(0.0, "face", [((2.0, 0.0, 0.4), 0.1)]))
    with pytest.raises(MessageError, match="from the stream's time"):
        wm.handle(batch(1.0e10, "face", []))
    with pytest.raises(MessageError, match="max_stamp_jump"):
        wm.handle(batch(0.0, "face", []) | {"stamp": 5000.0})
    fused = [wm.handle(batch(0.5 * i, "face", [((2.0, 0.0, 0.4), 0.1)])).fused for i in range(1, 8)]
    assert sum(fused) >= 3
    data = load_config().model_dump(mode="json")
    data["messages"]["max_stamp_jump"] = None
    free = WorldModel(config_from_mapping(data, "<test>"))
    free.handle(batch(0.0, "face", []))
    free.handle(batch(1.0e10, "face", []))


def test_identical_features_in_one_batch_count_once():
    wm = WorldModel()
    f = ((2.0, 0.0, 0.4), 0.1)
    update = wm.handle(batch(0.0, "face", [f, f, f]))
    (track,) = wm.tracks(include_tentative=True)
    assert track.n_features == 1
    assert any("3" not in w and "identical" in w for w in update.batch.warnings)
    other = WorldModel()
    other.handle(batch(0.0, "face", [f]))
    assert state(wm) == state(other)


def test_a_re_sent_batch_is_not_counted_twice():
    wm, once = WorldModel(), WorldModel()
    msgs = [batch(0.1 * i, "face", [((2.0, 0.0, 0.4), 0.1)]) for i in range(4)]
    for m in msgs:
        wm.handle(m)
        again = wm.handle(copy.deepcopy(m))
        assert again.kind == "duplicate" and again.unchanged and not again.fused
        once.handle(m)
    wm.flush()
    once.flush()
    assert state(wm)[:3] == state(once)[:3]
    # a batch of the same detector and stamp with other content counts
    changed = with_change("features.0.radius", 0.12, msgs[-1])
    assert wm.handle(changed).kind == "batch"


def seen_victim(wm: WorldModel) -> str:
    for i in range(5):
        wm.handle(batch(0.1 * i, "face", [((2.0, 0.0, 0.4), 0.1)]))
        wm.handle(batch(0.1 * i, "heat", [((2.1, 0.0, 0.4), 0.25)]))
    wm.flush()
    (victim,) = wm.objects()
    return victim.id


def add(wm, kind, stamp=1.0, **where):
    return wm.handle({"stamp": stamp, "verification": {"action": "add", "type": kind, **where}})


def test_verification_is_idempotent_and_an_object_never_holds_both():
    wm = WorldModel()
    victim = seen_victim(wm)
    first = add(wm, "verified_victim", object=victim)
    assert first.track_id == "verified_victim/1" and first.replaced == ()
    before = state(wm)
    again = add(wm, "verified_victim", 1.5, object=victim)
    assert again.track_id == "verified_victim/1" and again.unchanged and not again.fused
    assert state(wm) == before
    swapped = add(wm, "false_victim", 2.0, object=victim)
    assert swapped.replaced == ("verified_victim/1",)
    assert swapped.track_id == "false_victim/1"
    (obj,) = wm.objects()
    assert obj.id == victim and obj.type == "false_victim"
    kinds = {t.rpartition("/")[0] for t in obj.tracks}
    assert "verified_victim" not in kinds and "false_victim" in kinds
    assert [t.id for t in wm.tracks() if t.feature_type.endswith("victim")] == ["false_victim/1"]


def test_a_re_sent_verification_by_position_returns_the_existing_id():
    wm = WorldModel()
    where = {"position": [5.0, 5.0, 0.3], "radius": 0.3}
    assert add(wm, "verified_victim", **where).track_id == "verified_victim/1"
    assert add(wm, "verified_victim", 2.0, **where).track_id == "verified_victim/1"
    replaced = add(wm, "false_victim", 3.0, **where)
    assert replaced.replaced == ("verified_victim/1",)
    assert len(wm.objects()) == 1


def test_a_rejected_verification_changes_nothing_now_or_later():
    # object/99 used to force a fusion and renumber the objects that came later
    stream = [batch(0.1 * i, "face", [((2.0, 0.0, 0.4), 0.1)]) for i in range(5)]
    stream += [batch(0.5 + 0.1 * i, "hole", [((4.0, 1.0, 0.4), 0.2)]) for i in range(5)]
    bad = {"stamp": 0.45, "verification": {"action": "add", "type": "verified_victim",
                                           "object": "object/99"}}
    cfg = config_with()
    data = cfg.model_dump(mode="json")
    data["fusion"]["interval"] = "never"
    never = config_from_mapping(data, "<test>")
    for config in (cfg, never):
        plain, attacked = WorldModel(config), WorldModel(config)
        for i, m in enumerate(stream):
            plain.handle(m)
            attacked.handle(m)
            if i == 4:
                before = state(attacked)
                with pytest.raises(MessageError, match="object/99"):
                    attacked.handle(bad)
                assert state(attacked) == before
        plain.flush()
        attacked.flush()
        assert state(plain) == state(attacked)
        assert attacked.n_fusions == plain.n_fusions


@pytest.mark.parametrize(
    "bad",
    [
        with_change("featurs", []),
        with_change("p_unseen", 1e-300),
        with_change("stamp", 1.0e9),
        with_change("feature_type", "smell"),
        with_change("sensor.fov.min_range", 9.0),
        {"stamp": 1.0, "verification": {"action": "delete", "id": "verified_victim/7"}},
    ],
)
def test_a_rejected_message_changes_no_later_result(bad):
    stream = [batch(0.1 * i, "face", [((2.0, 0.0, 0.4), 0.1)]) for i in range(12)]
    plain, attacked = WorldModel(), WorldModel()
    for i, m in enumerate(stream):
        if i == 6:
            with pytest.raises(MessageError):
                attacked.handle(bad)
        plain.handle(m)
        attacked.handle(m)
    plain.flush()
    attacked.flush()
    assert state(plain) == state(attacked)


def test_the_tests_helper_and_frustum_are_strict_messages():
    assert parse_message(batch(0.0, "qr", [((1, 1, 1), 0.1, "A")], fov=FRUSTUM)).features


def test_many_batches_with_one_stamp_keep_the_duplicate_check_bounded():
    wm = WorldModel()
    for i in range(100):  # `detect` writes stamp 0 unless told otherwise
        wm.handle(batch(0.0, "face", [((2.0 + 0.01 * i, 0.0, 0.4), 0.1)]))
    assert len(wm._recent[("test_face", 0.0)]) == wm._RECENT_PER_KEY
    assert wm.handle(batch(0.0, "face", [((3.5, 0.0, 0.4), 0.1)])).kind == "batch"
    assert wm.handle(batch(0.0, "face", [((3.5, 0.0, 0.4), 0.1)])).kind == "duplicate"
