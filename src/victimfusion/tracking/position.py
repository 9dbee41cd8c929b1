"""Position and radius of a feature track (thesis 4.3.1), as position estimators.

Each estimator is a small class picked per feature type by
``position: {method: NAME, ...its parameters}`` from :data:`POSITION`:

* ``static``: the position and radius of the creating feature, never changed
  (used for operator verification, 4.6).
* ``mean``: the arithmetic mean of all assigned features (eq. 4.10/4.11),
  kept as a running mean ``m_N = m_{N-1} + (x_N - m_{N-1}) / N``. This is the
  same number as sum / N but never overflows and loses no precision over
  arbitrarily long runs (the thesis warns that the sum can overflow).
* ``kalman``: a Kalman filter for static objects (eq. 4.12-4.17) over the
  state (x, y, z, radius) with P_0 = A = H = I, Q = 0 and R = variance * I.
* ``cv_kalman`` (not in the thesis; 7.1 "moving objects"): a constant-velocity
  Kalman filter over (x, y, z, v_x, v_y, v_z), see :class:`CvKalman`.

The tracker calls, per batch: :meth:`PositionEstimator.predict_to` (all
tracks to the batch's stamp; only moving estimators change anything), then
:meth:`~PositionEstimator.pair_scores` for the eq. 4.9 gate,
:meth:`~PositionEstimator.update` for the assigned tracks (after their
``n_features`` was incremented; no row twice) and
:meth:`~PositionEstimator.init` for the created ones.

The track's position uncertainty is :meth:`PositionEstimator.position_covariance`
(n x 3 x 3, m^2); for ``cv_kalman`` the full 6 x 6 covariance is the table's
``extra["covariance"]`` column.
"""

from __future__ import annotations

from typing import ClassVar, Literal

import numpy as np
from pydantic import Field

from ..registry import Component, ComponentSettings, Registry
from ..settings.types import Number
from .table import TrackTable

#: The position estimators by name (the config's ``position.method``).
POSITION: Registry[PositionEstimator] = Registry("position", default="mean")


def eq_4_9_scores(
    table: TrackTable,
    f_idx: np.ndarray,
    rows: np.ndarray,
    positions: np.ndarray,
    radii: np.ndarray,
) -> np.ndarray:
    """Eq. 4.9 ``d(pos_track, pos_feature) / (radius_track + radius_feature)`` per pair."""
    d = np.linalg.norm(positions[f_idx] - table.position[rows], axis=1)
    return d / (table.radius[rows] + radii[f_idx])


def _filter_variance(
    estimator: PositionEstimator, table: TrackTable, rows: np.ndarray
) -> np.ndarray:
    """A Kalman filter's per-axis position variance: trace(P_pos) / 3 per row (eq. 4.17)."""
    if not len(rows):
        return np.zeros(0)
    cov = estimator.position_covariance(table, rows)
    return np.trace(cov, axis1=1, axis2=2) / 3.0


class PositionEstimator(Component):
    """A position strategy (4.3.1). The base is a static estimator that never moves a track.

    ``moving`` is True for an estimator that predicts positions over time; the
    tracker then predicts before scoring and asks it for the pair scores.
    """

    moving: ClassVar[bool] = False

    def attach(self, table: TrackTable) -> None:
        """Add the columns this estimator keeps in ``table`` (once, at the tracker's start)."""

    def init(
        self, table: TrackTable, rows: np.ndarray, positions: np.ndarray, radii: np.ndarray,
        stamp: float,
    ) -> None:
        """Start the state of new rows (their position and radius are the creating feature's)."""

    def predict_to(self, table: TrackTable, stamp: float) -> None:
        """Predict every track to ``stamp`` (a no-op for static estimators)."""

    def update(
        self, table: TrackTable, rows: np.ndarray, positions: np.ndarray, radii: np.ndarray
    ) -> None:
        """Take one feature per row into the estimate (``n_features`` already counts it)."""

    def positions_at(self, table: TrackTable, rows: np.ndarray, stamp: float) -> np.ndarray:
        """The rows' positions predicted to ``stamp`` without changing anything."""
        return table.position[rows]

    def position_covariance(self, table: TrackTable, rows: np.ndarray) -> np.ndarray:
        """(n, 3, 3) position uncertainty in m^2.

        Static and mean: the track's extent, ``radius^2 * I`` (what eq. 4.9
        divides by).
        """
        return table.radius[rows, None, None] ** 2 * np.eye(3)

    #: Variance (m^2) of one feature's position where the settings name none
    #: (the thesis' Kalman R, 4.3.1).
    default_measurement_variance: ClassVar[float] = 0.01

    def measurement_variance(self) -> float:
        """R: one feature's position variance, m^2 (the settings' or 0.01)."""
        return float(getattr(self.settings, "measurement_variance",
                             self.default_measurement_variance))

    def position_variance(self, table: TrackTable, rows: np.ndarray) -> np.ndarray:
        """Per-axis variance (m^2) of the rows' position estimates (the fusion's uncertainty).

        Static: one measurement's variance. Mean: that over the number of
        features averaged. The Kalman filters: their position covariance's mean
        diagonal (eq. 4.17; for ``cv_kalman`` H P H^T).
        """
        return np.full(len(rows), self.measurement_variance())

    def pair_scores(
        self,
        table: TrackTable,
        f_idx: np.ndarray,
        rows: np.ndarray,
        positions: np.ndarray,
        radii: np.ndarray,
    ) -> np.ndarray:
        """The gate score of (feature, track) pairs; eq. 4.9 unless the estimator moves."""
        return eq_4_9_scores(table, f_idx, rows, positions, radii)

    def reach(self, table: TrackTable) -> float:
        """Extra search radius (m) a k-d tree must add for :meth:`pair_scores` (0: eq. 4.9)."""
        return 0.0

    def gate_positions(self, table: TrackTable) -> np.ndarray:
        """(n, 3) the positions :meth:`pair_scores` measures from (the published ones)."""
        return table.position


class StaticSettings(ComponentSettings):
    """``static``: keep the creating feature's position and radius (verification, 4.6)."""

    method: Literal["static"] = Field(default="static", description="The method's name.")


@POSITION.register
class Static(PositionEstimator):
    """Static data: keep the creating feature's position and radius."""

    name = "static"
    Settings = StaticSettings


class MeanSettings(ComponentSettings):
    """``mean``: arithmetic mean of the assigned features (eq. 4.10, 4.11)."""

    method: Literal["mean"] = Field(default="mean", description="The method's name.")


@POSITION.register
class Mean(PositionEstimator):
    """Arithmetic mean of positions and radii (eq. 4.10, 4.11) as a running mean."""

    name = "mean"
    Settings = MeanSettings

    def update(
        self, table: TrackTable, rows: np.ndarray, positions: np.ndarray, radii: np.ndarray
    ) -> None:
        n = table.n_features[rows].astype(float)
        table.position[rows] += (positions - table.position[rows]) / n[:, None]
        table.radius[rows] += (radii - table.radius[rows]) / n

    def position_variance(self, table: TrackTable, rows: np.ndarray) -> np.ndarray:
        return self.measurement_variance() / np.maximum(table.n_features[rows], 1)


class KalmanSettings(ComponentSettings):
    """``kalman``: static Kalman filter (eq. 4.12-4.17) over (x, y, z, radius)."""

    method: Literal["kalman"] = Field(default="kalman", description="The method's name.")
    measurement_variance: Number = Field(
        default=0.01,
        gt=0.0,
        le=1.0e6,
        strict=True,
        description="R = measurement_variance * I, m^2 (P_0 = I as in the thesis)",
    )


@POSITION.register
class Kalman(PositionEstimator):
    """Static Kalman filter (eq. 4.13-4.17) with A = H = I, Q = 0, R = var * I."""

    name = "kalman"
    Settings = KalmanSettings

    def update(
        self, table: TrackTable, rows: np.ndarray, positions: np.ndarray, radii: np.ndarray
    ) -> None:
        var = self.settings.measurement_variance  # type: ignore[attr-defined]
        prior_var = table.kalman_variance[rows]  # P_k^- = P_{k-1}             (eq. 4.14)
        gain = prior_var / (prior_var + var)  # K_k = P^- (P^- + R)^-1   (eq. 4.15)
        # x_k^- = x_{k-1} (eq. 4.13)
        state = np.column_stack([table.position[rows], table.radius[rows]])
        z = np.column_stack([positions, radii])
        state += gain * (z - state)  # x_k = x^- + K (z - x^-)  (eq. 4.16)
        table.kalman_variance[rows] = (1.0 - gain) * prior_var  # P_k = (I - K) P^-  (eq. 4.17)
        table.position[rows] = state[:, :3]
        table.radius[rows] = state[:, 3]

    def position_variance(self, table: TrackTable, rows: np.ndarray) -> np.ndarray:
        return _filter_variance(self, table, rows)

    def position_covariance(self, table: TrackTable, rows: np.ndarray) -> np.ndarray:
        """diag(P_k) of x, y, z (eq. 4.17)."""
        v = table.kalman_variance[rows, :3]
        return v[:, :, None] * np.eye(3)


class CvKalmanSettings(ComponentSettings):
    """``cv_kalman``: constant-velocity Kalman filter over (x, y, z, v_x, v_y, v_z)."""

    method: Literal["cv_kalman"] = Field(default="cv_kalman", description="The method's name.")
    acceleration_psd: Number = Field(
        default=0.5,
        ge=0.0,
        le=1.0e3,
        strict=True,
        description="q, the spectral density of the white-noise acceleration, m^2/s^3 "
        "(0: constant velocity; a walking person about 0.1-1)",
    )
    static_acceleration_psd: Number = Field(
        default=0.0,
        ge=0.0,
        le=1.0e3,
        strict=True,
        description="q while the track is static (not moving), m^2/s^3: a static track's "
        "gate does not widen while nobody looks at it",
    )
    measurement_sigma: Number | None = Field(
        default=None,
        gt=0.0,
        le=1.0e3,
        strict=True,
        description="standard deviation of a feature's position per axis, m; null: "
        "radius_sigma_ratio * the feature's radius",
    )
    radius_sigma_ratio: Number = Field(
        default=1.0,
        gt=0.0,
        le=100.0,
        strict=True,
        description="sigma = this * the feature's radius when measurement_sigma is null",
    )
    initial_velocity_sigma: Number = Field(
        default=1.0,
        ge=0.0,
        le=100.0,
        strict=True,
        description="standard deviation of a new track's velocity (it starts at 0), m/s",
    )
    max_coast: Number = Field(
        default=1.0,
        gt=0.0,
        le=1.0e6,
        strict=True,
        description="a track not assigned a feature for this many stream seconds stops "
        "being predicted (it stays where it was last predicted), s",
    )
    motion_gate: Number = Field(
        default=16.27,
        gt=0.0,
        le=1.0e6,
        strict=True,
        description="a static track starts moving when the filter's position leaves the "
        "mean of its features: d^T (P_pp + R / n)^-1 d above this (chi^2, 3 degrees of "
        "freedom; 16.27 = 99.9 %); until then it publishes that mean (eq. 4.10)",
    )
    min_speed: Number = Field(
        default=0.15,
        ge=0.0,
        le=100.0,
        strict=True,
        description="a moving track stays moving while the filter's speed is above this, m/s",
    )


@POSITION.register
class CvKalman(PositionEstimator):
    """Constant-velocity Kalman filter, 6 states per track, all tracks at once in numpy.

    State ``x = [p; v]`` (p = the table's ``position``, v = ``extra["velocity"]``),
    covariance ``P`` (``extra["covariance"]``, 6 x 6), the time of the state
    ``extra["state_stamp"]``. With the 3 x 3 identity I and dt the time step:

    * predict (the thesis' eq. 4.13/4.14 with A = F and Q > 0; q is
      ``acceleration_psd`` while the track moves, ``static_acceleration_psd``
      while it is static)::

          F = [[I, dt I], [0, I]]
          Q = q [[dt^3/3 I, dt^2/2 I], [dt^2/2 I, dt I]]   (white-noise acceleration,
                                                           exact discretisation)
          x^- = F x,   P^- = F P F^T + Q

    * update (eq. 4.15-4.17 with H = [I 0])::

          S = H P^- H^T + R,  R = sigma^2 I
          K = P^- H^T S^-1
          x = x^- + K (z - H x^-),   P = (I - K H) P^-

    * gate: eq. 4.9 with the predicted uncertainty folded in, a Mahalanobis
      distance ``sqrt(y^T G^-1 y)`` of y = z - H x^- with
      ``G = (r_track + r_feature)^2 I + H P^- H^T``; with P^- = 0 it is eq. 4.9
      exactly. It is compared with the type's ``new_track_score``.

    The radius is the running mean of eq. 4.11. A new track starts at its
    feature with ``P_0 = diag(sigma^2 I, initial_velocity_sigma^2 I)`` and
    velocity 0; with q = 0 and initial_velocity_sigma = 0 the filter is the
    mean of eq. 4.10 weighted by 1 / sigma^2 (the mean itself for a constant sigma).

    Published position (the table's ``position``, what fusion and snapshots
    see): a static track publishes the running mean of the features it got
    since it last moved (eq. 4.10), which a filter with process noise cannot
    beat on a static object. It starts moving when the filter's position
    leaves that mean, ``d = p_filter - mean``, ``d^T (P_pp + R / n)^-1 d >
    motion_gate``, and stays moving while the filter's speed is above
    ``min_speed``; a moving track publishes the filter's position (and the
    mean restarts). The gate and the prediction always use the filter's own
    position ``extra["filter_position"]``.
    """

    name = "cv_kalman"
    Settings = CvKalmanSettings
    moving = True

    def attach(self, table: TrackTable) -> None:
        table.add_column("filter_position", (3,))
        table.add_column("velocity", (3,))
        table.add_column("covariance", (6, 6))
        table.add_column("state_stamp", ())
        table.add_column("mean_position", (3,))  # mean of the features since it last moved
        table.add_column("mean_count", ())
        table.add_column("moving", ())  # 1.0 while the velocity is significant

    def _publish(self, table: TrackTable, rows: np.ndarray) -> None:
        """The table's position: the filter's while moving, else the features' mean."""
        moving = table.extra["moving"][rows] > 0.0
        x = table.extra
        table.position[rows] = np.where(
            moving[:, None], x["filter_position"][rows], x["mean_position"][rows]
        )

    def _sigma2(self, radii: np.ndarray) -> np.ndarray:
        s: CvKalmanSettings = self.settings  # type: ignore[assignment]
        if s.measurement_sigma is not None:
            return np.full(len(radii), s.measurement_sigma**2)
        return (s.radius_sigma_ratio * radii) ** 2

    def init(
        self, table: TrackTable, rows: np.ndarray, positions: np.ndarray, radii: np.ndarray,
        stamp: float,
    ) -> None:
        s: CvKalmanSettings = self.settings  # type: ignore[assignment]
        p0 = np.zeros((len(rows), 6, 6))
        idx = np.arange(3)
        p0[:, idx, idx] = self._sigma2(radii)[:, None]  # position: the feature's sigma^2
        p0[:, idx + 3, idx + 3] = s.initial_velocity_sigma**2  # velocity
        table.extra["covariance"][rows] = p0
        table.extra["filter_position"][rows] = positions
        table.extra["velocity"][rows] = 0.0
        table.extra["state_stamp"][rows] = stamp
        table.extra["mean_position"][rows] = positions
        table.extra["mean_count"][rows] = 1.0
        table.extra["moving"][rows] = 0.0

    def _step(self, table: TrackTable, rows: np.ndarray, stamp: float) -> np.ndarray:
        """dt of each row to ``stamp``, not beyond its last feature + max_coast."""
        s: CvKalmanSettings = self.settings  # type: ignore[assignment]
        target = np.minimum(stamp, table.last_stamp[rows] + s.max_coast)
        return np.maximum(target - table.extra["state_stamp"][rows], 0.0)

    def predict(self, table: TrackTable, rows: np.ndarray, dt: np.ndarray) -> None:
        """x^- = F x, P^- = F P F^T + Q of these rows by their dt (eq. 4.13/4.14)."""
        s: CvKalmanSettings = self.settings  # type: ignore[assignment]
        moving = table.extra["moving"][rows] > 0.0
        q = np.where(moving, s.acceleration_psd, s.static_acceleration_psd)
        vel = table.extra["velocity"][rows]
        table.extra["filter_position"][rows] += vel * dt[:, None]  # p^- = p + dt v
        P = table.extra["covariance"][rows]
        # F P F^T blockwise: [[Ppp + dt(Pvp + Ppv) + dt^2 Pvv, Ppv + dt Pvv], [Pvp + dt Pvv, Pvv]]
        d = dt[:, None, None]
        Ppp, Ppv, Pvp, Pvv = P[:, :3, :3], P[:, :3, 3:], P[:, 3:, :3], P[:, 3:, 3:]
        out = np.empty_like(P)
        out[:, :3, :3] = Ppp + d * (Ppv + Pvp) + d * d * Pvv
        out[:, :3, 3:] = Ppv + d * Pvv
        out[:, 3:, :3] = Pvp + d * Pvv
        out[:, 3:, 3:] = Pvv
        if q.any():  # + Q (white-noise acceleration)
            idx = np.arange(3)
            out[:, idx, idx] += (q * dt**3 / 3.0)[:, None]
            out[:, idx, idx + 3] += (q * dt**2 / 2.0)[:, None]
            out[:, idx + 3, idx] += (q * dt**2 / 2.0)[:, None]
            out[:, idx + 3, idx + 3] += (q * dt)[:, None]
        table.extra["covariance"][rows] = out

    def predict_to(self, table: TrackTable, stamp: float) -> None:
        if not len(table):
            return
        rows = np.arange(len(table))
        dt = self._step(table, rows, stamp)
        moved = dt > 0.0
        if moved.any():
            rows, dt = rows[moved], dt[moved]
            self.predict(table, rows, dt)
            table.extra["state_stamp"][rows] += dt
            self._publish(table, rows)

    def update(
        self, table: TrackTable, rows: np.ndarray, positions: np.ndarray, radii: np.ndarray
    ) -> None:
        P = table.extra["covariance"][rows]
        S = P[:, :3, :3].copy()  # S = H P^- H^T + R
        idx = np.arange(3)
        S[:, idx, idx] += self._sigma2(radii)[:, None]
        # K^T = S^-1 H P^-  (S and P symmetric), so K = P^- H^T S^-1   (eq. 4.15)
        K = np.linalg.solve(S, P[:, :3, :]).transpose(0, 2, 1)  # (n, 6, 3)
        y = positions - table.extra["filter_position"][rows]  # innovation z - H x^-
        dx = np.einsum("nij,nj->ni", K, y)  # x = x^- + K y              (eq. 4.16)
        table.extra["filter_position"][rows] += dx[:, :3]
        vel = table.extra["velocity"][rows] + dx[:, 3:]
        table.extra["velocity"][rows] = vel
        P = P - K @ P[:, :3, :]  # P = (I - K H) P^-                        (eq. 4.17)
        P = 0.5 * (P + P.transpose(0, 2, 1))
        table.extra["covariance"][rows] = P
        s: CvKalmanSettings = self.settings  # type: ignore[assignment]
        # The mean of the features since the track last moved (eq. 4.10).
        count = table.extra["mean_count"][rows] + 1.0
        mean = table.extra["mean_position"][rows]
        mean += (positions - mean) / count[:, None]
        # Static -> moving: the filter left that mean (d^T (P_pp + R/n)^-1 d vs chi^2(3));
        # moving stays moving while the filter's speed is above min_speed.
        d = table.extra["filter_position"][rows] - mean
        C = P[:, :3, :3].copy()
        C[:, idx, idx] += (self._sigma2(radii) / count)[:, None]
        m2 = np.einsum("ni,ni->n", d, np.linalg.solve(C, d[:, :, None])[:, :, 0])
        was_moving = table.extra["moving"][rows] > 0.0
        speed = np.linalg.norm(vel, axis=1)
        moving = np.where(was_moving, speed > s.min_speed, m2 > s.motion_gate)
        table.extra["moving"][rows] = moving.astype(float)
        # While it moves, the mean restarts at each feature (the object's new place).
        table.extra["mean_position"][rows] = np.where(moving[:, None], positions, mean)
        table.extra["mean_count"][rows] = np.where(moving, 1.0, count)
        self._publish(table, rows)
        n = table.n_features[rows].astype(float)
        table.radius[rows] += (radii - table.radius[rows]) / n  # eq. 4.11
        # The measurement is taken as at the state's time; after a coast the state's
        # clock jumps to the batch's stamp.
        table.extra["state_stamp"][rows] = np.maximum(
            table.extra["state_stamp"][rows], table.last_stamp[rows]
        )

    def positions_at(self, table: TrackTable, rows: np.ndarray, stamp: float) -> np.ndarray:
        dt = self._step(table, rows, stamp)
        moving = table.extra["moving"][rows] > 0.0
        predicted = (
            table.extra["filter_position"][rows] + table.extra["velocity"][rows] * dt[:, None]
        )
        return np.where(moving[:, None], predicted, table.position[rows])

    def position_variance(self, table: TrackTable, rows: np.ndarray) -> np.ndarray:
        return _filter_variance(self, table, rows)

    def position_covariance(self, table: TrackTable, rows: np.ndarray) -> np.ndarray:
        """H P H^T: the position block of the filter's covariance (at the state's time)."""
        return table.extra["covariance"][rows, :3, :3].copy()

    def pair_scores(
        self,
        table: TrackTable,
        f_idx: np.ndarray,
        rows: np.ndarray,
        positions: np.ndarray,
        radii: np.ndarray,
    ) -> np.ndarray:
        """sqrt(y^T G^-1 y), G = (r_track + r_feature)^2 I + H P^- H^T (eq. 4.9 + Mahalanobis)."""
        if not len(f_idx):
            return np.zeros(0)
        G = table.extra["covariance"][rows, :3, :3].copy()
        idx = np.arange(3)
        G[:, idx, idx] += ((table.radius[rows] + radii[f_idx]) ** 2)[:, None]
        y = positions[f_idx] - table.extra["filter_position"][rows]
        w = np.linalg.solve(G, y[:, :, None])[:, :, 0]
        return np.sqrt(np.maximum(np.einsum("ni,ni->n", y, w), 0.0))

    def gate_positions(self, table: TrackTable) -> np.ndarray:
        return table.extra["filter_position"]

    def reach(self, table: TrackTable) -> float:
        """sqrt(max trace H P H^T): the largest eigenvalue of G is at most
        (r_track + r_feature)^2 plus this squared."""
        if not len(table):
            return 0.0
        cov = table.extra["covariance"]
        return float(np.sqrt(max(np.max(cov[:, 0, 0] + cov[:, 1, 1] + cov[:, 2, 2]), 0.0)))
