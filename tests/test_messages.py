"""Messages and their JSON-lines codecs (DESIGN.md)."""

from __future__ import annotations

import json

import pytest

from tests.helpers import batch
from victimfusion import FeatureBatch, MessageError, Verification, parse_line, parse_message
from victimfusion.messages import message_to_dict


def test_the_design_md_examples_parse():
    fb = parse_line(
        json.dumps(
            {
                "stamp": 12.5,
                "detector": "kinect_face",
                "feature_type": "face",
                "sensor": {
                    "frame": "kinect",
                    "position": [0.0, 0.0, 0.5],
                    "orientation": [0, 0, 0, 1],
                    "fov": {
                        "kind": "frustum",
                        "h_fov_deg": 58.0,
                        "v_fov_deg": 45.0,
                        "min_range": 0.5,
                        "max_range": 4.0,
                    },
                },
                "p_seen": 0.7,
                "p_unseen": 0.4,
                "features": [{"position": [2.0, 0.1, 0.3], "radius": 0.1, "text": None}],
            }
        )
    )
    assert isinstance(fb, FeatureBatch) and fb.features[0].position == (2.0, 0.1, 0.3)
    v = parse_line(
        '{"stamp": 30.0, "verification": {"action": "add", "type": "verified_victim",'
        ' "position": [2.0, 0.1, 0.3], "radius": 0.3}}'
    )
    assert isinstance(v, Verification) and v.verification.radius == 0.3
    d = parse_line(
        '{"stamp": 31.0, "verification": {"action": "delete", "id": "verified_victim/1"}}'
    )
    assert d.verification.id == "verified_victim/1"


def test_round_trip():
    msg = parse_message(batch(1.0, "qr", [((1.0, 2.0, 3.0), 0.05, "A")]))
    assert parse_message(json.loads(json.dumps(message_to_dict(msg)))) == msg


def test_sphere_field_of_view_and_empty_batch():
    msg = parse_message(batch(1.0, "heat", [], fov={"kind": "sphere", "radius": 2.0}))
    assert msg.features == () and msg.sensor.fov.radius == 2.0


@pytest.mark.parametrize(
    ("line", "fragment"),
    [
        ("{not json", "invalid JSON"),
        ("[1, 2]", "must be a JSON object"),
        ('{"hello": 1}', "unknown message"),
        (
            '{"stamp": Infinity, "detector": "d", "feature_type": "face", "p_seen": 0.7, '
            '"p_unseen": 0.4}',
            "stamp = Infinity",
        ),
        (
            '{"stamp": 1, "detector": "d", "feature_type": "Face", "p_seen": 0.7, "p_unseen": 0.4}',
            "feature_type",
        ),
    ],
)
def test_invalid_lines(line, fragment):
    with pytest.raises(MessageError) as info:
        parse_line(line)
    assert fragment in str(info.value)


def test_quaternion_is_normalised():
    msg = parse_message(batch(0.0, "face", [], orientation=(0.0, 0.0, 0.0, 2.0)))
    assert msg.sensor.orientation == (0.0, 0.0, 0.0, 1.0)


def _with_feature(**extra):
    msg = batch(1.0, "heat", [((2.0, 0.0, 0.4), 0.15)])
    msg["features"][0].update(extra)
    return msg


def test_physical_attributes_are_optional_declared_and_round_trip():
    plain = parse_message(batch(1.0, "heat", [((2.0, 0.0, 0.4), 0.15)]))
    assert plain.features[0].temperature_c is None
    # a batch without them is written as before: no new keys
    assert set(message_to_dict(plain)["features"][0]) == {"position", "radius", "text"}
    warm = parse_message(_with_feature(temperature_c=34.5, temperature_max_c=36.0, size_m=0.2))
    f = warm.features[0]
    assert (f.temperature_c, f.temperature_max_c, f.size_m) == (34.5, 36.0, 0.2)
    assert parse_message(message_to_dict(warm)) == warm


@pytest.mark.parametrize(
    ("extra", "fragment"),
    [
        ({"temperature_c": 34.0, "temperature_max_c": 30.0}, "below temperature_c"),
        ({"temperature_c": -300.0}, "temperature_c"),
        ({"temperature_c": 1e9}, "temperature_c"),
        ({"temperature_c": "34"}, "temperature_c"),
        ({"temperature_c": float("nan")}, "temperature_c"),
        ({"size_m": -0.1}, "size_m"),
        ({"size_m": 0.0}, "size_m"),
        ({"temperature": 34.0}, "temperature"),  # unknown keys stay errors
    ],
)
def test_bad_physical_attributes_are_named_errors(extra, fragment):
    with pytest.raises(MessageError, match=fragment):
        parse_message(_with_feature(**extra))
