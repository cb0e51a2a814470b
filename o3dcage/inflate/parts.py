"""Inflation by parts: each convex piece of the coarse cage is pushed out to
its mesh part and the pieces are re-welded with a manifold3d union.

The coarse cage is a union of convex pieces (tubes, junctions, caps); the
faces of part p lie on the boundary of its piece.  Here every piece is
rebuilt as the convex hull of its faces' vertices, written as half-spaces
``n_k·x ≤ h_k`` (one per distinct facet plane), and each ``h_k`` is raised to
the support of the part's mesh points along ``n_k`` plus Δd — Eq. 3–4 applied
to whole facets of a convex piece.  The inflated piece is the half-space
intersection, so it contains every point of its part, and so every mesh
triangle whose points all belong to the part; the union of the pieces is a
closed, oriented 2-manifold without self-intersection by construction of
manifold3d's booleans (but for a piece hull that manifold3d folds on
near-degenerate points: :func:`hull_manifold` has the qhull alternative, which
the inflation falls back to).  What the union still misses (triangles across part
seams) is found by :class:`o3dcage.inflate.probe.MeshProbe` and added to the
support of the piece nearest to it; a piece only ever grows, so every point
added is enclosed from then on.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from o3dcage.errors import StageError
from o3dcage.geometry.manifold_ops import status_name
from o3dcage.geometry.hulls import hull_arrays, hull_manifold, manifold_hull
from o3dcage.geometry.normals import face_cross, face_normals


@dataclass(frozen=True, eq=False, slots=True)
class Planes:
    """Half-spaces ``normals @ x <= offsets`` of a convex polytope: normals (p, 3)
    unit, offsets (p,), and center (3,) an interior point."""

    normals: np.ndarray
    offsets: np.ndarray
    center: np.ndarray


@dataclass(frozen=True, eq=False, slots=True)
class PieceUnion:
    """The union of the pieces: vertices (c, 3) float64, faces (f, 3) int32,
    face_part (f,) int32 the part of each face, face_piece (f,) int64 the index
    of the piece each face came from (-1 if unknown)."""

    vertices: np.ndarray
    faces: np.ndarray
    face_part: np.ndarray
    face_piece: np.ndarray


@dataclass(frozen=True, eq=False, slots=True)
class CachedSolid:
    """A piece's solid from an earlier weld and the key of the piece it was built
    from (:func:`_piece_key`): it serves while the piece's key is unchanged."""

    key: tuple
    solid: object  # m3d.Manifold


@dataclass(slots=True)
class Piece:
    """One convex piece: half-spaces ``normals @ x <= offsets``.

    part: coarse-cage part id; normals: (k, 3) unit; base: (k,) offsets of the
    coarse piece; offsets: (k,) current offsets; center: (3,) an interior point;
    corners: (q, 3) the coarse piece's hull vertices; points: (s, 3) the mesh
    points it must contain; margin: the clearance its planes keep.
    """

    part: int
    normals: np.ndarray
    base: np.ndarray
    offsets: np.ndarray
    center: np.ndarray
    corners: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    points: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    margin: float = 0.0


def coarse_pieces(
    vertices: np.ndarray, faces: np.ndarray, face_part: np.ndarray, angle_deg: float = 0.0
) -> list[Piece]:
    """Convex pieces of a coarse cage: per part id, the hull of its faces' vertices.

    vertices: (c, 3); faces: (f, 3); face_part: (f,) int; angle_deg: facet
    normals closer than this merge into one plane (:func:`support_planes`).
    Parts whose vertices span no volume are skipped.
    """
    v = np.asarray(vertices, dtype=np.float64)
    f = np.asarray(faces, dtype=np.int64)
    fp = np.asarray(face_part, dtype=np.int64)
    pieces = []
    for p in np.unique(fp).tolist():  # parts are few (tens)
        planes = support_planes(v[np.unique(f[fp == p])], angle_deg)
        if planes is None:
            continue
        corners = v[np.unique(f[fp == p])]
        pieces.append(Piece(p, planes.normals, planes.offsets, planes.offsets.copy(), planes.center, corners))
    return pieces


def support_planes(points: np.ndarray, angle_deg: float) -> Planes | None:
    """Supporting planes of the convex hull of ``points`` (k, 3).

    The hull's facets, coplanar ones merged; with ``angle_deg`` > 0, facets
    whose normals lie within that angle of a larger facet's normal join it
    (greedy by area) and the group's plane is the support plane along its
    area-weighted normal — a polytope that still contains the hull, with fewer
    faces.  None for a flat / degenerate set.
    """
    pts = np.asarray(points, dtype=np.float64)
    if len(pts) < 4:
        return None
    hull = manifold_hull(pts)
    if hull.is_empty() or hull.volume() <= 1e-12:
        return None
    hv, ht = hull_arrays(hull)
    cprod = face_cross(hv, ht)
    area = np.linalg.norm(cprod, axis=1)
    ok = area > 1e-14
    n, area = cprod[ok] / area[ok, None], area[ok]
    cos = np.cos(np.deg2rad(max(angle_deg, 1e-4)))
    label = _greedy_groups(n, np.argsort(-area, kind="stable"), cos)
    normals = np.zeros((int(label.max(initial=-1)) + 1, 3))
    np.add.at(normals, label, n * area[:, None])
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    offsets = np.max(normals @ hv.T, axis=1)
    return Planes(normals, offsets, hv.mean(axis=0))


def _greedy_groups(n: np.ndarray, order: np.ndarray, cos: float) -> np.ndarray:
    """(h,) group of each unit normal n (h, 3): in ``order``, a normal joins the
    earliest-made group whose first normal is nearest to it (largest dot) when
    that dot is at least ``cos``, else it starts a new group.  One vectorised
    step per group (the normals between two new groups take their best group
    at once)."""
    h = len(n)
    on = n[order]
    best = np.full(h, -np.inf)  # per order position: best dot to a group made before it
    group = np.full(h, -1, dtype=np.int64)
    label = np.empty(h, dtype=np.int64)
    made, pos = 0, 0
    while pos < h:
        starts = np.flatnonzero(best[pos:] < cos)
        q = pos + int(starts[0]) if len(starts) else h
        label[order[pos:q]] = group[pos:q]
        if q == h:
            break
        label[order[q]] = made
        d = on[q + 1 :] @ on[q]
        better = d > best[q + 1 :]  # strict: on a tie the earlier group keeps it
        best[q + 1 :][better] = d[better]
        group[q + 1 :][better] = made
        made += 1
        pos = q + 1
    return label


def piece_manifold(piece: Piece, robust: bool = False):  # -> m3d.Manifold
    """The convex polytope of a piece: the intersection of its half-spaces.

    When qhull cannot intersect them (near-degenerate planes), the piece falls
    back to the hull of its corners and points scaled about its centroid so
    that every facet plane moves out by at least the piece's margin.
    ``robust``: hulls built by :func:`hull_manifold`'s qhull triangulation.
    """
    from scipy.spatial import HalfspaceIntersection, QhullError

    halfspaces = np.concatenate([piece.normals, -piece.offsets[:, None]], axis=1)
    try:
        inside = piece.center
        if np.max(piece.normals @ inside - piece.offsets) >= -1e-9:
            inside = _chebyshev_center(piece.normals, piece.offsets)
        pts = HalfspaceIntersection(halfspaces, inside).intersections
        pts = pts[np.all(np.isfinite(pts), axis=1)]
        if _bounded_near(pts, np.concatenate([piece.corners, piece.points]), piece.margin):
            hull = hull_manifold(pts, robust)
            if not hull.is_empty() and hull.volume() > 0:
                return hull
    except (QhullError, StageError, ValueError):
        pass
    return _scaled_hull(np.concatenate([piece.corners, piece.points]), piece.margin, robust)


def _bounded_near(polytope: np.ndarray, reference: np.ndarray, margin: float, reach: float = 0.25) -> bool:
    """Whether the polytope's vertices (v, 3) stay near the points it was built
    around (r, 3): within their bounding box grown by ``reach`` × its diagonal
    plus twice the margin.  Merged facet planes of a flat or sliver piece can
    leave its half-spaces open along the flat directions, and qhull then
    returns far-away vertices (a two-plane tube piece can then span many times
    the mesh volume); such a piece falls back to its scaled hull."""
    if len(polytope) < 4:
        return False
    if len(reference) == 0:
        return True
    lo, hi = reference.min(axis=0), reference.max(axis=0)
    grow = reach * float(np.linalg.norm(hi - lo)) + 2.0 * margin
    return bool(np.all(polytope >= lo - grow) and np.all(polytope <= hi + grow))


def _scaled_hull(points: np.ndarray, margin: float, robust: bool = False):  # -> m3d.Manifold
    """Hull of ``points`` scaled about its centroid so every facet plane moves
    out by at least ``margin`` (as the hull baseline does); ``robust``: see
    :func:`hull_manifold`."""
    hv, ht = hull_arrays(hull_manifold(points, robust))
    if len(ht) < 4:
        raise StageError("inflate", "a part's points span no volume")
    center = hv.mean(axis=0)
    tri = hv[ht]
    n, _ = face_normals(hv, ht)
    h_min = float(np.min(np.einsum("fd,fd->f", tri[:, 0] - center, n)))
    radius = float(np.max(np.linalg.norm(hv - center, axis=1)))
    if h_min > 0 and margin * radius <= 0.5 * h_min * h_min:
        # scaling moves a vertex by margin·|v − centre| / h_min: allowed up to h_min / 2
        return hull_manifold(center + (1.0 + margin / h_min) * (hv - center), robust)
    # a flat or sliver hull: scaling about the centroid would blow it up by margin / h_min;
    # the hull of every vertex moved by ±√3·margin along the axes holds the ball of
    # radius margin around each (the octahedron of radius √3·m contains the ball of radius m)
    offsets = np.sqrt(3.0) * max(margin, 1e-9 * max(radius, 1.0)) * np.concatenate([np.eye(3), -np.eye(3)])
    return hull_manifold((hv[:, None, :] + offsets[None]).reshape(-1, 3), robust)


def _chebyshev_center(normals: np.ndarray, offsets: np.ndarray) -> np.ndarray:
    """(3,) centre of the largest ball inside ``normals @ x <= offsets``."""
    from scipy.optimize import linprog

    a = np.concatenate([normals, np.linalg.norm(normals, axis=1, keepdims=True)], axis=1)
    res = linprog(c=[0, 0, 0, -1], A_ub=a, b_ub=offsets, bounds=[(None, None)] * 3 + [(0, None)])
    if not res.success or res.x[3] <= 0:
        raise StageError("inflate", "an inflated part has no interior")
    return np.asarray(res.x[:3])


def inflate_piece(piece: Piece, points: np.ndarray, delta: float, inward: bool) -> None:
    """Set the piece's offsets to the support of ``points`` (k, 3) plus ``delta``
    (in place).  ``inward=False`` never lowers an offset below the coarse one;
    a piece without points keeps its coarse offsets."""
    piece.points = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    piece.margin = float(delta)
    if len(points) == 0:
        piece.offsets = piece.base.copy()
        return
    support = np.max(piece.normals @ piece.points.T, axis=1) + delta
    piece.offsets = support if inward else np.maximum(support, piece.base)


def _piece_key(piece: Piece, robust: bool) -> tuple:
    """Everything :func:`piece_manifold` reads of a piece (its solid is the same when this is)."""
    return (robust, float(piece.margin), piece.normals.tobytes(), piece.offsets.tobytes(), piece.center.tobytes(),
            piece.corners.tobytes(), piece.points.tobytes())


def unite_pieces(
    pieces: list[Piece], simplify: float, robust: bool = False, solids_cache: dict[int, CachedSolid] | None = None
) -> PieceUnion:
    """Union of the pieces, simplified within ``simplify`` (0 = not).
    ``robust``: every piece's hull from qhull (:func:`hull_manifold`).
    ``solids_cache``: piece index -> its solid of earlier welds of the same
    pieces (filled here); a piece unchanged since (same planes, offsets,
    points, margin) reuses its solid instead of intersecting its half-spaces again."""
    import manifold3d as m3d

    solids, piece_of = [], {}
    for k, piece in enumerate(pieces):
        key = _piece_key(piece, robust) if solids_cache is not None else None
        cached = solids_cache.get(k) if solids_cache is not None else None
        if cached is not None and cached.key == key:
            solid = cached.solid
        else:
            try:
                solid = piece_manifold(piece, robust)
            except StageError:
                continue  # a degenerate piece: what it should cover is left to the repair rounds
            if solids_cache is not None:
                solids_cache[k] = CachedSolid(key, solid)
        solid = solid.as_original()  # a fresh id per weld, in piece order
        piece_of[int(solid.original_id())] = k
        solids.append(solid)
    if not solids:
        raise StageError("inflate", "no inflated part is a solid")
    merged = m3d.Manifold.batch_boolean(solids, m3d.OpType.Add)
    if simplify > 0:
        merged = merged.simplify(simplify)
    if status_name(merged) != "NoError" or merged.is_empty():
        raise StageError("inflate", f"union of inflated parts failed ({status_name(merged)})")
    shells = merged.decompose()
    if len(shells) > 1 and any(sh.volume() < 0 for sh in shells):
        # pieces closing around an empty pocket leave an inner, inverted shell: fill it
        # (the cage only grows, and the void's boundary is not part of the cage surface)
        merged = m3d.Manifold.compose([sh for sh in shells if sh.volume() > 0])
    mesh = merged.to_mesh64()
    v = np.asarray(mesh.vert_properties, dtype=np.float64)[:, :3].copy()
    f = np.asarray(mesh.tri_verts, dtype=np.int64).reshape(-1, 3).astype(np.int32)
    run_ids = np.asarray(mesh.run_original_id, dtype=np.int64)
    run_start = np.asarray(mesh.run_index, dtype=np.int64) // 3
    run_piece = np.array([piece_of.get(int(i), -1) for i in run_ids], dtype=np.int64)
    fk = np.repeat(run_piece, np.diff(run_start))
    if len(fk) != len(f):
        fk = np.full(len(f), -1, dtype=np.int64)
    parts = np.array([p.part for p in pieces] + [-1], dtype=np.int32)
    return PieceUnion(v, f, parts[fk], fk)


def split_concave(
    pieces: list[Piece], threshold: float, depth: int, angle_deg: float, budget: int | None = None
) -> list[Piece]:
    """Split the pieces whose points are badly served by one convex hull.

    A piece's *concavity* is the largest distance from a hull facet's centroid
    to the nearest of its points (a hull spanning a bend or a curl has facets
    far from the surface).  The most concave piece above ``threshold`` is cut
    in two by the plane through its points' centroid normal to their
    principal axis, and the halves go back into the queue; a piece cut
    ``depth`` times is kept, and at most ``budget`` cuts are made in all
    (None: no limit) — so the cuts go where the hulls are worst.
    Deterministic (ties by order).
    """
    import heapq

    out: list[Piece] = []
    heap: list[tuple[float, int, int, Piece]] = []
    counter = 0
    for piece in pieces:
        conc = _concavity(piece.points) if len(piece.points) >= 16 else 0.0
        heapq.heappush(heap, (-conc, counter, 0, piece))
        counter += 1
    cuts = 0
    while heap:  # pieces: tens, cuts bounded by the budget
        neg, _, level, piece = heapq.heappop(heap)
        pts = piece.points
        if -neg <= threshold or level >= depth or len(pts) < 16 or (budget is not None and cuts >= budget):
            out.append(piece)
            continue
        halves = _cut(piece, threshold, angle_deg)
        if halves is None:
            out.append(piece)
            continue
        cuts += 1
        for half in halves:
            conc = _concavity(half.points) if len(half.points) >= 16 else 0.0
            heapq.heappush(heap, (-conc, counter, level + 1, half))
            counter += 1
    return out


def _cut(piece: Piece, threshold: float, angle_deg: float) -> list[Piece] | None:
    """The two halves of a piece cut at its points' centroid across their principal axis."""
    pts = piece.points
    center = pts.mean(axis=0)
    _, _, vt = np.linalg.svd(pts - center, full_matrices=False)
    axis = vt[0]
    height = (pts - center) @ axis
    side = height > 0
    # each half also holds the other half's points near the cut, flattened onto the
    # cut plane, so the two halves meet along the cross-section there
    flat = pts - height[:, None] * axis[None, :]
    near = np.abs(height) <= threshold
    halves = []
    for mask in (side, ~side):
        own = np.concatenate([pts[mask], flat[~mask & near]])
        planes = support_planes(own, angle_deg) if mask.sum() >= 4 else None
        if planes is None:
            return None
        halves.append(Piece(piece.part, planes.normals, planes.offsets, planes.offsets.copy(), planes.center,
                            np.zeros((0, 3)), own))
    return halves


def _concavity(points: np.ndarray) -> float:
    """Largest distance from a facet centroid of the points' hull to the nearest point."""
    from scipy.spatial import cKDTree

    hv, ht = hull_arrays(manifold_hull(points))
    if len(ht) == 0:
        return 0.0
    distance, _ = cKDTree(points).query(hv[ht].mean(axis=1))
    return float(distance.max())
