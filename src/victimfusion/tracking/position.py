"""Position and radius of a feature track (thesis 4.3.1).

Three strategies, picked per feature type by ``position_method``:

* ``static``: the position and radius of the creating feature, never changed
  (used for operator verification, 4.6).
* ``mean``: the arithmetic mean of all assigned features (eq. 4.10/4.11),
  kept as a running mean ``m_N = m_{N-1} + (x_N - m_{N-1}) / N``. This is the
  same number as sum / N but never overflows and loses no precision over
  arbitrarily long runs (the thesis warns that the sum can overflow).
* ``kalman``: a Kalman filter for static objects (eq. 4.12-4.17) over the
  state (x, y, z, radius) with P_0 = A = H = I, Q = 0 and R = variance * I.

Each strategy is ``update(table, rows, positions, radii, measurement_variance)``
and runs after ``n_features`` of the rows was incremented. ``rows`` holds no
row twice (a track gets at most one feature per batch).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from .table import TrackTable

PositionUpdate = Callable[[TrackTable, np.ndarray, np.ndarray, np.ndarray, float], None]


def update_static(
    table: TrackTable, rows: np.ndarray, positions: np.ndarray, radii: np.ndarray, _var: float
) -> None:
    """Static data: keep the creating feature's position and radius."""


def update_mean(
    table: TrackTable, rows: np.ndarray, positions: np.ndarray, radii: np.ndarray, _var: float
) -> None:
    """Arithmetic mean of positions and radii (eq. 4.10, 4.11) as a running mean."""
    n = table.n_features[rows].astype(float)
    table.position[rows] += (positions - table.position[rows]) / n[:, None]
    table.radius[rows] += (radii - table.radius[rows]) / n


def update_kalman(
    table: TrackTable, rows: np.ndarray, positions: np.ndarray, radii: np.ndarray, var: float
) -> None:
    """Static Kalman filter (eq. 4.13-4.17) with A = H = I, Q = 0, R = var * I."""
    prior_var = table.kalman_variance[rows]  # P_k^- = P_{k-1}             (eq. 4.14)
    gain = prior_var / (prior_var + var)  # K_k = P^- (P^- + R)^-1   (eq. 4.15)
    state = np.column_stack([table.position[rows], table.radius[rows]])  # x_k^- = x_{k-1} (4.13)
    z = np.column_stack([positions, radii])
    state += gain * (z - state)  # x_k = x^- + K (z - x^-)  (eq. 4.16)
    table.kalman_variance[rows] = (1.0 - gain) * prior_var  # P_k = (I - K) P^-  (eq. 4.17)
    table.position[rows] = state[:, :3]
    table.radius[rows] = state[:, 3]


POSITION_METHODS: dict[str, PositionUpdate] = {
    "static": update_static,
    "mean": update_mean,
    "kalman": update_kalman,
}
