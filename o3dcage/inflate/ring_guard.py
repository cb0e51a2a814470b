"""Rings as a constraint of the steps after the build: decimation, mesh collapses, shrink.

A :class:`RingGuard` holds the sections (as :class:`o3dcage.verify.rings.SectionFrame`,
unit space) whose rings the refinement must keep, and the rule of the ring
test (:class:`o3dcage.verify.rings.RingRule`; by default a little stricter than
the reported one, so the rings keep a margin).  A step is admissible only when
every guarded section that the cage rings before it is still ringed after it:

- :meth:`RingGuard.admissible_collapses` filters a batch of edge collapses
  (each removes b and moves a to its new position), in order, each judged
  with the ones kept before it applied;
- :meth:`RingGuard.lost_vertices` names the vertices a shrink proposal must
  back off: those in the ring zone of a section it leaves unringed.

The guard never adds a ring; it only keeps the ones there are.  A guard with
no sections admits everything.
"""
from __future__ import annotations

from dataclasses import dataclass, replace

import numba
import numpy as np

from o3dcage.verify.rings import RingRule, SectionFrame, plane_basis

#: the rule the refinement keeps: the reported one (0.35 r, 2.5 r, 3, 180°) with a margin
GUARD_RULE = RingRule(slab=0.3, reach=2.3, min_vertices=3, max_gap_deg=170.0)


@dataclass(frozen=True, eq=False, slots=True)
class RingGuard:
    """Guarded sections: centers (s, 3), unit normals (s, 3), radii (s,) float64,
    ``ids`` (s,) int64 the index of each in the caller's section list, ``rank`` (s,)
    int64 its place in the release order (:mod:`o3dcage.inflate.ring_budget`; the lowest
    is released first), and the rule."""

    centers: np.ndarray
    normals: np.ndarray
    radii: np.ndarray
    ids: np.ndarray
    rank: np.ndarray
    basis_u: np.ndarray
    basis_w: np.ndarray
    rule: RingRule = GUARD_RULE

    @staticmethod
    def of(frames: list[SectionFrame], order: list[int] | None = None, rule: RingRule = GUARD_RULE) -> "RingGuard":
        """The guard of ``frames`` (numbered 0..), released in ``order`` (indices; by default
        the last first)."""
        count = len(frames)
        rank = np.arange(count, dtype=np.int64)[::-1].copy()
        if order is not None:
            rank[np.asarray(order, dtype=np.int64)] = np.arange(len(order))
        normals = np.array([fr.normal for fr in frames], dtype=np.float64).reshape(count, 3)
        bases = [plane_basis(n) for n in normals]
        return RingGuard(
            centers=np.array([fr.center for fr in frames], dtype=np.float64).reshape(count, 3),
            normals=normals, radii=np.array([fr.radius for fr in frames], dtype=np.float64).reshape(count),
            ids=np.arange(count, dtype=np.int64), rank=rank,
            basis_u=np.array([u for u, _ in bases]).reshape(count, 3),
            basis_w=np.array([w for _, w in bases]).reshape(count, 3), rule=rule,
        )

    @staticmethod
    def empty() -> "RingGuard":
        return RingGuard.of([])

    def __len__(self) -> int:
        return int(len(self.radii))

    def subset(self, keep: np.ndarray) -> "RingGuard":
        """The guard of the sections where ``keep`` (s,) bool."""
        keep = np.asarray(keep, dtype=bool)
        return replace(self, centers=self.centers[keep], normals=self.normals[keep], radii=self.radii[keep],
                       ids=self.ids[keep], rank=self.rank[keep], basis_u=self.basis_u[keep],
                       basis_w=self.basis_w[keep])

    def released(self, count: int) -> tuple["RingGuard", np.ndarray]:
        """The guard without its ``count`` first sections in the release order, and their ids."""
        gone = np.zeros(len(self), dtype=bool)
        gone[np.argsort(self.rank, kind="stable")[: max(int(count), 0)]] = True
        return self.subset(~gone), self.ids[gone]

    def zones(self, points: np.ndarray) -> np.ndarray:
        """(k, s) bool: point k lies in section s's ring zone (the slab and the reach)."""
        offsets = np.asarray(points, dtype=np.float64).reshape(-1, 1, 3) - self.centers[None]
        height = np.einsum("ksd,sd->ks", offsets, self.normals)
        radial = offsets - height[..., None] * self.normals[None]
        in_plane = np.linalg.norm(radial, axis=2)
        return (np.abs(height) <= self.rule.slab * self.radii) & (in_plane <= self.rule.reach * self.radii)

    def ringed_one(self, s: int, points: np.ndarray) -> bool:
        """The ring test of section ``s`` on the points (k, 3) already known to lie in its zone."""
        if len(points) < self.rule.min_vertices:
            return False
        offsets = points - self.centers[s]
        x, y = offsets @ self.basis_u[s], offsets @ self.basis_w[s]
        off_axis = x * x + y * y > 1e-24 * self.radii[s] ** 2  # a vertex on the axis has no direction
        if not np.any(off_axis):
            return False
        angles = np.sort(np.arctan2(y[off_axis], x[off_axis]))
        gaps = np.diff(angles, append=angles[0] + 2.0 * np.pi)
        return bool(gaps.max() < np.deg2rad(self.rule.max_gap_deg))

    def ringed(self, vertices: np.ndarray, used: np.ndarray | None = None) -> np.ndarray:
        """(s,) bool: the guarded sections the cage vertices (n, 3) ring (only ``used`` (n,) bool ones count)."""
        v = np.asarray(vertices, dtype=np.float64)
        if used is not None:
            v = v[np.asarray(used, dtype=bool)]
        return self.ringed_zones(v, self.zones(v))

    def ringed_zones(self, v: np.ndarray, zone: np.ndarray) -> np.ndarray:
        """(s,) bool: the ring test of every section on the vertices v (n, 3) where ``zone`` (n, s)."""
        if not len(self) or not len(v):
            return np.zeros(len(self), dtype=bool)
        offsets = v[:, None, :] - self.centers[None]
        x = np.einsum("nsd,sd->ns", offsets, self.basis_u)
        y = np.einsum("nsd,sd->ns", offsets, self.basis_w)
        valid = zone & (x * x + y * y > 1e-24 * self.radii[None] ** 2)
        angles = np.sort(np.where(valid, np.arctan2(y, x), 10.0), axis=0)  # 10 > pi: after the valid ones
        count = valid.sum(axis=0)
        inner = np.where(np.arange(1, len(v))[:, None] < count[None], np.diff(angles, axis=0), 0.0)
        last = angles[np.clip(count - 1, 0, None), np.arange(len(self))]
        wrap = angles[0] + 2.0 * np.pi - last
        gap = np.maximum(inner.max(axis=0, initial=0.0), wrap)
        enough = zone.sum(axis=0) >= self.rule.min_vertices
        return enough & (count > 0) & (gap < np.deg2rad(self.rule.max_gap_deg))

    def holding(self, vertices: np.ndarray, used: np.ndarray | None = None) -> "RingGuard":
        """The guard restricted to the sections the cage rings now."""
        return self.subset(self.ringed(vertices, used)) if len(self) else self

    def admissible_collapses(
        self, vertices: np.ndarray, edges: np.ndarray, positions: np.ndarray, chosen: list[int]
    ) -> list[int]:
        """The collapses of ``chosen`` (indices into edges (e, 2) / positions (e, 3)) that keep
        every ringed guarded section ringed, in order, each judged with the ones kept before
        it applied (b removed, a moved to its position).  ``vertices`` (n, 3): every vertex of
        ``edges`` is in use (retired vertices must not be passed in the zones)."""
        if not len(self) or not chosen:
            return list(chosen)
        v = np.array(vertices, dtype=np.float64, copy=True)
        used = np.zeros(len(v), dtype=bool)
        used[np.unique(edges)] = True
        zone = self.zones(v) & used[:, None]
        before = self.ringed_zones(v, zone)
        picked = np.asarray(chosen, dtype=np.int64)
        keep = _admissible_kernel(
            v, np.ascontiguousarray(zone), before, self.centers, self.basis_u, self.basis_w, self.radii,
            float(np.deg2rad(self.rule.max_gap_deg)), int(self.rule.min_vertices),
            np.ascontiguousarray(edges[picked, 0]), np.ascontiguousarray(edges[picked, 1]),
            np.ascontiguousarray(positions[picked], dtype=np.float64), np.ascontiguousarray(self.zones(positions[picked])),
        )
        return [c for c, k in zip(chosen, keep) if k]

    def lost_vertices(self, old: np.ndarray, new: np.ndarray, used: np.ndarray) -> np.ndarray:
        """Indices of the vertices a move from ``old`` to ``new`` (n, 3) must give back: those
        (of ``used`` (n,) bool) in the ring zone, before the move, of a section ringed before
        it and not after it."""
        if not len(self):
            return np.zeros(0, dtype=np.int64)
        zone = self.zones(old) & used[:, None]
        lost = self.ringed_zones(old, zone) & ~self.ringed_zones(new, self.zones(new) & used[:, None])
        if not np.any(lost):
            return np.zeros(0, dtype=np.int64)
        return np.flatnonzero(zone[:, lost].any(axis=1))


@numba.njit(cache=True)
def _ring_holds(
    v: np.ndarray, zone: np.ndarray, s: int, center: np.ndarray, bu: np.ndarray, bw: np.ndarray, radius: float,
    max_gap: float, min_vertices: int, angles: np.ndarray,
) -> bool:
    """The ring test of section ``s`` on the vertices where ``zone[:, s]``; ``angles``: work space (n,)."""
    count = 0
    total = 0
    for i in range(len(v)):
        if not zone[i, s]:
            continue
        total += 1
        x = (v[i, 0] - center[0]) * bu[0] + (v[i, 1] - center[1]) * bu[1] + (v[i, 2] - center[2]) * bu[2]
        y = (v[i, 0] - center[0]) * bw[0] + (v[i, 1] - center[1]) * bw[1] + (v[i, 2] - center[2]) * bw[2]
        if x * x + y * y > 1e-24 * radius * radius:
            angles[count] = np.arctan2(y, x)
            count += 1
    if total < min_vertices or count == 0:
        return False
    ordered = np.sort(angles[:count])
    gap = ordered[0] + 2.0 * np.pi - ordered[count - 1]
    for k in range(1, count):
        gap = max(gap, ordered[k] - ordered[k - 1])
    return gap < max_gap


@numba.njit(cache=True)
def _admissible_kernel(
    v: np.ndarray, zone: np.ndarray, before: np.ndarray, centers: np.ndarray, basis_u: np.ndarray,
    basis_w: np.ndarray, radii: np.ndarray, max_gap: float, min_vertices: int, ends_a: np.ndarray,
    ends_b: np.ndarray, positions: np.ndarray, moved: np.ndarray,
) -> np.ndarray:
    """(c,) bool: collapse j (b = ends_b[j] retired, a = ends_a[j] moved to positions[j], in
    section zones ``moved[j]``) keeps every section ringed ``before`` that it touches, with
    the kept collapses before it applied (v (n, 3) and zone (n, s) are updated in place)."""
    keep = np.zeros(len(ends_a), dtype=np.bool_)
    angles = np.empty(len(v))
    row_a = np.empty(zone.shape[1], dtype=np.bool_)
    row_b = np.empty(zone.shape[1], dtype=np.bool_)
    old = np.empty(3)
    for j in range(len(ends_a)):
        a, b = ends_a[j], ends_b[j]
        row_a[:] = zone[a]
        row_b[:] = zone[b]
        old[:] = v[a]
        zone[b, :] = False
        zone[a, :] = moved[j]
        v[a] = positions[j]
        ok = True
        for s in range(zone.shape[1]):
            if before[s] and (row_a[s] or row_b[s] or moved[j, s]):
                if not _ring_holds(v, zone, s, centers[s], basis_u[s], basis_w[s], radii[s], max_gap,
                                   min_vertices, angles):
                    ok = False
                    break
        if ok:
            keep[j] = True
        else:
            zone[a] = row_a
            zone[b] = row_b
            v[a] = old
    return keep


def warm_up() -> None:
    """Compile (or load from numba's cache) this module's kernel on a tiny input."""
    frames = [SectionFrame(center=np.zeros(3), normal=np.array([0.0, 0.0, 1.0]), radius=1.0)]
    angles = 2.0 * np.pi * np.arange(5) / 5
    v = np.column_stack([np.cos(angles), np.sin(angles), np.zeros(5)])
    RingGuard.of(frames).admissible_collapses(v, np.array([[0, 1], [2, 3]]), np.zeros((2, 3)), [0, 1])
