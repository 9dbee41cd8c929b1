"""The pipeline's pieces: the detector stage over a stream, typed events, the builder's
order (stages, feeds, sinks) and the one reader of a journal's meta."""

from __future__ import annotations

import pytest

from tests.helpers import batch
from victimfusion.config import load_config
from victimfusion.detectors.sample import ScalarSample
from victimfusion.errors import ConfigError
from victimfusion.runtime import Input, Journal, JournalError, Sink
from victimfusion.runtime.pipeline import (
    DetectorStage,
    MapUpdate,
    Pipeline,
    Progress,
    Sensor,
    journaled_run,
    read_meta,
)

FACE = [((2.0, 0.0, 0.3), 0.1)]


def _co2_stage() -> DetectorStage:
    return DetectorStage.from_config(load_config(), {"co2": Sensor(("co2",), ["co2"],
                                                                   where="sensors.co2.co2")})


def test_the_detector_stage_turns_samples_into_batches_and_passes_the_rest():
    stage = _co2_stage()
    samples = [Input(f"s@{t}", events=(ScalarSample(stamp=t, value=420.0),
                                       Progress(t, 20.0, "s")), stamp=t)
               for t in map(float, range(20))]
    other = Input("map", events=(MapUpdate(None),))
    out = list(stage([samples[0], other, *samples[1:]]))
    assert out[1] is other  # not a sample: untouched, in its place
    assert out[0].event(Progress).done == 0.0 and out[0].event(ScalarSample) is None
    assert out[0].stamp == 0.0
    batches = [i.message for i in out if i.message is not None]
    # the CO2 detector warms up on its first readings (no batch), then reports each
    assert batches and all(b.feature_type == "co2" and b.detector == "co2" for b in batches)
    counts = stage.counts["co2"]
    assert counts["runs"] == len(batches) and counts["runs"] + counts["skipped"] == 20


def test_a_disabled_detector_does_not_run_and_an_unknown_name_is_a_named_error():
    stage = _co2_stage()
    stage.disabled.add("co2")
    found, errors = stage.detect(ScalarSample(stamp=0.0, value=900.0))
    assert found == [] and errors == [] and not stage.counts["co2"]
    with pytest.raises(ConfigError, match=r"sensors.co2.x: detectors \['nope'\] are not "):
        DetectorStage.from_config(load_config(), {"x": Sensor(("co2",), ["nope"],
                                                              where="sensors.co2.x")})


class _Log(Sink):
    def __init__(self, name: str, log: list) -> None:
        self.name, self.log = name, log

    def update(self, item, update) -> None:
        if item is not None:
            self.log.append((self.name, item.where))


def test_the_pipeline_runs_stages_then_feeds_then_sinks_in_order():
    log: list = []

    def stage(items):
        for item in items:
            log.append(("stage", item.where))
            yield item

    def feed(items):
        for item in items:
            log.append(("feed", item.where))
            yield item

    source = [Input(f"s:{k}", message=batch(0.5 * k, "face", FACE)) for k in range(2)]
    pipeline = Pipeline.for_stream(source, load_config(), stages=[stage], feeds=[feed],
                                   sinks=[_Log("a", log), _Log("b", log)])
    stats = pipeline.run()
    assert stats.accepted == 2
    assert log[:4] == [("stage", "s:0"), ("feed", "s:0"), ("a", "s:0"), ("b", "s:0")]


def test_the_meta_is_read_in_one_shape_and_a_wrong_command_is_named(tmp_path):
    from victimfusion.runtime import run
    from victimfusion.world import WorldModel

    meta = {"command": "replay", "recording": "/r.bag", "rate": 2, "source": {"kind": "x"}}
    run([Input("s:1", message=batch(0.0, "face", FACE))], WorldModel(),
        [Journal(tmp_path, meta=meta)])
    read = read_meta(tmp_path)
    assert (read.command, read.recording, read.rate, read.source) == (
        "replay", "/r.bag", 2.0, {"kind": "x"})
    assert journaled_run(tmp_path, command="replay").recording == "/r.bag"
    with pytest.raises(JournalError, match="not the journal of a node world"):
        journaled_run(tmp_path, command="node world")
    with pytest.raises(JournalError, match="no journal.sqlite"):
        read_meta(tmp_path / "elsewhere")
