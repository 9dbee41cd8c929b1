"""The operator as a source: messages from another thread, merged into the one loop.

The loop (:func:`~victimfusion.runtime.loop.run`) is single-threaded and pulls
from one source. A console's web server runs in its own thread; it hands the
operator's Verification messages to an :class:`OperatorInbox` and waits for
their results::

    inbox = OperatorInbox()
    run(with_operator(source, inbox, rate=1.0), world, [journal, console, inbox.replies])

    # in the server's thread:
    update = inbox.submit({"stamp": 12.0, "verification": {...}}).result(timeout=5)

:func:`with_operator` yields the operator's messages between the source's
inputs, also while a paced source waits for its next stamp and after the
source is exhausted, until the inbox is closed. The result of each one (the
:class:`~victimfusion.world.Update` with the new verification id, or the
:class:`~victimfusion.errors.MessageError` that rejected it) comes back through
:attr:`OperatorInbox.replies`, a sink; put it after the journal, so a
verification is on disk before the operator is told it was taken.
"""

from __future__ import annotations

import itertools
import queue
import threading
from collections.abc import Callable, Iterable, Iterator, Mapping
from concurrent.futures import Future
from typing import Any

from ..errors import MessageError, VictimFusionError
from ..world import Update, WorldModel
from .loop import Input, RunStats, Sink
from .pacing import Pacer, input_stamp

__all__ = [
    "OPERATOR_WHERE",
    "InboxClosed",
    "MergedSource",
    "OperatorInbox",
    "decision_reply",
    "with_operator",
]

#: ``where`` of the operator's inputs: ``operator#1``, ``operator#2``, ...
OPERATOR_WHERE = "operator#"


class InboxClosed(VictimFusionError):
    """The run has ended: the operator's message was not taken."""


def decision_reply(update: Update, objects: Iterable[Any] | None = None) -> dict[str, Any]:
    """The one answer to an operator's decision, at every door (console, bus, team station):
    ``{"ok": true, "kind", "id", "stamp", "objects"}`` with the objects that hold the
    verification track (``objects``: those to look in; default the update's)."""
    found = update.objects if objects is None else objects
    return {
        "ok": True,
        "kind": update.kind,
        "id": update.track_id,
        "stamp": update.stamp,
        "objects": [{"id": o.id, "type": o.type, "tracks": list(o.tracks)}
                    for o in found or () if update.track_id in o.tracks],
    }


class OperatorInbox:
    """A thread-safe queue of the operator's messages and the futures of their results.

    Args:
        resolve: Turns what the operator sent (a map point of the console's map, an
            object id) into the message the world model takes; called as the run takes
            each message (:meth:`get`), not by the web server. None: taken as sent.

    Attributes:
        replies: The sink that resolves the futures (add it to the loop's sinks).
    """

    def __init__(self, resolve: Callable[[dict[str, Any]], dict[str, Any]] | None = None) -> None:
        self.resolve = resolve
        self._queue: queue.Queue[Input] = queue.Queue()
        self._pending: dict[str, Future[Update]] = {}
        self._lock = threading.Lock()
        self._numbers = itertools.count(1)
        self._closed = threading.Event()
        self.replies = _Replies(self)

    @property
    def closed(self) -> bool:
        """Whether :meth:`close` was called (the merged source ends once it is empty)."""
        return self._closed.is_set()

    def submit(self, message: Mapping[str, Any]) -> Future[Update]:
        """Queue one message for the loop; thread-safe.

        Returns:
            A future that gets the :class:`Update` when the world model took the
            message, or a :class:`MessageError` when it rejected it.

        Raises:
            InboxClosed: the run has ended.
        """
        future: Future[Update] = Future()
        with self._lock:
            if self._closed.is_set():
                raise InboxClosed("the run has ended; the message was not taken")
            where = f"{OPERATOR_WHERE}{next(self._numbers)}"
            self._pending[where] = future
            self._queue.put(Input(where, message=dict(message)))
        return future

    def get(self, timeout: float | None) -> Input | None:
        """The next message, waiting at most ``timeout`` seconds (0: do not wait); None if none."""
        try:
            if timeout is not None and timeout <= 0.0:
                item = self._queue.get_nowait()
            else:
                item = self._queue.get(timeout=timeout)
        except queue.Empty:
            return None
        if self.resolve is not None and isinstance(item.message, dict):
            item = Input(item.where, message=self.resolve(item.message))
        return item

    def close(self) -> None:
        """No more messages: the merged source ends when the queue is empty."""
        with self._lock:
            self._closed.set()

    def _resolve(self, where: str, update: Update | None, error: str | None) -> None:
        with self._lock:
            future = self._pending.pop(where, None)
        if future is None or future.done():  # e.g. cancelled by its caller
            return
        if error is not None:
            future.set_exception(MessageError(error))
        else:
            assert update is not None
            future.set_result(update)

    def _fail_pending(self) -> None:
        with self._lock:
            self._closed.set()
            pending, self._pending = self._pending, {}
        while self.get(0.0) is not None:
            pass
        for future in pending.values():
            if not future.done():
                future.set_exception(InboxClosed("the run ended before the message was handled"))


class _Replies(Sink):
    def __init__(self, inbox: OperatorInbox) -> None:
        self.inbox = inbox

    def update(self, item: Input | None, update: Update) -> None:
        if item is not None and item.where.startswith(OPERATOR_WHERE):
            self.inbox._resolve(item.where, update, None)

    def skipped(self, item: Input, reason: str) -> None:
        if item.where.startswith(OPERATOR_WHERE):
            self.inbox._resolve(item.where, None, reason)

    def finish(self, world: WorldModel, stats: RunStats) -> None:
        self.inbox._fail_pending()


class MergedSource:
    """The iterator :func:`with_operator` returns; counts the source's inputs it yielded.

    Attributes:
        position: How many inputs of the source have been yielded (plus ``start``),
            so a restart can skip them (:mod:`victimfusion.runtime.journal`).
        source_done: Whether the source is exhausted.
    """

    def __init__(
        self,
        source: Iterable[Input],
        inbox: OperatorInbox,
        rate: float | None,
        start: int,
        poll_seconds: float,
        on_source_done: Callable[[], None] | None = None,
    ) -> None:
        self.source = source
        self.inbox = inbox
        self.pacer = Pacer(rate) if rate is not None else None
        self.position = start
        self.source_done = False
        self.poll_seconds = poll_seconds
        self.on_source_done = on_source_done

    def __iter__(self) -> Iterator[Input]:
        inbox = self.inbox
        for item in self.source:
            while (op := inbox.get(0.0)) is not None:
                yield op
            if self.pacer is not None:
                while (wait := self.pacer.delay(input_stamp(item))) > 0.0:
                    op = inbox.get(min(wait, self.poll_seconds))  # wakes at once for the operator
                    if op is not None:
                        yield op
            self.position += 1
            yield item
        self.source_done = True
        if self.on_source_done is not None:
            self.on_source_done()
        while True:  # the source is done; the operator may still verify
            op = inbox.get(self.poll_seconds)
            if op is not None:
                yield op
            elif inbox.closed:
                return


def with_operator(
    source: Iterable[Input],
    inbox: OperatorInbox,
    rate: float | None = None,
    start: int = 0,
    poll_seconds: float = 0.1,
    on_source_done: Callable[[], None] | None = None,
) -> MergedSource:
    """Merge the operator's messages into ``source``, optionally paced at ``rate`` x real time.

    Args:
        source: The inputs of the mission (JSONL, simulator, recording).
        inbox: Where the operator's messages arrive.
        rate: Stream seconds per wall-clock second, or None for as fast as possible.
        start: The source position of its first input (inputs skipped on a restart).
        poll_seconds: How often the closed flag is checked while nothing arrives.
        on_source_done: Called once when the source is exhausted.

    Returns:
        An iterable of inputs that ends after the source when ``inbox`` is closed.

    Raises:
        ConfigError: ``rate`` is not a finite number > 0.
    """
    return MergedSource(source, inbox, rate, start, poll_seconds, on_source_done)
