"""The one loop from a source through the world model to the sinks (DESIGN.md, "The runtime").

    with JsonlSource("run.jsonl") as source:
        stats = run(source, WorldModel(config), [ResultFiles(out_dir)], report=print)

Every command (``track``, ``run``, ``replay``) feeds its messages through
:func:`run`, so the policy for bad input lives here, once: a piece of input
that is not a valid message is reported with its place (``file:line``,
``recording@stamp topic``), skipped, and the loop goes on; an internal error
on one message skips that message only, so a long replay never loses its
results. At the end (also on Ctrl-C or an error) the world model is flushed
and every sink is finished, so the outputs are written.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from typing import Any, TypeVar

from ..errors import MessageError
from ..world import Update, WorldModel

__all__ = ["Input", "RunStats", "Sink", "run"]

T = TypeVar("T")


@dataclass(frozen=True)
class Input:
    """One piece of a source's stream.

    Attributes:
        where: Where it came from, for reports: ``arena.jsonl:12``,
            ``run.bag@12.300s /camera/color/image_raw``.
        message: A message for the world model (a JSON-like dict, a
            FeatureBatch or a Verification), or None for an events-only piece.
        error: Why this piece could not become a message (it is reported
            and skipped); None when it is fine.
        events: Typed events for the stages and the sinks (:mod:`.events`:
            a Frame or Sample, Transforms, MapUpdate, Progress, Annotated);
            :meth:`event` finds one by type.
        stamp: The stream time of the piece when it has no message (a frame's
            stamp), for pacing and the scene; None: the message's stamp.
        flush: Fuse what changed now (the source ended but the run goes on, e.g. the
            console waits for the operator: what the page shows is the final state).
    """

    where: str
    message: Any = None
    error: str | None = None
    events: tuple[Any, ...] = ()
    stamp: float | None = None
    flush: bool = False

    def event(self, kind: type[T]) -> T | None:
        """The first event of type ``kind`` (a class or a tuple of classes), or None."""
        for event in self.events:
            if isinstance(event, kind):
                return event
        return None


@dataclass
class RunStats:
    """What a run did: counts of input pieces, messages, accepted and skipped ones."""

    items: int = 0
    messages: int = 0
    accepted: int = 0
    skipped: int = 0
    fusions: int = 0
    interrupted: bool = False

    def summary(self) -> str:
        """``1234 messages, 2 skipped``."""
        return f"{self.messages} messages, {self.skipped} skipped"


class Sink:
    """Where the loop's results go. Every method does nothing unless a sink overrides it."""

    def start(self, world: WorldModel) -> None:
        """Called once before the first input."""

    def data(self, item: Input) -> None:
        """An input with ``events`` (images, poses, a map), before its message is handled."""

    def update(self, item: Input | None, update: Update) -> None:
        """A message the world model accepted (``item`` None for the final flush)."""

    def skipped(self, item: Input, reason: str) -> None:
        """An input that was reported and skipped."""

    def finish(self, world: WorldModel, stats: RunStats) -> None:
        """Called once at the end, also after Ctrl-C or an error: write the final outputs."""


def run(
    source: Iterable[Input],
    world: WorldModel,
    sinks: Sequence[Sink] = (),
    report: Callable[[str], None] | None = None,
    should_stop: Callable[[], bool] | None = None,
) -> RunStats:
    """Feed every input of ``source`` through ``world`` to ``sinks``.

    Args:
        source: An iterable of :class:`Input` (a JSONL reader, the simulator,
            a recording, ...).
        world: The world model.
        sinks: Result consumers, called in order.
        report: Gets one line per skipped input or warning
            (``arena.jsonl:12: skipped: ...``); None is silent.
        should_stop: Polled after each input; True ends the loop early (the
            outputs are still written).

    Returns:
        The counts (:class:`RunStats`); ``stats.accepted == 0`` with
        ``stats.items > 0`` means nothing of the input could be used.
    """
    say = report or (lambda line: None)
    stats = RunStats()
    for sink in sinks:
        sink.start(world)
    fusions_before = world.n_fusions
    try:
        for item in source:
            stats.items += 1
            if item.events:
                for sink in sinks:
                    sink.data(item)
            if item.flush:
                flushed = world.flush()
                if flushed.fused:
                    for sink in sinks:
                        sink.update(None, flushed)
            if item.error is not None:
                if item.message is None:
                    stats.messages += 1
                _skip(item, item.error, stats, sinks, say)
            elif item.message is not None:
                stats.messages += 1
                try:
                    update = world.handle(item.message)
                except MessageError as exc:
                    _skip(item, str(exc), stats, sinks, say)
                except Exception as exc:  # a bug must not lose the whole run's results
                    _skip(
                        item,
                        f"internal error (please report it with this input): "
                        f"{type(exc).__name__}: {exc}",
                        stats,
                        sinks,
                        say,
                    )
                else:
                    stats.accepted += 1
                    for warning in update.batch.warnings if update.batch else ():
                        say(f"{item.where}: warning: {warning}")
                    for sink in sinks:
                        sink.update(item, update)
            if should_stop is not None and should_stop():
                stats.interrupted = True
                break
    except KeyboardInterrupt:
        stats.interrupted = True
    finally:
        try:
            _finish(world, sinks, stats, fusions_before)
        except KeyboardInterrupt:
            # A signal that arrived as the stream ended is handled only here: finish
            # once more so the final outputs are written (a second one stops that).
            stats.interrupted = True
            _finish(world, sinks, stats, fusions_before)
    return stats


def _finish(world: WorldModel, sinks: Sequence[Sink], stats: RunStats, fusions_before: int) -> None:
    """Flush the world model and finish every sink (safe to call again after an interrupt)."""
    final = world.flush()
    if final.fused:
        for sink in sinks:
            sink.update(None, final)
    stats.fusions = world.n_fusions - fusions_before
    for sink in sinks:
        sink.finish(world, stats)


def _skip(
    item: Input, reason: str, stats: RunStats, sinks: Sequence[Sink], say: Callable[[str], None]
) -> None:
    stats.skipped += 1
    say(f"{item.where}: skipped: {reason}")
    for sink in sinks:
        sink.skipped(item, reason)
