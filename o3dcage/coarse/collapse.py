"""Removing the vertices a boolean union adds, keeping the protected ones.

The union of overlapping parts of the coarse cage creates vertices along the
intersection curves; the cage is meant to have the section-quad corners as
its vertices.  :func:`collapse_unprotected` removes unprotected vertices by
half-edge collapse (the vertex moves onto a neighbour), cheapest first, where
the cost is the distance from the removed vertex to the new surface around it.
A collapse is applied only if it keeps the mesh a closed 2-manifold of the
same genus (link condition), flips no triangle (normal turned by more than
about 78 degrees), creates no degenerate triangle, no fold onto a neighbour
and no triangle crossing another one.  The tests that need only the removed
vertex's fan (link, flip, degenerate) run for all its targets in one batch;
the others (fold, crossing) for the cheapest target that passed them, then
the next.

Candidates sit in a priority queue; after a collapse only the vertices around
it are re-evaluated (in one vectorised batch).  Each vertex keeps the set of
its faces, and each face its bounding box, so a test touches only the faces
near the collapse.
"""
from __future__ import annotations

import heapq

import numba
import numpy as np

from o3dcage.geometry.intersect import pair_crosses
from o3dcage.geometry.octahedron import octahedron
from o3dcage.geometry.tridist import point_triangle_pairs
from o3dcage.geometry.vec3 import cross


def collapse_unprotected(
    vertices: np.ndarray, faces: np.ndarray, protected: np.ndarray, max_cost: float = np.inf
) -> tuple[np.ndarray, np.ndarray]:
    """Half-edge-collapse every unprotected vertex that can go (module docstring).

    vertices: (n, 3) float64; faces: (m, 3) int, a closed oriented 2-manifold;
    protected: (n,) bool.  ``max_cost`` bounds how far (unit space) the surface
    may move at a collapse.  Returns (vertices, faces) with unused vertices
    dropped; deterministic (ties by vertex index).
    """
    v = np.asarray(vertices, dtype=np.float64)
    f = np.asarray(faces, dtype=np.int64).copy()
    prot = np.asarray(protected, dtype=bool)
    alive = np.ones(len(f), dtype=bool)
    scale = float(np.linalg.norm(v.max(axis=0) - v.min(axis=0))) if len(v) else 1.0
    eps = 1e-9 * scale
    version = np.zeros(len(v), dtype=np.int64)
    heap: list[tuple[float, int, int, tuple[tuple[float, int], ...]]] = []
    fans = _Fans(v, f)

    def push(ids: list[int]) -> None:
        """Queue vertices ``ids`` with their collapse targets, cheapest first."""
        for i, order in _collapse_orders(v, f, fans, ids, max_cost):
            heapq.heappush(heap, (order[0][0], i, int(version[i]), order))

    push([i for i in np.unique(f).tolist() if not prot[i]])
    while heap:
        _, i, ver, order = heapq.heappop(heap)
        if ver != version[i]:
            continue  # stale: the neighbourhood changed since it was queued
        targets = [t for _, t in order]
        shaped = _shape_ok(v, f, fans, i, targets, eps)
        target = next(
            (t for t, ok in zip(targets, shaped) if ok and _clear_of_others(v, f, alive, fans, i, t, eps)), None
        )
        if target is None:
            continue  # stays until a neighbour's collapse re-queues it
        around = fans.of(i)
        ring = np.unique(f[around])
        both = around[(f[around] == target).any(axis=1)]
        alive[both] = False
        moved = around[~(f[around] == target).any(axis=1)]
        f[moved] = np.where(f[moved] == i, target, f[moved])
        fans.collapse(i, target, both, moved)
        version[ring] += 1
        push([k for k in ring.tolist() if k != i and not prot[k]])
    f = f[alive]
    used = np.unique(f)
    remap = np.full(len(v), -1, dtype=np.int64)
    remap[used] = np.arange(len(used))
    return v[used], remap[f]


class _Fans:
    """The live faces around every vertex and every face's bounding box, kept
    up to date through the collapses (vertices never move: a half-edge
    collapse only renames one)."""

    def __init__(self, v: np.ndarray, f: np.ndarray) -> None:
        self.sets: list[set[int]] = [set() for _ in range(len(v))]
        for face, corners in enumerate(f.tolist()):
            for x in corners:
                self.sets[x].add(face)
        tri = v[f]
        self.lo, self.hi = tri.min(axis=1), tri.max(axis=1)
        self._v, self._f = v, f

    def of(self, i: int) -> np.ndarray:
        """(k,) int64 live faces around vertex i, ascending."""
        return np.array(sorted(self.sets[i]), dtype=np.int64)

    def collapse(self, i: int, t: int, dead: np.ndarray, moved: np.ndarray) -> None:
        """Vertex i went into t: faces ``dead`` are gone, faces ``moved`` now use t."""
        for face in dead.tolist():
            for x in self._f[face].tolist():
                self.sets[x].discard(face)
        self.sets[t].update(moved.tolist())
        self.sets[i].clear()
        tri = self._v[self._f[moved]]
        self.lo[moved], self.hi[moved] = tri.min(axis=1), tri.max(axis=1)


def _collapse_orders(
    v: np.ndarray, f: np.ndarray, fans: _Fans, ids: list[int], max_cost: float, chunk: int = 256
) -> list[tuple[int, tuple[tuple[float, int], ...]]]:
    """For each vertex i of ``ids`` with a target within ``max_cost``: (i, its
    targets as (cost, t), cheapest first, ties by t).  The cost of t is the
    distance from i to the nearest triangle the collapse of i into t leaves
    (its fan without the faces on t, i renamed t).  Vectorised over all
    (vertex, target, fan face) triples of ``chunk`` vertices at a time."""
    out: list[tuple[int, tuple[tuple[float, int], ...]]] = []
    rows, fan_ids = [], []
    for i in ids:
        fan = fans.of(i)
        if len(fan):
            rows.append(i)
            fan_ids.append(fan)
    for start in range(0, len(rows), chunk):
        out.extend(_orders_of(v, f, rows[start : start + chunk], fan_ids[start : start + chunk], max_cost))
    return out


def _orders_of(
    v: np.ndarray, f: np.ndarray, rows: list[int], fan_ids: list[np.ndarray], max_cost: float
) -> list[tuple[int, tuple[tuple[float, int], ...]]]:
    """:func:`_collapse_orders` of vertices ``rows`` with their live faces ``fan_ids``."""
    out: list[tuple[int, tuple[tuple[float, int], ...]]] = []
    k = max(len(x) for x in fan_ids)
    table = np.full((len(rows), k), -1, dtype=np.int64)
    for r, fan in enumerate(fan_ids):
        table[r, : len(fan)] = fan
    valid = table >= 0
    fan = np.where(valid[..., None], f[np.where(valid, table, 0)], -1)  # (p, k, 3)
    me = np.array(rows, dtype=np.int64)
    # targets: the ring of each vertex, ascending, padded at the end (big)
    big = np.iinfo(np.int64).max
    ring = np.sort(np.where((fan < 0) | (fan == me[:, None, None]), big, fan).reshape(len(rows), -1), axis=1)
    ring[:, 1:][ring[:, 1:] == ring[:, :-1]] = big
    ring = np.sort(ring, axis=1)
    has_t = ring < big  # (p, r)
    width = int(has_t.sum(axis=1).max())
    ring, has_t = ring[:, :width], has_t[:, :width]
    targets = np.where(has_t, ring, 0)
    # (p, r, k): fan face kept by the collapse into that target
    on_t = (fan[:, None, :, :] == targets[:, :, None, None]).any(axis=3)
    keep = has_t[:, :, None] & valid[:, None, :] & ~on_t
    tri_ids = np.where(fan[:, None] == me[:, None, None, None], targets[:, :, None, None], fan[:, None])
    pi, ri, ki = np.nonzero(keep)
    d = point_triangle_pairs(v[me[pi]], v[tri_ids[pi, ri, ki]])
    cost = np.full(has_t.shape, np.inf)
    np.minimum.at(cost, (pi, ri), d)
    for r, i in enumerate(rows):
        n_t = int(has_t[r].sum())
        c, t = cost[r, :n_t], targets[r, :n_t]
        order = tuple((float(c[j]), int(t[j])) for j in np.argsort(c, kind="stable") if c[j] <= max_cost)
        if order:
            out.append((i, order))
    return out


def _shape_ok(v: np.ndarray, f: np.ndarray, fans: _Fans, i: int, targets: list[int], eps: float) -> list[bool]:
    """Per target t of ``targets``: the collapse of i into t passes the link
    condition, creates no degenerate triangle and flips none (normal turned by
    more than about 78 degrees) — the tests that need only i's fan, run for all
    targets of i at once (a (targets, fan faces) batch)."""
    fan_i = fans.sets[i]
    ring_i = {x for face in fan_i for x in f[face].tolist()} - {i}
    fan_list = sorted(fan_i)
    fan_ids = np.array(fan_list, dtype=np.int64)
    old_all = f[fan_ids]  # (k, 3)
    ok = [False] * len(targets)
    rows, keep = [], []
    for r, t in enumerate(targets):
        ring_t = {x for face in fans.sets[t] for x in f[face].tolist()} - {t}
        if t not in ring_i or len(ring_i & ring_t) != 2:
            continue
        fan_t = fans.sets[t]
        stays = [face not in fan_t for face in fan_list]  # fan faces the collapse keeps (sorted, as fan_i - fan_t)
        if not any(stays):
            continue
        rows.append(r)
        keep.append(stays)
    if not rows:
        return ok
    stays = np.array(keep, dtype=bool)  # (T, k)
    tt = np.array([targets[r] for r in rows], dtype=np.int64)
    old = np.broadcast_to(old_all, (len(rows),) + old_all.shape)[stays]  # (q, 3), target by target
    owner = np.repeat(np.arange(len(rows)), stays.sum(axis=1))
    new = np.where(old == i, tt[owner, None], old)
    a, b, c = v[new[:, 0]], v[new[:, 1]], v[new[:, 2]]
    n_new = cross(b - a, c - a)
    area = np.linalg.norm(n_new, axis=1)
    oa, ob, oc = v[old[:, 0]], v[old[:, 1]], v[old[:, 2]]
    n_old = cross(ob - oa, oc - oa)
    with np.errstate(divide="ignore", invalid="ignore"):  # a degenerate new triangle fails anyway
        cos = np.einsum("kd,kd->k", n_new, n_old) / (area * np.maximum(np.linalg.norm(n_old, axis=1), 1e-300))
    bad = np.zeros(len(rows), dtype=bool)
    np.logical_or.at(bad, owner, (area <= 1e3 * eps * eps) | (cos <= 0.2))
    for r, b_ in zip(rows, bad.tolist()):
        ok[r] = not b_
    return ok


def _clear_of_others(
    v: np.ndarray, f: np.ndarray, alive: np.ndarray, fans: _Fans, i: int, t: int, eps: float
) -> bool:
    """For a collapse of i into t that passed :func:`_shape_ok`: no fold onto a
    neighbour, no duplicate triangle and no crossing with any other triangle
    (a compiled kernel over the triangles near the new fan)."""
    fan_i, fan_t = fans.sets[i], fans.sets[t]
    old = f[np.array(sorted(fan_i - fan_t), dtype=np.int64)]
    return bool(_clear_kernel(v, f, alive, fans.lo, fans.hi, old, np.array(sorted(fan_i), dtype=np.int64), i, t, eps))


@numba.njit(cache=True)
def _clear_kernel(
    v: np.ndarray, f: np.ndarray, alive: np.ndarray, lo: np.ndarray, hi: np.ndarray, old: np.ndarray,
    fan_i: np.ndarray, i: int, t: int, eps: float,
) -> bool:
    """:func:`_clear_of_others`: old (k, 3) the fan faces of i the collapse
    keeps, fan_i (q,) all faces around i, lo / hi (m, 3) the faces' boxes.

    Only the live triangles within the new fan's box (grown by eps) can fold
    onto or cross it.  A fold: a new triangle and one sharing an edge with it
    face nearly opposite ways (unit normals' dot < -0.9); a duplicate: the same
    three vertices; a crossing: :func:`o3dcage.geometry.intersect.pair_crosses` with a
    triangle sharing at most one vertex."""
    k = len(old)
    new = old.copy()
    for r in range(k):
        for c in range(3):
            if new[r, c] == i:
                new[r, c] = t
    blo = np.full(3, np.inf)
    bhi = np.full(3, -np.inf)
    for r in range(k):
        for c in range(3):
            for d in range(3):
                blo[d] = min(blo[d], v[new[r, c], d])
                bhi[d] = max(bhi[d], v[new[r, c], d])
    blo -= eps
    bhi += eps
    # the triangles to test: the new ones first, then the live ones near them outside i's fan
    tris = np.empty((k + len(f), 3), dtype=np.int64)
    tris[:k] = new
    m = k
    for face in range(len(f)):
        if alive[face] and _box_meets(lo[face], hi[face], blo, bhi) and not _member(fan_i, face):
            tris[m] = f[face]
            m += 1
    corners = np.empty((m, 3, 3))
    unit = np.empty((m, 3))
    tlo = np.empty((m, 3))
    thi = np.empty((m, 3))
    for j in range(m):
        for c in range(3):
            corners[j, c] = v[tris[j, c]]
        e1 = corners[j, 1] - corners[j, 0]
        e2 = corners[j, 2] - corners[j, 0]
        nx = e1[1] * e2[2] - e1[2] * e2[1]
        ny = e1[2] * e2[0] - e1[0] * e2[2]
        nz = e1[0] * e2[1] - e1[1] * e2[0]
        # (the new triangles passed _shape_ok: none is degenerate; the floor only keeps
        # a zero-area one from raising)
        length = max(np.sqrt(nx * nx + ny * ny + nz * nz), 1e-300)
        unit[j, 0], unit[j, 1], unit[j, 2] = nx / length, ny / length, nz / length
        for d in range(3):
            tlo[j, d] = min(min(corners[j, 0, d], corners[j, 1, d]), corners[j, 2, d])
            thi[j, d] = max(max(corners[j, 0, d], corners[j, 1, d]), corners[j, 2, d])
    for r in range(k):
        for j in range(m):
            if j == r:
                continue
            shared = 0
            for c in range(3):
                x = tris[j, c]
                if x == new[r, 0] or x == new[r, 1] or x == new[r, 2]:
                    shared += 1
            if shared == 3:
                return False  # a duplicate triangle would be non-manifold
            if shared == 2:
                if unit[r, 0] * unit[j, 0] + unit[r, 1] * unit[j, 1] + unit[r, 2] * unit[j, 2] < -0.9:
                    return False  # a fold
                continue
            if j < k:
                continue
            apart = False
            for d in range(3):
                if tlo[r, d] > thi[j, d] + eps or tlo[j, d] > thi[r, d] + eps:
                    apart = True
                    break
            if not apart and pair_crosses(corners[r], corners[j], eps):
                return False
    return True


@numba.njit(cache=True)
def _box_meets(lo: np.ndarray, hi: np.ndarray, blo: np.ndarray, bhi: np.ndarray) -> bool:
    """The box lo..hi (3,) meets the box blo..bhi (3,) (closed)."""
    for d in range(3):
        if lo[d] > bhi[d] or hi[d] < blo[d]:
            return False
    return True


@numba.njit(cache=True)
def _member(ids: np.ndarray, x: int) -> bool:
    """x is one of ids (k,) (a face fan: a handful)."""
    for q in range(len(ids)):
        if ids[q] == x:
            return True
    return False


def warm_up() -> None:
    """Compile (or load from numba's cache) this module's kernels on a tiny input."""
    v, f = octahedron()
    _clear_of_others(v, f, np.ones(len(f), dtype=bool), _Fans(v, f), 0, 2, 1e-9)
