"""``victimfusion run SCENARIO --sensor-level``: render, detect, track, fuse, evaluate (no I/O).

The sensor-level twin of :func:`victimfusion.sim.runs.run_scenario`: the
stream comes from :class:`~victimfusion.sim.sensor_level.SensorLevelSim`
(rendered frames through the real detectors) and goes through the one
runtime loop (:func:`victimfusion.runtime.run`) into a world model with the
occlusion test of the run's map; the evaluation is the same chapter-6
evaluation, with the ground truth of the arena. The result is a
:class:`~victimfusion.sim.runs.RunOutput`, so ``write_run`` writes the
same run folder (features.jsonl, tracks.json, objects.json, ground_truth.json,
evaluation.json/.md, report.html, map.yaml, config.yaml).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from pathlib import Path

from ..config import Config, load_config
from ..evaluation import evaluate_run
from ..runtime import Input, Sink
from ..runtime.pipeline import Progress
from ..world import Update
from .runs import RunOutput, stopped_at, world_run
from .scenario import Scenario
from .sensor_level import SensorLevelSim

__all__ = ["run_sensor_scenario"]


class _Progress(Sink):
    def __init__(self, progress: Callable[[str, float, float], None]) -> None:
        self.progress = progress
        self.n = 0

    def data(self, item: Input) -> None:
        done = item.event(Progress)
        if done is not None:
            self.n += 1
            if self.n % 10 == 0:
                self.progress("simulation", done.done, done.total or 0.0)

    def update(self, item: Input | None, update: Update) -> None:
        return None


def run_sensor_scenario(
    scenario: Scenario,
    config: Config | None = None,
    seed: int | None = None,
    match_distance: float = 0.5,
    outlier_distance: float = 0.3,
    progress: Callable[[str, float, float], None] | None = None,
    bag_dir: Path | None = None,
    backend: str | None = None,
    sinks: Sequence[Sink] = (),
    rate: float | None = None,
    should_stop: Callable[[], bool] | None = None,
) -> RunOutput:
    """Render ``scenario``'s arena, run the detectors, the world model and the evaluation.

    Args:
        scenario: A scenario with an ``arena:`` section.
        config: The config (its detectors, feature and object types); None: default.
        seed: The noise seed; None: the scenario's.
        match_distance: Metres within which tracks/objects match the ground truth.
        outlier_distance: Features farther than this from every true feature are
            outliers of the noise table.
        progress: ``progress(phase, done, total)``, phase ``simulation`` (simulated seconds).
        bag_dir: Also write the rendered stream as a ROS 2 bag there (needs
            ``victimfusion[ros]``).
        backend: ``numpy`` or ``numba`` ray casting; None: numba if installed.
        sinks: More sinks of the loop (MCAP writer, Foxglove server, ...); the
            stream starts with the arena's map as a ``MapUpdate`` event.
        rate: Feed the loop at ``rate`` x stream time (None: as fast as possible).
        should_stop: Polled after each input (a signal): True ends the run
            there, with the stream up to the last message the world model took.

    Returns:
        A RunOutput; ``sim_seconds`` is the rendering and detector time,
        ``world_seconds`` the rest of the loop (tracking, fusion).

    Raises:
        ScenarioError: no arena or a bad arena; VictimFusionError: the stream
            was rejected (a bug), the bag cannot be written.
    """
    config = config if config is not None else load_config()
    writer = None
    if bag_dir is not None:
        from .bag import RenderedBagWriter

        writer = RenderedBagWriter(bag_dir)
    sim = SensorLevelSim(scenario, config, seed=seed, backend=backend,
                         on_frame=None if writer is None else writer.write)
    loop_sinks: list[Sink] = [] if progress is None else [_Progress(progress)]
    t0 = time.perf_counter()
    try:
        world, stats = world_run(scenario, sim.grid, sim.inputs(), config,
                                 [*loop_sinks, *sinks], rate, should_stop, what="rendered",
                                 warnings_reject=False)
    finally:
        if writer is not None:
            writer.close()
    elapsed = time.perf_counter() - t0
    tracks, objects = world.tracks_document(), world.objects_document()
    result = sim.result()
    if stats.interrupted:
        result = stopped_at(result, stats.messages)
    evaluation = evaluate_run(
        result.messages, result.ground_truth, tracks, objects, config, match_distance,
        outlier_distance,
    )
    evaluation["sensor_level"] = {
        "frames_rendered": sim.n_rendered,
        "render_seconds": round(sim.render_seconds, 3),
        "detector_seconds": round(sim.detect_seconds, 3),
        "backend": sim.backend,
    }
    sim_seconds = sim.render_seconds + sim.detect_seconds
    return RunOutput(result, tracks, objects, evaluation, config, sim_seconds,
                     max(elapsed - sim_seconds, 0.0), interrupted=stats.interrupted)
