"""Edge collapses tested against the mesh, for a cage stuck above its face target.

Enclosing decimation (:mod:`o3dcage.inflate.decimate`) only places a collapse on the
outer side of every plane of its star, so the cage contains the one it came
from.  Around saddles and thin concave regions no such position exists (the
outer half-spaces of the star do not meet, or every position crosses another
face), and the decimation stalls above ``max_faces``.  But a cage need only
contain the *mesh*.  Here an edge (a, b) collapses into a, b, their midpoint
or the decimation's own (pushed-out) position where it has one (whichever
changes the volume least, the others when that one was refused), and the
collapse is kept only when:

- no mesh point (vertices and dense surface points) is outside the new cage,
  and none is within about half the ``clearance`` of a new face: none is
  outside the cage whose new stars' vertices (the link's too) are moved in by
  that gap along their vertex normals — a face then moves in by the gap times
  the cosine between its normal and its corners' (the gap itself on smooth
  stars, gap/√3 at a box corner; a heuristic margin: the caller's exact
  verification is the guarantee).  Only the points and edges near the changed
  stars are tested: elsewhere nothing changed; and only near the collapses
  that pass the next test (a ray per point is the dearest test; most
  collapses a point refuses, an edge refuses too);
- no mesh edge crosses a new face, no edge of a new face crosses a mesh
  triangle (a mesh triangle crossing the cage crosses it along an edge of one
  of the two); the new faces' edges first (three rays a face), the mesh edges
  only near the collapses those pass (the same first hits);
- the new faces neither degenerate, turn over against the faces they replace,
  nor cross any other cage face (the tests of :func:`o3dcage.inflate.decimate.bad_collapses`).

Collapses of one round have disjoint stars; a round whose tests refuse some
collapses is re-tested without them.  The tests are in float32 ray precision
(Open3D), so the caller verifies the result exactly and keeps it only then.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from o3dcage.inflate.solve import incident_table
from o3dcage.inflate.decimate import (
    apply_collapses,
    bad_collapses,
    collapse_candidates,
    independent_collapses,
    star_faces,
    star_volume,
    volume_gradient,
)
from o3dcage.geometry.normals import face_normals, vertex_normals
from o3dcage.inflate.ring_guard import RingGuard
from o3dcage.inflate.shrink import MeshSide
from o3dcage.mesh.topology import undirected_edges
from o3dcage.inflate.probe import faces_with_edge_hits, segment_first_hits


def _mesh_refusals(
    mesh: MeshSide, v: np.ndarray, f: np.ndarray, changed: list[np.ndarray], gap: float,
    v_old: np.ndarray, f_old: np.ndarray,
) -> np.ndarray:
    """(k,) True where collapse k lets the mesh out of the cage or brings a new
    face within about ``gap`` of a mesh point (the moved-in cage of the module doc).

    v, f: the cage after the collapses; v_old, f_old: before; changed: per
    collapse, (new face, old face) ids of its star.  Only the mesh points and
    edges near the stars are tested: a point changes sides only inside the
    region between a star's old and new faces, which lies in the bounding box
    of their corners; the points (the dearer test) only near the collapses
    whose edge tests passed."""
    import open3d as o3d

    from o3dcage.geometry.distance_scene import distance_scene, outside_mask

    bad = np.zeros(len(changed), dtype=bool)
    if not changed:
        return bad
    ids = np.concatenate([c[:, 0] for c in changed])
    owner = np.repeat(np.arange(len(changed)), [len(c) for c in changed])
    # the new faces' edges through the mesh first (three rays a face), then the mesh edges
    # near the collapses that passed, against every new face (an edge meeting a new face
    # lies near its collapse, and its first hit is the same as with every edge cast)
    bad[owner[faces_with_edge_hits(mesh.scene, v, f[ids])]] = True
    if np.all(bad):
        return bad
    tri = v[f[ids[~bad[owner]]]]  # the new faces of the collapses that passed: only they can be hit
    edges = mesh.near_edges(tri.min(axis=1) - gap, tri.max(axis=1) + gap)
    new_scene = distance_scene(v, f[ids])
    if len(edges):
        e = mesh.edges[edges]
        _, prim = segment_first_hits(new_scene, mesh.vertices[e[:, 0]], mesh.vertices[e[:, 1]])
        bad[owner[prim]] = True
    # the points last, near the collapses the edge tests passed (a ray per point; a mesh
    # crossing a new face crosses it along an edge, so they mostly find the gap only)
    if np.all(bad):
        return bad
    # per collapse: the box of its old and new star corners, grown by the gap
    corners = np.concatenate([v_old[f_old[np.concatenate([c[:, 1] for c in changed])]], v[f[ids]]], axis=1)
    lo = np.full((len(changed), 3), np.inf)
    hi = np.full((len(changed), 3), -np.inf)
    np.minimum.at(lo, owner, corners.min(axis=1))
    np.maximum.at(hi, owner, corners.max(axis=1))
    points = mesh.near_points(lo[~bad] - gap, hi[~bad] + gap)
    if len(points):
        # outside, or within the gap of a new face: outside the cage whose new stars are
        # moved in by the gap (along their vertex normals); those go to their nearest new face
        inner = np.array(v, copy=True)
        star = np.unique(f[ids])
        inner[star] -= gap * vertex_normals(v, f)[star]
        outside = outside_mask(distance_scene(inner, f), mesh.points32[points])
        if np.any(outside):
            near = new_scene.compute_closest_points(o3d.core.Tensor(mesh.points32[points[outside]]))
            bad[owner[near["primitive_ids"].numpy().astype(np.int64)]] = True
    return bad


class _EdgeCosts:
    """The per-edge terms of one round of :func:`collapse_against_mesh` over
    cage v (n, 3), f (m, 3): ``table`` (n, K) incident faces, ``normals``
    (m, 3), ``edges`` (e, 2), ``cands`` (e, 4, 3) the candidate positions (a,
    b, the midpoint, the enclosing decimation's position; 0 where it has
    none) and ``dv`` (e, 4) the volume change of each (inf where none).  A
    round that accepts nothing leaves the cage as it was: the next one reuses
    these."""

    def __init__(self, v: np.ndarray, f: np.ndarray, n: int) -> None:
        self.table = incident_table(f, n)
        self.normals, _ = face_normals(v, f)
        self.edges, _, _ = undirected_edges(f)
        edges = self.edges
        sid, valid = star_faces(self.table, edges)
        grad = volume_gradient(v, f, edges, sid, valid)
        before = star_volume(v, f, sid, valid)
        # candidates: a, b, the midpoint and the enclosing decimation's own position
        # (outside every plane of the star; inf cost where there is none)
        hull_pos, hull_cost = collapse_candidates(v, f, edges, self.table, self.normals, 0.0)
        self.cands = np.stack([v[edges[:, 0]], v[edges[:, 1]], 0.5 * (v[edges[:, 0]] + v[edges[:, 1]]),
                               np.where(np.isfinite(hull_cost)[:, None], hull_pos, 0.0)], axis=1)
        self.dv = np.einsum("ed,ekd->ek", grad, self.cands) - before[:, None]
        self.dv[~np.isfinite(hull_cost), 3] = np.inf


@dataclass(frozen=True, eq=False, slots=True)
class MeshCollapseFacts:
    """What one :func:`collapse_against_mesh` call did: rounds run, collapses kept,
    collapses undone, and of those the ones the cage tests and the mesh tests refused."""

    rounds: int
    collapses: int
    undone: int
    refused_by_cage: int
    refused_by_mesh: int

    def to_dict(self) -> dict[str, int]:
        return {"rounds": self.rounds, "collapses": self.collapses, "undone": self.undone,
                "refused_by_cage": self.refused_by_cage, "refused_by_mesh": self.refused_by_mesh}


@dataclass(frozen=True, eq=False, slots=True)
class MeshCollapseResult:
    """The cage after the collapses: vertices (k, 3) float64, faces (h, 3) int64, and its facts."""

    vertices: np.ndarray
    faces: np.ndarray
    facts: MeshCollapseFacts


@dataclass(slots=True)
class _Tally:
    """Counts of one :func:`collapse_against_mesh` call."""

    collapses: int = 0
    undone: int = 0
    refused_by_cage: int = 0
    refused_by_mesh: int = 0


def _tested_collapses(
    mesh: MeshSide, v: np.ndarray, f: np.ndarray, geometry: _EdgeCosts, pick: np.ndarray, chosen: list[int],
    clearance: float, eps: float, refused: set[tuple[int, int, int]], tally: _Tally,
) -> tuple[list[int], tuple[np.ndarray, np.ndarray] | None]:
    """Apply the ``chosen`` collapses (edge ids, candidate ``pick`` per edge) and test
    them, re-testing without the refused ones: the cage tests first, the (costlier)
    mesh tests only on a set the cage tests pass, at most three times.  Refused
    collapses go to ``refused`` (edge, candidate) and ``tally``.  Returns the
    collapses kept and the cage (faces, vertices) they give, or None when no set passed."""
    edges = geometry.edges
    mesh_tests = 0
    while chosen and mesh_tests < 3:
        pos = geometry.cands[chosen, pick[chosen]]
        f_new, v_new, changed = apply_collapses(f, v, edges[chosen], pos, geometry.table)
        bad_cage = bad_collapses(v_new, f_new, changed, geometry.normals, eps)
        bad_mesh = np.zeros_like(bad_cage)
        if not np.any(bad_cage):
            bad_mesh = _mesh_refusals(mesh, v_new, f_new, changed, 0.5 * clearance, v, f)
            mesh_tests += 1
        bad = bad_cage | bad_mesh
        if not np.any(bad):
            return chosen, (f_new, v_new)
        tally.undone += int(bad.sum())
        tally.refused_by_cage += int(bad_cage.sum())
        tally.refused_by_mesh += int(bad_mesh.sum())
        refused.update((int(edges[c, 0]), int(edges[c, 1]), int(pick[c])) for c, b in zip(chosen, bad) if b)
        chosen = [c for c, b in zip(chosen, bad) if not b]
    return chosen, None


def collapse_against_mesh(
    cage_vertices: np.ndarray,
    cage_faces: np.ndarray,
    mesh: MeshSide,
    target_faces: int,
    clearance: float,
    max_cost: float = np.inf,
    max_rounds: int = 40,
    batch_fraction: float = 0.25,
    patience: int = 3,
    guard: RingGuard | None = None,
) -> MeshCollapseResult:
    """Collapse edges of an enclosing cage towards ``target_faces`` while the
    mesh stays inside (module doc).

    cage_vertices: (c, 3) float64; cage_faces: (g, 3) int, closed, outward,
    enclosing the mesh; ``mesh``: its mesh side (points, edges, scene);
    ``clearance``: new faces keep about half of it from every mesh point (module doc);
    ``max_cost``: no collapse may add more volume than this (one that removes
    volume is always welcome); it stops after ``patience`` rounds in a row
    without a collapse; ``guard``: the sections whose rings every collapse must keep
    (:mod:`o3dcage.inflate.ring_guard`).  Deterministic.
    """
    v = np.array(cage_vertices, dtype=np.float64, copy=True)
    f = np.array(cage_faces, dtype=np.int64, copy=True)
    n = len(v)
    scale = float(np.linalg.norm(v.max(axis=0) - v.min(axis=0))) or 1.0
    eps = 1e-9 * scale
    refused: set[tuple[int, int, int]] = set()  # (a, b, candidate) refused since the star last changed
    rounds = idle = 0
    tally = _Tally()
    geometry = None  # the round's per-edge terms: kept while the cage stays the same
    for rounds in range(1, max_rounds + 1):
        if len(f) <= target_faces or idle >= patience:
            break
        if geometry is None:
            geometry = _EdgeCosts(v, f, n)
        edges, dv = geometry.edges, geometry.dv
        if refused:
            # each refused (a, b, candidate) as one code, matched against every edge's four
            key = np.array(list(refused), dtype=np.int64)
            width = geometry.cands.shape[1]
            codes = (edges[:, 0] * n + edges[:, 1])[:, None] * width + np.arange(width)
            dv = np.where(np.isin(codes, (key[:, 0] * n + key[:, 1]) * width + key[:, 2]), np.inf, dv)
        pick = np.argmin(np.abs(dv), axis=1)
        cost = dv[np.arange(len(edges)), pick]
        order = np.argsort(np.abs(cost), kind="stable")
        order = order[np.isfinite(cost[order]) & (cost[order] <= max_cost)]
        want = max(1, min(int(batch_fraction * len(f) / 2), (len(f) - target_faces + 1) // 2))
        chosen = independent_collapses(order, edges, f, geometry.table, want)
        if guard is not None and len(guard) and chosen:
            kept = guard.admissible_collapses(v, edges, geometry.cands[np.arange(len(edges)), pick], chosen, f)
            refused.update((int(edges[c, 0]), int(edges[c, 1]), int(pick[c])) for c in set(chosen) - set(kept))
            if not kept:
                idle += 1
                continue
            chosen = kept
        if not chosen:
            break
        chosen, accepted = _tested_collapses(mesh, v, f, geometry, pick, chosen, clearance, eps, refused, tally)
        if accepted is None:
            idle += 1
            continue
        idle = 0
        tally.collapses += len(chosen)
        table = geometry.table
        star = np.concatenate([table[edges[chosen, 0]].ravel(), table[edges[chosen, 1]].ravel()])
        ring = set(np.unique(f[star[star >= 0]]).tolist())
        refused = {r for r in refused if r[0] not in ring and r[1] not in ring}
        f, v = accepted
        geometry = None
    used = np.unique(f)
    remap = np.full(len(v), -1, dtype=np.int64)
    remap[used] = np.arange(len(used))
    facts = MeshCollapseFacts(rounds=rounds, collapses=tally.collapses, undone=tally.undone,
                              refused_by_cage=tally.refused_by_cage, refused_by_mesh=tally.refused_by_mesh)
    return MeshCollapseResult(v[used], remap[f], facts)
