"""A small TF buffer: frame trees from ``/tf`` and ``/tf_static``, looked up at any time.

Each frame has at most one parent. A *static* edge holds one transform valid at all
times; a *dynamic* edge holds a time series of transforms. To answer
``lookup(target, source, t)`` — the pose of ``source`` expressed in ``target`` at time
``t``, i.e. the transform that maps points from ``source`` coordinates into ``target``
coordinates, as tf2's ``lookupTransform(target, source, t)`` — the buffer walks from
both frames up to their nearest common ancestor ``C`` and composes

    T_target_source(t) = T_C_target(t)⁻¹ · T_C_source(t)

where each dynamic edge is interpolated at ``t``: translation linearly, rotation by
slerp (:func:`pomona.geometry.interp_series`, :func:`pomona.geometry.slerp`).

A query outside an edge's buffered time range fails with :class:`TfLookupError`
unless it is within ``tolerance_ns`` of the range, in which case the end sample is
used (or, with ``extrapolate=True``, translation and rotation are extrapolated
linearly from the last two samples). ``stamp_ns=None`` asks for the latest time at
which every dynamic edge of the chain is known (tf2's "time 0").
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, field

import numpy as np

from pomona.errors import PomonaError
from pomona.geometry import interp_series, se3_inverse, se3_matrix, slerp
from pomona.types import Pose3D, Transform


class TfLookupError(PomonaError, LookupError):
    """A TF query cannot be answered: unknown frame, disconnected trees, or a time outside the buffer."""


@dataclass
class _Edge:
    """The transforms of one child frame in its parent (static: one sample; dynamic: a series)."""

    parent: str
    static: bool
    stamps: list[int] = field(default_factory=list)
    poses: list[Pose3D] = field(default_factory=list)
    _arrays: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None

    def add(self, stamp_ns: int, pose: Pose3D) -> None:
        if self.static:
            self.stamps, self.poses = [stamp_ns], [pose]
        else:
            self.stamps.append(stamp_ns)
            self.poses.append(pose)
        self._arrays = None

    def arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(stamps int64, positions (N,3), quaternions (N,4))`` sorted by time (cached until the next add)."""
        if self._arrays is None:
            t = np.asarray(self.stamps, dtype=np.int64)
            order = np.argsort(t, kind="stable")
            pos = np.array([p.position for p in self.poses])[order]
            quat = np.array([p.quaternion for p in self.poses])[order]
            self._arrays = (t[order], pos, quat)
        return self._arrays


class TfBuffer:
    """Holds transforms and answers "pose of frame A in frame B at time t".

    ``tolerance_ns`` is how far outside a dynamic edge's buffered time range a query
    may fall and still be answered; ``extrapolate`` chooses between holding the end
    sample (default) and linear extrapolation within that tolerance.
    """

    def __init__(self, *, tolerance_ns: int = 0, extrapolate: bool = False) -> None:
        if tolerance_ns < 0:
            raise ValueError("tolerance_ns must be >= 0")
        self.tolerance_ns = int(tolerance_ns)
        self.extrapolate = bool(extrapolate)
        self._edges: dict[str, _Edge] = {}

    # ------------------------------------------------------------ filling
    def add(self, tf: Transform) -> None:
        """Add one transform (static or dynamic).

        A static transform replaces the edge's previous value. A frame cannot change
        parent, nor switch between static and dynamic: both raise :class:`TfLookupError`.
        """
        parent, child = tf.parent_frame.lstrip("/"), tf.child_frame.lstrip("/")
        if not parent or not child:
            raise TfLookupError(f"transform with an empty frame name ({tf.parent_frame!r} -> {tf.child_frame!r})")
        if parent == child:
            raise TfLookupError(f"transform from frame {child!r} to itself")
        edge = self._edges.get(child)
        if edge is None:
            edge = self._edges[child] = _Edge(parent, bool(tf.static))
        elif edge.parent != parent:
            raise TfLookupError(f"frame {child!r} has parent {edge.parent!r}; a transform gives it parent {parent!r}")
        elif edge.static != bool(tf.static):
            kind = "static" if edge.static else "dynamic"
            got = "static" if tf.static else "dynamic"
            raise TfLookupError(f"frame {child!r} is {kind} in this buffer; got a {got} transform")
        edge.add(int(tf.stamp_ns), tf.pose)

    def add_all(self, transforms: Iterable[Transform]) -> int:
        """Add every transform of ``transforms``; return how many were added."""
        n = 0
        for tf in transforms:
            self.add(tf)
            n += 1
        return n

    # ------------------------------------------------------------ inspection
    def frames(self) -> list[str]:
        """Every frame the buffer knows (parents and children), sorted."""
        names = set(self._edges)
        names.update(e.parent for e in self._edges.values())
        return sorted(names)

    def parent(self, frame: str) -> str | None:
        """The parent of ``frame``, or ``None`` for a root (or unknown) frame."""
        edge = self._edges.get(frame.lstrip("/"))
        return edge.parent if edge else None

    def time_range(self, child_frame: str) -> tuple[int, int] | None:
        """``(first, last)`` stamp of a dynamic edge, or ``None`` for a static or unknown one."""
        edge = self._edges.get(child_frame.lstrip("/"))
        if edge is None or edge.static:
            return None
        t = edge.arrays()[0]
        return int(t[0]), int(t[-1])

    def latest_time(self, target_frame: str, source_frame: str) -> int | None:
        """The newest stamp at which ``target_frame`` → ``source_frame`` can be looked up without extrapolating.

        That is the oldest of the newest samples of the dynamic edges between them (tf2's "time 0");
        ``2**63 - 1`` when every edge is static; ``None`` for unknown or unconnected frames. A live
        scan stamped at or before it has its final pose (:class:`pomona.ros.tf_poses.LiveTfPoses`).
        """
        try:
            up_s, up_t = self._path_edges(target_frame.lstrip("/"), source_frame.lstrip("/"))
        except TfLookupError:
            return None
        newest = self._newest_common(up_s + up_t)
        return 2**63 - 1 if newest is None else newest

    def clear_dynamic(self) -> None:
        """Forget every dynamic edge (a live stream started again); the static tree stays."""
        self._edges = {child: e for child, e in self._edges.items() if e.static}

    def prune(self, before_ns: int) -> int:
        """Drop dynamic samples older than ``before_ns``, keeping the newest one before it (a live buffer stays
        bounded and a lookup at ``before_ns`` still interpolates); return how many were dropped."""
        dropped = 0
        for edge in self._edges.values():
            if edge.static or len(edge.stamps) < 2:
                continue
            t = edge.arrays()[0]
            k = int(np.searchsorted(t, int(before_ns), side="right")) - 1  # newest sample at or before before_ns
            if k <= 0:
                continue
            order = np.argsort(np.asarray(edge.stamps, dtype=np.int64), kind="stable")
            keep = order[k:]
            edge.stamps = [edge.stamps[i] for i in keep]
            edge.poses = [edge.poses[i] for i in keep]
            edge._arrays = None
            dropped += k
        return dropped

    # ------------------------------------------------------------ queries
    def _path_edges(self, target: str, source: str) -> tuple[list[str], list[str]]:
        """The child frames of the edges from ``source`` and from ``target`` up to their common ancestor
        (:class:`TfLookupError` for unknown or unconnected frames)."""
        if target == source:
            return [], []
        known = self.frames()
        for name in (target, source):
            if name not in known:
                listed = ", ".join(known) if known else "(none)"
                raise TfLookupError(f"unknown frame {name!r}; known frames: {listed}")
        up_s, up_t = self._chain(source), self._chain(target)
        common = next((f for f in up_s if f in set(up_t)), None)
        if common is None:
            raise TfLookupError(
                f"frames {source!r} and {target!r} are not connected "
                f"({source!r} is under root {up_s[-1]!r}, {target!r} under root {up_t[-1]!r})"
            )
        return up_s[: up_s.index(common)], up_t[: up_t.index(common)]

    def _chain(self, frame: str) -> list[str]:
        """``[frame, parent, grandparent, …, root]``."""
        chain = [frame]
        seen = {frame}
        while (edge := self._edges.get(chain[-1])) is not None:
            if edge.parent in seen:
                raise TfLookupError(f"frame tree has a loop through {edge.parent!r}")
            chain.append(edge.parent)
            seen.add(edge.parent)
        return chain

    def _edge_matrix(self, child: str, stamp_ns: int) -> np.ndarray:
        edge = self._edges[child]
        t, pos, quat = edge.arrays()
        if edge.static:
            return se3_matrix(pos[-1], quat[-1])
        lo, hi = int(t[0]), int(t[-1])
        if stamp_ns < lo - self.tolerance_ns or stamp_ns > hi + self.tolerance_ns:
            off = lo - stamp_ns if stamp_ns < lo else stamp_ns - hi
            side = "before" if stamp_ns < lo else "after"
            raise TfLookupError(
                f"time {stamp_ns} is {off / 1e6:.3f} ms {side} the buffered range [{lo}, {hi}] of "
                f"{edge.parent} -> {child} (tolerance {self.tolerance_ns / 1e6:.3f} ms)"
            )
        if t.size == 1:
            return se3_matrix(pos[0], quat[0])
        p = interp_series(np.array([stamp_ns]), t, pos, extrapolate=self.extrapolate)[0]
        # Bracketing samples and the fraction between them (beyond [0, 1] only when extrapolating).
        k = int(np.clip(np.searchsorted(t, stamp_ns, side="right"), 1, t.size - 1))
        span = float(t[k] - t[k - 1])
        w = float(stamp_ns - t[k - 1]) / span if span > 0 else 0.0
        if not self.extrapolate:
            w = min(max(w, 0.0), 1.0)
        q = slerp(quat[k - 1], quat[k], w)
        return se3_matrix(p, q)

    def _newest_common(self, frames: Iterable[str]) -> int | None:
        """The oldest of the newest samples of the dynamic edges of ``frames`` (None: all static)."""
        lasts = [int(self._edges[f].arrays()[0][-1]) for f in frames if not self._edges[f].static]
        return min(lasts) if lasts else None

    def lookup_matrix(self, target_frame: str, source_frame: str, stamp_ns: int | None = None) -> np.ndarray:
        """4×4 transform mapping ``source_frame`` coordinates to ``target_frame`` coordinates at ``stamp_ns``."""
        target, source = target_frame.lstrip("/"), source_frame.lstrip("/")
        if target == source:
            return np.eye(4)
        edges_s, edges_t = self._path_edges(target, source)
        if stamp_ns is None:
            stamp_ns = self._newest_common(edges_s + edges_t) or 0
        stamp_ns = int(stamp_ns)

        def to_common(edges: list[str]) -> np.ndarray:
            mat = np.eye(4)
            for child in edges:  # frame -> parent -> … : left-multiply each parent's edge
                mat = self._edge_matrix(child, stamp_ns) @ mat
            return mat

        return se3_inverse(to_common(edges_t)) @ to_common(edges_s)

    def lookup(self, target_frame: str, source_frame: str, stamp_ns: int | None = None) -> Pose3D:
        """Pose of ``source_frame`` in ``target_frame`` at ``stamp_ns`` (``None``: latest common time).

        Raises :class:`TfLookupError` for unknown frames, disconnected trees and times
        outside the buffered range (beyond ``tolerance_ns``).
        """
        return Pose3D.from_matrix(self.lookup_matrix(target_frame, source_frame, stamp_ns))

    def can_transform(self, target_frame: str, source_frame: str, stamp_ns: int | None = None) -> bool:
        """True when :meth:`lookup` would succeed."""
        try:
            self.lookup_matrix(target_frame, source_frame, stamp_ns)
        except TfLookupError:
            return False
        return True

    def transform_points(
        self, points: np.ndarray, target_frame: str, source_frame: str, stamp_ns: int | None = None
    ) -> np.ndarray:
        """Map ``(N, 3)`` points from ``source_frame`` to ``target_frame`` at ``stamp_ns``."""
        mat = self.lookup_matrix(target_frame, source_frame, stamp_ns)
        pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        return pts @ mat[:3, :3].T + mat[:3, 3]
