"""Synthetic recordings (written once per test session) and their replays."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import pytest

pytest.importorskip("rosbags")
pytest.importorskip("segno")
pytest.importorskip("skimage")

from victimfusion.config import Config, load_config  # noqa: E402
from victimfusion.runtime.detect_stage import DetectorStage  # noqa: E402
from victimfusion.runtime.pipeline import Pipeline  # noqa: E402
from victimfusion.runtime.recording import Recording, RecordingSource  # noqa: E402
from victimfusion.world import WorldModel  # noqa: E402

from .bagdata import Truth, write_recording  # noqa: E402

FORMATS = ("ros1", "sqlite3", "mcap")


@dataclass
class Replayed:
    """One replay through the API: the world model, the source, what was reported."""

    world: WorldModel
    source: RecordingSource
    stats: object
    reports: list[str]
    batches: list
    stage: DetectorStage


def replay(path: Path, config: Config | None = None) -> Replayed:
    config = config or load_config()
    reports: list[str] = []
    with Recording(path) as rec:
        pipeline = Pipeline.for_recording(rec, config, report=reports.append)
        batches = []

        def keep(items):
            for item in items:
                if item.message is not None:
                    batches.append(item.message)
                yield item

        pipeline.stages.append(keep)
        stats = pipeline.run()
    return Replayed(pipeline.world, pipeline.source, stats, reports, batches,
                    pipeline.detector_stage)


def config_with(folder: Path, data: dict) -> Config:
    """The default config with ``data`` merged on, loaded from a user's file in ``folder``."""
    import yaml

    path = folder / "config.yaml"
    path.write_text(yaml.safe_dump(data), encoding="utf-8")
    return load_config(path)


@pytest.fixture(scope="session")
def bags(tmp_path_factory) -> dict[str, tuple[Path, Truth]]:
    """The full recording in each format: ``{"ros1": (path, truth), ...}``."""
    root = tmp_path_factory.mktemp("bags")
    out = {}
    for storage in FORMATS:
        path = root / ("run.bag" if storage == "ros1" else f"run_{storage}")
        out[storage] = (path, write_recording(path, storage))
    return out


@pytest.fixture(scope="session")
def replays(bags) -> dict[str, Replayed]:
    """Each full recording replayed with the default config."""
    return {storage: replay(path) for storage, (path, _) in bags.items()}
