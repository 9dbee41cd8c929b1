"""The world model: verification (4.6), stable object ids, bad input."""

from __future__ import annotations

import copy

import pytest

from tests.helpers import batch
from victimfusion import MessageError, WorldModel


def seen_victim(wm: WorldModel, n: int = 5, t0: float = 0.0) -> None:
    for i in range(n):
        wm.handle(batch(t0 + 0.1 * i, "face", [((2.0, 0.0, 0.4), 0.1)]))
        wm.handle(batch(t0 + 0.1 * i, "heat", [((2.1, 0.0, 0.4), 0.25)]))


def verify(wm, stamp, kind="verified_victim", position=(2.0, 0.0, 0.4)):
    return wm.handle(
        {
            "stamp": stamp,
            "verification": {
                "action": "add",
                "type": kind,
                "position": list(position),
                "radius": 0.3,
            },
        }
    )


def test_verification_turns_a_victim_into_verified_victim_and_deletion_turns_it_back():
    wm = WorldModel()
    seen_victim(wm)
    wm.flush()
    (victim,) = wm.objects()
    assert victim.type == "victim"
    added = verify(wm, 1.0)
    assert added.track_id == "verified_victim/1"
    (obj,) = wm.objects()
    assert obj.type == "verified_victim" and obj.id == victim.id
    assert "verified_victim/1" in obj.tracks and obj.scores["verified_victim"] == pytest.approx(1.0)
    wm.handle({"stamp": 2.0, "verification": {"action": "delete", "id": "verified_victim/1"}})
    (obj,) = wm.objects()
    assert obj.type == "victim" and obj.id == victim.id


def test_false_victim():
    wm = WorldModel()
    seen_victim(wm)
    verify(wm, 1.0, "false_victim")
    assert [o.type for o in wm.objects()] == ["false_victim"]


def test_a_verified_victim_survives_everything_the_sensors_say():
    wm = WorldModel()
    verify(wm, 0.0)
    for i in range(50):  # the camera looks at the spot and sees nothing, for a long time
        wm.handle(batch(1.0 + 0.1 * i, "face", []))
    (obj,) = wm.objects()
    assert obj.type == "verified_victim" and obj.probability == 1.0


def test_each_verification_is_its_own_track():
    wm = WorldModel()
    verify(wm, 0.0)
    verify(wm, 0.1, position=(2.0, 0.05, 0.4))
    ids = [t.id for t in wm.tracks()]
    assert ids == ["verified_victim/1", "verified_victim/2"]
    assert len(wm.objects()) == 2  # at most one verification track per object


def test_object_ids_stay_stable_while_tracks_persist():
    wm = WorldModel()
    seen_victim(wm)
    for i in range(5):
        wm.handle(batch(0.1 * i, "hole", [((5.0, 0.0, 0.2), 0.15)]))
    wm.flush()
    first = {o.type: o.id for o in wm.objects()}
    seen_victim(wm, t0=2.0)  # more features, new fusion cycles
    for i in range(5):
        wm.handle(batch(2.0 + 0.1 * i, "qr", [((3.5, 0.0, 0.8), 0.05, "SHEET")]))
    wm.flush()
    later = {o.type: o.id for o in wm.objects()}
    assert later["victim"] == first["victim"] and later["hole"] == first["hole"]
    assert later["qr_code"] not in first.values()


@pytest.mark.parametrize(
    ("mutate", "fragment"),
    [
        (lambda m: m["features"][0].update(position=[float("nan"), 0, 0]), "features.0.position"),
        (lambda m: m["features"][0].update(radius=-0.1), "features.0.radius = -0.1"),
        (
            lambda m: m["features"][0].update(position=[1e308, 0, 0]),
            "features.0.position.0 = 1e+308",
        ),
        (lambda m: m["features"][0].update(radius=1e300), "features.0.radius = 1e+300"),
        (lambda m: m.update(p_seen=1.0), "p_seen = 1.0"),
        (lambda m: m.update(p_unseen=0.0), "p_unseen = 0.0"),
        (lambda m: m.update(feature_type="smoke"), "feature_type = 'smoke': unknown feature type"),
        (lambda m: m.pop("stamp"), "stamp: missing (required)"),
        (lambda m: m["sensor"].update(orientation=[0, 0, 0, 0]), "sensor.orientation"),
        (lambda m: m["sensor"]["fov"].update(kind="cone"), "sensor.fov"),
        (
            lambda m: m["features"].append({"position": [1, 2], "radius": 0.1}),
            "features.1.position",
        ),
    ],
)
def test_a_malformed_message_is_rejected_naming_the_field_and_changes_nothing(mutate, fragment):
    wm = WorldModel()
    seen_victim(wm)
    before_tracks = wm.tracks(include_tentative=True)
    before_objects = wm.objects()
    msg = batch(5.0, "face", [((2.0, 0.0, 0.4), 0.1)])
    bad = copy.deepcopy(msg)
    mutate(bad)
    with pytest.raises(MessageError) as info:
        wm.handle(bad)
    assert fragment in str(info.value)
    assert wm.tracks(include_tentative=True) == before_tracks
    assert wm.objects() == before_objects
    wm.handle(msg)  # and it goes on
    assert wm.tracks()[0].n_features == 6


def test_qr_features_need_their_text():
    wm = WorldModel()
    with pytest.raises(MessageError, match="features.0.text = null"):
        wm.handle(batch(0.0, "qr", [((1.0, 0.0, 0.5), 0.05)]))


def test_bad_verification_messages():
    wm = WorldModel()
    with pytest.raises(MessageError, match="action .add. needs type"):
        wm.handle({"stamp": 0.0, "verification": {"action": "add"}})
    with pytest.raises(MessageError, match="not a verification type"):
        wm.handle(
            {
                "stamp": 0.0,
                "verification": {
                    "action": "add",
                    "type": "face",
                    "position": [0, 0, 0],
                    "radius": 0.2,
                },
            }
        )
    with pytest.raises(MessageError, match="no such verification track"):
        wm.handle({"stamp": 0.0, "verification": {"action": "delete", "id": "verified_victim/9"}})
    with pytest.raises(MessageError, match="not the id of a verification track"):
        wm.handle({"stamp": 0.0, "verification": {"action": "delete", "id": "face/1"}})
    assert wm.tracks(include_tentative=True) == []


def test_accepts_message_objects_as_well_as_dicts():
    from victimfusion import parse_message

    wm = WorldModel()
    wm.handle(parse_message(batch(0.0, "face", [((2.0, 0.0, 0.4), 0.1)])))
    assert len(wm.tracks(include_tentative=True)) == 1


def test_inputs_found_in_review_are_clear_errors():
    wm = WorldModel()
    seen_victim(wm)
    before = wm.tracks(include_tentative=True)
    # a huge quaternion used to normalise to zero and crash after changing a track
    huge = batch(5.0, "face", [((2.0, 0.0, 0.4), 0.1)], orientation=(1e200, 0.0, 0.0, 0.0))
    wm.handle(huge)  # valid: it is the rotation (1, 0, 0, 0)
    after = {t.id: t.n_features for t in wm.tracks()}
    assert after["face/1"] == before[0].n_features + 1
    for bad_id in ("verified_victim/²", "verified_victim/٣", "verified_victim/01"):
        with pytest.raises(MessageError, match="not the id of a verification track"):
            wm.handle({"stamp": 6.0, "verification": {"action": "delete", "id": bad_id}})
    with pytest.raises(MessageError, match="only the operator adds those"):
        wm.handle(batch(6.0, "verified_victim", [((2.0, 0.0, 0.4), 0.3)]))
    with pytest.raises(MessageError, match="stamp = true"):
        wm.handle({**batch(6.0, "face", []), "stamp": True})


def test_deeply_nested_json_is_a_message_error():
    from victimfusion import parse_line

    with pytest.raises(MessageError, match="nested deeper than"):
        parse_line("[" * 100000 + "]" * 100000)


def test_the_operator_verifies_a_found_object_by_its_id():
    wm = WorldModel()
    seen_victim(wm)
    wm.flush()
    (victim,) = wm.objects()
    added = wm.handle(
        {
            "stamp": 1.0,
            "verification": {"action": "add", "type": "verified_victim", "object": victim.id},
        }
    )
    (obj,) = wm.objects()
    assert obj.id == victim.id and obj.type == "verified_victim"
    (vtrack,) = [t for t in wm.tracks() if t.id == added.track_id]
    assert vtrack.position == pytest.approx(victim.position) and vtrack.radius == victim.radius
    with pytest.raises(MessageError, match=r"verification.object = 'object/9': no such object"):
        wm.handle(
            {
                "stamp": 2.0,
                "verification": {"action": "add", "type": "false_victim", "object": "object/9"},
            }
        )
