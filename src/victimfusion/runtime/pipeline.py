"""One pipeline behind every door: source -> stages -> world model -> sinks (DESIGN.md).

    with Recording("run.bag") as rec:
        pipeline = Pipeline.for_recording(rec, config)
        pipeline.sinks.append(ResultFiles(out_dir))
        stats = pipeline.run()

A :class:`Pipeline` holds what a run is made of, and :meth:`Pipeline.run`
feeds it through the one loop (:func:`victimfusion.runtime.loop.run`):

* the **source**: an iterable of :class:`~.loop.Input` with typed events
  (:mod:`.events`): a recording (:class:`~.recording.RecordingSource`), a JSON-lines
  stream (:class:`~.jsonl.JsonlSource`), the simulators, the bus;
* the **stages**: functions from inputs to inputs, in order; the
  :class:`~.detect_stage.DetectorStage` turns Frame and Sample events into
  FeatureBatch messages;
* the **feeds**: wrappers applied after the stages (the operator console merges
  its verifications in, the journal's inputs come first on a resume);
* the **world model** (with its occlusion test) and the **sinks**, called in order;
* ``rate``: played at this multiple of stream time (None: as fast as possible).

The builders (:meth:`Pipeline.for_recording`, :meth:`Pipeline.for_stream`) make
the pieces every command shares; a command adds its sinks and runs it. The
journal's meta of a run (:mod:`.journal`) is read here too: :func:`read_meta`
is the one reader of it, in one shape (:class:`RunMeta`).
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..config import Config
from ..errors import ConfigError
from ..world import WorldModel
from .detect_stage import DetectorStage, Sensor
from .events import Annotated, MapUpdate, Progress, Transforms
from .loop import Input, RunStats, Sink, run
from .pacing import paced

__all__ = [
    "Annotated",
    "DetectorStage",
    "MapUpdate",
    "Pipeline",
    "Progress",
    "RunMeta",
    "Sensor",
    "Stage",
    "Transforms",
    "config_document",
    "config_from_meta",
    "journaled_run",
    "read_meta",
    "run_config",
]

#: A stage: inputs in, inputs out (a generator over the stream).
Stage = Callable[[Iterable[Input]], Iterable[Input]]


@dataclass
class Pipeline:
    """What a run is made of (see the module); :meth:`run` runs it once.

    Attributes:
        source: The inputs, from their beginning.
        world: The world model.
        stages: Input transforms, in order (the detector stage).
        feeds: Wrappers after the stages and the pacing (the console's merge).
        sinks: Result consumers, called in order.
        rate: Stream seconds per wall-clock second; None: as fast as possible.
        report: Gets one line per skipped input or warning.
        should_stop: Polled after each input; True ends the run (outputs written).
        detector_stage: The detector stage among ``stages`` (its counts), if any.
        console: The operator console's session (:meth:`with_console`), if any.
    """

    source: Iterable[Input]
    world: WorldModel
    stages: list[Stage] = field(default_factory=list)
    feeds: list[Stage] = field(default_factory=list)
    sinks: list[Sink] = field(default_factory=list)
    rate: float | None = None
    report: Callable[[str], None] | None = None
    should_stop: Callable[[], bool] | None = None
    detector_stage: DetectorStage | None = None
    console: Any = None
    console_total: int | None = None
    console_unit: str = "messages"

    # ---------------------------------------------------------------- builders
    @classmethod
    def for_recording(cls, recording: Any, config: Config, annotate: bool = False,
                      **options: Any) -> Pipeline:
        """A recording (an open :class:`~.recording.Recording`) through the config's
        detectors into a world model with the recording's map as its occlusion test.

        Args:
            recording: The open recording.
            config: The config (its ``sensors``, ``detectors``, ``map``).
            annotate: The detector stage adds the annotated images (image sinks).
            options: More :class:`Pipeline` fields (``sinks``, ``rate``, ``report``).

        Raises:
            RecordingError: no configured topic is in the recording.
            ConfigError: invalid detector settings.
        """
        from .recording import RecordingSource

        source = RecordingSource(recording, config)
        stage = DetectorStage.from_config(config, source.sensors, annotate=annotate)
        world = WorldModel(config, occlusion=source.occlusion)
        return cls(source, world, stages=[stage], detector_stage=stage, **options)

    @classmethod
    def for_stream(cls, source: Iterable[Input], config: Config | None = None,
                   world: WorldModel | None = None, occlusion: Any = None,
                   **options: Any) -> Pipeline:
        """Messages (a JSON-lines stream, a simulation) into a world model.

        Args:
            source: The inputs.
            config: The world model's config (None: ``world``'s, or the default).
            world: The world model; None: a new one of ``config``, with ``occlusion``
                (None: the config's map, as :meth:`WorldModel.from_config`).
            options: More :class:`Pipeline` fields.

        Raises:
            VictimFusionError: the config's map cannot be loaded.
        """
        if world is None:
            if occlusion is not None:
                world = WorldModel(config, occlusion=occlusion)
            else:
                world = WorldModel.from_config(config)
        return cls(source, world, **options)

    # -------------------------------------------------------------- composing
    def write_to(self, out_dir: str | Path, checkpoint_every: float | None = None,
                 features: str | None = "features.jsonl") -> Pipeline:
        """Add the run folder's sinks: ``features`` (the accepted batches; None: not
        written), then tracks.json, objects.json and manifest.json (:class:`ResultFiles`,
        also every ``checkpoint_every`` seconds of stream time)."""
        from .files import ResultFiles
        from .jsonl import JsonlWriter

        if features is not None:
            self.sinks.append(JsonlWriter(Path(out_dir) / features))
        self.sinks.append(ResultFiles(out_dir, checkpoint_every=checkpoint_every))
        return self

    def with_console(self, session: Any, total: int | None = None,
                     unit: str = "messages") -> Pipeline:
        """The operator console on this run (a :class:`~victimfusion.console.session.
        ConsoleSession`): its verifications merged in after the stages, at its own rate
        (the journal's inputs first on a resume); its sinks (the page, the journal)
        after this pipeline's. ``total`` and ``unit`` are for its progress line."""
        self.console, self.console_total, self.console_unit = session, total, unit
        self.rate = None  # the session paces the stream (its options.rate)
        return self

    # ----------------------------------------------------------------- running
    def inputs(self) -> Iterable[Input]:
        """The source through the stages, paced, then through the feeds (and the console)."""
        items: Iterable[Input] = self.source
        for stage in self.stages:
            items = stage(items)
        items = paced(items, self.rate)
        for feed in self.feeds:
            items = feed(items)
        if self.console is not None:
            items = self.console.source(items, total=self.console_total,
                                        unit=self.console_unit)
        return items

    def all_sinks(self) -> list[Sink]:
        """The sinks, then the console's (when there is one)."""
        return [*self.sinks, *(self.console.sinks() if self.console is not None else ())]

    def run(self) -> RunStats:
        """Feed every input through the world model to the sinks (:func:`.loop.run`)."""
        return run(self.inputs(), self.world, self.all_sinks(), report=self.report,
                   should_stop=self.should_stop)


# ------------------------------------------------------------------ run meta


def config_document(config: Config) -> dict[str, Any]:
    """The config as a journal's meta keeps it (a map file by its absolute path)."""
    document = config.model_dump(mode="json")
    if (document.get("map") or {}).get("file"):
        document["map"]["file"] = str(Path(document["map"]["file"]).resolve())
    return document


def config_from_meta(meta: Mapping[str, Any], run_dir: str | Path) -> Config:
    """The config a journaled run used (stored in its meta), else the built-in default.

    A relative ``map.file`` is relative to the run folder (the simulator saves
    its world there as ``map.yaml``).

    Raises:
        ConfigError: the stored config is not valid.
    """
    from ..config import load_config

    document = meta.get("config")
    if document is None:
        return load_config()
    try:
        config = Config.model_validate({k: v for k, v in document.items() if k != "inherit"})
    except ValueError as exc:  # pydantic's ValidationError
        raise ConfigError(f"{run_dir}: the journal's config is not valid: {exc}") from None
    if config.map.file is not None and not Path(config.map.file).is_absolute():
        new_map = config.map.model_copy(update={"file": str(Path(run_dir) / config.map.file)})
        config = config.model_copy(update={"map": new_map})
    return config


@dataclass(frozen=True)
class RunMeta:
    """What a journaled run was (its ``meta`` in the journal), in one shape.

    Attributes:
        run_dir: The run folder.
        command: The command that made it (``replay``, ``node world``, ``live``);
            None for the console's own runs (a scenario or a stream).
        source: The source's kind and place (``{"kind": "bus"}``, ``{"kind": "jsonl",
            "path": ...}``, ``{"kind": "scenario", "name": ..., "seed": ...}``).
        recording: The recording a replay played (None: not a replay).
        rate: The rate it played at (None: as fast as possible, or not said).
        user_config: The config file the user gave (None: none).
        raw: The whole meta document (``config`` among it).
    """

    run_dir: Path
    command: str | None
    source: dict[str, Any]
    recording: str | None
    rate: float | None
    user_config: str | None
    raw: dict[str, Any]

    @property
    def kind(self) -> str | None:
        """The command, else the source's kind (for messages)."""
        return self.command or self.source.get("kind")

    @property
    def has_config(self) -> bool:
        return isinstance(self.raw.get("config"), dict)

    def config(self) -> Config:
        """The config the run used (the built-in default when the meta holds none).

        Raises:
            ConfigError: the stored config is not valid today.
        """
        return config_from_meta(self.raw, self.run_dir)


def read_meta(run_dir: str | Path) -> RunMeta:
    """The meta of the journaled run in ``run_dir``, in its one shape (the one reader of it).

    Raises:
        JournalError: no journal there, or one that cannot be read.
    """
    from .journal import stored_meta

    run_dir = Path(run_dir)
    raw = stored_meta(run_dir)
    source = raw.get("source") if isinstance(raw.get("source"), dict) else {}
    rate = raw.get("rate")
    return RunMeta(
        run_dir=run_dir,
        command=raw.get("command"),
        source=dict(source),
        recording=raw.get("recording"),
        rate=float(rate) if isinstance(rate, (int, float)) and not isinstance(rate, bool)
        else None,
        user_config=raw.get("user_config"),
        raw=raw,
    )


def journaled_run(run_dir: str | Path, command: str | None = None,
                  kind: str | None = None) -> RunMeta:
    """What the journaled run in ``run_dir`` was, to resume or export it (:func:`read_meta`).

    Args:
        run_dir: The run folder (with its journal).
        command: Require the run to be of this command (``replay``, ``node world``).
        kind: Require its source to be of this kind (``bus``).

    Raises:
        JournalError: no journal there, one that cannot be read, or the journal
            of another command or source than required.
    """
    from .journal import JournalError

    meta = read_meta(run_dir)
    if (command is not None and meta.command != command) or (
            kind is not None and meta.source.get("kind") != kind):
        raise JournalError(
            f"{run_dir}: not the journal of a {command or kind} (it is of {meta.kind!r}); "
            "resume it with the command that made it")
    return meta


def run_config(run_dir: str | Path) -> Config:
    """The config of the journaled run in ``run_dir`` (its meta's config).

    Raises:
        JournalError: no readable journal; ConfigError: its config is not valid.
    """
    return read_meta(run_dir).config()
