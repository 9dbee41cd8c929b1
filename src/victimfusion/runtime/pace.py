"""Pacing a stream at (a multiple of) real time, from the stamps inside its messages.

The core has no clock (DESIGN.md): a replay runs as fast as the CPU allows.
An operator who watches a simulated or recorded mission wants it at the pace
it happened, so :func:`paced` holds each input back until its stamp is due::

    for item in paced(JsonlSource(path), rate=1.0):  # 1.0 = real time, 10.0 = ten times
        ...

:class:`Pacer` is the clock arithmetic alone, so a source that must do
something else while it waits (:func:`victimfusion.runtime.merge.with_operator`
takes the operator's messages) uses the same rule.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterable, Iterator
from typing import Any

from .loop import Input

__all__ = ["Pacer", "input_stamp", "paced"]


def input_stamp(item: Input) -> float | None:
    """The stamp of an input's message (a dict or a message object), or None."""
    message: Any = item.message
    if message is None:
        return None
    stamp = message.get("stamp") if isinstance(message, dict) else getattr(message, "stamp", None)
    if isinstance(stamp, bool) or not isinstance(stamp, int | float):
        return None
    return float(stamp)


class Pacer:
    """When a stamp is due: the first stamp starts the clock, later ones follow at ``rate``.

    Args:
        rate: Stream seconds per wall-clock second (1.0 real time, 10.0 ten
            times faster); must be positive.
        clock: A monotonic clock in seconds (``time.monotonic``).

    Raises:
        ValueError: ``rate`` is not positive.

    A stamp earlier than the latest one is due at once (the stream is never
    held back by going backwards), and so is every stamp when the consumer
    has fallen behind.
    """

    def __init__(self, rate: float, clock: Callable[[], float] = time.monotonic) -> None:
        if not rate > 0.0:
            raise ValueError(f"rate = {rate!r}: must be a positive number (1.0 is real time)")
        self.rate = float(rate)
        self.clock = clock
        self._start: tuple[float, float] | None = None  # (stamp, wall) of the first stamp

    def delay(self, stamp: float | None) -> float:
        """Seconds to wait before the input with ``stamp`` is due (0 when due or unstamped)."""
        if stamp is None:
            return 0.0
        now = self.clock()
        if self._start is None:
            self._start = (stamp, now)
            return 0.0
        stamp0, wall0 = self._start
        return max(0.0, wall0 + (stamp - stamp0) / self.rate - now)


def paced(
    source: Iterable[Input],
    rate: float | None,
    sleep: Callable[[float], None] = time.sleep,
    clock: Callable[[], float] = time.monotonic,
) -> Iterator[Input]:
    """Yield the inputs of ``source``, each when its stamp is due at ``rate`` (None: at once).

    Raises:
        ValueError: ``rate`` is not positive.
    """
    if rate is None:
        yield from source
        return
    pacer = Pacer(rate, clock)
    for item in source:
        wait = pacer.delay(input_stamp(item))
        if wait > 0.0:
            sleep(wait)
        yield item
