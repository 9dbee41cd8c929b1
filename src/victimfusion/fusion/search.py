"""The production object fusion: the same objects as the literal Algorithm 2, fast.

The literal algorithm (:mod:`.literal`) builds every hypothesis and then
takes the best valid one again and again. Because scores never change and a
hypothesis that became invalid never becomes valid again, that is the same as
walking through all hypotheses in increasing (score, track keys) order and
taking each one that is still valid. This module produces them in that order
without building them all, and it is exact:

1. **Best-first search.** Every step of a hypothesis adds a distance or a
   penalty, both >= 0, so a partial hypothesis never scores more than its
   completions. A priority queue of partial hypotheses (popped before complete
   ones of equal score) therefore yields the complete hypotheses in
   increasing order, like uniform-cost search. A partial hypothesis holding a
   non-shared track that an object already holds is dropped: every
   completion of it is invalid.
2. **Bound.** No hypothesis scoring more than a single track alone
   (:meth:`FusionRules.singleton_score`, U) is ever chosen: the chosen one
   must hold a (founding) track in no object, and that track alone is a valid
   hypothesis scoring U. Partial hypotheses above U are never expanded.
3. **Independent clusters.** A hypothesis with score <= U has summed
   distances of at most ``penalty_no_feature * (slots - 1)``; since each
   position so far is a weighted mean of its tracks, no two of its tracks are
   further apart than that. Tracks are split into the connected components of
   "closer than that bound", and each component is fused on its own.
4. **Incremental.** With a :class:`FusionCache`, a cluster whose tracks are
   exactly those of the last cycle reuses that cycle's hypotheses.
"""

from __future__ import annotations

import functools
import heapq
import itertools
import math
from collections.abc import Sequence
from dataclasses import replace

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from .hypothesis import (
    FusionRules,
    FusionTrack,
    Hypothesis,
    add_track,
    can_fill,
    has_new_track,
    leave_empty,
    new_object,
    pair_allowed,
    slot_types,
    type_allowed,
)


def clusters(rules: FusionRules, tracks: Sequence[FusionTrack]) -> list[list[FusionTrack]]:
    """Split tracks into groups that no choosable hypothesis spans (see module doc).

    Two tracks are joined when they could lie in one choosable hypothesis
    (:func:`pair_reach`, each pair with its own radii and spreads); the groups
    are the connected components of that graph, so a track with a wide spread
    (an operator's verification) widens only its own pairs, not everyone's.
    """
    n = len(tracks)
    if n <= 1:
        return [list(tracks)] if n else []
    pairs = joinable_pairs(rules, tracks)
    graph = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(n, n))
    _, labels = connected_components(graph, directed=False)
    groups: dict[int, list[FusionTrack]] = {}
    for label, track in zip(labels.tolist(), tracks, strict=True):
        groups.setdefault(label, []).append(track)
    return list(groups.values())


def _slack(rules: FusionRules, reach: np.ndarray) -> np.ndarray:
    """Never split on a rounding error: the slack the bound U has (a distance below the
    scores' rounding step vanishes from them)."""
    return reach + 1e-9 * (reach + 1.0 + abs(rules.singleton_score()))


@functools.lru_cache(maxsize=32)
def _compatible(rules: FusionRules) -> np.ndarray:
    """compatible[a, b]: whether tracks of types a and b may share an object (4.4, 4.6)."""
    n = len(rules.slots)
    return np.array(
        [
            [rules.slots[a] > 1 if a == b else type_allowed(rules, frozenset((a,)), b)
             for b in range(n)]
            for a in range(n)
        ],
        dtype=bool,
    )


def _reach(
    rules: FusionRules,
    same: np.ndarray,
    slots: np.ndarray,
    radius_sum: np.ndarray,
    spread: np.ndarray,
) -> np.ndarray:
    """The reach of :func:`pair_reach` before the type rules (see there)."""
    pnf = rules.penalty_no_feature
    if rules.max_pair_score is not None:
        return np.where(same, pnf * (slots - 1), rules.max_pair_score * radius_sum)
    budget = rules.total_slots - 1  # B / penalty_no_feature
    reach = np.full(len(same), budget * pnf, dtype=float)
    given = [d for row in rules.pair_distance or () for d in row if d is not None]
    if given:  # a cost c covers c * D / penalty_no_feature metres
        reach = np.maximum(reach, math.inf if pnf <= 0.0 else budget * max(given))
    if rules.cost_method == "mahalanobis":  # c covers c * sqrt(2 sigma^2) * gate / pnf
        wide = budget * np.sqrt(2.0 * spread) * rules.mahalanobis_gate
        reach = np.maximum(reach, np.full_like(wide, math.inf) if pnf <= 0.0 else wide)
    return reach


def pair_reach(
    rules: FusionRules,
    types: np.ndarray,
    radii: np.ndarray,
    spreads: np.ndarray,
    a: np.ndarray,
    b: np.ndarray,
) -> np.ndarray:
    """How far apart tracks ``a[i]`` and ``b[i]`` may lie and still share a choosable hypothesis.

    -1 where they never can (two verification types, an exclusive type with
    another, two tracks of a type with one slot). A chosen hypothesis scores
    at most U (:meth:`FusionRules.singleton_score`), so its added costs sum to
    at most ``B = penalty_no_feature * (slots - 1)``, and (each position being
    a weighted mean of the tracks so far) no two of its tracks lie further
    apart than the costs' distances summed.

    * With the pair gate (``max_pair_score``), every two tracks of different
      types in a hypothesis lie within ``max_pair_score * (r_a + r_b)``
      (:func:`pair_allowed`); a hypothesis of one type only costs metres, so
      its tracks lie within ``penalty_no_feature * (slots of the type - 1)``.
      Either way its tracks are connected by such pairs.
    * Without it, a cost of ``c`` covers at most ``c * kappa`` metres, kappa as
      in :meth:`FusionRules.reach_factor` for the hypothesis' widest track M;
      every track of the hypothesis lies within ``B * kappa(M)`` of M, so the
      pair (t, M), whose wider spread is M's, is within its own reach.
    """
    ta, tb = types[a], types[b]
    slots = np.asarray(rules.slots)[ta]
    reach = _reach(rules, ta == tb, slots, radii[a] + radii[b], np.maximum(spreads[a], spreads[b]))
    return np.where(_compatible(rules)[ta, tb], _slack(rules, reach), -1.0)


def joinable_pairs(rules: FusionRules, tracks: Sequence[FusionTrack]) -> np.ndarray:
    """The pairs (i, j), i < j, of ``tracks`` within their :func:`pair_reach`, as an (m, 2) array.

    The k-d tree is asked for the pairs within the reach of the common tracks;
    the few tracks of a far larger reach (wide verification tracks, CO2
    plumes) are asked for their own neighbours, so they widen no other query.
    """
    n = len(tracks)
    positions = np.array([t.position for t in tracks], dtype=float)
    types = np.array([t.type_index for t in tracks], dtype=np.int64)
    radii = np.array([t.radius for t in tracks], dtype=float)
    spreads = np.array([t.spread for t in tracks], dtype=float)
    slots = np.asarray(rules.slots)[types]
    # half[i] + half[j] >= reach(i, j) for every pair
    if rules.max_pair_score is not None:
        half = np.maximum(rules.max_pair_score * radii, rules.penalty_no_feature * (slots - 1) / 2)
    else:  # reach(i, j) = max(reach(i, i), reach(j, j)) before the type rules
        half = _reach(rules, np.zeros(n, dtype=bool), slots, 2.0 * radii, spreads)
    half = _slack(rules, half)
    if not np.isfinite(half).all():
        candidates = np.array(np.triu_indices(n, k=1)).T
    else:
        tree = cKDTree(positions)
        common = float(np.quantile(half, 0.9))
        found = [tree.query_pairs(2.0 * common, output_type="ndarray").reshape(-1, 2)]
        top = float(half.max())
        for i in np.flatnonzero(half > common).tolist():
            near = np.asarray(tree.query_ball_point(positions[i], half[i] + top), dtype=np.int64)
            near = near[near != i]
            found.append(np.column_stack([np.minimum(near, i), np.maximum(near, i)]))
        candidates = np.unique(np.concatenate(found), axis=0)
    if not len(candidates):
        return np.zeros((0, 2), dtype=np.int64)
    a, b = candidates[:, 0], candidates[:, 1]
    reach = pair_reach(rules, types, radii, spreads, a, b)
    d = np.linalg.norm(positions[a] - positions[b], axis=1)
    return candidates[d <= reach]


class _ClusterSearch:
    """Best-first search over the hypotheses of one cluster (see the module doc).

    The priority of a partial hypothesis is its score plus ``penalty_no_feature``
    for every later slot that can only stay empty (a type with too few tracks
    left in the cluster, an exclusive type that cannot mix, a second
    verification type). That estimate never exceeds what any completion adds
    and never falls by more than a step's cost (it is consistent, as in A*),
    so complete hypotheses still come out in increasing order, and far fewer
    partial ones are expanded.
    """

    def __init__(self, rules: FusionRules, tracks: Sequence[FusionTrack]) -> None:
        self.rules = rules
        self.table = slot_types(rules)
        self.n_slots = len(self.table)
        bound = rules.singleton_score()
        self.bound = bound + 1e-9 * (1.0 + abs(bound))  # keep ties with U despite rounding
        self.by_type: dict[int, list[FusionTrack]] = {}
        for t in sorted(tracks, key=lambda t: t.key):
            self.by_type.setdefault(t.type_index, []).append(t)
        self.positions = {
            k: np.array([t.position for t in ts], dtype=float) for k, ts in self.by_type.items()
        }
        self.index = {t.key: i for ts in self.by_type.values() for i, t in enumerate(ts)}
        self.count = [len(self.by_type.get(k, ())) for k in range(len(rules.slots))]
        self._forced: dict[tuple, int] = {}  # forced_empty by what it depends on
        self.kappa = rules.reach_factor(tracks)  # distance <= kappa * cost

    def forced_empty(self, h: Hypothesis) -> int:
        """How many of the slots still to decide can only stay empty (a lower bound)."""
        j = self.table[h.slot][1] if h.slot < self.n_slots else 0
        key = (h.slot, h.types, h.type_closed, h.tracks[-1].key if j > 0 else None)
        forced = self._forced.get(key)
        if forced is None:
            forced = self._forced[key] = self._count_forced(h)
        return forced

    def _count_forced(self, h: Hypothesis) -> int:
        rules = self.rules
        forced = 0
        s = h.slot
        while s < self.n_slots:
            k, j = self.table[s]
            left = rules.slots[k] - j  # slots of type k from s on
            if not (can_fill(rules, h, (k, j)) if j > 0 else type_allowed(rules, h.types, k)):
                forced += left
            else:
                available = self.count[k]
                if j > 0:  # combinations: only tracks after the last one added
                    available -= self.index[h.tracks[-1].key] + 1
                forced += max(0, left - available)
            s += left
        return forced

    def priority(self, h: Hypothesis) -> float:
        """The score plus one penalty per slot that must stay empty.

        Added one by one, as the completions add them: a product could round
        above the sum and put a hypothesis behind its own completion.
        """
        f = h.score
        for _ in range(self.forced_empty(h)):
            f += self.rules.penalty_no_feature
        return f

    def select(self) -> list[Hypothesis]:
        rules, table, n_slots, bound = self.rules, self.table, self.n_slots, self.bound
        if len(self.index) == 1:  # one track: its only hypothesis, every other slot empty
            (track,) = (t for ts in self.by_type.values() for t in ts)
            h = new_object(rules, track)
            while h.slot < n_slots:
                h = leave_empty(rules, h, table)
            return [h] if h.score <= bound else []
        held: set[int] = set()
        blocked: set[int] = set()  # held tracks of non-shared types
        chosen: list[Hypothesis] = []
        counter = itertools.count()
        # Entries: (priority, 0, counter, h) for partial and (score, 1, key, h) for
        # complete hypotheses, so partial ones are expanded before complete ones of
        # equal score and complete ones come out in the literal selection's order.
        heap: list[tuple] = []

        def push(h: Hypothesis) -> None:
            if h.slot == n_slots:
                if h.score <= bound:
                    heapq.heappush(heap, (h.score, 1, h.key, h))
                return
            f = self.priority(h)
            if f <= bound:
                heapq.heappush(heap, (f, 0, next(counter), h))

        for ts in self.by_type.values():
            for t in ts:
                push(new_object(rules, t))

        while heap:
            _, complete, _, h = heapq.heappop(heap)
            if any(t.key in blocked for t in h.tracks):
                continue  # shares a non-shared track with a chosen object: never valid again
            if complete:
                if not has_new_track(rules, h, held):
                    continue  # needs a (founding) track that no object holds yet
                chosen.append(h)
                for t in h.tracks:
                    held.add(t.key)
                    if not rules.shared[t.type_index]:
                        blocked.add(t.key)
                continue
            k, j = table[h.slot]
            push(leave_empty(rules, h, table))
            if k not in self.by_type or not can_fill(rules, h, (k, j)):
                continue
            candidates = self.by_type[k]
            start = self.index[h.tracks[-1].key] + 1 if j > 0 else 0
            room = (bound - h.score) * self.kappa
            diff = self.positions[k][start:] - np.asarray(h.position)
            if np.isfinite(room):
                d2 = np.einsum("ij,ij->i", diff, diff)
                near = np.flatnonzero(d2 <= room * room * (1 + 1e-9))
            else:
                near = np.arange(len(diff))
            for i in (near + start).tolist():
                t = candidates[i]
                if t.key not in blocked and pair_allowed(rules, h, t):
                    push(add_track(h, t, rules))
        return chosen


Signature = tuple[tuple[str, int, tuple[float, float, float], float, float, float, float], ...]


def signature(tracks: Sequence[FusionTrack], ordered: bool = False) -> Signature:
    """Everything of the tracks that the search depends on, in key order (or as given).

    Keys themselves are left out: the search uses them only to order tracks
    and break ties, and a cluster's tracks keep their relative order from one
    cycle to the next (type order, then age), whatever happens elsewhere.
    """
    return tuple(
        (t.id, t.type_index, t.position, t.radius, t.probability, t.weight, t.variance)
        for t in (tracks if ordered else sorted(tracks, key=lambda t: t.key))
    )


class FusionCache:
    """The chosen hypotheses of each cluster of the last cycle, by :func:`signature`.

    A cluster whose tracks did not change since the last cycle (a place the
    robot no longer looks at) has the same hypotheses, so :func:`fuse` takes
    them from here instead of searching again: incremental, and still exact.
    Only the clusters of the latest cycle are kept, so the cache never grows
    beyond the current tracks.
    """

    def __init__(self) -> None:
        # signature -> (the cluster's keys, its chosen hypotheses)
        self._chosen: dict[Signature, tuple[tuple[int, ...], list[Hypothesis]]] = {}
        self.hits = 0
        self.misses = 0

    def cluster(self, rules: FusionRules, group: list[FusionTrack], keep: dict) -> list[Hypothesis]:
        sig = signature(group)
        keys = tuple(sorted(t.key for t in group))
        cached = self._chosen.get(sig)
        if cached is None:
            self.misses += 1
            chosen = _ClusterSearch(rules, group).select()
        else:
            self.hits += 1
            old_keys, chosen = cached
            if old_keys != keys:  # the same tracks under new keys: re-key the hypotheses
                by_id = {t.id: t for t in group}
                chosen = [replace(h, tracks=tuple(by_id[t.id] for t in h.tracks)) for h in chosen]
        keep[sig] = (keys, chosen)
        return chosen

    def replace_with(self, keep: dict) -> None:
        self._chosen = keep


def fuse(
    rules: FusionRules, tracks: Sequence[FusionTrack], cache: FusionCache | None = None
) -> list[Hypothesis]:
    """The objects of Algorithm 2 + the rules of 4.4, as chosen hypotheses.

    Args:
        rules: The fusion rules of the config.
        tracks: The tracks that count.
        cache: Optional: reuse the result of clusters unchanged since the last
            call with this cache (exact, see :class:`FusionCache`).

    Returns:
        The chosen hypotheses in the literal algorithm's selection order
        (score, then track keys).
    """
    chosen: list[Hypothesis] = []
    keep: dict = {}
    for group in clusters(rules, tracks):
        if cache is None:
            chosen.extend(_ClusterSearch(rules, group).select())
        else:
            chosen.extend(cache.cluster(rules, group, keep))
    if cache is not None:
        cache.replace_with(keep)
    chosen.sort(key=lambda h: (h.score, h.key))
    return chosen
