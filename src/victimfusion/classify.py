"""Object classification (thesis 4.5, eq. 4.29/4.30, Table 4.1).

For each object type, the score of an object is

    score = sum_i weight_i * probability_i / weight_total        (eq. 4.29)

over the object's feature types i, with ``probability_i`` the probability of
its most probable track of that type and ``weight_i`` the object type's
weight for it (Table 4.1). ``weight_total`` (eq. 4.30) sums the object type's
positive weights over all feature types, whether or not the object has a
track of them: a lone heat track then scores 1.0 * p for ``heat_source`` but
only p / 3 for ``victim``, whose evidence (face, heat, motion) is mostly
missing. (Summing only over the object's own types would make a lone heat
track tie between heat source, heated hole and victim.) The best score names
the object; ties go to the object type listed first in the config.
"""

from __future__ import annotations

from collections.abc import Mapping

from .config import Config


def best_probabilities(tracks: list[tuple[str, float]]) -> dict[str, float]:
    """The highest probability per feature type among (feature_type, probability) pairs."""
    best: dict[str, float] = {}
    for feature_type, p in tracks:
        if p > best.get(feature_type, -1.0):
            best[feature_type] = p
    return best


def object_type_scores(config: Config, probabilities: Mapping[str, float]) -> dict[str, float]:
    """Eq. 4.29 for every object type, given the best probability per feature type."""
    scores = {}
    for name, obj in config.object_types.items():
        total = sum(w for w in obj.weights.values() if w > 0.0)  # eq. 4.30
        s = sum(obj.weights.get(ft, 0.0) * p for ft, p in probabilities.items())
        scores[name] = s / total
    return scores


def classify(config: Config, tracks: list[tuple[str, float]]) -> tuple[str, dict[str, float]]:
    """The object type with the highest score, and every type's score."""
    scores = object_type_scores(config, best_probabilities(tracks))
    best = max(scores, key=lambda name: scores[name])  # first listed wins a tie
    return best, scores
