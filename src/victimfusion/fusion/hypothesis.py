"""Hypotheses of the object fusion (thesis 4.4, Algorithm 2) and their scores.

A hypothesis is an object candidate: a set of feature tracks, built one
feature type (tracker) after the other in config order. Its score is

* eq. 4.23 when it starts a new object with a track of the k-th type:
  ``penalty_new_object + penalty_no_feature * N_t``, N_t counting the slots of
  the earlier types (all empty);
* eq. 4.21 for adding a track: ``+ d(pos_old, pos_track)``, where ``pos_old``
  is the position of the object the hypothesis' tracks form so far (4.4.1);
  with ``fusion.cost: {method: mahalanobis}`` (not in the thesis) the metres
  become ``penalty_no_feature * d_M / gate``, d_M the distance in standard
  deviations of the two positions' uncertainty (see :func:`add_cost`), and a
  pair of types with a distance in ``fusion.pair_distances`` costs
  ``penalty_no_feature * d / D_pair``;
* eq. 4.22 for leaving a slot empty: ``+ penalty_no_feature``.

A type that allows M tracks per object (``max_per_object``, QR sheets) has M
slots, each empty one costing ``penalty_no_feature``. Its tracks are added as
combinations, not permutations (Figure 4.19): in increasing track order, and
once a slot of the type is left empty the type's later slots stay empty.

The rules of 4.4 that restrict which tracks a hypothesis may combine live
here too: exclusive types (QR objects hold only QR tracks) and at most one
verification track per object. The rules about which hypotheses stay valid
during selection (shared types, "needs a track no object holds yet") live in
the selection code.

Both the literal Algorithm 2 (:mod:`.literal`, the test oracle) and the
production search (:mod:`.search`) build hypotheses with the functions of this
module, so their scores are the same floating-point numbers.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property
from typing import TYPE_CHECKING, Any

from .cost import FUSION_COST

if TYPE_CHECKING:
    from ..config import Config


@dataclass(frozen=True)
class FusionTrack:
    """A feature track as the fusion sees it.

    Attributes:
        key: the track's place in a total order (type order, then age); ties
            between equal scores are broken by these keys.
        id: the track's id, e.g. ``"face/3"``.
        type_index: index of the feature type in config order.
        position, radius, probability: the track's estimates.
        weight: the track's weight in an object's position (4.4.1): 1 for
            ``sphere``, the type's ``fusion_weight`` for ``weighted``, 1/radius
            for ``inverse_radius``.
        variance: the variance (m^2, per axis) of the track's position
            estimate (4.3.1): the Kalman P_k of the position, or the
            measurement variance over the number of features for the mean;
            0 when unknown. Used only by the ``mahalanobis`` cost.
    """

    key: int
    id: str
    type_index: int
    position: tuple[float, float, float]
    radius: float
    probability: float
    weight: float
    variance: float = 0.0

    @property
    def spread(self) -> float:
        """sigma^2 of where the track's thing lies: the estimate's variance plus its extent."""
        return self.variance + self.radius * self.radius


@dataclass(frozen=True)
class FusionRules:
    """Per-type rules and the penalties, derived from the config once per fusion."""

    type_names: tuple[str, ...]
    slots: tuple[int, ...]  # max_per_object per type
    shared: tuple[bool, ...]
    exclusive: tuple[bool, ...]
    verification: tuple[bool, ...]
    penalty_no_feature: float
    penalty_new_object: float
    # Pair gate (not in the thesis): tracks of two types share an object only while
    # d / (r_a + r_b) stays below this; None = no gate (the thesis' fixed distance).
    max_pair_score: float | None = None
    # Cost of adding a track (eq. 4.21): "distance" (the thesis' metres) or
    # "mahalanobis" (penalty_no_feature * d_M / mahalanobis_gate).
    cost_method: str = "distance"
    mahalanobis_gate: float = 2.0
    # The cost's settings (fusion.cost), for a FUSION_COST class with parameters.
    cost_settings: Any = None
    # pair_distance[a][b]: D_ab in metres (adding costs penalty_no_feature * d / D_ab),
    # None where the config gives no distance for the pair; None: no pair distances.
    pair_distance: tuple[tuple[float | None, ...], ...] | None = None
    # founds[k]: a track of type k can be an object's one track that no earlier object
    # holds (4.4); () = every type can (the thesis).
    founds: tuple[bool, ...] = ()

    @classmethod
    def from_config(cls, config: Config) -> FusionRules:
        names = tuple(config.feature_types)
        ft = [config.feature_types[n] for n in names]
        cost = config.fusion.cost
        pairs = config.fusion.pair_distances
        table = None
        if pairs:
            table = tuple(
                tuple(
                    pairs.get(a, {}).get(b, pairs.get(b, {}).get(a)) if a != b else None
                    for b in names
                )
                for a in names
            )
        return cls(
            type_names=names,
            slots=tuple(c.max_per_object for c in ft),
            shared=tuple(c.shared for c in ft),
            exclusive=tuple(c.exclusive for c in ft),
            verification=tuple(c.verification for c in ft),
            penalty_no_feature=config.fusion.penalty_no_feature,
            penalty_new_object=config.fusion.penalty_new_object,
            max_pair_score=config.fusion.max_pair_score,
            cost_method=cost.method,
            mahalanobis_gate=getattr(cost, "gate", 2.0),
            cost_settings=cost,
            pair_distance=table,
            founds=tuple(c.founds_object for c in ft),
        )

    def reach_factor(self, tracks: Sequence[FusionTrack]) -> float:
        """kappa: every cost of adding one of ``tracks`` is at least (distance / kappa).

        The search bounds distances by costs (clusters, the candidates of a
        step); with the thesis' metres kappa is 1.
        """
        kappa = 1.0
        if self.cost_method != "distance" and tracks:
            # a second track of a type still costs metres: kappa never falls below 1
            kappa = max(kappa, FUSION_COST[self.cost_method].reach_factor(self, tracks))
        if self.pair_distance is not None:
            given = [d for row in self.pair_distance for d in row if d is not None]
            if given:
                pnf = self.penalty_no_feature
                kappa = max(kappa, math.inf if pnf <= 0.0 else max(given) / pnf)
        return kappa
    @cached_property
    def exclusive_types(self) -> frozenset[int]:
        return frozenset(k for k, e in enumerate(self.exclusive) if e)

    @cached_property
    def verification_types(self) -> frozenset[int]:
        return frozenset(k for k, v in enumerate(self.verification) if v)

    @property
    def total_slots(self) -> int:
        return sum(self.slots)

    def slots_before(self, type_index: int) -> int:
        """N_t of eq. 4.23: the slots of the trackers before this one."""
        return sum(self.slots[:type_index])

    def singleton_score(self) -> float:
        """The score of every one-track hypothesis: eq. 4.23 plus all other slots empty.

        No hypothesis scoring more than this is ever chosen: as long as some
        track is in no object, its singleton is valid and scores this much.
        """
        return self.penalty_new_object + self.penalty_no_feature * (self.total_slots - 1)


@dataclass(frozen=True)
class Hypothesis:
    """A (partial) object candidate.

    ``slot`` is the index of the next slot to decide (slots are numbered over
    all types in config order); a hypothesis with ``slot == total_slots`` is
    complete. ``tracks`` are in the order they were added.
    """

    score: float
    slot: int
    tracks: tuple[FusionTrack, ...]
    sum_weighted_position: tuple[float, float, float]
    sum_weight: float
    # whether the previous slot of the current type was left empty
    type_closed: bool
    # the feature types (indices) of the tracks
    types: frozenset[int]
    # sum of w^2 * spread over the tracks: the variance of the weighted mean position
    # is sum_w2_spread / sum_weight^2 (used by the mahalanobis cost)
    sum_w2_spread: float = 0.0

    @property
    def key(self) -> tuple[int, ...]:
        return tuple(t.key for t in self.tracks)

    @property
    def position(self) -> tuple[float, float, float]:
        """Position of the object these tracks form so far (weighted mean, 4.4.1)."""
        s, w = self.sum_weighted_position, self.sum_weight
        return (s[0] / w, s[1] / w, s[2] / w)


def has_new_track(rules: FusionRules, h: Hypothesis, held: set[int]) -> bool:
    """4.4: a chosen hypothesis needs a track that no chosen object holds.

    With ``founds`` (feature types' ``founds_object``), that track must be of a
    founding type, unless the hypothesis has none (a CO2 area report alone): a
    heat track that one object holds does not make a second object with a CO2
    sphere that happens to reach it.
    """
    tracks = h.tracks
    if rules.founds:
        founding = [t for t in tracks if rules.founds[t.type_index]]
        tracks = founding or tracks
    return any(t.key not in held for t in tracks)


def slot_types(rules: FusionRules) -> tuple[tuple[int, int], ...]:
    """For each slot: (type index, index of the slot within its type)."""
    return tuple((k, j) for k, m in enumerate(rules.slots) for j in range(m))


def new_object(rules: FusionRules, track: FusionTrack) -> Hypothesis:
    """Eq. 4.23: ``track`` starts a new object; the next slot follows its type's first."""
    k = track.type_index
    n_t = rules.slots_before(k)
    w = track.weight
    p = track.position
    return Hypothesis(
        score=rules.penalty_new_object + rules.penalty_no_feature * n_t,
        slot=n_t + 1,
        tracks=(track,),
        sum_weighted_position=(w * p[0], w * p[1], w * p[2]),
        sum_weight=w,
        type_closed=False,
        types=frozenset((k,)),
        sum_w2_spread=w * w * track.spread,
    )


def leave_empty(
    rules: FusionRules, h: Hypothesis, slot_table: Sequence[tuple[int, int]]
) -> Hypothesis:
    """Eq. 4.22: the next slot holds no track."""
    nxt = h.slot + 1
    # A new type starts open; within a type, an empty slot closes the type.
    closed = nxt < len(slot_table) and slot_table[nxt][1] != 0
    return Hypothesis(
        score=h.score + rules.penalty_no_feature,
        slot=nxt,
        tracks=h.tracks,
        sum_weighted_position=h.sum_weighted_position,
        sum_weight=h.sum_weight,
        type_closed=closed,
        types=h.types,
        sum_w2_spread=h.sum_w2_spread,
    )


def add_cost(rules: FusionRules | None, h: Hypothesis, track: FusionTrack) -> float:
    """The cost of adding ``track`` to ``h`` (eq. 4.21 and its uncertainty-aware forms).

    * ``distance`` (the thesis): d = |pos_h - pos_track| in metres.
    * a pair distance D_ab for the track's type and one of ``h``'s types (the
      smallest such D, the strictest): ``penalty_no_feature * d / D_ab``, so a
      track D_ab away costs what an empty slot costs (eq. 4.22).
    * ``mahalanobis`` (as Hector's object tracker gates): ``penalty_no_feature *
      d_M / gate`` with ``d_M = d / sqrt(sigma_h^2 + sigma_track^2)``; sigma^2
      of a track is its position variance plus its radius squared (where on the
      thing the feature lies), sigma_h^2 that of the hypothesis' weighted mean
      (sum w^2 sigma^2 / (sum w)^2). A face and a body's heat 0.2 m apart
      (radii 0.07, 0.15) are 1.2 sigma apart; a wood-grain face 0.4 m from a
      heat reflection 2.3 sigma. A second track of a type the object holds
      already (the codes of one QR sheet, Figure 4.19) is another thing, not
      another measurement of the same one: it costs the thesis' metres.
    """
    d = math.dist(h.position, track.position)
    if rules is None:
        return d
    pnf = rules.penalty_no_feature
    if rules.pair_distance is not None:
        row = rules.pair_distance[track.type_index]
        given = [row[k] for k in sorted(h.types) if row[k] is not None]
        if given:
            return pnf * d / min(given)  # type: ignore[type-var]
    if rules.cost_method != "distance" and track.type_index not in h.types:
        return FUSION_COST[rules.cost_method].add_cost(rules, h, track, d)
    return d


def add_track(h: Hypothesis, track: FusionTrack, rules: FusionRules | None = None) -> Hypothesis:
    """Eq. 4.21: the next slot holds ``track``, at its cost (:func:`add_cost`; metres
    when ``rules`` is None or its cost method is ``distance``)."""
    p = track.position
    w = track.weight
    s = h.sum_weighted_position
    return Hypothesis(
        score=h.score + add_cost(rules, h, track),
        slot=h.slot + 1,
        tracks=(*h.tracks, track),
        sum_weighted_position=(s[0] + w * p[0], s[1] + w * p[1], s[2] + w * p[2]),
        sum_weight=h.sum_weight + w,
        type_closed=False,
        types=h.types | {track.type_index},
        sum_w2_spread=h.sum_w2_spread + w * w * track.spread,
    )


def type_allowed(rules: FusionRules, types: frozenset[int], k: int) -> bool:
    """Whether a hypothesis holding tracks of ``types`` may take a track of type ``k`` (4.4).

    Exclusive types: an object with such a track holds only tracks of that
    type. Verification: at most one verification track per object (4.6).
    """
    exclusive, verification = rules.exclusive_types, rules.verification_types
    if types and (k in exclusive or types & exclusive) and types != {k}:
        return False
    return not (k in verification and types & verification)


def can_fill(rules: FusionRules, h: Hypothesis, slot: tuple[int, int]) -> bool:
    """Whether some track of the slot's type may fill the next slot of ``h``.

    Everything but the order of tracks within a type (see :func:`may_add`) is
    decided by the slot and the types ``h`` holds already.
    """
    k, j = slot
    if h.type_closed or (j > 0 and h.tracks[-1].type_index != k):
        return False
    return type_allowed(rules, h.types, k)


def may_add(rules: FusionRules, h: Hypothesis, slot: tuple[int, int], track: FusionTrack) -> bool:
    """Whether ``track`` may fill the next slot of ``h`` (combinations and the rules of 4.4)."""
    k, j = slot
    if track.type_index != k:
        return False
    # combinations, not permutations (Figure 4.19): increasing order within a type
    if j > 0 and track.key <= h.tracks[-1].key:
        return False
    return can_fill(rules, h, slot) and pair_allowed(rules, h, track)


def pair_allowed(rules: FusionRules, h: Hypothesis, track: FusionTrack) -> bool:
    """The pair gate: ``track`` lies within ``max_pair_score`` summed radii of every track
    of another type in ``h`` (eq. 4.9's score, the trackers' measure of "the same place").

    A track's radius is its own measure of extent and uncertainty (4.3.1), so
    a face 0.3 m from the heat blob of a heated hole (score 1.8 with radii
    0.07 and 0.1) stays apart while a victim's face and body heat (0.2 m,
    radii 0.07 and 0.15: 0.9) fuse, where one fixed distance fuses both.
    """
    gate = rules.max_pair_score
    if gate is None:
        return True
    p, r, k = track.position, track.radius, track.type_index
    return all(
        u.type_index == k or math.dist(u.position, p) <= gate * (u.radius + r) for u in h.tracks
    )


def must_leave_empty(h: Hypothesis, slot: tuple[int, int]) -> bool:
    """Whether the next slot can only stay empty (its type was closed by an empty slot)."""
    return slot[1] > 0 and h.type_closed
