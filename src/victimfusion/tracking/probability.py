"""Existence probability of a feature track (thesis 4.3.2).

Three strategies, small classes picked per feature type by
``probability: {method: NAME, ...}`` from :data:`PROBABILITY`:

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

Each strategy's :meth:`ProbabilityMethod.update` is called after the tracker
updated ``n_features``/``n_visible`` of the rows; :meth:`~ProbabilityMethod.init`
for the creating feature. The functions ``observe_*`` are the same updates
as plain functions (for tests and the old interface).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import ClassVar, Literal

import numpy as np
from pydantic import Field, model_validator

from ..registry import Component, ComponentSettings, Registry
from ..settings.types import Number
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


#: The probability methods by name (the config's ``probability.method``).
PROBABILITY: Registry[ProbabilityMethod] = Registry("probability", default="sensor")


class ProbabilityMethod(Component):
    """An existence-probability strategy (4.3.2).

    ``observes_unseen`` is False for a method that ignores "unseen" updates, so
    the tracker need not test which tracks were visible.
    """

    observes_unseen: ClassVar[bool] = True

    def init(self, table: TrackTable, rows: np.ndarray, p_seen: float) -> None:
        """New rows: the creating feature is the first detection (DESIGN.md)."""
        self.update(table, rows, p_seen)

    def update(self, table: TrackTable, rows: np.ndarray, p_z: float) -> None:
        """One measurement ``P(f|z_t) = p_z`` (p_seen or p_unseen) for these rows."""


class StaticProbabilitySettings(ComponentSettings):
    """``static``: the initial probability, never changed (verification, 4.6)."""

    method: Literal["static"] = Field(default="static", description="The method's name.")


@PROBABILITY.register
class StaticProbability(ProbabilityMethod):
    """Static probability: unchanged."""

    name = "static"
    Settings = StaticProbabilitySettings
    observes_unseen = False


class DetectionRateSettings(ComponentSettings):
    """``detection_rate``: N_features / N_visible (eq. 4.18)."""

    method: Literal["detection_rate"] = Field(
        default="detection_rate", description="The method's name."
    )


@PROBABILITY.register
class DetectionRate(ProbabilityMethod):
    """Detection rate N_features / N_visible (eq. 4.18)."""

    name = "detection_rate"
    Settings = DetectionRateSettings

    def update(self, table: TrackTable, rows: np.ndarray, p_z: float) -> None:
        observe_detection_rate(table, rows, p_z, None)


class SensorSettings(ComponentSettings):
    """``sensor``: the recursive sensor update of eq. 4.19/4.20 in log-odds."""

    method: Literal["sensor"] = Field(default="sensor", description="The method's name.")
    clamp: tuple[Number, Number] | None = Field(
        default=None,
        description="[min, max] the probability is held in (0 < min < max < 1), as OctoMap "
        "clamps; null: no clamp (the thesis)",
    )

    @model_validator(mode="after")
    def _clamp(self) -> SensorSettings:
        if self.clamp is not None:
            lo, hi = self.clamp
            if not 0.0 < lo < hi < 1.0:
                raise ValueError(
                    f"probability.clamp must be [min, max] with 0 < min < max < 1, got [{lo}, {hi}]"
                )
        return self


@PROBABILITY.register
class Sensor(ProbabilityMethod):
    """Sensor probability (eq. 4.19/4.20) as a log-odds sum, optionally clamped."""

    name = "sensor"
    Settings = SensorSettings

    def update(self, table: TrackTable, rows: np.ndarray, p_z: float) -> None:
        observe_sensor(table, rows, p_z, self.settings.clamp)  # type: ignore[attr-defined]


PROBABILITY_METHODS: dict[str, ProbabilityUpdate] = {
    "static": observe_static,
    "detection_rate": observe_detection_rate,
    "sensor": observe_sensor,
}
