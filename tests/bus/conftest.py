"""The recording of tests/runtime (a few seconds), replayed in-process for reference."""

from __future__ import annotations

import pytest

pytest.importorskip("rosbags")
pytest.importorskip("segno")
pytest.importorskip("skimage")

from tests.runtime.bagdata import write_recording  # noqa: E402
from tests.runtime.conftest import replay  # noqa: E402


@pytest.fixture(scope="session")
def bag(tmp_path_factory):
    """A ROS 2 bag (sqlite3) of the synthetic run: 40 RGB-D and 40 thermal frames."""
    path = tmp_path_factory.mktemp("busbag") / "run_sqlite3"
    write_recording(path, "sqlite3")
    return path


@pytest.fixture(scope="session")
def reference(bag):
    """The objects of the in-process replay of ``bag`` (as ``victimfusion replay``)."""
    return replay(bag).world.objects_document()
