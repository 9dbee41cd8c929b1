"""Physical attributes of tracks: what the sensor measured besides the place.

A heat feature may carry its blob's temperature (``temperature_c``, the mean
over the blob, and ``temperature_max_c``; eq. 4.5), a face its metric size
(``size_m``). :class:`AttributeStats` keeps, for every track, the mean of each
attribute over the features assigned to it (and the maximum of
``temperature_max_c``), next to the tracker and changed only in the world
model's ``handle`` (as the evidence counter). The default profile's
classification uses them (:func:`victimfusion.classify.attribute_log_likelihood`):
a radiator at 60 C is not a person. The thesis profile ignores them.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence

from .messages import FeatureBatch

#: The attributes a feature may carry, as named in FeatureBatch.
ATTRIBUTES = ("temperature_c", "size_m")


class AttributeStats:
    """Per track: (count, sum) of every attribute its features carried, and the max temperature."""

    def __init__(self) -> None:
        self._sums: dict[str, dict[str, list[float]]] = {}
        self._max_t: dict[str, float] = {}

    def observe(self, batch: FeatureBatch, owners: Sequence[str | None]) -> None:
        """Add the attributes of each feature of ``batch`` to the track it went to."""
        for f, owner in zip(batch.features, owners, strict=True):
            if owner is None:
                continue
            for name in ATTRIBUTES:
                value = getattr(f, name)
                if value is None:
                    continue
                c = self._sums.setdefault(owner, {}).setdefault(name, [0.0, 0.0])
                c[0] += 1.0
                c[1] += float(value)
            if f.temperature_max_c is not None:
                self._max_t[owner] = max(self._max_t.get(owner, -1e9), f.temperature_max_c)

    def of(self, track_id: str) -> dict[str, tuple[int, float]]:
        """attribute -> (number of features that carried it, mean value) for one track."""
        return {
            k: (int(n), s / n) for k, (n, s) in self._sums.get(track_id, {}).items() if n > 0
        }

    def max_temperature(self, track_id: str) -> float | None:
        """The highest ``temperature_max_c`` any feature of the track carried."""
        return self._max_t.get(track_id)

    def merge(self, kept: str, absorbed: str) -> None:
        """Add an absorbed track's attributes to the track it merged into."""
        for name, (n, s) in self._sums.pop(absorbed, {}).items():
            c = self._sums.setdefault(kept, {}).setdefault(name, [0.0, 0.0])
            c[0] += n
            c[1] += s
        t = self._max_t.pop(absorbed, None)
        if t is not None:
            self._max_t[kept] = max(self._max_t.get(kept, t), t)

    def prune(self, live: Iterable[str]) -> None:
        """Forget deleted tracks."""
        keep = set(live)
        for key in [k for k in self._sums if k not in keep]:
            del self._sums[key]
        for key in [k for k in self._max_t if k not in keep]:
            del self._max_t[key]


def object_attributes(
    track_ids: Sequence[str], stats: AttributeStats
) -> dict[str, float]:
    """attribute -> value for one object: each from the object's track that measured it most."""
    best: dict[str, tuple[int, float]] = {}
    for tid in track_ids:
        for name, (n, mean) in stats.of(tid).items():
            if name not in best or n > best[name][0]:
                best[name] = (n, mean)
    return {k: v for k, (_, v) in best.items()}


def attributes_signature(values: Mapping[str, float]) -> tuple:
    """A hashable form (for the object cache)."""
    return tuple(sorted(values.items()))
