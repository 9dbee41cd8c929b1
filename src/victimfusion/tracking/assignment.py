"""Assignment of a batch's features to tracks (Algorithm 1, Figure 4.17; 7.1).

Each strategy is a small class picked per feature type by
``assignment: {method: NAME}`` (or just ``assignment: NAME``) from
:data:`ASSIGNMENT`. It gets the candidate pairs whose gate score beats the
type's ``new_track_score`` (every other pair loses to "new track" anyway) and
returns the chosen ``(feature, row)`` pairs; every feature left over starts a
new track.

* ``greedy``: take the best hypothesis first and drop all others with the
  same feature or track, exactly as Algorithm 1 / Figure 4.17; ties by
  feature order in the batch, then by track age.
* ``global``: minimise the batch's total score (linear assignment, 7.1); ties
  as scipy's linear assignment breaks them.
"""

from __future__ import annotations

from typing import Literal

import numpy as np
from pydantic import Field
from scipy.optimize import linear_sum_assignment
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from ..registry import Component, ComponentSettings, Registry

#: Up to this many candidate pairs, the global assignment is one linear assignment.
_SMALL_ASSIGNMENT = 48

Pairs = list[tuple[int, int]]


class Assignment(Component):
    """An assignment strategy."""

    def assign(
        self,
        f_idx: np.ndarray,
        rows: np.ndarray,
        scores: np.ndarray,
        n_features: int,
        n_rows: int,
        new_track_score: float,
    ) -> Pairs:
        """The chosen (feature, row) pairs among the candidates (feature ``f_idx[k]``,
        track row ``rows[k]``, gate score ``scores[k]`` < ``new_track_score``)."""
        raise NotImplementedError


#: The assignment methods by name (the config's ``assignment.method``).
ASSIGNMENT: Registry[Assignment] = Registry("assignment", default="greedy")


class GreedySettings(ComponentSettings):
    """``greedy``: best hypothesis first (Algorithm 1)."""

    method: Literal["greedy"] = Field(default="greedy", description="The method's name.")


@ASSIGNMENT.register
class Greedy(Assignment):
    """Algorithm 1: repeatedly take the best hypothesis, drop its feature and track."""

    name = "greedy"
    Settings = GreedySettings

    def assign(self, f_idx, rows, scores, n_features, n_rows, new_track_score):  # noqa: D102
        # Best first; ties by feature order, then by track age (row order).
        order = np.lexsort((rows, f_idx, scores))
        feature_free = np.ones(n_features, dtype=bool)
        row_free = np.ones(n_rows, dtype=bool)
        pairs = []
        for k in order.tolist():
            f, r = int(f_idx[k]), int(rows[k])
            if feature_free[f] and row_free[r]:
                feature_free[f] = row_free[r] = False
                pairs.append((f, r))
        # Every feature still free takes its "new track" hypothesis.
        return pairs


class GlobalSettings(ComponentSettings):
    """``global``: minimum total score over the batch (linear assignment, 7.1)."""

    method: Literal["global"] = Field(default="global", description="The method's name.")


@ASSIGNMENT.register
class Global(Assignment):
    """Minimum total score: each feature to one track or to a new track of its own.

    Features and tracks fall apart into groups linked by the pairs that beat
    "new track"; the total is a sum over groups, so each group is solved on
    its own (exact). A lone pair is simply taken; larger groups go to a
    linear assignment.
    """

    name = "global"
    Settings = GlobalSettings

    def assign(self, f_idx, rows, scores, n_features, n_rows, new_track_score):  # noqa: D102
        if not len(f_idx):
            return []
        if len(f_idx) <= _SMALL_ASSIGNMENT:  # one small assignment beats finding the groups
            return _linear_assignment(f_idx, rows, scores, new_track_score)
        cand_rows, col = np.unique(rows, return_inverse=True)
        n_f, n_t = n_features, len(cand_rows)
        links = coo_matrix((np.ones(len(f_idx)), (f_idx, n_f + col)), shape=(n_f + n_t, n_f + n_t))
        _, label = connected_components(links, directed=False)
        pair_label = label[f_idx]
        pairs_in_group = np.bincount(pair_label, minlength=label.max() + 1)
        lone = pairs_in_group[pair_label] == 1
        pairs = [(int(f), int(r)) for f, r in zip(f_idx[lone], rows[lone], strict=True)]
        shared = np.flatnonzero(~lone)
        if len(shared):
            order = shared[np.argsort(pair_label[shared], kind="stable")]
            for group in np.split(order, np.flatnonzero(np.diff(pair_label[order])) + 1):
                pairs.extend(
                    _linear_assignment(f_idx[group], rows[group], scores[group], new_track_score)
                )
        return sorted(pairs)


def _linear_assignment(
    f_idx: np.ndarray, rows: np.ndarray, scores: np.ndarray, s_new: float
) -> Pairs:
    """Minimum total score over these pairs, each feature's "new track" as its alternative."""
    g_f, g_f_col = np.unique(f_idx, return_inverse=True)
    g_r, g_r_col = np.unique(rows, return_inverse=True)
    m, n = len(g_f), len(g_r)
    cost = np.full((m, n + m), 1e6 * (1.0 + s_new))
    cost[g_f_col, g_r_col] = scores
    cost[np.arange(m), n + np.arange(m)] = s_new  # "new track" of feature i only
    chosen_f, chosen_c = linear_sum_assignment(cost)
    return [
        (int(g_f[fi]), int(g_r[c]))
        for fi, c in zip(chosen_f.tolist(), chosen_c.tolist(), strict=True)
        if c < n and cost[fi, c] < s_new
    ]
