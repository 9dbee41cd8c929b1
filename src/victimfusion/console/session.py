"""One console for one run: the web server, its state, the journal and the operator's inbox.

A command adds the console to its run in two lines::

    with ConsoleSession(run_dir, config, options, meta=...) as console:
        run(console.source(inputs), world, [*sinks, *console.sinks()], report=say)

:meth:`ConsoleSession.source` merges the operator's verifications into the
inputs (paced at ``options.rate``) and, for a resumed run, replays the journal
first and skips the inputs the journaled run had already taken.
"""

from __future__ import annotations

import dataclasses
import itertools
import threading
import time
from collections.abc import Callable, Iterable, Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..config import Config
from ..geometry.grid import OccupancyGrid
from ..runtime.events import MapUpdate, Progress
from ..runtime.journal import RunJournal, restore_world, resume_position
from ..runtime.loop import Input, Sink
from ..runtime.merge import MergedSource, OperatorInbox, with_operator
from ..world import WorldModel
from .state import ConsoleState

__all__ = ["ConsoleOptions", "ConsoleSession", "LOOPBACK_HOSTS"]

LOOPBACK_HOSTS = ("127.0.0.1", "::1", "localhost")


@dataclass(frozen=True)
class ConsoleOptions:
    """How the console serves.

    Attributes:
        host: Address to bind; anything but loopback must be asked for explicitly.
        port: TCP port (0: a free one).
        public_read: Reads without the token (changes always need it).
        rate: Pace of the source in stream seconds per second (None: as fast as possible).
        token: The access token (None: a new random one).
        snapshot_every: Journaled messages between snapshots (see ``ConsoleSession``).
    """

    host: str = "127.0.0.1"
    port: int = 8080
    public_read: bool = False
    rate: float | None = 1.0
    token: str | None = None
    snapshot_every: int = 5000


class ConsoleSession:
    """The console of one run (see the module docstring).

    Args:
        run_dir: The run folder (journal.sqlite, export/).
        config: The world model's config (colours, verification types).
        options: Where and how to serve.
        meta: What the run was started with, for ``--resume`` (stored in the journal).
        grid: The map to show, if any.
        resume: Replay the run folder's journal first and go on from there.
        say: Gets user-facing lines (the URL, "the stream has ended").
        snapshot_every: Journaled messages between snapshots of the state
            (None: ``options.snapshot_every``).

    Raises:
        JournalError: a resume without a journal, or a new run into a folder with one.
        DamagedJournalError: a resume of a journal with a damaged entry (named, with the
            last good one: ``--resume-to-last-good``).
        OSError: the address cannot be bound.
    """

    def __init__(
        self,
        run_dir: str | Path,
        config: Config,
        options: ConsoleOptions | None = None,
        meta: Mapping[str, Any] | None = None,
        grid: OccupancyGrid | None = None,
        resume: bool = False,
        say: Callable[[str], None] | None = None,
        snapshot_every: int | None = None,
    ) -> None:
        from .server import ConsoleServer, create_app, new_token

        self.run_dir = Path(run_dir)
        self.say = say or (lambda line: None)
        self.options = options or ConsoleOptions()
        self.token = self.options.token or new_token()
        self.resume = resume
        self.state = ConsoleState(config, grid)
        # what the operator clicked becomes a Verification as the run takes it
        self.inbox = OperatorInbox(resolve=self.state.operator_message)
        self.merged: MergedSource | None = None
        every = snapshot_every if snapshot_every is not None else self.options.snapshot_every
        # the folder's journal, new or resumed (the same as node world's without a console)
        self.run_journal = RunJournal(
            self.run_dir, config, meta, resume=resume, say=self.say, position=self._position,
            snapshot_every=every, extra=self.state.save, load_extra=self.state.load)
        self.journal = self.run_journal.journal
        self.snapshots = self.run_journal.snapshots
        if resume:  # the page shows the restored state from its first request on
            if self.run_journal.saved is not None:
                from ..config import MapConfig

                _, saved_state, extra = self.run_journal.saved
                if extra is not None:
                    self.state.load(extra)
                shown = WorldModel(config.model_copy(update={"map": MapConfig()}))
                restore_world(shown, saved_state)
                self.state.show_world(shown)
            taken = resume_position(self.run_dir)
            if taken:
                self.state.set_catching_up((0, taken))
        loopback = self.options.host in LOOPBACK_HOSTS
        self.app = create_app(
            self.state,
            self.inbox,
            self.token,
            self.options.public_read,
            export=self.export,
            allowed_hosts=list(LOOPBACK_HOSTS) if loopback else None,
        )
        self.server = ConsoleServer(self.app, self.options.host, self.options.port)

    @property
    def url(self) -> str:
        """``http://127.0.0.1:8080/?token=...``: what the operator opens."""
        host = self.options.host
        host = f"[{host}]" if ":" in host else host
        return f"http://{host}:{self.server.port}/?token={self.token}"

    def _position(self) -> int | None:
        return None if self.merged is None else self.merged.position

    def source(
        self, inputs: Iterable[Input], total: int | None = None, unit: str = "messages"
    ) -> Iterable[Input]:
        """The run's inputs with the operator's merged in (journal replay first on a resume).

        Args:
            inputs: The mission's inputs, from their beginning (a resume skips
                those the journal says were taken).
            total: How many inputs there are, for the progress line, if known.
            unit: What they are (``batches``).
        """
        start = resume_position(self.run_dir) if self.resume else 0
        live: Iterable[Input] = _skip(inputs, start, self.state)
        live = _with_progress(live, start, total, unit)
        self.merged = with_operator(
            live, self.inbox, self.options.rate, start=start, on_source_done=self._source_done
        )
        self.state.source_done = lambda: self.merged is not None and self.merged.source_done
        if not self.resume:
            return self.merged
        return itertools.chain(self.run_journal.resumed_inputs(), self.merged)

    def resumed_inputs(self) -> Iterable[Input]:
        """On a resume of a run whose source this session does not build (the bus): the
        journal's inputs after the latest snapshot that loads (which :meth:`sinks` gives the
        world model at its start), to take before the source's new inputs."""
        return self.run_journal.resumed_inputs()

    def feed(
        self,
        put: Callable[[Input], None],
        stop: threading.Event,
        nodes: Callable[[], Mapping[str, Mapping[str, Any]]] | None = None,
        every_s: float = 0.1,
        status_every_s: float = 1.0,
    ) -> threading.Thread:
        """Hand the operator's inputs to a source this session does not build (the bus).

        The world model of ``victimfusion live`` / ``node world`` reads its own
        inbox (:meth:`victimfusion.bus.nodes.WorldNode.submit`); a thread moves
        each verification from the page there, until ``stop`` or :meth:`close`.
        The replies come back as always, through :meth:`sinks`.

        Args:
            put: Takes one operator input (``where = operator#N``).
            stop: Ends the thread.
            nodes: The bus's status lines (``StatusBoard.snapshot``) for the page;
                it is redrawn every ``status_every_s`` so a stale node shows.
            every_s: How long one wait for the page lasts.
            status_every_s: Seconds between status redraws.

        Returns:
            The started (daemon) thread.
        """
        self.state.nodes_status = nodes

        def pump() -> None:
            shown = time.monotonic()
            while not stop.is_set() and not self.inbox.closed:
                item = self.inbox.get(every_s)
                if item is not None:
                    put(item)
                if nodes is not None and time.monotonic() - shown >= status_every_s:
                    shown = time.monotonic()
                    self.state.touch()

        thread = threading.Thread(target=pump, name="console-feed", daemon=True)
        thread.start()
        return thread

    def _source_done(self) -> None:
        self.say("the stream has ended; the console stays open for verifications (Ctrl-C ends)")

    def sinks(self) -> list[Sink]:
        """Journal (first: a verification is on disk before anyone is told), page, snapshots,
        replies (last)."""
        return [self.run_journal.restore, self.journal, self.state, self.snapshots,
                self.inbox.replies]

    def export(self) -> dict[str, Path]:
        """Write the victims list and map of the current state into ``run_dir/export``."""
        from ..runtime.journal import verification_records
        from .export import victims_list, write_export

        with self.state.lock:
            objects = self.state.object_dicts()
            paths = {k: list(p) for k, p in self.state.paths.items()}
            grid = self.state.grid
        victims = victims_list(objects, verification_records(self.run_dir),
                               self.state.config.operator.confirm)
        return write_export(self.run_dir / "export", victims, grid, paths, str(self.run_dir))

    def close(self) -> None:
        """No more verifications: a finished source ends the run."""
        self.inbox.close()

    def __enter__(self) -> ConsoleSession:
        self.server.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.inbox.close()
        self.server.stop()


def _skip(inputs: Iterable[Input], n: int, state: ConsoleState) -> Iterator[Input]:
    """``inputs`` after the first ``n`` (taken before a restart); the maps among those
    still reach the page (a recording's map comes with its inputs, not from the journal)."""
    iterator = iter(inputs)
    if n:
        state.set_catching_up((0, n))
    for k, item in enumerate(itertools.islice(iterator, n), 1):
        new_map = item.event(MapUpdate)
        if new_map is not None:
            state.data(Input(item.where, events=(new_map,)))
        if k % 20 == 0:
            state.set_catching_up((k, n))
    if n:
        state.set_catching_up(None)
    yield from iterator


def _with_progress(
    inputs: Iterable[Input], start: int, total: int | None, unit: str, every: int = 20
) -> Iterator[Input]:
    """Add a ``Progress(done, total, unit)`` event to every ``every``-th input and the last."""
    done = start
    for item in inputs:
        done += 1
        if done % every == 0 or (total is not None and done >= total):
            item = dataclasses.replace(
                item, events=(*(e for e in item.events if not isinstance(e, Progress)),
                              Progress(done, total, unit)))
        yield item
