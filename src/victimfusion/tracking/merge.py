"""Track merging: same-type tracks that keep agreeing become the older one (not in the thesis).

A feature whose noise beats the new-track gate (eq. 4.9 score above
``new_track_score``) starts a second track beside the first; both then take
features alternately, converge on the same place and live on, and the fusion
makes two objects (two victims) of one face. Two tracks *agree* while the
eq. 4.9 score of their centres, ``d / (r_a + r_b)``, is below
``merge.max_score``: each lies within the other's extent, its own measure of
uncertainty (4.3.1). After ``merge.min_duration`` stream seconds of
agreement the younger track is merged into the older (:func:`merge_rows`).

Agreement only changes when a track moves, so each batch re-tests the pairs
of the tracks it changed (assigned or created) against all others.
"""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np

from ..config import MergeConfig
from .table import TrackTable


def merge_rows(t: TrackTable, keep: int, gone: int) -> None:
    """Fold row ``gone`` into row ``keep`` (the caller deletes ``gone``).

    Position and radius are the feature-count weighted means (as the mean
    estimator of eq. 4.10/4.11 over both tracks' features); ``n_features``
    add up; ``n_visible`` is the larger (both tracks were in view of the same
    frames), and at least ``n_features``; the probability is the larger (the
    stronger track's evidence, eq. 4.19 in log-odds; adding log-odds would
    count the same frames twice);
    the Kalman variance the smaller; the stamps span both.
    """
    na, nb = float(t.n_features[keep]), float(t.n_features[gone])
    w = nb / (na + nb)
    t.position[keep] = (1.0 - w) * t.position[keep] + w * t.position[gone]
    t.radius[keep] = (1.0 - w) * t.radius[keep] + w * t.radius[gone]
    t.n_features[keep] += t.n_features[gone]
    t.n_visible[keep] = max(t.n_visible[keep], t.n_visible[gone], t.n_features[keep])
    if t.log_odds[gone] > t.log_odds[keep]:
        t.log_odds[keep] = t.log_odds[gone]
        t.probability[keep] = t.probability[gone]
    t.kalman_variance[keep] = np.minimum(t.kalman_variance[keep], t.kalman_variance[gone])
    t.first_stamp[keep] = min(t.first_stamp[keep], t.first_stamp[gone])
    t.last_stamp[keep] = max(t.last_stamp[keep], t.last_stamp[gone])


class TrackMerger:
    """The agreement state of one tracker's track pairs, and the merges it triggers.

    Args:
        config: ``feature_types.<name>.merge``.
        text_match: only tracks with the same text may merge (QR-like types).
    """

    def __init__(self, config: MergeConfig, text_match: bool = False) -> None:
        self.config = config
        self.text_match = text_match
        self._since: dict[tuple[int, int], float] = {}  # (older, younger) -> agreeing since

    def update(
        self, t: TrackTable, changed: Iterable[int], stamp: float
    ) -> tuple[tuple[int, int], ...]:
        """Re-test the pairs of the ``changed`` track numbers; merge those agreeing long enough.

        Returns:
            (kept, absorbed) track numbers, in the order merged.
        """
        numbers = t.number
        alive = set(numbers.tolist())
        self._since = {k: v for k, v in self._since.items() if k[0] in alive and k[1] in alive}
        row_of = {int(n): i for i, n in enumerate(numbers.tolist())}
        for n in changed:
            r = row_of.get(int(n))
            if r is None:
                continue
            d = np.linalg.norm(t.position - t.position[r], axis=1)
            score = d / (t.radius + t.radius[r])
            agree = score < self.config.max_score
            agree[r] = False
            if self.text_match:
                agree &= np.array([x == t.text[r] for x in t.text], dtype=bool)
            n = int(n)
            partners = {int(m) for m in numbers[agree].tolist()}
            for key in [k for k in self._since if n in k]:
                if (key[0] if key[1] == n else key[1]) not in partners:
                    del self._since[key]
            for m in partners:
                self._since.setdefault((min(n, m), max(n, m)), stamp)
        wait = self.config.min_duration
        due = sorted(k for k, since in self._since.items() if stamp - since >= wait)
        merged: list[tuple[int, int]] = []
        gone: set[int] = set()
        for a, b in due:
            if a in gone or b in gone:
                continue
            merge_rows(t, row_of[a], row_of[b])
            gone.add(b)
            merged.append((a, b))
        if gone:
            t.keep(~np.isin(t.number, list(gone)))
            self._since = {k: v for k, v in self._since.items() if not (set(k) & gone)}
        return tuple(merged)
