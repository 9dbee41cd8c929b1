"""Existence probability of a feature track (thesis 4.3.2).

Three strategies, picked per feature type by ``probability_method``:

* ``static``: the initial probability, never changed (verification, 4.6).
* ``detection_rate``: P = N_features / N_visible (eq. 4.18).
* ``sensor``: the recursive update of eq. 4.19/4.20 starting at 0.5,

      P(f|z_1:t) = [1 + (1 - P(f|z_t)) / P(f|z_t) * (1 - P(f|z_1:t-1)) / P(f|z_1:t-1)]^-1

  with P(f|z_t) = p_seen when a feature was assigned and p_unseen when the
  track was visible but got none. In odds this is odds_t = odds(P(f|z_t)) *
  odds_{t-1}, so it is computed as a sum of log-odds: the same numbers, but a
  track seen a thousand times does not round to P = 1 and stick there. An
  optional clamp of the log-odds (as OctoMap does) lets a long-seen track
  still change its mind.

Each strategy is ``observe(table, rows, p_z, clamp)``, called after the
tracker updated ``n_features``/``n_visible`` of the rows.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from .table import TrackTable

ProbabilityUpdate = Callable[[TrackTable, np.ndarray, float, "tuple[float, float] | None"], None]


def logit(p: float | np.ndarray) -> float | np.ndarray:
    """log(p / (1 - p))."""
    return np.log(p) - np.log1p(-p)


def sigmoid(log_odds: np.ndarray) -> np.ndarray:
    """The probability of a log-odds value (inverse of :func:`logit`)."""
    return 0.5 * (1.0 + np.tanh(0.5 * log_odds))


def sensor_update_eq_4_19(p_previous: float, p_measurement: float) -> float:
    """Eq. 4.19 written as in the thesis, for one track (a reference for tests)."""
    return 1.0 / (1.0 + (1.0 - p_measurement) / p_measurement * (1.0 - p_previous) / p_previous)


def observe_static(
    table: TrackTable, rows: np.ndarray, p_z: float, clamp: tuple[float, float] | None
) -> None:
    """Static probability: unchanged."""


def observe_detection_rate(
    table: TrackTable, rows: np.ndarray, p_z: float, clamp: tuple[float, float] | None
) -> None:
    """Detection rate N_features / N_visible (eq. 4.18)."""
    table.probability[rows] = table.n_features[rows] / np.maximum(table.n_visible[rows], 1)


def observe_sensor(
    table: TrackTable, rows: np.ndarray, p_z: float, clamp: tuple[float, float] | None
) -> None:
    """Sensor probability (eq. 4.19/4.20) as a log-odds sum, optionally clamped."""
    log_odds = table.log_odds[rows] + logit(p_z)
    if clamp is not None:
        log_odds = np.clip(log_odds, logit(clamp[0]), logit(clamp[1]))
    table.log_odds[rows] = log_odds
    table.probability[rows] = sigmoid(log_odds)


PROBABILITY_METHODS: dict[str, ProbabilityUpdate] = {
    "static": observe_static,
    "detection_rate": observe_detection_rate,
    "sensor": observe_sensor,
}
