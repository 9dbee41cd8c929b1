"""The state of one tracker's feature tracks, stored column-wise.

A tracker may hold thousands of tracks, and every batch touches all of those
in its sensor's field of view, so the tracks live in numpy columns (one row a
track) rather than in one Python object each. The strategies of 4.3.1 and
4.3.2 update these columns in place.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass
class TrackTable:
    """One row per live feature track of one feature type.

    Attributes:
        number: the per-type serial number of each track (its id is ``type/number``).
        position: (n, 3) estimated position in ``map`` (4.3.1).
        radius: (n,) estimated radius in metres (4.3.1).
        n_features: features assigned so far, the creating one included (N_features, eq. 4.18).
        n_visible: updates in which the track was seen or should have been (N_visible, eq. 4.18).
        probability: existence probability P(f | z_1:t) (4.3.2).
        log_odds: log-odds of ``probability`` for the sensor method (eq. 4.19 in log-odds form).
        kalman_variance: (n, 4) diagonal of the Kalman covariance P_k over (x, y, z, radius)
            (eq. 4.12-4.17; with P_0 = I, A = H = I, Q = 0 and a diagonal R it stays diagonal).
        text: decoded text of QR-like tracks, else None.
        first_stamp / last_stamp: stamp of the creating feature and of the last assigned one.
        extra: columns a position estimator adds for its own state, by name (e.g. the
            ``cv_kalman`` filter's ``velocity`` (n, 3), ``covariance`` (n, 6, 6) and
            ``state_stamp`` (n,)); appended as zeros, kept and copied like the others.
    """

    number: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    position: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    radius: np.ndarray = field(default_factory=lambda: np.zeros(0))
    n_features: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    n_visible: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    probability: np.ndarray = field(default_factory=lambda: np.zeros(0))
    log_odds: np.ndarray = field(default_factory=lambda: np.zeros(0))
    kalman_variance: np.ndarray = field(default_factory=lambda: np.zeros((0, 4)))
    text: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=object))
    first_stamp: np.ndarray = field(default_factory=lambda: np.zeros(0))
    last_stamp: np.ndarray = field(default_factory=lambda: np.zeros(0))
    extra: dict[str, np.ndarray] = field(default_factory=dict)

    _COLUMNS = (
        "number",
        "position",
        "radius",
        "n_features",
        "n_visible",
        "probability",
        "log_odds",
        "kalman_variance",
        "text",
        "first_stamp",
        "last_stamp",
    )

    def __len__(self) -> int:
        return len(self.number)

    def add_column(self, name: str, shape: tuple[int, ...]) -> None:
        """Add an ``extra`` column of per-row ``shape`` (zeros for the rows there are)."""
        if name not in self.extra:
            self.extra[name] = np.zeros((len(self), *shape))

    def append(self, **columns: np.ndarray) -> np.ndarray:
        """Append rows (every column must be given); returns the new rows' indices.

        The ``extra`` columns get zero rows; their owner fills them.
        """
        start = len(self)
        for name in self._COLUMNS:
            setattr(self, name, np.concatenate([getattr(self, name), columns[name]]))
        n = len(self) - start
        for name, col in self.extra.items():
            self.extra[name] = np.concatenate([col, np.zeros((n, *col.shape[1:]))])
        return np.arange(start, len(self))

    def keep(self, mask: np.ndarray) -> None:
        """Keep only the rows where ``mask`` is True (deletes the others)."""
        for name in self._COLUMNS:
            setattr(self, name, getattr(self, name)[mask])
        for name, col in self.extra.items():
            self.extra[name] = col[mask]

    def copy(self) -> TrackTable:
        return TrackTable(
            **{name: getattr(self, name).copy() for name in self._COLUMNS},
            extra={name: col.copy() for name, col in self.extra.items()},
        )
