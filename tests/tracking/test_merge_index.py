"""The track merger through a k-d tree gives the merges of a loop over every track.

``ReferenceMerger`` is the merger before the spatial index, written as the
module doc says it (each changed track against every row, the pairs in one
dict); the production merger must merge the same pairs at the same stamps
and leave the same table, on tables small (dense path) and large (k-d tree).
"""

from __future__ import annotations

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from victimfusion.config import MergeConfig
from victimfusion.tracking.merge import TrackMerger, merge_rows
from victimfusion.tracking.table import TrackTable


class ReferenceMerger:
    def __init__(self, config, text_match=False):
        self.config = config
        self.text_match = text_match
        self._since = {}

    def update(self, t, changed, stamp):
        numbers = t.number
        alive = set(numbers.tolist())
        self._since = {k: v for k, v in self._since.items() if k[0] in alive and k[1] in alive}
        row_of = {int(n): i for i, n in enumerate(numbers.tolist())}
        for n in changed:
            r = row_of.get(int(n))
            if r is None:
                continue
            d = np.linalg.norm(t.position - t.position[r], axis=1)
            agree = d / (t.radius + t.radius[r]) < self.config.max_score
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
        due = sorted(k for k, s in self._since.items() if stamp - s >= self.config.min_duration)
        merged, gone = [], set()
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


def table(n, rng, side, texts):
    t = TrackTable()
    n_features = rng.integers(1, 10, n)
    log_odds = rng.normal(0.0, 1.0, n)
    t.append(
        number=np.arange(1, n + 1),
        position=rng.uniform(0.0, side, (n, 3)),
        radius=rng.choice([0.0, 0.05, 0.1, 0.3], n),
        n_features=n_features,
        n_visible=n_features.copy(),
        probability=1.0 / (1.0 + np.exp(-log_odds)),
        log_odds=log_odds,
        kalman_variance=rng.uniform(0.0, 1.0, (n, 4)),
        text=np.array([f"c{rng.integers(2)}" if texts else None for _ in range(n)], dtype=object),
        first_stamp=np.zeros(n),
        last_stamp=np.zeros(n),
    )
    return t


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    st.integers(0, 10_000),
    st.sampled_from([5, 40, 150]),
    st.sampled_from([0.5, 2.0]),
    st.booleans(),
    st.sampled_from([0.5, 1.0, 1.5]),
)
def test_the_indexed_merger_merges_what_the_loop_over_every_track_merges(
    seed, n, side, texts, max_score
):
    rng = np.random.default_rng(seed)
    config = MergeConfig(max_score=max_score, min_duration=0.5)
    ours, theirs = table(n, rng, side, texts), None
    theirs = ours.copy()
    fast, slow = TrackMerger(config, texts), ReferenceMerger(config, texts)
    for step in range(12):
        stamp = 0.2 * step
        if len(ours) and rng.random() < 0.3:  # a deletion between batches
            keep = rng.random(len(ours)) > 0.1
            ours.keep(keep)
            theirs.keep(keep.copy())
        if not len(ours):
            break
        changed = rng.choice(ours.number, size=min(len(ours), int(rng.integers(1, 8))))
        moved = np.isin(ours.number, changed)
        shift = rng.normal(0.0, 0.05, (int(moved.sum()), 3))
        ours.position[moved] += shift
        theirs.position[moved] += shift
        wanted = [*changed.tolist(), 10_000]  # a number no row has
        assert fast.update(ours, wanted, stamp) == slow.update(theirs, wanted, stamp)
        assert fast._since == slow._since
        for name in TrackTable._COLUMNS:
            a, b = getattr(ours, name), getattr(theirs, name)
            assert a.tolist() == b.tolist(), name
