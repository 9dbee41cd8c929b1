"""Play a stream at a multiple of its own time (``--rate R``): a source wrapper.

    run(paced(source, rate=1.0), world, sinks)   # as fast as the recording was made

The loop itself has no clock (DESIGN.md: time is the stamp inside messages);
pacing is only for a person watching a live view. :func:`paced` yields the
inputs of ``source`` no earlier than ``(stamp - first stamp) / rate`` seconds
after the first one, so ``rate = 2`` plays twice as fast as real time. An
input without a stamp (a map, a note) passes at once; a stamp that goes
back does not wait. The results are the same as unpaced: only the wall-clock
time differs.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Iterable, Iterator, Mapping
from typing import Any

from ..errors import ConfigError
from .loop import Input

__all__ = ["Pacer", "input_stamp", "paced"]


def input_stamp(item: Input) -> float | None:
    """The stream stamp of an input: its message's ``stamp``, else ``item.stamp``, else None."""
    message = item.message
    stamp: Any = None
    if isinstance(message, Mapping):
        stamp = message.get("stamp")
    elif message is not None:
        stamp = getattr(message, "stamp", None)
    if stamp is None:
        stamp = item.stamp
    if isinstance(stamp, bool) or not isinstance(stamp, (int, float)) or not math.isfinite(stamp):
        return None
    return float(stamp)


class Pacer:
    """When a stamp is due: the first stamp starts the clock, later ones follow at ``rate``.

    Args:
        rate: Stream seconds per wall-clock second (1.0 real time, 10.0 ten
            times faster); a finite number > 0.
        clock: A monotonic clock in seconds (``time.monotonic``).

    Raises:
        ConfigError: ``rate`` is not a finite number > 0.

    A stamp earlier than the latest one is due at once (the stream is never
    held back by going backwards), and so is every stamp when the consumer
    has fallen behind.
    """

    def __init__(self, rate: float, clock: Callable[[], float] = time.monotonic) -> None:
        if (
            isinstance(rate, bool)
            or not isinstance(rate, (int, float))
            or not (math.isfinite(rate) and rate > 0)
        ):
            raise ConfigError(f"rate = {rate!r}: must be a finite number > 0 (1.0 = real time)")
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
    clock: Callable[[], float] = time.monotonic,
    sleep: Callable[[float], None] = time.sleep,
) -> Iterator[Input]:
    """The inputs of ``source``, each held back until its stream time at ``rate`` x real time.

    Args:
        source: Any iterable of :class:`Input`.
        rate: Stream seconds per wall-clock second (1.0 = real time); None
            passes the inputs at once.
        clock: Wall-clock seconds (monotonic); replaceable for tests.
        sleep: Waits that many seconds; replaceable for tests.

    Raises:
        ConfigError: ``rate`` is not None and not a finite number > 0 (at the call).
    """
    if rate is None:
        return iter(source)
    return _paced(source, Pacer(rate, clock), sleep)


def _paced(source: Iterable[Input], pacer: Pacer, sleep: Callable[[float], None]
           ) -> Iterator[Input]:
    for item in source:
        wait = pacer.delay(input_stamp(item))
        if wait > 0:
            sleep(wait)
        yield item
