"""Track and object ids as values: TYPE/NUMBER, parsed once, a named error when malformed."""

from __future__ import annotations

import pytest
from hypothesis import given
from hypothesis import strategies as st

from victimfusion.errors import MessageError
from victimfusion.ids import IdError, ObjectId, TrackId, id_number, id_type

TYPES = st.from_regex(r"[a-z][a-z0-9_]{0,12}", fullmatch=True)


@given(TYPES, st.integers(min_value=0, max_value=10**17))
def test_parse_is_the_inverse_of_str(kind, number):
    tid = TrackId(kind, number)
    assert TrackId.parse(str(tid)) == tid
    assert id_type(str(tid)) == kind and id_number(str(tid)) == number


def test_json_form_unchanged():
    assert str(TrackId("face", 3)) == "face/3"
    assert str(ObjectId.of(2)) == "object/2"
    assert ObjectId.parse("object/2").number == 2
    assert sorted([TrackId("face", 10), TrackId("face", 9)])[0].number == 9


@pytest.mark.parametrize(
    "bad", ["face", "face/", "/3", "face/03", "face/-1", "Face/3", "face/3/4", "face/x", 3, None,
            "face/1234567890123456789"],
)
def test_a_malformed_id_is_a_named_error(bad):
    with pytest.raises(IdError, match="not TYPE/NUMBER") as info:
        TrackId.parse(bad)
    assert isinstance(info.value, MessageError)
    assert TrackId.try_parse(bad) is None


def test_id_type_of_another_robots_id_is_none():
    assert id_type("a/face/1") is None  # a team's world holds other robots' ids
    assert id_type("face/1") == "face"


def test_an_object_id_is_object_slash_number():
    with pytest.raises(IdError, match="not object/NUMBER"):
        ObjectId.parse("face/2")
