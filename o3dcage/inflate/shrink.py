"""Shrinking an enclosing cage back towards the mesh.

Enclosing decimation (:mod:`o3dcage.inflate.decimate`) only ever grows a cage: every
collapse is placed against the planes of the cage it simplifies, never against
the mesh, so the empty space between cage and mesh accumulates over the
rounds.  :func:`shrink_cage` takes it back: every vertex moves inward along
its (area-weighted) normal, as far as a local test allows, keeping the
topology.  A proposal (all vertices at once) is accepted only when the region
the cage sweeps is free of the mesh:

- no mesh point (vertices and the dense surface points) lies outside the moved
  cage — all of them were inside the old one, so none is in the swept region;
  only points in the box of a moved face and within its largest corner
  displacement (plus the clearance: the tested move) of the old cage are
  tested (a point of the prism between an old face and its tested copy is in
  the box of their corners and within that of the old face; the points' distances are
  bounded below from one query of the mesh vertices' distances, the edges'
  too, see :meth:`MeshSide.distance_bounds`).  Tested last, on a proposal
  that passes the other tests (a ray per point is the dearest test, and a
  mesh that meets the new surface crosses it along an edge, which the next
  test finds: the points catch a piece swept whole, or a crossing the float32
  rays missed: a proposal seldom fails on the points alone);
- no mesh edge crosses a moved face and no edge of a moved face crosses a
  mesh triangle;
- moved faces keep their orientation (they turn by less than ``max_turn_deg``)
  and cross no other cage face (:mod:`o3dcage.geometry.intersect`; touching is not
  crossing).

The mesh tests run on the move extended by ``clearance``, so the new faces
keep about that distance from the mesh.  Every vertex starts with a step of
``step`` × its distance to the mesh along −normal (ray cast); the vertices of
a failing face scale their step by ``backoff`` (to zero below 2·10⁻⁴ of the
cage size) and the whole proposal is tested again, so every sweep ends
with a cage that passes every test.  The faces' own tests (shape, their edges
through the mesh: a few rays per face) run first, and the swept-region tests
(mesh edges and points, crossings) only on a proposal whose faces all pass
them; after a failed test the own tests and the crossings are run again only
for the faces whose corners backed off since (the others have not changed),
the mesh edges and points against every moved face.
Vectorised over all vertices.  The tests
are local and in float32 ray precision: the caller verifies the result
(:func:`o3dcage.verify.checks.verify_arrays`) and keeps it only if it verifies.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from o3dcage.geometry.cell_grid import CellGrid
from o3dcage.inflate.decimate import box_pairs
from o3dcage.geometry.intersect import triangle_pairs_intersect
from o3dcage.mesh.topology import undirected_edges
from o3dcage.inflate.probe import faces_with_edge_hits, segment_first_hits
from o3dcage.inflate.ring_guard import RingGuard
from o3dcage.geometry.normals import face_normals, vertex_normals

_MAX_ASSIGNED = 256  # outside points given to their nearest moved face per test


class MeshSide:
    """The static mesh side of the shrink tests."""

    def __init__(self, vertices: np.ndarray, faces: np.ndarray, points: np.ndarray, scene=None) -> None:
        from o3dcage.geometry.distance_scene import distance_scene

        self.vertices = np.asarray(vertices, dtype=np.float64)
        self.faces = np.asarray(faces, dtype=np.int64)
        self.points = np.asarray(points, dtype=np.float64)
        self.points32 = np.array(self.points, dtype=np.float32)
        self.edges, _, _ = undirected_edges(self.faces)
        a, b = self.vertices[self.edges[:, 0]], self.vertices[self.edges[:, 1]]
        self.edge_mid32 = (0.5 * (a + b)).astype(np.float32)
        self.edge_half = 0.5 * np.linalg.norm(b - a, axis=1)
        self.edge_lo, self.edge_hi = np.minimum(a, b), np.maximum(a, b)  # (e, 3) the edges' boxes
        self.edge_pad = float(self.edge_half.max(initial=0.0))  # an edge's midpoint is this near its box
        # the points start with the vertices (as surface_points builds them): the distances
        # of the points and edges to a surface are then bounded from the vertices' alone
        n = len(self.vertices)
        self.vertices_first = len(self.points) >= n and np.array_equal(self.points[:n], self.vertices)
        self.scene = scene if scene is not None else distance_scene(self.vertices, self.faces)
        self._grid = None
        self._anchors = None

    def _point_anchors(self) -> tuple[np.ndarray, np.ndarray]:
        """((k,) the mesh vertex nearest to every point, (k,) its distance): a point's
        distance to a surface is at least its vertex's less that (0 for the vertices)."""
        if self._anchors is None:
            from scipy.spatial import cKDTree

            r, idx = cKDTree(self.vertices).query(self.points)
            n = len(self.vertices)
            idx[:n], r[:n] = np.arange(n), 0.0  # the vertices themselves (a duplicate could be nearer)
            self._anchors = (idx.astype(np.int64), r)
        return self._anchors

    def distance_bounds(self, scene) -> tuple[np.ndarray, np.ndarray]:
        """((k,) points, (e,) edges: lower bounds of their distances to the surface
        of ``scene``).  When the points start with the vertices, one query of the
        vertices' distances: a point's bound is its nearest vertex's distance less
        the way to it (exact for the vertices), an edge's the nearer endpoint's
        distance less half the edge's length (every point of the edge is within
        half its length of an endpoint).  Otherwise the points and the edge
        midpoints are queried."""
        import open3d as o3d

        if self.vertices_first:
            n = len(self.vertices)
            dv = scene.compute_distance(o3d.core.Tensor(self.points32[:n])).numpy().astype(np.float64)
            idx, r = self._point_anchors()
            points = dv[idx] - r
            ends = np.minimum(dv[self.edges[:, 0]], dv[self.edges[:, 1]])
        else:
            points = scene.compute_distance(o3d.core.Tensor(self.points32)).numpy().astype(np.float64)
            ends = scene.compute_distance(o3d.core.Tensor(self.edge_mid32)).numpy().astype(np.float64)
        return points, ends - self.edge_half

    def _cells(self) -> tuple[CellGrid, np.ndarray, np.ndarray]:
        """(grid, (k,) point cells, (e,) edge-midpoint cells): a
        :class:`o3dcage.geometry.cell_grid.CellGrid` over the points, built on first use."""
        if self._grid is None:
            grid = CellGrid(np.concatenate([self.points, self.vertices]))
            self._grid = (grid, grid.cell_of(self.points), grid.cell_of(self.edge_mid32.astype(np.float64)))
        return self._grid

    def near_points(self, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
        """Indices of the mesh points that may lie in any box (b, 3) lo..hi: a
        superset, from the cell grid."""
        grid, point_cell, _ = self._cells()
        return np.flatnonzero(grid.touched(lo, hi)[point_cell])

    def near_edges(self, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
        """Indices of the mesh edges whose bounding boxes meet any box (b, 3) lo..hi
        (every edge that meets a box), ascending: the cell grid picks the edges
        whose midpoints are within their largest half-length of a box, their own
        boxes are then compared."""
        grid, _, edge_cell = self._cells()
        return grid.items_meeting(edge_cell, self.edge_lo, self.edge_hi, lo, hi, self.edge_pad)

    def within_reach(
        self, lo: np.ndarray, hi: np.ndarray, reach: np.ndarray, point_distance: np.ndarray,
        edge_distance: np.ndarray,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Indices of the mesh points and edges that may lie in (meet) a box (b, 3)
        lo..hi whose ``reach`` (b,) is at least their distance (``point_distance`` (k,),
        ``edge_distance`` (e,): lower bounds of their distances to a surface every box
        point is within its reach of): a superset, from the cell grid (per cell, the
        largest reach of the boxes over it)."""
        grid, point_cell, edge_cell = self._cells()
        pad = self.edge_pad
        points = np.flatnonzero(point_distance <= grid.box_max(lo, hi, reach)[point_cell])
        edges = np.flatnonzero(edge_distance <= grid.box_max(lo - pad, hi + pad, reach)[edge_cell])
        return points, edges


def _own_bad(
    mesh: MeshSide, new: np.ndarray, test: np.ndarray, f: np.ndarray, own: np.ndarray,
    normals_old: np.ndarray, cos_turn: float, eps: float,
) -> np.ndarray:
    """(m,) True for the faces ``own`` (indices) whose own tests fail: they
    degenerate or turn by more than the allowed angle at ``new``, or one of
    their edges at ``test`` (the move extended by the clearance) crosses a mesh
    triangle.  A few rays per face: the cheap tests, run before the others."""
    bad = np.zeros(len(f), dtype=bool)
    if len(own):
        n_new, area2 = face_normals(new, f[own])
        bad[own] |= area2 <= eps * eps
        bad[own] |= np.einsum("kd,kd->k", n_new, normals_old[own]) < cos_turn
        bad[own[np.unique(faces_with_edge_hits(mesh.scene, test, f[own]))]] = True
    return bad


def _swept_bad(
    mesh: MeshSide, new: np.ndarray, test: np.ndarray, f: np.ndarray, moved: np.ndarray, eps: float,
    near_points: np.ndarray, near_edges: np.ndarray, changed: np.ndarray | None = None,
) -> np.ndarray:
    """(m,) True for moved faces that let the mesh into the swept region or cross
    another cage face (see module doc).

    new: (n, 3) cage vertices after the move; test: (n, 3) the move extended by
    the clearance (used for the mesh tests); moved: (m,) bool, the faces that
    moved; changed: (m,) bool, the faces whose corners changed since the last
    such test of this proposal (None: all of them) — only their crossings are
    tested again; near_points / near_edges: indices of the mesh points / edges
    close enough to be reached (always tested against every moved face)."""
    import open3d as o3d

    from o3dcage.geometry.distance_scene import distance_scene, outside_mask

    bad = np.zeros(len(f), dtype=bool)
    mf = np.flatnonzero(moved)
    scene = None
    if len(mf):
        scene = distance_scene(test, f[mf])
        # mesh edges through the moved faces
        if len(near_edges):
            e = mesh.edges[near_edges]
            _, prim = segment_first_hits(scene, mesh.vertices[e[:, 0]], mesh.vertices[e[:, 1]])
            bad[mf[np.unique(prim)]] = True
    # crossings with the rest of the cage (new positions); a changed face that no longer
    # moves is back at its old position, which the moved faces were not tested against
    tri = new[f]
    ci, cj = box_pairs(tri, eps, moved if changed is None else changed)
    if len(ci):
        hit = triangle_pairs_intersect(tri[ci], tri[cj], eps)
        bad[ci[hit]] = True
        bad[cj[hit]] = True
    if scene is not None and len(near_points) and not np.any(bad):
        # mesh points in the swept region: inside the old cage (all of them), outside the new
        # one; each goes to the moved face nearest to it.  Last, on a proposal that passed the
        # other tests: a mesh that meets the new surface crosses it along an edge, which the
        # edge tests find, so the points only catch a piece swept whole (or a crossing the
        # float32 rays missed) — and they cost a ray per point
        pts = mesh.points32[near_points]
        outside = outside_mask(distance_scene(test, f), pts)
        if np.any(outside):
            # a few hundred find the faces to back off; the others are found again by the next test
            count = int(np.count_nonzero(outside))
            out = pts[outside][:: -(-count // _MAX_ASSIGNED)]
            near = scene.compute_closest_points(o3d.core.Tensor(out))["primitive_ids"].numpy()
            bad[mf[np.unique(near.astype(np.int64))]] = True
    return bad


@dataclass(frozen=True, eq=False, slots=True)
class ShrinkFacts:
    """What one :func:`shrink_cage` call did: proposals given the swept-region tests,
    proposals refused by the faces' own tests, vertices that moved, their mean move."""

    tests: int
    own_failures: int
    moved_vertices: int
    mean_move: float

    def to_dict(self) -> dict[str, float]:
        return {"tests": self.tests, "own_failures": self.own_failures, "moved_vertices": self.moved_vertices,
                "mean_move": self.mean_move}


@dataclass(frozen=True, eq=False, slots=True)
class ShrinkResult:
    """The shrunk cage's vertices (c, 3) float64 (the faces are unchanged) and its facts."""

    vertices: np.ndarray
    facts: ShrinkFacts


@dataclass(frozen=True, eq=False, slots=True)
class _Limits:
    """The fixed terms of one shrink: clearance kept from the mesh, float tolerance,
    smallest step worth testing, cosine of the largest face turn, step backoff."""

    clearance: float
    eps: float
    scale: float
    min_move: float
    cos_turn: float
    backoff: float


@dataclass(frozen=True, eq=False, slots=True)
class _Settled:
    """The end of one sweep's proposals: whether one passed, the per-vertex steps
    (n,) it took (all zero when none passed), and the tests it cost."""

    accepted: bool
    steps: np.ndarray
    tests: int
    own_failures: int


def _first_steps(
    mesh: MeshSide, v: np.ndarray, nv: np.ndarray, used: np.ndarray, step: float, limits: _Limits
) -> np.ndarray:
    """(n,) the step every used vertex tries first: ``step`` × its ray distance to the
    mesh along −normal (twice its distance when the ray misses), less the clearance;
    steps below the smallest move are 0."""
    import open3d as o3d

    rays = np.concatenate([v, -nv], axis=1).astype(np.float32)
    hit = mesh.scene.cast_rays(o3d.core.Tensor(rays))["t_hit"].numpy().astype(np.float64)
    near = mesh.scene.compute_distance(o3d.core.Tensor(v.astype(np.float32))).numpy().astype(np.float64)
    reach = np.where(np.isfinite(hit), hit, 2.0 * near)
    s = np.where(used, step * (reach - limits.clearance), 0.0)
    s[s < limits.min_move] = 0.0
    return s


def _settle(
    mesh: MeshSide, v: np.ndarray, f: np.ndarray, nv: np.ndarray, s: np.ndarray, normals_old: np.ndarray,
    d_pts: np.ndarray, d_edges: np.ndarray, limits: _Limits, guard: RingGuard | None = None,
) -> _Settled:
    """Test the proposal ``v - s nv`` and back the culprits' steps off until one passes
    every test of the module doc (or every step is zero).  ``d_pts`` / ``d_edges``:
    lower bounds of the mesh points' / edges' distances to the cage ``v``; ``guard``:
    the sections the proposal must keep ringed (the vertices of a ring it breaks back off)."""
    clearance, eps, scale = limits.clearance, limits.eps, limits.scale
    tests = own_failures = 0
    own_at = swept_at = None  # the steps at the last own / swept test of this proposal
    while np.any(s > 0):
        new = v - s[:, None] * nv
        test = v - (s + np.where(s > 0, clearance, 0.0))[:, None] * nv
        moved = (s[f] > 0).any(axis=1)
        # the cheap own tests first (faces whose corners changed since they last passed them);
        # the swept-region tests only on a proposal whose faces all pass theirs
        own = moved if own_at is None else moved & (s[f] != own_at[f]).any(axis=1)
        lost = _ring_culprits(guard, v, new, f, s)
        if len(lost):  # a ring first: the other tests run on a proposal that keeps them all
            s[lost] *= limits.backoff
            s[s < limits.min_move] = 0.0
            continue
        bad = _own_bad(mesh, new, test, f, np.flatnonzero(own), normals_old, limits.cos_turn, eps)
        own_at = s.copy()
        if np.any(bad):
            own_failures += 1
        else:
            tests += 1
            # a mesh point / edge the move reaches lies in the box of a moved face's old and
            # tested corners (its swept prism is in their hull), within the face's largest
            # tested corner move (step + clearance) of the old cage
            corners = np.concatenate([v[f[moved]], test[f[moved]]], axis=1)
            pad = 2.0 * eps + 1e-6 * scale
            reach = s[f[moved]].max(axis=1) + clearance + pad
            near_points, near_edges = mesh.within_reach(
                corners.min(axis=1) - pad, corners.max(axis=1) + pad, reach, d_pts, d_edges)
            changed = None if swept_at is None else (s[f] != swept_at[f]).any(axis=1)
            bad = _swept_bad(mesh, new, test, f, moved, eps, near_points, near_edges, changed)
            swept_at = s.copy()
            if not np.any(bad):
                return _Settled(True, s, tests, own_failures)
        culprits = np.unique(f[bad].ravel())
        s[culprits] *= limits.backoff
        s[s < limits.min_move] = 0.0
    return _Settled(False, s, tests, own_failures)


def _ring_culprits(guard: RingGuard | None, v: np.ndarray, new: np.ndarray, f: np.ndarray, s: np.ndarray) -> np.ndarray:
    """The moving vertices (indices) in the ring zone of a guarded section the move from
    ``v`` to ``new`` (n, 3) leaves unringed (none without a guard)."""
    if guard is None or not len(guard):
        return np.zeros(0, dtype=np.int64)
    used = np.zeros(len(v), dtype=bool)
    used[f.ravel()] = True
    lost = guard.lost_vertices(v, new, used)
    return lost[s[lost] > 0]


def shrink_cage(
    cage_vertices: np.ndarray,
    cage_faces: np.ndarray,
    mesh_vertices: np.ndarray,
    mesh_faces: np.ndarray,
    points: np.ndarray,
    clearance: float,
    sweeps: int = 6,
    step: float = 0.9,
    backoff: float = 0.35,
    max_turn_deg: float = 60.0,
    mesh_scene=None,
    mesh_side: MeshSide | None = None,
    guard: RingGuard | None = None,
) -> ShrinkResult:
    """Move the vertices of an enclosing cage inward while the tests of the
    module doc pass.

    cage_vertices: (c, 3) float64; cage_faces: (f, 3) int (closed, outward,
    enclosing the mesh); mesh_vertices (n, 3), mesh_faces (m, 3): the mesh;
    points: (k, 3) mesh surface points (including the vertices); clearance:
    distance kept from the mesh (unit space); sweeps: rounds of moves; step:
    fraction of the ray distance to the mesh tried first; mesh_scene / mesh_side:
    the mesh's RaycastingScene / its whole :class:`MeshSide` (for the same mesh
    and points) when the caller has them; ``guard``: the sections whose rings no move
    may break (:mod:`o3dcage.inflate.ring_guard`).  Deterministic.
    """
    v = np.array(cage_vertices, dtype=np.float64, copy=True)
    f = np.asarray(cage_faces, dtype=np.int64)
    mesh = mesh_side if mesh_side is not None else MeshSide(mesh_vertices, mesh_faces, points, mesh_scene)
    from o3dcage.geometry.distance_scene import distance_scene

    scale = float(np.linalg.norm(v.max(axis=0) - v.min(axis=0))) or 1.0
    limits = _Limits(clearance=clearance, eps=1e-9 * scale, scale=scale, min_move=2e-4 * scale,
                     cos_turn=float(np.cos(np.deg2rad(max_turn_deg))), backoff=backoff)
    used = np.zeros(len(v), dtype=bool)
    used[f.ravel()] = True
    moved_total = np.zeros(len(v))
    tests = own_failures = 0
    d_pts = d_edges = None
    for _sweep in range(sweeps):
        normals_old, _ = face_normals(v, f)
        nv = vertex_normals(v, f)
        s = _first_steps(mesh, v, nv, used, step, limits)
        if not np.any(s > 0):
            break
        # lower bounds of the mesh points' / edges' distances to the cage (see the test below):
        # to the first cage, less the displacements since
        if d_pts is None:
            d_pts, d_edges = mesh.distance_bounds(distance_scene(v, f))
        settled = _settle(mesh, v, f, nv, s, normals_old, d_pts, d_edges, limits,
                          None if guard is None else guard.holding(v, used))
        tests += settled.tests
        own_failures += settled.own_failures
        s = settled.steps
        if settled.accepted:
            moved_total += s
            d_pts = d_pts - float(s.max())
            d_edges = d_edges - float(s.max())
            v = v - s[:, None] * nv
        if not settled.accepted or float(s[used].mean()) < limits.min_move:
            break
    facts = ShrinkFacts(tests=tests, own_failures=own_failures, moved_vertices=int(np.count_nonzero(moved_total)),
                        mean_move=float(moved_total[used].mean()))
    return ShrinkResult(v, facts)


def revert_near(
    v_new: np.ndarray, v_old: np.ndarray, f: np.ndarray, points: np.ndarray, rings: int = 1
) -> np.ndarray:
    """(n, 3) vertices: ``v_new`` with the corners of the faces nearest to
    ``points`` (k, 3) — and ``rings`` rings of faces around them — put back to
    ``v_old``.  Undoes a shrink where the verification found the mesh outside."""
    import open3d as o3d

    from o3dcage.geometry.distance_scene import distance_scene

    near = distance_scene(v_new, f).compute_closest_points(
        o3d.core.Tensor(np.asarray(points, dtype=np.float32)))["primitive_ids"].numpy().astype(np.int64)
    back = np.zeros(len(v_new), dtype=bool)
    back[f[np.unique(near)].ravel()] = True
    for _ in range(rings):
        back[f[back[f].any(axis=1)].ravel()] = True
    out = np.array(v_new, copy=True)
    out[back] = v_old[back]
    return out
