"""Broken recordings (issue 26.5): every broken message is refused and counted as not used.

Image data longer than height x step, a CameraInfo with a NaN in K (P valid)
or an infinite distortion, a tf quaternion whose norm is off (tf2's
TF_DENORMALIZED_QUATERNION) -- in bags written by rosbags, replayed as a user
would, and as messages mutated at random straight into the decode layer.
"""

from __future__ import annotations

import copy
import math
import random

import numpy as np
import pytest

pytest.importorskip("rosbags")

from tests.fuzz.conftest import cases  # noqa: E402
from tests.runtime import bagdata  # noqa: E402
from tests.runtime.conftest import config_with, replay  # noqa: E402
from victimfusion.errors import RecordingError  # noqa: E402
from victimfusion.runtime.ros_decode import (  # noqa: E402
    QUATERNION_TOLERANCE,
    camera_from_info,
    decode_image,
    transforms_from_tf,
)


def _longer_image(msg):
    return type(msg)(header=msg.header, height=msg.height, width=msg.width,
                     encoding=msg.encoding, is_bigendian=msg.is_bigendian, step=msg.step,
                     data=np.concatenate([msg.data, np.zeros(msg.step, np.uint8)]))


def _info_with(msg, field: str, index: int, value: float):
    fields = {f: getattr(msg, f) for f in msg.__dataclass_fields__}
    array = np.array(fields[field], dtype=np.float64)
    array[index] = value
    fields[field] = array
    return type(msg)(**fields)


def _denormalised_tf(msg, scale: float):
    ts = msg.transforms[0]
    q = ts.transform.rotation
    rot = type(q)(x=q.x * scale, y=q.y * scale, z=q.z * scale, w=q.w * scale)
    tr = type(ts.transform)(translation=ts.transform.translation, rotation=rot)
    return type(msg)(transforms=[type(ts)(header=ts.header, child_frame_id=ts.child_frame_id,
                                          transform=tr)])


BROKEN = {  # (key, n) -> how it is broken
    ("color", 2): lambda m: _longer_image(m),
    ("info", 5): lambda m: _info_with(m, "k", 0, math.nan),  # fx = NaN, P valid
    ("info", 8): lambda m: _info_with(m, "d", 1, math.inf),  # distortion = inf
    ("tf", 4): lambda m: _denormalised_tf(m, 0.58),  # norm 0.58
    ("tf", 9): lambda m: _denormalised_tf(m, 1.006),  # |q|^2 - 1 = 0.012: tf2 refuses
}


def _break(key: str, n: int, msg):
    return BROKEN[(key, n)](msg) if (key, n) in BROKEN else msg


def test_broken_messages_in_a_bag_are_counted_as_not_used(tmp_path):
    path = tmp_path / "broken"
    truth = bagdata.write_recording(path, "sqlite3", duration_s=1.5,
                                    mutate=_break)
    config = config_with(tmp_path, {"sensors": {"cameras": {
        "rgbd": {"detectors": ["kinect_hole"]}, "thermal": {"detectors": ["thermal_heat"]}}}})
    result = replay(path, config)
    counts = result.source.counts
    assert counts["bad_message"] == len(BROKEN), (dict(counts), result.reports)
    said = " ".join(result.reports)
    assert "more than height x step" in said
    assert "CameraInfo K[0] is nan" in said and "CameraInfo D[1] is inf" in said
    assert said.count("TF_DENORMALIZED_QUATERNION") == 2
    # the good ones still made their frames: only the broken image's frame is missing
    assert result.source.streams["rgbd"].counts["frames"] >= truth.frames - 4


def test_the_replay_command_says_not_used_for_them(tmp_path):
    from typer.testing import CliRunner

    from victimfusion.cli import app

    path = tmp_path / "broken"
    bagdata.write_recording(path, "sqlite3", duration_s=1.5, mutate=_break)
    config_with(tmp_path, {"sensors": {"cameras": {
        "rgbd": {"detectors": ["kinect_hole"]}, "thermal": {"detectors": ["thermal_heat"]}}}})
    out = tmp_path / "out"
    result = CliRunner().invoke(app, ["replay", str(path), "--config",
                                      str(tmp_path / "config.yaml"), "--out", str(out)])
    assert result.exit_code == 0, result.output
    assert f"not used: bad_message {len(BROKEN)}" in result.output.replace("\n", " ")


# ----------------------------------------------------------------------------- the decode layer


def _store():
    from rosbags.typesys import Stores, get_typestore

    return get_typestore(Stores.ROS2_HUMBLE)


def _mutated_image(rng: random.Random, msgs) -> object:
    enc, dtype, ch = rng.choice([("rgb8", np.uint8, 3), ("mono8", np.uint8, 1),
                                 ("16UC1", np.uint16, 1), ("32FC1", np.float32, 1)])
    h, w = rng.randint(1, 6), rng.randint(1, 6)
    array = np.zeros((h, w, ch) if ch > 1 else (h, w), dtype)
    msg = msgs.image(1.0, "cam", array, enc)
    fields = {f: getattr(msg, f) for f in msg.__dataclass_fields__}
    what = rng.choice(["height", "width", "step", "data", "none"])
    if what in ("height", "width", "step"):
        fields[what] = max(0, fields[what] + rng.choice([-2, -1, 1, 2, 7]))
    elif what == "data":
        n = max(0, len(fields["data"]) + rng.choice([-5, -1, 1, 3, 100]))
        fields["data"] = np.zeros(n, np.uint8)
    return type(msg)(**fields)


def _kind(encoding: str) -> str:
    return "depth" if encoding in ("16UC1", "32FC1") else "color"


BAD_FLOATS = [math.nan, math.inf, -math.inf]


def _mutated_info(rng: random.Random, msgs) -> object:
    msg = msgs.camera_info(1.0, "cam", 64, 48, 60.0)
    for _ in range(rng.randint(0, 2)):
        field = rng.choice(["k", "p", "d", "r"])
        n = len(getattr(msg, field))
        msg = _info_with(msg, field, rng.randrange(n),
                         rng.choice(BAD_FLOATS + [0.0, -1.0, 1e308, 5.0]))
    return msg


def _mutated_tf(rng: random.Random, msgs) -> object:
    angle = rng.uniform(-math.pi, math.pi)
    q = (0.0, 0.0, math.sin(angle / 2), math.cos(angle / 2))
    msg = msgs.tf([(1.0, "map", "base_link", (0.0, 0.0, 0.0), q)])
    scale = rng.choice([1.0, 1.0, 0.58, 1.004, 0.996, 1.006, 0.99, 2.0, 1e-3, math.nan])
    return _denormalised_tf(msg, scale)


def test_mutated_messages_are_decoded_right_or_refused(tally):
    rng = random.Random(265)
    msgs = bagdata._Messages(_store(), ros1=False)
    for n in range(cases(600, 30_000)):
        group = n % 3
        try:
            if group == 0:
                msg = _mutated_image(rng, msgs)
                image = decode_image(msg, _kind(msg.encoding), "fuzz")
                px = {"rgb8": 3, "mono8": 1, "16UC1": 2, "32FC1": 4}[msg.encoding]
                good = (len(msg.data) == msg.height * msg.step
                        and msg.step >= msg.width * px
                        and image.shape[:2] == (msg.height, msg.width))
            elif group == 1:
                msg = _mutated_info(rng, msgs)
                camera_from_info(msg, "fuzz")
                good = all(np.isfinite(np.asarray(getattr(msg, f), float)).all()
                           for f in ("k", "p", "d", "r"))
            else:
                msg = _mutated_tf(rng, msgs)
                (_, _, _, transform), = transforms_from_tf(msg, "fuzz")
                q = msg.transforms[0].transform.rotation
                good = abs(q.x**2 + q.y**2 + q.z**2 + q.w**2 - 1.0) < QUATERNION_TOLERANCE
        except RecordingError:
            tally.add("rejected")
            continue
        except Exception as exc:  # noqa: BLE001 - any other exception is a crash
            tally.add("crashes", f"group {group}: {exc!r}")
            continue
        if good:
            tally.add("accepted")
        else:
            tally.add("silent_acceptances", f"group {group}: {copy.copy(msg)!r:.300}")
    tally.check()
