"""Rigid transforms and a time-stamped transform buffer (thesis eq. 4.3 and 4.7, Section 5.2).

A :class:`Transform` maps coordinates from a *source* frame into a *target*
frame: ``p_target = R · p_source + t``. Equivalently it is the pose of the
source frame in the target frame (position ``t``, orientation quaternion
``R`` as x, y, z, w, the ROS order). ``transform_camera_to_world`` of
eq. 4.3/4.7 is ``buffer.lookup("map", "kinect", stamp)``.

:class:`TransformBuffer` plays the role of ROS tf2 (the thesis uses a
``tf::TransformListener``, Section 5.2): a tree of named frames linked by
static or time-stamped transforms, looked up by chaining through the tree
with linear interpolation of positions and spherical interpolation (slerp)
of orientations between stamps.

Frames follow REP-103: a body frame has x forward, y left, z up; a camera's
optical frame has z forward, x right, y down. :data:`OPTICAL_TO_BODY` is the
constant rotation between the two.

All rotation maths is done by :class:`scipy.spatial.transform.Rotation`.
"""

from __future__ import annotations

import bisect
from collections.abc import Iterable
from dataclasses import dataclass, field

import numpy as np
from scipy.spatial.transform import Rotation, Slerp

from ..errors import GeometryError

__all__ = [
    "BODY_TO_OPTICAL",
    "OPTICAL_TO_BODY",
    "Transform",
    "TransformBuffer",
    "body_to_optical",
    "interpolate",
    "optical_to_body",
]


def _vector(value: object, size: int, name: str) -> np.ndarray:
    """``value`` as a finite float vector of length ``size``, else :class:`GeometryError`."""
    try:
        arr = np.asarray(value, dtype=float).reshape(-1)
    except (TypeError, ValueError) as exc:
        raise GeometryError(f"{name} must be {size} numbers, got {value!r}") from exc
    if arr.shape != (size,):
        raise GeometryError(f"{name} must be {size} numbers, got {value!r}")
    if not np.all(np.isfinite(arr)):
        raise GeometryError(f"{name} must be finite, got {arr.tolist()!r}")
    return arr


def _points(points: object, name: str = "points") -> tuple[np.ndarray, bool]:
    """``points`` as an (n, 3) float array and whether a single (3,) point was given."""
    arr = np.asarray(points, dtype=float)
    if arr.shape == (3,):
        return arr.reshape(1, 3), True
    if arr.ndim != 2 or arr.shape[1] != 3:
        raise GeometryError(f"{name} must have shape (n, 3) or (3,), got {arr.shape}")
    return arr, False


@dataclass(frozen=True, eq=False)
class Transform:
    """A rigid transform: the pose of a source frame in a target frame.

    Args:
        position: Translation ``t`` (x, y, z) in metres.
        orientation: Rotation ``R`` as a quaternion (x, y, z, w); normalised
            on construction.

    Raises:
        GeometryError: When a value is not finite, has the wrong length, or
            the quaternion has zero length.
    """

    position: np.ndarray = field(default_factory=lambda: np.zeros(3))
    orientation: np.ndarray = field(default_factory=lambda: np.array([0.0, 0.0, 0.0, 1.0]))

    def __post_init__(self) -> None:
        position = _vector(self.position, 3, "transform position")
        orientation = _vector(self.orientation, 4, "transform orientation (x, y, z, w)")
        norm = float(np.linalg.norm(orientation))
        if norm < 1e-9:
            raise GeometryError(
                f"transform orientation (x, y, z, w) must have non-zero length, "
                f"got {orientation.tolist()!r}"
            )
        position.setflags(write=False)
        orientation = orientation / norm
        orientation.setflags(write=False)
        object.__setattr__(self, "position", position)
        object.__setattr__(self, "orientation", orientation)

    # -- construction -----------------------------------------------------

    @classmethod
    def identity(cls) -> Transform:
        """The transform that changes nothing."""
        return cls()

    @classmethod
    def from_rotation(
        cls, rotation: Rotation, position: Iterable[float] = (0.0, 0.0, 0.0)
    ) -> Transform:
        """A transform from a scipy :class:`Rotation` and an optional translation."""
        return cls(np.asarray(position, dtype=float), rotation.as_quat())

    @classmethod
    def from_matrix(cls, matrix: object) -> Transform:
        """A transform from a 4×4 homogeneous matrix ``[[R, t], [0, 0, 0, 1]]``.

        Raises:
            GeometryError: When the matrix is not 4×4, not finite, or its
                upper-left 3×3 block is not a rotation.
        """
        m = np.asarray(matrix, dtype=float)
        if m.shape != (4, 4):
            raise GeometryError(f"a transform matrix must be 4x4, got shape {m.shape}")
        if not np.all(np.isfinite(m)):
            raise GeometryError("a transform matrix must be finite")
        rot = m[:3, :3]
        if not np.allclose(rot @ rot.T, np.eye(3), atol=1e-6) or np.linalg.det(rot) < 0.0:
            raise GeometryError("the upper-left 3x3 block of a transform matrix must be a rotation")
        return cls(m[:3, 3], Rotation.from_matrix(rot).as_quat())

    # -- views ------------------------------------------------------------

    @property
    def rotation(self) -> Rotation:
        """The orientation as a scipy :class:`Rotation`."""
        return Rotation.from_quat(self.orientation)

    def as_matrix(self) -> np.ndarray:
        """The 4×4 homogeneous matrix ``[[R, t], [0, 0, 0, 1]]``."""
        m = np.eye(4)
        m[:3, :3] = self.rotation.as_matrix()
        m[:3, 3] = self.position
        return m

    # -- operations -------------------------------------------------------

    def apply(self, points: object) -> np.ndarray:
        """Map points from the source frame into the target frame (eq. 4.3).

        Args:
            points: An (n, 3) array, or a single (3,) point.

        Returns:
            ``R · p + t`` with the same shape as ``points``.
        """
        arr, single = _points(points)
        out = self.rotation.apply(arr) + self.position
        return out[0] if single else out

    def apply_vector(self, vectors: object) -> np.ndarray:
        """Rotate direction vectors from the source into the target frame (eq. 4.7).

        Directions are not translated: ``R · v``.

        Args:
            vectors: An (n, 3) array, or a single (3,) vector.
        """
        arr, single = _points(vectors, "vectors")
        out = self.rotation.apply(arr)
        return out[0] if single else out

    def compose(self, other: Transform) -> Transform:
        """``self ∘ other``: first ``other``, then ``self``.

        If ``self`` maps frame b into a and ``other`` maps c into b, the
        result maps c into a: ``T_a_c = T_a_b.compose(T_b_c)``.
        """
        rot = self.rotation
        moved = rot.apply(np.array(other.position))  # scipy needs a writable array
        return Transform(moved + self.position, (rot * other.rotation).as_quat())

    def __matmul__(self, other: Transform) -> Transform:
        return self.compose(other)

    def inverse(self) -> Transform:
        """The transform from the target frame back into the source frame."""
        inv = self.rotation.inv()
        return Transform(-inv.apply(np.array(self.position)), inv.as_quat())

    def is_close(self, other: Transform, atol: float = 1e-9) -> bool:
        """Whether two transforms map every point to within ``atol`` (q and −q are equal)."""
        same_rot = abs(float(np.dot(self.orientation, other.orientation))) >= 1.0 - atol
        return same_rot and bool(np.allclose(self.position, other.position, atol=atol))

    def __repr__(self) -> str:
        p = ", ".join(f"{c:.6g}" for c in self.position)
        q = ", ".join(f"{c:.6g}" for c in self.orientation)
        return f"Transform(position=[{p}], orientation=[{q}])"


def interpolate(a: Transform, b: Transform, fraction: float) -> Transform:
    """Interpolate between two transforms: lerp of positions, slerp of orientations.

    Args:
        a: The transform at ``fraction == 0``.
        b: The transform at ``fraction == 1``.
        fraction: In [0, 1].
    """
    fraction = float(fraction)
    position = (1.0 - fraction) * a.position + fraction * b.position
    slerp = Slerp([0.0, 1.0], Rotation.from_quat(np.stack([a.orientation, b.orientation])))
    return Transform(position, slerp([fraction]).as_quat()[0])


#: The rotation that maps a camera's optical frame (z forward, x right, y down)
#: into its REP-103 body frame (x forward, y left, z up): optical z → body x,
#: optical x → body −y, optical y → body −z. Its quaternion (−0.5, 0.5, −0.5, 0.5)
#: is the static ``<camera>_link → <camera>_optical_frame`` transform of ROS drivers.
OPTICAL_TO_BODY = Transform.from_rotation(
    Rotation.from_matrix([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])
)
#: The inverse of :data:`OPTICAL_TO_BODY`.
BODY_TO_OPTICAL = OPTICAL_TO_BODY.inverse()


def optical_to_body(points: object) -> np.ndarray:
    """Rotate points or directions from a camera's optical frame into its body frame."""
    return OPTICAL_TO_BODY.apply_vector(points)


def body_to_optical(points: object) -> np.ndarray:
    """Rotate points or directions from a camera's body frame into its optical frame."""
    return BODY_TO_OPTICAL.apply_vector(points)


@dataclass
class _Edge:
    """The transforms from a child frame to its parent, static or over time."""

    parent: str
    static: Transform | None = None
    stamps: list[float] = field(default_factory=list)
    transforms: list[Transform] = field(default_factory=list)

    def at(self, stamp: float | None, child: str) -> Transform:
        if self.static is not None:
            return self.static
        if stamp is None:
            return self.transforms[-1]
        first, last = self.stamps[0], self.stamps[-1]
        if not first <= stamp <= last:
            raise GeometryError(
                f"transform {self.parent!r} -> {child!r} at stamp {stamp!r} is out of range: "
                f"the buffer holds stamps {first!r} to {last!r} (extrapolation is not done)"
            )
        i = bisect.bisect_left(self.stamps, stamp)
        if self.stamps[i] == stamp:
            return self.transforms[i]
        t0, t1 = self.stamps[i - 1], self.stamps[i]
        return interpolate(self.transforms[i - 1], self.transforms[i], (stamp - t0) / (t1 - t0))


class TransformBuffer:
    """Named frames linked by static and time-stamped transforms, like ROS tf2.

    Each frame has at most one parent, so the frames form a forest; a lookup
    chains the transforms from the source frame up to the common ancestor and
    down to the target. Moving transforms are interpolated between stored
    stamps (lerp + slerp); stamps outside the stored range raise rather than
    extrapolate.

    Args:
        cache_seconds: How long moving transforms are kept, measured back from
            the newest stamp of each link (tf2's default is 10 s).

    Example:
        >>> buf = TransformBuffer()
        >>> buf.set_static("base_link", "kinect", Transform([0.1, 0.0, 0.5]))
        >>> buf.set_transform("map", "base_link", Transform([1.0, 0.0, 0.0]), stamp=0.0)
        >>> buf.set_transform("map", "base_link", Transform([2.0, 0.0, 0.0]), stamp=1.0)
        >>> buf.lookup("map", "kinect", 0.5).position.tolist()
        [1.6, 0.0, 0.5]
    """

    def __init__(self, cache_seconds: float = 10.0) -> None:
        if not cache_seconds > 0.0:
            raise GeometryError(f"cache_seconds must be > 0, got {cache_seconds!r}")
        self.cache_seconds = float(cache_seconds)
        self._edges: dict[str, _Edge] = {}

    # -- filling ----------------------------------------------------------

    def _edge(self, parent: str, child: str, static: bool) -> _Edge:
        for name, what in ((parent, "parent"), (child, "child")):
            if not isinstance(name, str) or not name:
                raise GeometryError(f"{what} frame must be a non-empty string, got {name!r}")
        if parent == child:
            raise GeometryError(f"a frame cannot be its own parent: {parent!r}")
        edge = self._edges.get(child)
        if edge is None:
            # Refuse a link that would close a loop (parent already below child).
            frame: str | None = parent
            while frame is not None:
                if frame == child:
                    raise GeometryError(
                        f"linking {parent!r} -> {child!r} would make a loop in the frame tree"
                    )
                frame = self._edges[frame].parent if frame in self._edges else None
            edge = self._edges[child] = _Edge(parent)
        elif edge.parent != parent:
            raise GeometryError(
                f"frame {child!r} already has parent {edge.parent!r}; a frame has one parent, "
                f"got {parent!r}"
            )
        if static and edge.transforms:
            raise GeometryError(f"{parent!r} -> {child!r} is a moving transform, not static")
        if not static and edge.static is not None:
            raise GeometryError(f"{parent!r} -> {child!r} is a static transform, not moving")
        return edge

    def set_static(self, parent: str, child: str, transform: Transform) -> None:
        """Store a transform that holds at all times (e.g. ``base_link`` → ``kinect``).

        Args:
            parent: The target frame of ``transform``.
            child: The source frame of ``transform`` (the pose of ``child`` in ``parent``).
            transform: Maps ``child`` coordinates into ``parent`` coordinates.
        """
        self._edge(parent, child, static=True).static = transform

    def set_transform(self, parent: str, child: str, transform: Transform, stamp: float) -> None:
        """Store a moving transform (e.g. ``map`` → ``base_link`` from localisation) at ``stamp``.

        Stamps may arrive out of order; a repeated stamp replaces the old value.

        Raises:
            GeometryError: When ``stamp`` is not finite or the link is static.
        """
        stamp = float(stamp)
        if not np.isfinite(stamp):
            raise GeometryError(f"stamp of {parent!r} -> {child!r} must be finite, got {stamp!r}")
        edge = self._edge(parent, child, static=False)
        i = bisect.bisect_left(edge.stamps, stamp)
        if i < len(edge.stamps) and edge.stamps[i] == stamp:
            edge.transforms[i] = transform
        else:
            edge.stamps.insert(i, stamp)
            edge.transforms.insert(i, transform)
        oldest = edge.stamps[-1] - self.cache_seconds
        # keep the last stamp before the window too, so every stamp inside the
        # window can still be interpolated (as tf2 does)
        drop = max(bisect.bisect_left(edge.stamps, oldest) - 1, 0)
        if drop:
            del edge.stamps[:drop]
            del edge.transforms[:drop]

    # -- queries ----------------------------------------------------------

    @property
    def frames(self) -> frozenset[str]:
        """All frame names the buffer knows."""
        return frozenset(self._edges) | frozenset(e.parent for e in self._edges.values())

    def _chain(self, frame: str) -> list[str]:
        """``frame`` and its ancestors up to the root."""
        chain = [frame]
        while chain[-1] in self._edges:
            chain.append(self._edges[chain[-1]].parent)
        return chain

    def _to_ancestor(self, chain: list[str], stamp: float | None) -> Transform:
        """The transform from ``chain[0]`` into ``chain[-1]`` at ``stamp``."""
        result = Transform.identity()
        for child in reversed(chain[:-1]):
            result = result.compose(self._edges[child].at(stamp, child))
        return result

    def _path(self, target: str, source: str) -> tuple[list[str], list[str]]:
        known = self.frames
        for name, what in ((target, "target"), (source, "source")):
            if name not in known:
                raise GeometryError(
                    f"unknown {what} frame {name!r}; known frames: {sorted(known)!r}"
                )
        up_source, up_target = self._chain(source), self._chain(target)
        common = set(up_target)
        for i, frame in enumerate(up_source):
            if frame in common:
                return up_source[: i + 1], up_target[: up_target.index(frame) + 1]
        raise GeometryError(
            f"frames {target!r} and {source!r} are not connected: their roots are "
            f"{up_target[-1]!r} and {up_source[-1]!r}"
        )

    def latest_common_stamp(self, target: str, source: str) -> float | None:
        """The newest stamp at which every moving link between the frames is known.

        ``None`` when the path has only static links.

        Raises:
            GeometryError: When the frames are unknown or not connected, or
                the moving links share no stamp range.
        """
        up_source, up_target = self._path(target, source)
        edges = [self._edges[f] for f in up_source[:-1] + up_target[:-1]]
        moving = [e for e in edges if e.static is None]
        if not moving:
            return None
        latest = min(e.stamps[-1] for e in moving)
        if latest < max(e.stamps[0] for e in moving):
            raise GeometryError(
                f"the links between {target!r} and {source!r} share no common stamp range"
            )
        return latest

    def lookup(self, target: str, source: str, stamp: float | None = None) -> Transform:
        """The transform that maps ``source`` coordinates into ``target`` at ``stamp``.

        Same argument order as tf2's ``lookupTransform(target, source, time)``.

        Args:
            target: The frame to express data in (e.g. ``"map"``).
            source: The frame the data is in (e.g. ``"kinect"``).
            stamp: Time in seconds; ``None`` means the latest stamp common to
                all moving links on the path (tf2's ``Time(0)``).

        Raises:
            GeometryError: When a frame is unknown, the frames are not
                connected, or ``stamp`` lies outside a link's stored range.
        """
        if stamp is None:
            stamp = self.latest_common_stamp(target, source)
        elif not np.isfinite(float(stamp)):
            raise GeometryError(f"lookup stamp must be finite, got {stamp!r}")
        up_source, up_target = self._path(target, source)
        source_to_common = self._to_ancestor(up_source, stamp)
        target_to_common = self._to_ancestor(up_target, stamp)
        return target_to_common.inverse().compose(source_to_common)

    def can_transform(self, target: str, source: str, stamp: float | None = None) -> bool:
        """Whether :meth:`lookup` would succeed."""
        try:
            self.lookup(target, source, stamp)
        except GeometryError:
            return False
        return True
