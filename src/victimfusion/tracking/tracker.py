"""The feature tracker of one feature type (thesis 4.3, Algorithm 1).

The life cycle of a feature track, in one place:

1. **Create.** A feature that is not assigned to an existing track starts a
   new one at the feature's position and radius. The creating feature counts
   as the first detection: the probability starts at ``initial_probability``
   (0.5 for the sensor method) and is updated as *seen* in the same batch.
2. **Predict, assign.** A moving position estimator (``cv_kalman``) first
   predicts every track to the batch's stamp. Each batch then scores every
   (feature, track) pair with eq. 4.9,
   ``d(pos_track, pos_feature) / (radius_track + radius_feature)`` (for
   ``cv_kalman`` on the predicted position, with the predicted uncertainty
   folded in as a Mahalanobis distance), against
   the type's ``new_track_score`` for "new track" (default 1.5). QR-like
   types (``text_match``) only pair features and tracks with the same text.
   The assignment strategy (:mod:`~victimfusion.tracking.assignment`):
   ``greedy`` takes the best hypothesis first and drops all others with the
   same feature or track, exactly as Algorithm 1 / Figure 4.17; ``global``
   minimises the batch's total score instead (7.1).
3. **Update.** An assigned track updates its position and radius (4.3.1) and
   its probability as seen (4.3.2). Every other track inside the batch's field
   of view, and not hidden according to the optional occlusion test, updates
   its probability as unseen.
4. **Confirm.** A track *counts* (is published and fused) once it was
   assigned ``min_features`` features (default 3); before that it is
   tentative, tracked and updated like any other.
5. **Delete.** A track whose probability falls below ``deletion_threshold``
   is deleted. A tentative track that got no feature for ``tentative_timeout``
   stream seconds (default 60) is deleted too: clutter a moving robot leaves
   behind is never seen again and would live forever. Counted tracks never
   expire. Verification tracks (4.6) never decay: they are deleted only by
   id, on the operator's request.
6. **Merge** (optional, ``merge``; not in the thesis). Two tracks of the type
   whose centres stay within their radii (eq. 4.9 score ``d / (r_a + r_b)``
   below ``merge.max_score``) for ``merge.min_duration`` stream seconds become
   one: the younger is merged into the older (features and probability
   combined, see :func:`~victimfusion.tracking.merge.merge_rows`), so feature
   noise that once beat the new-track gate does not leave two tracks of one
   thing (two victims from one face).

With ``greedy``, ties between equal scores are broken by feature order in the
batch, then by track age; ``global`` breaks ties as scipy's linear assignment
does. Both are deterministic: a replay always gives the same tracks.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from ..config import FeatureTypeConfig
from ..errors import VictimFusionError
from ..geometry.fov import points_in_view
from ..messages import Feature, FeatureBatch, SensorView, TrackSnapshot
from .assignment import ASSIGNMENT
from .merge import TrackMerger
from .position import POSITION
from .probability import PROBABILITY, logit
from .table import TrackTable

#: An occlusion test: which of the given points (n×3, already inside the
#: sensor's field of view) the sensor could actually see. The geometry
#: package's ``OcclusionTest`` casts rays through a map.
OcclusionTest = Callable[[SensorView, np.ndarray], np.ndarray]

# Below this many (feature, track) pairs all scores are computed densely;
# above it a k-d tree finds only the pairs that can beat "new track".
_DENSE_PAIRS = 4096


@dataclass(frozen=True)
class BatchResult:
    """What one batch did to a tracker (for tests, logs and the CLI)."""

    assigned: dict[int, int]  # feature index -> track number
    created: tuple[int, ...]  # track numbers created by this batch
    unseen: tuple[int, ...]  # track numbers updated as visible but unseen
    deleted: tuple[int, ...]  # track numbers deleted by this batch
    warnings: tuple[str, ...] = ()  # problems handled without losing anything
    merged: tuple[tuple[int, int], ...] = ()  # (kept, absorbed) track numbers (merge)


class FeatureTracker:
    """Tracks the features of one type over time (Algorithm 1).

    Args:
        feature_type: the type's name, e.g. ``"face"``.
        config: the type's settings (``feature_types.<name>`` of the config).
    """

    def __init__(self, feature_type: str, config: FeatureTypeConfig) -> None:
        self.feature_type = feature_type
        self.config = config
        self.table = TrackTable()
        self._next_number = 1
        #: The strategies of this type (4.3.1, 4.3.2, Algorithm 1), built from the config.
        self.position = POSITION.build(config.position)
        self.probability = PROBABILITY.build(config.probability)
        self.assignment = ASSIGNMENT.build(config.assignment)
        self.position.attach(self.table)
        self._merger = (
            TrackMerger(config.merge, config.text_match)
            if config.merge is not None and not config.verification
            else None
        )
        # text -> numbers of its tracks (text_match types): a feature is compared
        # only with the tracks of its own text, so a batch costs the same at 26 000
        # texts as at 10 (track numbers increase with the rows, so rows are found
        # by binary search).
        self._by_text: dict[str | None, list[int]] = {}

    # ------------------------------------------------------------------ reading
    def __len__(self) -> int:
        return len(self.table)

    def track_id(self, number: int) -> str:
        return f"{self.feature_type}/{number}"  # str(TrackId(type, number)), without the tuple

    def counted_rows(self) -> np.ndarray:
        """Rows of the tracks that count (``n_features >= min_features``)."""
        return np.flatnonzero(self.table.n_features >= self.config.min_features)

    def snapshot(self, row: int) -> TrackSnapshot:
        t = self.table
        return TrackSnapshot(
            id=self.track_id(int(t.number[row])),
            feature_type=self.feature_type,
            position=tuple(float(c) for c in t.position[row]),  # type: ignore[arg-type]
            radius=float(t.radius[row]),
            probability=float(t.probability[row]),
            n_features=int(t.n_features[row]),
            n_visible=int(t.n_visible[row]),
            text=t.text[row],
        )

    def position_covariance(self, rows: np.ndarray | None = None) -> np.ndarray:
        """(n, 3, 3) position uncertainty of the rows (all rows by default), m^2.

        ``cv_kalman``: the filter's H P H^T at the state's time (the last
        batch's stamp, or the end of its coast); ``kalman``: diag(P_k);
        ``static`` / ``mean``: ``radius^2 * I``. See
        :meth:`~victimfusion.tracking.position.PositionEstimator.position_covariance`.
        """
        rows = np.arange(len(self.table)) if rows is None else np.asarray(rows, dtype=np.int64)
        return self.position.position_covariance(self.table, rows)

    def positions_at(self, rows: np.ndarray, stamp: float | None) -> np.ndarray:
        """The rows' positions predicted to ``stamp`` (unchanged for static estimators)."""
        if stamp is None or not self.position.moving:
            return self.table.position[rows]
        return self.position.positions_at(self.table, rows, stamp)

    def tracks(self, include_tentative: bool = False) -> list[TrackSnapshot]:
        """Snapshots of the tracks that count (or of all tracks)."""
        rows = range(len(self.table)) if include_tentative else self.counted_rows()
        return [self.snapshot(int(r)) for r in rows]

    # ------------------------------------------------------------------ writing
    def handle(self, batch: FeatureBatch, occlusion: OcclusionTest | None = None) -> BatchResult:
        """Process one batch: assign, create, update, delete (Algorithm 1)."""
        features = batch.features
        n_old = len(self.table)
        positions = np.array([f.position for f in features], dtype=float).reshape(-1, 3)
        radii = np.array([f.radius for f in features], dtype=float)
        # 2. predict every track to the batch's stamp (moving estimators only)
        self.position.predict_to(self.table, batch.stamp)

        if self.config.verification or n_old == 0 or not features:
            pairs: list[tuple[int, int]] = []  # each verification feature is its own track (4.6)
        else:
            f_idx, rows, scores = self._candidate_pairs(features, positions, radii)
            pairs = self.assignment.assign(
                f_idx, rows, scores, len(features), n_old, self.config.new_track_score
            )

        t = self.table
        assigned_features = np.array([f for f, _ in pairs], dtype=np.int64)
        assigned_rows = np.array([r for _, r in pairs], dtype=np.int64)
        assigned = {int(f): int(t.number[r]) for f, r in pairs}
        # Everything that can fail (the visibility test) happens before the first change.
        warnings: list[str] = []
        unseen_rows = self._visible_unassigned(
            batch.sensor, n_old, assigned_rows, occlusion, warnings
        )

        # 3. update the assigned tracks: position/radius (4.3.1), seen (4.3.2)
        if len(assigned_rows):
            t.n_features[assigned_rows] += 1
            t.n_visible[assigned_rows] += 1
            t.last_stamp[assigned_rows] = batch.stamp
            self.position.update(
                t, assigned_rows, positions[assigned_features], radii[assigned_features]
            )
            self.probability.update(t, assigned_rows, batch.p_seen)

        # ... every other visible track: unseen
        if len(unseen_rows):
            t.n_visible[unseen_rows] += 1
            self.probability.update(t, unseen_rows, batch.p_unseen)
        unseen = tuple(int(n) for n in t.number[unseen_rows])

        # 1. create tracks for the features left over; the creating feature is seen
        taken = np.zeros(len(features), dtype=bool)
        taken[assigned_features] = True
        new_features = np.flatnonzero(~taken)
        created = self._create(batch, new_features, positions, radii)

        # 5. delete what fell below the threshold, and tentative tracks that got no
        #    feature for tentative_timeout stream seconds
        deleted: tuple[int, ...] = ()
        if not self.config.verification:
            doomed = t.probability < self.config.deletion_threshold
            timeout = self.config.tentative_timeout
            if timeout is not None:
                doomed |= (t.n_features < self.config.min_features) & (
                    batch.stamp - t.last_stamp > timeout
                )
            if doomed.any():
                deleted = tuple(int(n) for n in t.number[doomed])
                self._keep(~doomed)
        # 6. merge tracks that kept agreeing
        merged: tuple[tuple[int, int], ...] = ()
        if self._merger is not None:
            changed = set(assigned.values()) | set(created)
            merged = self._merger.update(t, changed, batch.stamp)
            if merged and self.config.text_match:  # the merger removed rows itself
                self._by_text = {}
                for number, text in zip(t.number.tolist(), t.text.tolist(), strict=True):
                    self._by_text.setdefault(text, []).append(number)
        return BatchResult(
            merged=merged,
            assigned=assigned,
            created=created,
            unseen=unseen,
            deleted=deleted,
            warnings=tuple(warnings),
        )

    def add_verification(self, stamp: float, position: Sequence[float], radius: float) -> str:
        """Create a verification track with the operator's position and radius (4.6)."""
        feature = Feature(position=tuple(position), radius=radius)  # type: ignore[arg-type]
        batch = FeatureBatch(
            stamp=stamp,
            detector="operator",
            feature_type=self.feature_type,
            sensor=SensorView(
                frame="operator", position=feature.position, orientation=(0, 0, 0, 1), fov=None
            ),
            p_seen=0.6,  # a static probability ignores them
            p_unseen=0.4,
            features=(feature,),
        )
        created = self.handle(batch).created
        return self.track_id(created[0])

    def delete(self, number: int) -> bool:
        """Delete the track with this number; False when there is none."""
        mask = self.table.number != number
        if mask.all():
            return False
        self._keep(mask)
        return True

    def _keep(self, mask: np.ndarray) -> None:
        """Keep the rows where ``mask`` is True; the text index forgets the others."""
        if self.config.text_match:
            gone = ~mask
            for number, text in zip(
                self.table.number[gone].tolist(), self.table.text[gone].tolist(), strict=True
            ):
                numbers = self._by_text[text]
                numbers.remove(number)
                if not numbers:
                    del self._by_text[text]
        self.table.keep(mask)

    # ------------------------------------------------------------ assignment
    def _candidate_pairs(
        self, features: Sequence[Feature], positions: np.ndarray, radii: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(feature, row, score) of the pairs whose eq. 4.9 score beats "new track".

        Only these can ever be chosen: a feature's own "new track" hypothesis
        (score ``new_track_score``) comes before any pair scoring as much or
        more, so pruning the rest changes nothing (ties go to "new track").
        """
        t = self.table
        s_new = self.config.new_track_score
        n_old = len(t)
        if self.config.text_match:
            return self._candidate_pairs_by_text(features, positions, radii)
        if self.position.moving:
            return self._candidate_pairs_moving(positions, radii)
        if len(features) * n_old <= _DENSE_PAIRS:
            diff = positions[:, None, :] - t.position[None, :, :]
            dist = np.sqrt(np.einsum("ftk,ftk->ft", diff, diff))
            score = dist / (t.radius[None, :] + radii[:, None])  # eq. 4.9
            f_idx, rows = np.nonzero(score < s_new)
            scores = score[f_idx, rows]
        else:
            tree = cKDTree(t.position)
            # score < s_new  =>  d < s_new * (r_track + r_feature) <= s_new * (r_max + r_feature)
            reach = s_new * (radii + t.radius.max())
            hits = tree.query_ball_point(positions, reach)
            counts = np.fromiter((len(h) for h in hits), dtype=np.int64, count=len(hits))
            f_idx = np.repeat(np.arange(len(features)), counts)
            rows = np.fromiter((r for h in hits for r in h), dtype=np.int64, count=counts.sum())
            d = np.linalg.norm(positions[f_idx] - t.position[rows], axis=1)
            scores = d / (t.radius[rows] + radii[f_idx])  # eq. 4.9
            keep = scores < s_new
            f_idx, rows, scores = f_idx[keep], rows[keep], scores[keep]
        return f_idx, rows, scores

    def _candidate_pairs_by_text(
        self, features: Sequence[Feature], positions: np.ndarray, radii: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """:meth:`_candidate_pairs` for text_match types: only tracks of the same text."""
        t = self.table
        f_list: list[int] = []
        row_list: list[np.ndarray] = []
        for i, f in enumerate(features):
            numbers = self._by_text.get(f.text)
            if numbers:
                rows = np.searchsorted(t.number, numbers)
                f_list.extend([i] * len(rows))
                row_list.append(rows)
        if not f_list:
            empty = np.zeros(0, dtype=np.int64)
            return empty, empty, np.zeros(0)
        f_idx = np.array(f_list, dtype=np.int64)
        rows = np.concatenate(row_list).astype(np.int64)
        scores = self.position.pair_scores(t, f_idx, rows, positions, radii)  # eq. 4.9
        keep = scores < self.config.new_track_score
        return f_idx[keep], rows[keep], scores[keep]

    def _candidate_pairs_moving(
        self, positions: np.ndarray, radii: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """:meth:`_candidate_pairs` with the estimator's own gate score (``cv_kalman``).

        A k-d tree over the predicted positions finds the pairs within the
        widest reach any track's uncertainty allows; the estimator scores them.
        """
        t = self.table
        s_new = self.config.new_track_score
        n_f, n_old = len(positions), len(t)
        if n_f * n_old <= _DENSE_PAIRS:
            f_idx = np.repeat(np.arange(n_f), n_old)
            rows = np.tile(np.arange(n_old), n_f)
        else:
            tree = cKDTree(self.position.gate_positions(t))
            extra = self.position.reach(t)
            reach = s_new * np.sqrt((radii + t.radius.max()) ** 2 + extra**2)
            hits = tree.query_ball_point(positions, reach)
            counts = np.fromiter((len(h) for h in hits), dtype=np.int64, count=len(hits))
            f_idx = np.repeat(np.arange(n_f), counts)
            rows = np.fromiter((r for h in hits for r in h), dtype=np.int64, count=counts.sum())
        scores = self.position.pair_scores(t, f_idx, rows, positions, radii)
        keep = scores < s_new
        return f_idx[keep], rows[keep], scores[keep]

    # ------------------------------------------------------------ visibility
    def _visible_unassigned(
        self,
        sensor: SensorView,
        n_old: int,
        assigned_rows: np.ndarray,
        occlusion: OcclusionTest | None,
        warnings: list[str],
    ) -> np.ndarray:
        """Rows of existing tracks that the sensor should have seen but got no feature.

        When the occlusion test fails (e.g. a sensor below the map's floor),
        no track is counted as unseen in this batch: a track must never be
        lost because the map could not answer.
        """
        if n_old == 0 or sensor.fov is None or not self.probability.observes_unseen:
            return np.zeros(0, dtype=np.int64)
        inside = points_in_view(sensor, self.table.position[:n_old])
        inside[assigned_rows] = False
        rows = np.flatnonzero(inside)
        if occlusion is not None and len(rows):
            # Hook for ray casting through a map: a track behind a wall is not "unseen".
            try:
                visible = np.asarray(occlusion(sensor, self.table.position[rows]), dtype=bool)
            except VictimFusionError as exc:
                warnings.append(f"occlusion test failed, no track counted as unseen: {exc}")
                return np.zeros(0, dtype=np.int64)
            rows = rows[visible]
        return rows

    # -------------------------------------------------------------- creation
    def _create(
        self,
        batch: FeatureBatch,
        new_features: np.ndarray,
        positions: np.ndarray,
        radii: np.ndarray,
    ) -> tuple[int, ...]:
        n = len(new_features)
        if n == 0:
            return ()
        numbers = np.arange(self._next_number, self._next_number + n, dtype=np.int64)
        self._next_number += n
        p0 = self.config.initial_probability
        rows = self.table.append(
            number=numbers,
            position=positions[new_features].copy(),
            radius=radii[new_features].copy(),
            n_features=np.ones(n, dtype=np.int64),
            n_visible=np.ones(n, dtype=np.int64),
            probability=np.full(n, p0),
            log_odds=np.full(n, logit(p0) if p0 < 1.0 else np.inf),
            kalman_variance=np.ones((n, 4)),  # P_0 = I (4.3.1)
            text=np.array([batch.features[i].text for i in new_features] + [None], dtype=object)[
                :-1
            ],
            first_stamp=np.full(n, batch.stamp),
            last_stamp=np.full(n, batch.stamp),
        )
        if self.config.text_match:
            for number, i in zip(numbers.tolist(), new_features.tolist(), strict=True):
                self._by_text.setdefault(batch.features[i].text, []).append(number)
        self.position.init(
            self.table, rows, positions[new_features], radii[new_features], batch.stamp
        )
        # The creating feature is the track's first detection (DESIGN.md).
        self.probability.init(self.table, rows, batch.p_seen)
        return tuple(int(x) for x in numbers)
