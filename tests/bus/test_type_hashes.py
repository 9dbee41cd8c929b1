"""The type hasher against rosidl's own generator (tests/bus/data/rosidl_type_hashes.json).

The reference hashes were computed by ``scripts/rosidl_type_hashes.py``, which runs
rosidl's code (``rosidl_adapter`` msg->IDL, ``rosidl_parser``,
``rosidl_generator_type_description``) over the ROS 2 Jazzy sources named in the
file (repository and commit). test_msgs holds a field of every primitive type
(``char`` and ``byte`` included), in arrays, bounded and unbounded sequences, bounded
strings, wide strings, defaults and constants; its ``.msg`` texts are in the file
too and are registered with rosbags here, as they are not in its type store.
"""

from __future__ import annotations

import json
from functools import cache
from pathlib import Path

import pytest

pytest.importorskip("rosbags")

from victimfusion.bus import rmw_zenoh as rz  # noqa: E402

DATA = json.loads((Path(__file__).parent / "data" / "rosidl_type_hashes.json").read_text())


@cache
def _store():
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    store = get_typestore(Stores.ROS2_JAZZY)
    types = {}
    for name, text in DATA["definitions"].items():
        types.update(get_types_from_msg(text, name))
    store.register(types)
    return store


def test_the_reference_names_where_it_came_from():
    assert set(DATA["sources"]) == {"rosidl", "rcl_interfaces", "common_interfaces",
                                    "geometry2", "test_interface_files"}
    assert all(len(s["commit"]) == 40 and s["branch"] == "jazzy"
               for s in DATA["sources"].values())
    basic = DATA["definitions"]["test_msgs/msg/BasicTypes"].split()
    primitives = {"bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16",
                  "uint16", "int32", "uint32", "int64", "uint64"}
    assert primitives <= set(basic[::2])  # every primitive has a field


@pytest.mark.parametrize("msgtype", sorted(DATA["hashes"]))
def test_the_hash_equals_rosidls_generator(msgtype):
    assert rz.type_hash(msgtype, _store()) == DATA["hashes"][msgtype]


def test_char_is_uint8_as_the_msg_to_idl_adapter_has_it():
    field = rz.type_description("std_msgs/msg/Char")["type_description"]["fields"][0]
    assert field["type"]["type_id"] == 3  # FIELD_TYPE_UINT8, not FIELD_TYPE_CHAR (13)
    # rosbags' own hasher keeps char as 13: it differs from rosidl's where ours agrees
    assert _store().hash_rihs01("std_msgs/msg/Char") != DATA["hashes"]["std_msgs/msg/Char"]


def _has_char(store, name: str, seen: set[str]) -> bool:
    """Whether ``name`` or a type it refers to has a ``char`` field (array or sequence too)."""
    from rosbags.interfaces import Nodetype

    if name in seen:
        return False
    seen.add(name)
    for _, (node, rest) in store.fielddefs[name][1]:
        while node in (Nodetype.ARRAY, Nodetype.SEQUENCE):
            (node, rest), _ = rest
        if (node == Nodetype.BASE and rest[0] == "char") or (
                node == Nodetype.NAME and _has_char(store, str(rest), seen)):
            return True
    return False


def test_every_jazzy_message_hashes_as_rosbags_unless_it_holds_a_char():
    """rosbags' hasher and this one differ exactly in `char` (13 there, uint8 here): over the
    whole Jazzy type store, the two agree on every type without a char field, on none with."""
    store = rz.typestore()
    names = [n for n in store.fielddefs if "/msg/" in n]
    with_char = {n for n in names if _has_char(store, n, set())}
    assert "std_msgs/msg/Char" in with_char and len(names) > 100
    for name in names:
        assert (rz.type_hash(name) == store.hash_rihs01(name)) == (name not in with_char), name
