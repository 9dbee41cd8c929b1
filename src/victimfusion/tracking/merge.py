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
of the tracks it changed (assigned or created), found through a k-d tree.
"""

from __future__ import annotations

import itertools
from collections.abc import Iterable

import numpy as np
from scipy.spatial import cKDTree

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

    The agreeing pairs are kept as a graph (track number -> partners since
    when), and a batch's changed tracks find their partners through a k-d
    tree over the table, so a batch costs the tracks it changed, not the
    tracks times the pairs.

    Args:
        config: ``feature_types.<name>.merge``.
        text_match: only tracks with the same text may merge (QR-like types).
    """

    # Below this many rows the changed tracks are compared with every row densely.
    _DENSE_ROWS = 64

    def __init__(self, config: MergeConfig, text_match: bool = False) -> None:
        self.config = config
        self.text_match = text_match
        self._since: dict[tuple[int, int], float] = {}  # (older, younger) -> agreeing since
        self._partners: dict[int, set[int]] = {}  # number -> numbers it agrees with

    def update(
        self, t: TrackTable, changed: Iterable[int], stamp: float
    ) -> tuple[tuple[int, int], ...]:
        """Re-test the pairs of the ``changed`` track numbers; merge those agreeing long enough.

        Returns:
            (kept, absorbed) track numbers, in the order merged.
        """
        numbers = t.number
        if self._partners:  # forget the pairs of deleted tracks
            known = np.fromiter(self._partners, dtype=np.int64, count=len(self._partners))
            for n in known[~np.isin(known, numbers)].tolist():
                self._forget(n)
        rows_of = _row_finder(numbers)
        wanted = sorted({int(n) for n in changed})
        found = rows_of(np.asarray(wanted, dtype=np.int64))
        rows = [r for r in found.tolist() if r >= 0]
        for r, partners in zip(rows, self._agreeing(t, rows), strict=True):
            n = int(numbers[r])
            old = self._partners.get(n, set())
            for m in old - partners:
                self._unlink(n, m)
            for m in partners - old:
                self._link(n, m, stamp)
        wait = self.config.min_duration
        due = sorted(k for k, since in self._since.items() if stamp - since >= wait)
        merged: list[tuple[int, int]] = []
        gone: set[int] = set()
        for a, b in due:
            if a in gone or b in gone:
                continue
            at = rows_of(np.array([a, b], dtype=np.int64)).tolist()
            merge_rows(t, at[0], at[1])
            gone.add(b)
            merged.append((a, b))
        if gone:
            t.keep(~np.isin(t.number, list(gone)))
            for b in gone:
                self._forget(b)
        return tuple(merged)

    def _agreeing(self, t: TrackTable, rows: list[int]) -> list[set[int]]:
        """For each of ``rows``: the numbers of the other tracks it agrees with.

        Agreement is the eq. 4.9 score of the centres, ``d / (r_a + r_b)``, below
        ``max_score``; the k-d tree only proposes the rows within
        ``max_score * (r + the largest radius)``, each then scored exactly.
        """
        if not rows:
            return []
        limit = self.config.max_score
        pos, radius, numbers = t.position, t.radius, t.number
        at = np.asarray(rows, dtype=np.int64)
        if len(t) <= self._DENSE_ROWS:
            counts = np.full(len(at), len(t))
            cand = np.tile(np.arange(len(t)), len(at))
        else:
            reach = limit * (radius[at] + radius.max())
            reach = reach * (1.0 + 1e-9) + 1e-12
            found = cKDTree(pos).query_ball_point(pos[at], reach)
            counts = np.array([len(c) for c in found])
            cand = np.fromiter(itertools.chain.from_iterable(found), dtype=np.int64,
                               count=int(counts.sum()))
        owner = np.repeat(at, counts)  # the changed row of each candidate pair
        d = np.linalg.norm(pos[cand] - pos[owner], axis=1)
        with np.errstate(divide="ignore", invalid="ignore"):  # radii 0: never agree
            agree = (d / (radius[cand] + radius[owner]) < limit) & (cand != owner)
        if self.text_match:
            agree &= t.text[cand] == t.text[owner]
        which = np.repeat(np.arange(len(at)), counts)[agree]
        partners = numbers[cand[agree]]
        ends = np.searchsorted(which, np.arange(len(at)), side="right")
        out, start = [], 0
        for end in ends.tolist():
            out.append(set(partners[start:end].tolist()))
            start = end
        return out

    def _link(self, n: int, m: int, stamp: float) -> None:
        self._since.setdefault((min(n, m), max(n, m)), stamp)
        self._partners.setdefault(n, set()).add(m)
        self._partners.setdefault(m, set()).add(n)

    def _unlink(self, n: int, m: int) -> None:
        self._since.pop((min(n, m), max(n, m)), None)
        for a, b in ((n, m), (m, n)):
            mine = self._partners.get(a)
            if mine is not None:
                mine.discard(b)
                if not mine:
                    del self._partners[a]

    def _forget(self, n: int) -> None:
        for m in list(self._partners.get(n, ())):
            self._unlink(n, m)


def _row_finder(numbers: np.ndarray):
    """numbers -> rows (-1 where absent): a binary search while the table is in number order
    (rows are appended with rising numbers and deleted in place), else a dict."""
    if len(numbers) < 2 or bool((np.diff(numbers) > 0).all()):

        def find(wanted: np.ndarray) -> np.ndarray:
            at = np.minimum(np.searchsorted(numbers, wanted), max(len(numbers) - 1, 0))
            if not len(numbers):
                return np.full(len(wanted), -1, dtype=np.int64)
            return np.where(numbers[at] == wanted, at, -1)

        return find
    row_of = {int(n): i for i, n in enumerate(numbers.tolist())}
    return lambda wanted: np.array([row_of.get(int(n), -1) for n in wanted], dtype=np.int64)
