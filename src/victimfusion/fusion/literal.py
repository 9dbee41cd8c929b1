"""The literal, unoptimised object fusion: Algorithm 2 and the rules of 4.4.

This is the test oracle. It enumerates every hypothesis exactly as Algorithm 2
describes (exponential in the number of feature types) and selects them one
by one. :mod:`.search` must return the same objects; the property tests
compare the two on random scenes. Use it only for small scenes.
"""

from __future__ import annotations

from collections.abc import Sequence

from .hypothesis import (
    FusionRules,
    FusionTrack,
    Hypothesis,
    add_track,
    has_new_track,
    leave_empty,
    may_add,
    must_leave_empty,
    new_object,
    slot_types,
)


def enumerate_hypotheses(rules: FusionRules, tracks: Sequence[FusionTrack]) -> list[Hypothesis]:
    """All complete hypotheses of Algorithm 2 (lines 1-12), one slot after the other."""
    table = slot_types(rules)
    hypotheses: list[Hypothesis] = []
    for s, (k, j) in enumerate(table):
        extended: list[Hypothesis] = []
        for h in hypotheses:
            assert h.slot == s
            extended.append(leave_empty(rules, h, table))  # line 4, eq. 4.22
            if must_leave_empty(h, (k, j)):
                continue
            for t in tracks:  # lines 5-7, eq. 4.21
                if may_add(rules, h, (k, j), t):
                    extended.append(add_track(h, t, rules))
        if j == 0:
            for t in tracks:  # lines 9-11, eq. 4.23
                if t.type_index == k:
                    extended.append(new_object(rules, t))
        hypotheses = extended
    return hypotheses


def select(rules: FusionRules, hypotheses: Sequence[Hypothesis]) -> list[Hypothesis]:
    """Lines 13-18 of Algorithm 2 with the validity rules of 4.4.

    Repeatedly take the best (lowest score; ties by track keys) valid
    hypothesis. It makes every hypothesis invalid that shares a track with it,
    unless that track's type is shared; and a hypothesis stays valid only
    while it holds at least one track that no chosen object holds.
    """
    valid = list(hypotheses)
    chosen: list[Hypothesis] = []
    held: set[int] = set()
    while valid:
        best = min(valid, key=lambda h: (h.score, h.key))
        chosen.append(best)
        held.update(t.key for t in best.tracks)
        best_exclusive = {t.key for t in best.tracks if not rules.shared[t.type_index]}
        valid = [
            h
            for h in valid
            if h is not best
            and not any(t.key in best_exclusive for t in h.tracks)
            and has_new_track(rules, h, held)
        ]
    return chosen


def fuse_literal(rules: FusionRules, tracks: Sequence[FusionTrack]) -> list[Hypothesis]:
    """The objects of the literal Algorithm 2, as the chosen hypotheses in selection order."""
    return select(rules, enumerate_hypotheses(rules, tracks))
