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
    is released first), ``basis_u`` / ``basis_w`` (s, 3) two unit vectors spanning each
    section's plane (the angles around its axis), and the rule."""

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
        pts = np.array(points, dtype=np.float64, order="C").reshape(-1, 3)  # a writable copy: one kernel type
        return _zones_kernel(pts, self.centers, self.normals, self.radii, float(self.rule.slab), float(self.rule.reach))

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
        return _ringed_kernel(np.array(v, dtype=np.float64, order="C"), np.array(zone, order="C"), self.centers,
                              self.basis_u, self.basis_w, self.radii, float(np.deg2rad(self.rule.max_gap_deg)),
                              int(self.rule.min_vertices))

    def holding(self, vertices: np.ndarray, used: np.ndarray | None = None) -> "RingGuard":
        """The guard restricted to the sections the cage rings now."""
        return self.subset(self.ringed(vertices, used)) if len(self) else self

    def admissible_collapses(
        self, vertices: np.ndarray, edges: np.ndarray, positions: np.ndarray, chosen: list[int],
        faces: np.ndarray | None = None,
    ) -> list[int]:
        """The collapses of ``chosen`` (indices into edges (e, 2) / positions (e, 3)) that keep
        every ringed guarded section ringed, in order, each judged with the ones kept before
        it applied (b removed, a moved to its position).  ``vertices`` (n, 3): the cage's
        vertices, those of ``faces`` (m, 3) in use (all of them when None)."""
        if not len(self) or not chosen:
            return list(chosen)
        v = np.array(vertices, dtype=np.float64, copy=True)
        used = np.ones(len(v), dtype=bool)
        if faces is not None:
            used[:] = False
            used[np.asarray(faces).ravel()] = True
        zone = self.zones(v) & used[:, None]
        before = self.ringed_zones(v, zone)
        picked = np.asarray(chosen, dtype=np.int64)
        keep = _admissible_kernel(
            v, np.array(zone, order="C"), before, self.centers, self.basis_u, self.basis_w, self.radii,
            float(np.deg2rad(self.rule.max_gap_deg)), int(self.rule.min_vertices),
            np.array(edges[picked, 0], dtype=np.int64), np.array(edges[picked, 1], dtype=np.int64),
            np.array(positions[picked], dtype=np.float64, order="C"), self.zones(positions[picked]),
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
def _zones_kernel(
    points: np.ndarray, centers: np.ndarray, normals: np.ndarray, radii: np.ndarray, slab: float, reach: float
) -> np.ndarray:
    """(k, s) bool: point k within slab x r of section s's plane and reach x r of its centre in the plane."""
    out = np.zeros((len(points), len(radii)), dtype=np.bool_)
    for s in range(len(radii)):
        lim_h, lim_r = slab * radii[s], (reach * radii[s]) ** 2
        for i in range(len(points)):
            d0, d1, d2 = points[i, 0] - centers[s, 0], points[i, 1] - centers[s, 1], points[i, 2] - centers[s, 2]
            h = d0 * normals[s, 0] + d1 * normals[s, 1] + d2 * normals[s, 2]
            if abs(h) <= lim_h and d0 * d0 + d1 * d1 + d2 * d2 - h * h <= lim_r:
                out[i, s] = True
    return out


@numba.njit(cache=True)
def _gap_holds(angles: np.ndarray, count: int, total: int, max_gap: float, min_vertices: int) -> bool:
    """At least ``min_vertices`` vertices (``total``) and no gap of ``max_gap`` between the
    ``count`` directions ``angles[:count]`` (none: not a ring)."""
    if total < min_vertices or count == 0:
        return False
    ordered = np.sort(angles[:count])
    gap = ordered[0] + 2.0 * np.pi - ordered[count - 1]
    for k in range(1, count):
        gap = max(gap, ordered[k] - ordered[k - 1])
    return gap < max_gap


@numba.njit(cache=True)
def _angle_into(v: np.ndarray, i: int, center: np.ndarray, bu: np.ndarray, bw: np.ndarray, radius: float,
                angles: np.ndarray, count: int) -> int:
    """Append the direction of vertex i around the axis to ``angles`` (not for one on the axis)."""
    d0, d1, d2 = v[i, 0] - center[0], v[i, 1] - center[1], v[i, 2] - center[2]
    x = d0 * bu[0] + d1 * bu[1] + d2 * bu[2]
    y = d0 * bw[0] + d1 * bw[1] + d2 * bw[2]
    if x * x + y * y > 1e-24 * radius * radius:
        angles[count] = np.arctan2(y, x)
        return count + 1
    return count


@numba.njit(cache=True)
def _ringed_kernel(
    v: np.ndarray, zone: np.ndarray, centers: np.ndarray, basis_u: np.ndarray, basis_w: np.ndarray,
    radii: np.ndarray, max_gap: float, min_vertices: int,
) -> np.ndarray:
    """(s,) bool: the ring test of every section on the vertices where ``zone`` (n, s)."""
    out = np.zeros(zone.shape[1], dtype=np.bool_)
    angles = np.empty(len(v))
    for s in range(zone.shape[1]):
        count = total = 0
        for i in range(len(v)):
            if zone[i, s]:
                total += 1
                count = _angle_into(v, i, centers[s], basis_u[s], basis_w[s], radii[s], angles, count)
        out[s] = _gap_holds(angles, count, total, max_gap, min_vertices)
    return out


@numba.njit(cache=True)
def _ring_after(
    v: np.ndarray, zone: np.ndarray, s: int, members: np.ndarray, start: int, stop: int, extra: np.ndarray,
    extras: int, centers: np.ndarray, basis_u: np.ndarray, basis_w: np.ndarray, radii: np.ndarray,
    max_gap: float, min_vertices: int, angles: np.ndarray,
) -> bool:
    """The ring test of section s on its zone members: ``members[start:stop]`` (the zone at the
    start) and ``extra[:extras]`` (vertices moved in since), those still in the zone."""
    count = total = 0
    for k in range(start, stop):
        i = members[k]
        if zone[i, s]:
            total += 1
            count = _angle_into(v, i, centers[s], basis_u[s], basis_w[s], radii[s], angles, count)
    for k in range(extras):
        i = extra[k]
        if zone[i, s]:
            total += 1
            count = _angle_into(v, i, centers[s], basis_u[s], basis_w[s], radii[s], angles, count)
    return _gap_holds(angles, count, total, max_gap, min_vertices)


#: angular bins of the quick ring test (5 degrees)
_BINS = 72


@numba.njit(cache=True)
def _bin_of(v: np.ndarray, i: int, center: np.ndarray, bu: np.ndarray, bw: np.ndarray, radius: float) -> int:
    """The angular bin of vertex i around the axis (-1 on the axis)."""
    d0, d1, d2 = v[i, 0] - center[0], v[i, 1] - center[1], v[i, 2] - center[2]
    x = d0 * bu[0] + d1 * bu[1] + d2 * bu[2]
    y = d0 * bw[0] + d1 * bw[1] + d2 * bw[2]
    if x * x + y * y <= 1e-24 * radius * radius:
        return -1
    return min(int((np.arctan2(y, x) + np.pi) / (2.0 * np.pi) * _BINS), _BINS - 1)


@numba.njit(cache=True)
def _surely_ringed(hist: np.ndarray, total: int, max_gap: float, min_vertices: int) -> bool:
    """A sufficient test: enough vertices and no run of empty bins long enough to hide a gap
    of ``max_gap`` (a gap spans at most its empty bins and the two bins at its ends)."""
    if total < min_vertices:
        return False
    longest = run = 0
    for k in range(2 * _BINS):  # twice round: a run may wrap
        if hist[k % _BINS] == 0:
            run += 1
            longest = max(longest, run)
        else:
            run = 0
    width = 2.0 * np.pi / _BINS
    return longest < _BINS and (longest + 2) * width < max_gap


@numba.njit(cache=True)
def _count_into(hist: np.ndarray, v: np.ndarray, i: int, center: np.ndarray, bu: np.ndarray, bw: np.ndarray,
                radius: float, step: int) -> None:
    k = _bin_of(v, i, center, bu, bw, radius)
    if k >= 0:
        hist[k] += step


@numba.njit(cache=True)
def _zone_members(
    v: np.ndarray, zone: np.ndarray, centers: np.ndarray, basis_u: np.ndarray, basis_w: np.ndarray,
    radii: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The zone members of every section: (s + 1,) starts and (m,) vertex ids (CSR), (s, bins)
    their counts per angular bin and (s,) their number."""
    n, sections = zone.shape
    start = np.zeros(sections + 1, dtype=np.int64)
    for s in range(sections):
        start[s + 1] = start[s] + np.count_nonzero(zone[:, s])
    members = np.empty(start[sections], dtype=np.int64)
    fill = start[:-1].copy()
    hist = np.zeros((sections, _BINS), dtype=np.int64)
    total = np.zeros(sections, dtype=np.int64)
    for i in range(n):
        for s in range(sections):
            if zone[i, s]:
                members[fill[s]] = i
                fill[s] += 1
                total[s] += 1
                _count_into(hist[s], v, i, centers[s], basis_u[s], basis_w[s], radii[s], 1)
    return start, members, hist, total


@numba.njit(cache=True)
def _admissible_kernel(
    v: np.ndarray, zone: np.ndarray, before: np.ndarray, centers: np.ndarray, basis_u: np.ndarray,
    basis_w: np.ndarray, radii: np.ndarray, max_gap: float, min_vertices: int, ends_a: np.ndarray,
    ends_b: np.ndarray, positions: np.ndarray, moved: np.ndarray,
) -> np.ndarray:
    """(c,) bool: collapse j (b = ends_b[j] retired, a = ends_a[j] moved to positions[j], in
    section zones ``moved[j]``) keeps every section ringed ``before`` that it touches, with
    the kept collapses before it applied (v (n, 3) and zone (n, s) are updated in place).
    Each section's zone members are counted in angular bins: a ring that surely holds
    (:func:`_surely_ringed`) is not tested vertex by vertex."""
    n, sections = zone.shape
    start, members, hist, total = _zone_members(v, zone, centers, basis_u, basis_w, radii)
    extra = np.empty((sections, len(ends_a)), dtype=np.int64)  # vertices moved into a zone since
    extras = np.zeros(sections, dtype=np.int64)
    keep = np.zeros(len(ends_a), dtype=np.bool_)
    angles = np.empty(n + len(ends_a))
    row_a = np.empty(sections, dtype=np.bool_)
    row_b = np.empty(sections, dtype=np.bool_)
    touched = np.zeros(sections, dtype=np.bool_)
    old = np.empty(3)
    for j in range(len(ends_a)):
        a, b = ends_a[j], ends_b[j]
        row_a[:] = zone[a]
        row_b[:] = zone[b]
        old[:] = v[a]
        for s in range(sections):
            touched[s] = before[s] and (row_a[s] or row_b[s] or moved[j, s])
            if touched[s]:  # the bins without a and b at their old places
                for w, inside in ((a, row_a[s]), (b, row_b[s])):
                    if inside:
                        _count_into(hist[s], v, w, centers[s], basis_u[s], basis_w[s], radii[s], -1)
                        total[s] -= 1
        zone[b, :] = False
        zone[a, :] = moved[j]
        v[a] = positions[j]
        ok = True
        for s in range(sections):
            if not touched[s]:
                continue
            if moved[j, s]:
                _count_into(hist[s], v, a, centers[s], basis_u[s], basis_w[s], radii[s], 1)
                total[s] += 1
            if not row_a[s]:
                extra[s, extras[s]] = a  # a may be new to the zone
                extras[s] += 1
            if ok and not _surely_ringed(hist[s], total[s], max_gap, min_vertices):
                ok = _ring_after(v, zone, s, members, start[s], start[s + 1], extra[s], extras[s], centers,
                                 basis_u, basis_w, radii, max_gap, min_vertices, angles)
        if ok:
            keep[j] = True
            continue
        for s in range(sections):  # undone: the bins, the extra lists and the vertex as they were
            if not touched[s]:
                continue
            if moved[j, s]:
                _count_into(hist[s], v, a, centers[s], basis_u[s], basis_w[s], radii[s], -1)
                total[s] -= 1
            if not row_a[s]:
                extras[s] -= 1
        zone[a] = row_a
        zone[b] = row_b
        v[a] = old
        for s in range(sections):
            if touched[s]:
                for w, inside in ((a, row_a[s]), (b, row_b[s])):
                    if inside:
                        _count_into(hist[s], v, w, centers[s], basis_u[s], basis_w[s], radii[s], 1)
                        total[s] += 1
    return keep


def warm_up() -> None:
    """Compile (or load from numba's cache) this module's kernels on a tiny input."""
    frames = [SectionFrame(center=np.zeros(3), normal=np.array([0.0, 0.0, 1.0]), radius=1.0)]
    angles = 2.0 * np.pi * np.arange(5) / 5
    v = np.column_stack([np.cos(angles), np.sin(angles), np.zeros(5)])
    guard = RingGuard.of(frames)
    guard.ringed(v)
    guard.admissible_collapses(v, np.array([[0, 1], [2, 3]]), np.zeros((2, 3)), [0, 1])
