"""Enclosing decimation: edge collapses that only ever grow the cage.

A progressive-hull style simplification (after Sander et al., "Silhouette
clipping", 2000): an edge (a, b) collapses into one new vertex v placed on the
outer side of the plane of every face around a or b.  Each new face then lies
outside the old surface it replaces, so the volume only grows and the
simplified cage contains the one it came from — and with it the mesh.

Each round (compiled per-edge / per-collapse kernels, numpy between them):

1. every edge gets a candidate position: starting points (the midpoint and
   the least-squares point of the star's planes) pushed along the edge's mean
   normal or a vertex normal just far enough to clear all the planes of the
   edge's star; the cheapest ones get the exact LP position; the cost is the
   volume the collapse adds (linear in v);
2. the cheapest collapses whose neighbourhoods do not overlap are applied
   (link condition checked, so the mesh stays a closed 2-manifold);
3. a collapse whose new faces flip, degenerate or cross any other face of the
   cage is undone.

Rounds repeat until the face target is met or nothing can collapse.
"""
from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np

from o3dcage.geometry.box_pairs import overlapping_pairs
from o3dcage.inflate.solve import incident_table
from o3dcage.geometry.intersect import triangle_pairs_intersect
from o3dcage.geometry.normals import face_normals
from o3dcage.mesh.topology import undirected_edges
from o3dcage.geometry.octahedron import octahedron
from o3dcage.geometry.vec3 import cross
from o3dcage.inflate.ring_guard import RingGuard


class FaceTerms:
    """Per-face terms of the collapse costs, computed once per round for every
    face instead of once per star entry (the same floats):

    - ``offset`` (m,): n_f · (first corner), the plane offset of face f;
    - ``corner_cross`` (m, 3, 3): ``[f, k]`` = the cross product of the two
      corners after corner k (in the face's order), the volume gradient of a
      face whose corner k moves;
    - ``volume`` (m,): the signed volume of the origin cone over face f.
    """

    def __init__(self, v: np.ndarray, f: np.ndarray, normals: np.ndarray) -> None:
        self.offset = np.einsum("md,md->m", normals, v[f[:, 0]])
        self.corner_cross = corner_crosses(v, f)
        self.volume = cone_volumes(v, f, self.corner_cross)


def corner_crosses(v: np.ndarray, f: np.ndarray) -> np.ndarray:
    """(m, 3, 3): ``[f, k]`` = the cross product of the two corners of face f after corner k."""
    c0, c1, c2 = v[f[:, 0]], v[f[:, 1]], v[f[:, 2]]
    return np.stack([cross(c1, c2), cross(c2, c0), cross(c0, c1)], axis=1)


def cone_volumes(v: np.ndarray, f: np.ndarray, corner_cross: np.ndarray | None = None) -> np.ndarray:
    """(m,) signed volume of the origin cone over every face (``corner_cross``: :func:`corner_crosses`)."""
    cc = corner_crosses(v, f) if corner_cross is None else corner_cross
    return np.einsum("md,md->m", v[f[:, 0]], cc[:, 0]) / 6.0


def collapse_candidates(
    v: np.ndarray, f: np.ndarray, edges: np.ndarray, table: np.ndarray, normals: np.ndarray, clearance: float
) -> tuple[np.ndarray, np.ndarray]:
    """Position (e, 3) and added volume (e,) of every edge collapse (inf = none).

    For edge (a, b) with star S (the faces around a, then those around b; a
    face on the edge twice) of planes n_s . x >= d_s (offsets + clearance):
    starting points the midpoint and the least-squares point of the star's
    planes (a quadric-error position, the midpoint when it lies more than
    four edge lengths away), each pushed along the star's mean normal and
    along the two vertex normals just far enough to clear every plane; the
    cheapest point that clears them all wins.  The cost is the volume the
    collapse adds: c . x (the new faces' origin cones, linear in x) minus the
    old star's volume.  A compiled per-edge kernel; v (n, 3), f (m, 3),
    edges (e, 2), table (n, K) incident faces (-1 padded), normals (m, 3)."""
    if len(edges) == 0:
        return np.zeros((0, 3)), np.zeros(0)
    terms = FaceTerms(v, f, normals)
    return _candidates_kernel(
        np.ascontiguousarray(v, dtype=np.float64), np.ascontiguousarray(f, dtype=np.int64),
        np.ascontiguousarray(edges, dtype=np.int64), np.ascontiguousarray(table, dtype=np.int64),
        np.ascontiguousarray(normals, dtype=np.float64), float(clearance),
        terms.offset, np.ascontiguousarray(terms.corner_cross), terms.volume,
    )


def star_faces(table: np.ndarray, edges: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(e, S) distinct face ids of each edge's star, valid ones first (0 where
    padded), and (e, S) their validity; table: (n, K) incident faces per vertex."""
    star = np.concatenate([table[edges[:, 0]], table[edges[:, 1]]], axis=1)
    srt = np.sort(star, axis=1)
    srt[:, 1:][srt[:, 1:] == srt[:, :-1]] = -1  # each face once
    srt = -np.sort(-srt, axis=1)  # valid ids first
    valid = srt >= 0
    return np.where(valid, srt, 0), valid


def star_volume(
    v: np.ndarray, f: np.ndarray, sid: np.ndarray, valid: np.ndarray, face_volume: np.ndarray | None = None
) -> np.ndarray:
    """(e,) signed volume (origin cones) of the distinct faces of each star;
    ``face_volume`` (m,): :attr:`FaceTerms.volume` when the caller has it."""
    vol = (cone_volumes(v, f) if face_volume is None else face_volume)[sid]
    # a face around both a and b appears twice in the star: count it once
    s = np.where(valid, sid, -1)
    dup = np.zeros_like(valid)
    srt = np.sort(s, axis=1)
    order = np.argsort(s, axis=1, kind="stable")
    rep = np.zeros_like(valid)
    rep[:, 1:] = (srt[:, 1:] == srt[:, :-1]) & (srt[:, 1:] >= 0)
    np.put_along_axis(dup, order, rep, axis=1)
    return np.where(valid & ~dup, vol, 0.0).sum(axis=1)


def _lp_refine(
    v: np.ndarray, f: np.ndarray, edges: np.ndarray, table: np.ndarray, normals: np.ndarray, clearance: float,
    pos: np.ndarray, cost: np.ndarray, max_planes: int = 16,
) -> tuple[np.ndarray, np.ndarray]:
    """The exact cheapest position of each collapse: the linear programme
    min c·x s.t. n_s·x ≥ d_s over the distinct planes of the edge's star,
    solved by enumerating the vertices of the feasible region (every triple of
    planes; a bounded LP attains its minimum at one), kept within four edge
    lengths of the midpoint.  Returns the better of it and ``pos`` (e, 3) with
    the cost (e,) updated.  Stars with more than ``max_planes`` planes keep
    ``pos``.  A compiled per-edge kernel."""
    pos = np.array(pos, dtype=np.float64, copy=True)
    cost = np.array(cost, dtype=np.float64, copy=True)
    if len(edges) == 0:
        return pos, cost
    scale = float(np.linalg.norm(v.max(axis=0) - v.min(axis=0))) or 1.0
    _lp_kernel(
        np.ascontiguousarray(v, dtype=np.float64), np.ascontiguousarray(f, dtype=np.int64),
        np.ascontiguousarray(edges, dtype=np.int64), np.ascontiguousarray(table, dtype=np.int64),
        np.ascontiguousarray(normals, dtype=np.float64), float(clearance), corner_crosses(v, f), pos, cost,
        int(max_planes), scale,
    )
    return pos, cost


def volume_gradient(
    v: np.ndarray, f: np.ndarray, edges: np.ndarray, sid: np.ndarray, valid: np.ndarray,
    corner_cross: np.ndarray | None = None,
) -> np.ndarray:
    """(e, 3) c with c·x the signed volume (origin cones) of the faces a collapse
    into x leaves (the star faces not on the edge, a / b replaced by x); the
    star faces in ``sid`` (e, S) where ``valid`` (a face on both a and b may
    appear twice: it is on the edge); ``corner_cross``: :func:`corner_crosses`
    of the faces when the caller has it."""
    if corner_cross is None:
        corner_cross = corner_crosses(v, f)
    a, b = edges[:, 0], edges[:, 1]
    tri = f[sid]
    on_edge = (np.any(tri == a[:, None, None], axis=2) & np.any(tri == b[:, None, None], axis=2)) | ~valid
    pos = np.argmax((tri == a[:, None, None]) | (tri == b[:, None, None]), axis=2)  # corner of a or b
    return np.where(on_edge[..., None], 0.0, corner_cross[sid, pos]).sum(axis=1) / 6.0


@dataclass(frozen=True, eq=False, slots=True)
class DecimationFacts:
    """What one :func:`decimate_enclosing` call did: rounds run, collapses kept, collapses undone."""

    rounds: int
    collapses: int
    undone: int

    def to_dict(self) -> dict[str, int]:
        return {"rounds": self.rounds, "collapses": self.collapses, "undone": self.undone}


@dataclass(frozen=True, eq=False, slots=True)
class DecimationResult:
    """The decimated cage: vertices (k, 3) float64, faces (g, 3) int64, and its facts."""

    vertices: np.ndarray
    faces: np.ndarray
    facts: DecimationFacts


@dataclass(slots=True)
class _CostCache:
    """Per-edge collapse positions and costs of the last round, keyed by ``a * n + b``
    (ascending: the edges come sorted); ``refined``: the LP placement ran on it."""

    key: np.ndarray
    pos: np.ndarray
    cost: np.ndarray
    refined: np.ndarray

    @staticmethod
    def empty() -> "_CostCache":
        return _CostCache(np.zeros(0, dtype=np.int64), np.zeros((0, 3)), np.zeros(0), np.zeros(0, dtype=bool))


@dataclass(frozen=True, eq=False, slots=True)
class _LpPolicy:
    """When the cheapest candidates of a round get the exact LP position (see :func:`decimate_enclosing`)."""

    planes: int
    faces_factor: float
    batch_fraction: float
    target_faces: int


def _want(batch_fraction: float, faces: int, target_faces: int) -> int:
    """How many collapses a round takes at most: a batch, but no more than the target needs."""
    return max(1, min(int(batch_fraction * faces / 2), (faces - target_faces + 1) // 2))


def _round_costs(
    v: np.ndarray, f: np.ndarray, edges: np.ndarray, key: np.ndarray, table: np.ndarray, normals: np.ndarray,
    clearance: float, cache: _CostCache, dirty: np.ndarray, lp: _LpPolicy,
) -> tuple[np.ndarray, np.ndarray]:
    """Position (e, 3) and cost (e,) of every edge's collapse this round: the cached
    ones where neither endpoint's neighbourhood changed, fresh candidates elsewhere,
    the cheapest of them placed exactly (LP) once the cage is small enough.  The
    cache is updated in place."""
    slot = np.clip(np.searchsorted(cache.key, key), 0, max(len(cache.key) - 1, 0))
    known = (len(cache.key) > 0) & ~dirty[edges[:, 0]] & ~dirty[edges[:, 1]]
    if len(cache.key):
        known &= cache.key[slot] == key
    pos = np.empty((len(edges), 3))
    cost = np.empty(len(edges))
    if np.any(known):
        pos[known], cost[known] = cache.pos[slot[known]], cache.cost[slot[known]]
    fresh = ~known
    if np.any(fresh):
        pos[fresh], cost[fresh] = collapse_candidates(v, f, edges[fresh], table, normals, clearance)
    if lp.planes > 0 and len(f) <= lp.faces_factor * lp.target_faces:
        # exact placement for the cheapest candidates not refined yet
        refined = np.zeros(len(edges), dtype=bool)
        if np.any(known):
            refined[known] = cache.refined[slot[known]]
        top = np.argsort(cost, kind="stable")[: 3 * _want(lp.batch_fraction, len(f), lp.target_faces)]
        top = top[~refined[top]]
        if len(top):
            pos[top], cost[top] = _lp_refine(v, f, edges[top], table, normals, clearance, pos[top], cost[top],
                                             max_planes=lp.planes)
            refined[top] = True
        cache.refined = refined
    else:
        cache.refined = np.zeros(len(edges), dtype=bool)
    cache.key, cache.pos, cache.cost = key, pos.copy(), cost.copy()
    return pos, cost


def _compact(v: np.ndarray, f: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The vertices (k, 3) the faces use, and the faces (g, 3) renumbered onto them."""
    used = np.unique(f)
    remap = np.full(len(v), -1, dtype=np.int64)
    remap[used] = np.arange(len(used))
    return v[used], remap[f]


def decimate_enclosing(
    vertices: np.ndarray,
    faces: np.ndarray,
    target_faces: int,
    clearance: float = 0.0,
    max_rounds: int = 60,
    batch_fraction: float = 0.25,
    max_cost: float = np.inf,
    lp_planes: int = 16,
    lp_faces_factor: float = np.inf,
    guard: RingGuard | None = None,
) -> DecimationResult:
    """Collapse edges of a closed, self-intersection-free cage down to about
    ``target_faces`` while it keeps containing itself (see module doc).

    vertices: (n, 3) float64; faces: (m, 3) int outward.  ``clearance``: extra
    distance every new vertex keeps outside the old planes; ``max_cost``: no
    collapse may add more volume than this (so the target may not be met);
    ``lp_planes``: the cheapest candidates of each round whose star has at most
    this many planes get the exact (LP) position (0 = heuristic only), once the
    cage has at most ``lp_faces_factor`` × ``target_faces`` faces.  ``guard``: the
    sections whose rings every collapse must keep (:mod:`o3dcage.inflate.ring_guard`).
    """
    v = np.array(vertices, dtype=np.float64, copy=True)
    f = np.array(faces, dtype=np.int64, copy=True)
    scale = float(np.linalg.norm(v.max(axis=0) - v.min(axis=0))) or 1.0
    eps = 1e-9 * scale
    rounds = collapses = undone = 0
    failed: set[tuple[int, int]] = set()  # collapses undone since their neighbourhood last changed
    n = len(v)  # vertex ids stay valid: a collapse moves a and retires b
    cache = _CostCache.empty()
    lp = _LpPolicy(lp_planes, lp_faces_factor, batch_fraction, target_faces)
    dirty = np.ones(n, dtype=bool)
    for rounds in range(1, max_rounds + 1):
        if len(f) <= target_faces:
            break
        table = incident_table(f, n)
        normals, _ = face_normals(v, f)
        edges, _, _ = undirected_edges(f)
        key = edges[:, 0] * n + edges[:, 1]
        pos, cost = _round_costs(v, f, edges, key, table, normals, clearance, cache, dirty, lp)
        if failed:
            fkey = np.array([a * n + b for a, b in failed], dtype=np.int64)
            cost = np.where(np.isin(key, fkey), np.inf, cost)
        order = np.argsort(cost, kind="stable")
        order = order[np.isfinite(cost[order]) & (cost[order] <= max_cost)]
        chosen = _guarded_choice(order, edges, f, table, _want(batch_fraction, len(f), target_faces), v, pos,
                                 guard, failed)
        if not chosen:
            break
        f_new, v_new, changed = apply_collapses(f, v, edges[chosen], pos[chosen], table)
        bad = bad_collapses(v_new, f_new, changed, normals, eps)
        if np.any(bad):
            keep = [c for c, b in zip(chosen, bad) if not b]
            if guard is not None:
                keep = guard.admissible_collapses(v, edges, pos, keep, f)
            undone += int(np.sum(bad))
            failed.update((int(edges[c, 0]), int(edges[c, 1])) for c, b in zip(chosen, bad) if b)
            if not keep:
                continue
            f_new, v_new, _ = apply_collapses(f, v, edges[keep], pos[keep], table)
            chosen = keep
        collapses += len(chosen)
        star = np.concatenate([table[edges[chosen, 0]].ravel(), table[edges[chosen, 1]].ravel()])
        ring = np.unique(f[star[star >= 0]])
        dirty = np.zeros(n, dtype=bool)
        dirty[ring] = True
        failed = {(a, b) for a, b in failed if not dirty[a] and not dirty[b]}
        f, v = f_new, v_new
    v_out, f_out = _compact(v, f)
    return DecimationResult(v_out, f_out, DecimationFacts(rounds=rounds, collapses=collapses, undone=undone))


def _guarded_choice(
    order: np.ndarray, edges: np.ndarray, f: np.ndarray, table: np.ndarray, want: int, v: np.ndarray,
    pos: np.ndarray, guard: RingGuard | None, failed: set[tuple[int, int]], tries: int = 4,
) -> list[int]:
    """:func:`independent_collapses` of ``order`` that the ring guard admits (all of them
    without a guard): the ones it refuses join ``failed`` and the choice is made again
    without them (at most ``tries`` times) while it refuses every one."""
    chosen = independent_collapses(order, edges, f, table, want)
    if guard is None or not len(guard):
        return chosen
    for _ in range(tries):
        kept = guard.admissible_collapses(v, edges, pos, chosen, f)
        refused = set(chosen) - set(kept)
        failed.update((int(edges[c, 0]), int(edges[c, 1])) for c in refused)
        if kept or not refused:
            return kept
        order = order[~np.isin(order, list(refused))]
        chosen = independent_collapses(order, edges, f, table, want)
    return []


def independent_collapses(
    order: np.ndarray, edges: np.ndarray, f: np.ndarray, table: np.ndarray, want: int
) -> list[int]:
    """Greedy set of cheapest collapses whose stars share no face, each passing
    the link condition (a and b share exactly the two opposite vertices).

    Stars are disjoint when no endpoint of one collapse lies in the closed
    one-ring of another's endpoints.  order: (k,) edge ids, cheapest first;
    edges: (e, 2); f: (m, 3); table: (n, K) incident faces, -1 padded; want:
    at most this many (at least one is taken when any passes).
    Returns the chosen edge ids in order."""
    chosen = _independent_kernel(
        np.ascontiguousarray(order, dtype=np.int64), np.ascontiguousarray(edges, dtype=np.int64),
        np.ascontiguousarray(f, dtype=np.int64), np.ascontiguousarray(table, dtype=np.int64), max(int(want), 1),
    )
    return chosen.tolist()


@numba.njit(cache=True)
def _independent_kernel(order: np.ndarray, edges: np.ndarray, f: np.ndarray, table: np.ndarray, want: int) -> np.ndarray:
    n, width = table.shape
    in_ring = np.zeros(n, dtype=np.bool_)  # closed rings of the chosen collapses
    endpoint = np.zeros(n, dtype=np.bool_)  # endpoints of the chosen collapses
    seen_a = np.full(n, -1, dtype=np.int64)  # stamp: in the ring of a of edge number `step`
    seen_b = np.full(n, -1, dtype=np.int64)
    ring = np.empty(6 * width + 2, dtype=np.int64)  # the union of both rings (distinct)
    ring_b = np.empty(3 * width, dtype=np.int64)
    chosen = np.empty(min(max(want, 0), len(order)), dtype=np.int64)
    count = 0
    for step in range(len(order)):
        if count >= want:
            break
        e = order[step]
        a, b = edges[e, 0], edges[e, 1]
        if in_ring[a] or in_ring[b]:
            continue
        size = _ring_into(a, table, f, seen_a, step, ring)
        common = 0
        for r in range(_ring_into(b, table, f, seen_b, step, ring_b)):
            x = ring_b[r]
            if seen_a[x] == step:
                common += x != a
            else:
                ring[size] = x
                size += 1
        if common != 2 or size < 5:
            continue
        clash = endpoint[a] or endpoint[b]
        for r in range(size):
            if endpoint[ring[r]]:
                clash = True
                break
        if clash:
            continue
        in_ring[a] = in_ring[b] = True
        for r in range(size):
            in_ring[ring[r]] = True
        endpoint[a] = endpoint[b] = True
        chosen[count] = e
        count += 1
    return chosen[:count]


@numba.njit(cache=True)
def _ring_into(w: int, table: np.ndarray, f: np.ndarray, seen: np.ndarray, step: int, out: np.ndarray) -> int:
    """Write the distinct neighbours of vertex w (the corners of its faces but w)
    to out, stamping them with ``step`` in ``seen``; returns how many."""
    size = 0
    for k in range(table.shape[1]):
        t = table[w, k]
        if t < 0:
            continue
        for c in range(3):
            x = f[t, c]
            if x != w and seen[x] != step:
                seen[x] = step
                out[size] = x
                size += 1
    return size


@numba.njit(cache=True)
def _fan_into(w: int, table: np.ndarray, out: np.ndarray, start: int) -> int:
    """Write the faces around vertex w (table's order) to out from ``start``;
    returns the end."""
    end = start
    for k in range(table.shape[1]):
        t = table[w, k]
        if t >= 0:
            out[end] = t
            end += 1
    return end


@numba.njit(cache=True)
def _holds(f: np.ndarray, t: int, x: int) -> bool:
    """Face t has corner x."""
    return f[t, 0] == x or f[t, 1] == x or f[t, 2] == x


def apply_collapses(
    f: np.ndarray, v: np.ndarray, edges: np.ndarray, pos: np.ndarray, table: np.ndarray
) -> tuple[np.ndarray, np.ndarray, list[np.ndarray]]:
    """Collapse every edge (b into a, a moved to pos); returns new faces, new
    vertices and, per collapse, (new face index, old face index) of its faces
    (the surviving faces of its star, by old index)."""
    v2 = v.copy()
    v2[edges[:, 0]] = pos
    mapping = np.arange(len(v))
    mapping[edges[:, 1]] = edges[:, 0]
    g = mapping[f]
    alive = (g[:, 0] != g[:, 1]) & (g[:, 1] != g[:, 2]) & (g[:, 2] != g[:, 0])
    new_index = np.cumsum(alive) - 1
    pairs, counts = _star_pairs_kernel(
        np.ascontiguousarray(edges, dtype=np.int64), np.ascontiguousarray(table, dtype=np.int64), alive, new_index
    )
    changed = np.split(pairs, np.cumsum(counts)[:-1]) if len(counts) else []
    return g[alive], v2, changed


@numba.njit(cache=True)
def _star_pairs_kernel(
    edges: np.ndarray, table: np.ndarray, alive: np.ndarray, new_index: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Per collapse (a, b): the distinct faces around a or b that stay alive,
    ascending, as (new index, old index) rows; ((k, 2) all rows, (c,) rows per collapse)."""
    width = table.shape[1]
    counts = np.zeros(len(edges), dtype=np.int64)
    out = np.empty((len(edges) * 2 * width, 2), dtype=np.int64)
    star = np.empty(2 * width, dtype=np.int64)
    row = 0
    for e in range(len(edges)):
        size = _fan_into(edges[e, 1], table, star, _fan_into(edges[e, 0], table, star, 0))
        ordered = np.sort(star[:size])
        for r in range(len(ordered)):
            if not alive[ordered[r]] or (r > 0 and ordered[r] == ordered[r - 1]):
                continue
            out[row, 0] = new_index[ordered[r]]
            out[row, 1] = ordered[r]
            row += 1
            counts[e] += 1
    return out[:row], counts


def bad_collapses(
    v: np.ndarray, f: np.ndarray, changed: list[np.ndarray], normals_old: np.ndarray, eps: float
) -> np.ndarray:
    """(k,) True where a collapse's new faces degenerate, turn over against the
    faces they replace, or cross any other face (touching is not crossing)."""
    n_new, area2 = face_normals(v, f)
    bad = np.zeros(len(changed), dtype=bool)
    pairs = np.concatenate(changed) if changed else np.zeros((0, 2), dtype=np.int64)
    ids, old_ids = pairs[:, 0], pairs[:, 1]
    owner = np.repeat(np.arange(len(changed)), [len(c) for c in changed])
    np.logical_or.at(bad, owner, area2[ids] <= eps * eps)
    # a face keeps its slot: it must not turn over against the face it replaces
    np.logical_or.at(bad, owner, np.einsum("kd,kd->k", n_new[ids], normals_old[old_ids]) <= 0.0)
    if len(ids) == 0:
        return bad
    # crossings of the new faces with any face: box pairs by a sweep on x, then the SAT
    tri = v[f]
    face_owner = np.full(len(f), -1, dtype=np.int64)
    face_owner[ids] = owner
    ci, cj = box_pairs(tri, eps, face_owner >= 0)
    if len(ci):
        hit = triangle_pairs_intersect(tri[ci], tri[cj], eps)
        for side in (face_owner[ci[hit]], face_owner[cj[hit]]):
            np.logical_or.at(bad, side[side >= 0], True)
    return bad


def box_pairs(tri: np.ndarray, eps: float, marked: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Face pairs (i, j), i < j, of triangles tri (m, 3, 3) whose boxes (grown
    by eps) overlap, with at least one ``marked`` face: ((c,), (c,)) int64."""
    pairs = overlapping_pairs(tri.min(axis=1) - eps, tri.max(axis=1) + eps, marked)
    return pairs[:, 0], pairs[:, 1]


@numba.njit(cache=True)
def _solve3(g: np.ndarray, r: np.ndarray) -> np.ndarray:
    """x (3,) with g x = r for a (3, 3) g: Gaussian elimination, partial pivoting."""
    m = g.copy()
    x = r.copy()
    for col in range(3):
        piv = col
        for row in range(col + 1, 3):
            if abs(m[row, col]) > abs(m[piv, col]):
                piv = row
        if piv != col:
            for k in range(3):
                m[col, k], m[piv, k] = m[piv, k], m[col, k]
            x[col], x[piv] = x[piv], x[col]
        for row in range(col + 1, 3):
            fct = m[row, col] / m[col, col]
            for k in range(col, 3):
                m[row, k] -= fct * m[col, k]
            x[row] -= fct * x[col]
    for col in range(2, -1, -1):
        acc = x[col]
        for k in range(col + 1, 3):
            acc -= m[col, k] * x[k]
        x[col] = acc / m[col, col]
    return x


@numba.njit(cache=True)
def _unit3(x: np.ndarray) -> np.ndarray:
    n = np.sqrt(x[0] * x[0] + x[1] * x[1] + x[2] * x[2])
    return x / max(n, 1e-300)


@numba.njit(cache=True)
def _star_gradient(f: np.ndarray, corner_cross: np.ndarray, fid: int, a: int, b: int, c: np.ndarray) -> None:
    """Add to c (3,) the volume gradient of face fid when its corner a or b moves
    (nothing for a face on the edge (a, b))."""
    if _holds(f, fid, a) and _holds(f, fid, b):
        return
    for k in range(3):
        if f[fid, k] == a or f[fid, k] == b:
            for d in range(3):
                c[d] += corner_cross[fid, k, d]
            return


@numba.njit(cache=True)
def _gather_star(
    a: int, b: int, f: np.ndarray, table: np.ndarray, normals: np.ndarray, clearance: float, offset: np.ndarray,
    corner_cross: np.ndarray, volume: np.ndarray, sid: np.ndarray, nrm: np.ndarray, dd: np.ndarray,
    sums: np.ndarray, gram: np.ndarray, rhs: np.ndarray,
) -> tuple[int, float]:
    """The star of edge (a, b) into the work arrays: face ids ``sid``, their planes
    ``nrm`` (S, 3) . x >= ``dd`` (S,) (offset + clearance); ``sums`` (4, 3): the sums
    of the normals over the star, over a's fan and over b's fan, and the volume
    gradient c of the collapse; ``gram`` (3, 3) and ``rhs`` (3,): the normal
    equations of the planes.  Returns (star size, the old star's volume)."""
    na = _fan_into(a, table, sid, 0)  # a's fan first, then b's (a face on the edge twice)
    s_count = _fan_into(b, table, sid, na)
    sums[:] = 0.0
    gram[:] = 0.0
    rhs[:] = 0.0
    old = 0.0
    for s in range(s_count):
        t = sid[s]
        for d in range(3):
            nrm[s, d] = normals[t, d]
        dd[s] = offset[t] + clearance
        for d in range(3):
            sums[0, d] += nrm[s, d]
            if s < na:
                sums[1, d] += nrm[s, d]
            else:
                sums[2, d] += nrm[s, d]
            rhs[d] += nrm[s, d] * dd[s]
            for q in range(3):
                gram[d, q] += nrm[s, d] * nrm[s, q]
        _star_gradient(f, corner_cross, t, a, b, sums[3])
        # the old star's volume, each face once (a face of b's fan holding a is in a's fan too)
        if s < na or not _holds(f, t, a):
            old += volume[t]
    for d in range(3):
        sums[3, d] /= 6.0
    return s_count, old


@numba.njit(cache=True)
def _start_points(v: np.ndarray, a: int, b: int, gram: np.ndarray, rhs: np.ndarray, starts: np.ndarray) -> None:
    """The two starting points of a collapse into ``starts`` (2, 3): the midpoint of
    (a, b) and the least-squares point of the star's planes (the midpoint when that
    lies more than four edge lengths away)."""
    for d in range(3):
        gram[d, d] += 1e-9
    lsq = _solve3(gram, rhs)
    length = 0.0
    far = 0.0
    for d in range(3):
        starts[0, d] = 0.5 * (v[a, d] + v[b, d])
        length += (v[a, d] - v[b, d]) ** 2
    for d in range(3):
        far += (lsq[d] - starts[0, d]) ** 2
    if np.sqrt(far) > 4.0 * np.sqrt(length):
        lsq = starts[0].copy()
    starts[1] = lsq


@numba.njit(cache=True)
def _cheapest_push(
    starts: np.ndarray, dirs: np.ndarray, nrm: np.ndarray, dd: np.ndarray, s_count: int, c: np.ndarray,
    slack: np.ndarray, best: np.ndarray, cost: np.ndarray, e: int,
) -> None:
    """Push each starting point along each direction just far enough to clear every
    plane of the star; the cheapest point (volume c . x) that clears them all goes
    to ``best[e]``, its volume to ``cost[e]`` (left at inf when none does)."""
    for p in range(2):
        for s in range(s_count):
            slack[p, s] = dd[s] - (nrm[s, 0] * starts[p, 0] + nrm[s, 1] * starts[p, 1] + nrm[s, 2] * starts[p, 2])
    for q in range(3):
        uu = dirs[q]
        for p in range(2):
            blocked = False
            tmax = 0.0
            for s in range(s_count):
                if slack[p, s] > 0:
                    nu = nrm[s, 0] * uu[0] + nrm[s, 1] * uu[1] + nrm[s, 2] * uu[2]
                    if nu <= 1e-6:
                        blocked = True
                        break
                    tmax = max(tmax, slack[p, s] / nu)
            if blocked:
                continue
            x = starts[p] + tmax * uu
            ok = True
            for s in range(s_count):
                if nrm[s, 0] * x[0] + nrm[s, 1] * x[1] + nrm[s, 2] * x[2] < dd[s] - 1e-12:
                    ok = False
                    break
            if not ok:
                continue
            vol = c[0] * x[0] + c[1] * x[1] + c[2] * x[2]
            if vol < cost[e]:
                best[e] = x
                cost[e] = vol


@numba.njit(cache=True)
def _candidates_kernel(
    v: np.ndarray, f: np.ndarray, edges: np.ndarray, table: np.ndarray, normals: np.ndarray, clearance: float,
    offset: np.ndarray, corner_cross: np.ndarray, volume: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """Position (e, 3) and added volume (e,) of every edge collapse (inf = none):
    see :func:`collapse_candidates`."""
    ne = len(edges)
    width = table.shape[1]
    best = np.full((ne, 3), np.nan)
    cost = np.full(ne, np.inf)
    sid = np.empty(2 * width, dtype=np.int64)
    nrm = np.empty((2 * width, 3))
    dd = np.empty(2 * width)
    slack = np.empty((2, 2 * width))
    starts = np.empty((2, 3))
    dirs = np.empty((3, 3))
    sums = np.empty((4, 3))
    gram = np.empty((3, 3))
    rhs = np.empty(3)
    for e in range(ne):
        a, b = edges[e, 0], edges[e, 1]
        s_count, old = _gather_star(a, b, f, table, normals, clearance, offset, corner_cross, volume, sid, nrm, dd,
                                    sums, gram, rhs)
        _start_points(v, a, b, gram, rhs, starts)
        for q in range(3):
            dirs[q] = _unit3(sums[q])
        _cheapest_push(starts, dirs, nrm, dd, s_count, sums[3], slack, best, cost, e)
        cost[e] -= old
    return best, cost


@numba.njit(cache=True)
def _lp_kernel(
    v: np.ndarray, f: np.ndarray, edges: np.ndarray, table: np.ndarray, normals: np.ndarray, clearance: float,
    corner_cross: np.ndarray, pos: np.ndarray, cost: np.ndarray, max_planes: int, scale: float,
) -> None:
    """:func:`_lp_refine` in place on pos (e, 3) and cost (e,)."""
    width = table.shape[1]
    sid = np.empty(2 * width, dtype=np.int64)
    nrm = np.empty((2 * width, 3))
    dd = np.empty(2 * width)
    for e in range(len(edges)):
        if not np.isfinite(cost[e]):
            continue
        a, b = edges[e, 0], edges[e, 1]
        # the distinct planes: a's fan, then the faces of b's that do not hold a (the others are a's too)
        s_count = _fan_into(a, table, sid, 0)
        for r in range(s_count, _fan_into(b, table, sid, s_count)):  # compacted in place (r >= s_count)
            if not _holds(f, sid[r], a):
                sid[s_count] = sid[r]
                s_count += 1
        if s_count < 3 or s_count > max_planes:
            continue
        c = np.zeros(3)
        for s in range(s_count):
            t = sid[s]
            for d in range(3):
                nrm[s, d] = normals[t, d]
            dd[s] = nrm[s, 0] * v[f[t, 0], 0] + nrm[s, 1] * v[f[t, 0], 1] + nrm[s, 2] * v[f[t, 0], 2] + clearance
            _star_gradient(f, corner_cross, t, a, b, c)
        c /= 6.0
        mid = 0.5 * (v[a] + v[b])
        length = np.sqrt(np.sum((v[a] - v[b]) ** 2))
        lp = np.inf
        xbest = np.zeros(3)
        for i in range(s_count):
            for j in range(i + 1, s_count):
                c_ij = np.array([nrm[i, 1] * nrm[j, 2] - nrm[i, 2] * nrm[j, 1],
                                 nrm[i, 2] * nrm[j, 0] - nrm[i, 0] * nrm[j, 2],
                                 nrm[i, 0] * nrm[j, 1] - nrm[i, 1] * nrm[j, 0]])
                for k in range(j + 1, s_count):
                    # Cramer: the point on the three planes i, j, k
                    c_jk = np.array([nrm[j, 1] * nrm[k, 2] - nrm[j, 2] * nrm[k, 1],
                                     nrm[j, 2] * nrm[k, 0] - nrm[j, 0] * nrm[k, 2],
                                     nrm[j, 0] * nrm[k, 1] - nrm[j, 1] * nrm[k, 0]])
                    det = nrm[i, 0] * c_jk[0] + nrm[i, 1] * c_jk[1] + nrm[i, 2] * c_jk[2]
                    if abs(det) <= 1e-9:
                        continue
                    c_ki = np.array([nrm[k, 1] * nrm[i, 2] - nrm[k, 2] * nrm[i, 1],
                                     nrm[k, 2] * nrm[i, 0] - nrm[k, 0] * nrm[i, 2],
                                     nrm[k, 0] * nrm[i, 1] - nrm[k, 1] * nrm[i, 0]])
                    x = (dd[i] * c_jk + dd[j] * c_ki + dd[k] * c_ij) / det
                    if np.sqrt(np.sum((x - mid) ** 2)) > 4.0 * length:
                        continue
                    val = c[0] * x[0] + c[1] * x[1] + c[2] * x[2]
                    if val >= lp:
                        continue
                    feasible = True
                    for s in range(s_count):
                        if nrm[s, 0] * x[0] + nrm[s, 1] * x[1] + nrm[s, 2] * x[2] - dd[s] < -1e-9 * scale:
                            feasible = False
                            break
                    if feasible:
                        lp = val
                        xbest = x
        now = c[0] * pos[e, 0] + c[1] * pos[e, 1] + c[2] * pos[e, 2]
        if np.isfinite(lp) and lp < now:
            pos[e] = xbest
            cost[e] -= now - lp


def warm_up() -> None:
    """Compile (or load from numba's cache) this module's kernels on a tiny input."""
    v, f = octahedron()
    table = incident_table(f, len(v))
    normals, _ = face_normals(v, f)
    edges, _, _ = undirected_edges(f)
    pos, cost = collapse_candidates(v, f, edges, table, normals, 0.0)
    _lp_refine(v, f, edges, table, normals, 0.0, pos, cost)
    chosen = independent_collapses(np.argsort(cost, kind="stable"), edges, f, table, 2)
    apply_collapses(f, v, edges[chosen], pos[chosen], table)
