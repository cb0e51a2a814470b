"""Finding, locally, where an inflated cage fails to enclose the mesh.

:class:`MeshProbe` holds the static mesh (its edges, its surface points and an
Open3D ray scene) and reports, for a candidate cage, *offenders*: (cage face,
point) pairs such that pushing that face's anchor plane past that point
repairs a failure.

- Surface crossings are found (up to float32 ray precision) as
  segment/triangle hits both ways — mesh edges against cage triangles and
  cage edges against mesh triangles; every intersection segment of two
  triangles ends where an edge of one meets the other, so together they find
  every crossing.  A mesh edge through face t gives the crossing point to t; a
  cage edge through a mesh triangle gives the crossing point to both faces of
  the edge.
- Surface points outside the cage (ray parity, majority of 3 rays) go to the
  faces of the cage feature nearest to them
  (:func:`o3dcage.inflate.anchors.nearest_face_pairs`), which keeps the update local;
  so do ``interior`` points (inside the mesh, e.g. coarse-cage vertices) that
  the cage leaves out — a cavity, which no surface test can see.

:func:`cage_self_crossings` lists the pairs of cage faces that cross
(:mod:`o3dcage.geometry.intersect`; touching is not crossing).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from o3dcage.inflate.anchors import nearest_face_pairs
from o3dcage.geometry.distance_scene import distance_scene
from o3dcage.geometry.intersect import self_intersecting_pairs
from o3dcage.mesh.topology import undirected_edges


def segment_hits(scene, starts: np.ndarray, ends: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Segments starts (k, 3) → ends (k, 3) against a scene.

    Returns (segment ids, primitive ids, parameters in (0, 1)) of every hit
    strictly inside a segment.
    """
    import open3d as o3d

    if len(starts) == 0:
        return np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros(0)
    rays = np.concatenate([starts, ends - starts], axis=1).astype(np.float32)
    res = scene.list_intersections(o3d.core.Tensor(rays))
    t = res["t_hit"].numpy().astype(np.float64)
    prim = res["primitive_ids"].numpy().astype(np.int64)
    ray = res["ray_ids"].numpy().astype(np.int64)
    inside = (t > 0.0) & (t < 1.0)
    return ray[inside], prim[inside], t[inside]


def segment_first_hits(scene, starts: np.ndarray, ends: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Segments starts (k, 3) → ends (k, 3) that hit the scene strictly inside:
    (segment ids, primitive id of the first hit).  One nearest-hit query per
    segment instead of every hit along the whole ray (:func:`segment_hits`);
    a segment whose first hit is at its very start (a later hit could hide
    behind it) is asked again with :func:`segment_hits`."""
    import open3d as o3d

    if len(starts) == 0:
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    rays = np.concatenate([starts, ends - starts], axis=1).astype(np.float32)
    res = scene.cast_rays(o3d.core.Tensor(rays))
    t = res["t_hit"].numpy().astype(np.float64)
    prim = res["primitive_ids"].numpy().astype(np.int64)
    hit = (t > 1e-6) & (t < 1.0)
    unsure = np.flatnonzero(t <= 1e-6)
    ids, prims = np.flatnonzero(hit), prim[hit]
    if len(unsure):
        seg, p2, _ = segment_hits(scene, starts[unsure], ends[unsure])
        ids, prims = np.concatenate([ids, unsure[seg]]), np.concatenate([prims, p2])
    return ids, prims


def faces_with_edge_hits(scene, vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Indices into ``faces`` (k, 3) of the triangles (over ``vertices`` (n, 3))
    one of whose three edges crosses the surface of ``scene`` strictly inside
    (:func:`segment_first_hits`); repeats possible."""
    ends = np.roll(faces, -1, axis=1)
    seg, _ = segment_first_hits(scene, vertices[faces].reshape(-1, 3), vertices[ends].reshape(-1, 3))
    return seg // 3


def edge_faces(faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Undirected edges (u, 2) of a closed mesh and their two faces (u, 2) (-1 if absent)."""
    f = np.asarray(faces, dtype=np.int64)
    edges, _, inverse = undirected_edges(f)
    out = np.full((len(edges), 2), -1, dtype=np.int64)
    face_of = np.repeat(np.arange(len(f)), 3)
    order = np.argsort(inverse, kind="stable")
    inv = inverse[order]
    first = np.r_[True, inv[1:] != inv[:-1]]
    out[inv[first], 0] = face_of[order[first]]
    out[inv[~first], 1] = face_of[order[~first]]
    return edges, out


@dataclass(frozen=True, eq=False, slots=True)
class Offenders:
    """What :meth:`MeshProbe.offenders` found: push face ``faces[k]`` past ``points[k]``.

    faces: (k,) int64 cage faces; points: (k, 3) float64; and the counts behind
    them: mesh edges through cage faces, cage edges through mesh triangles,
    surface points outside the cage, interior points outside it (a cavity).
    """

    faces: np.ndarray
    points: np.ndarray
    mesh_edge_hits: int
    cage_edge_hits: int
    outside_points: int
    cavity_points: int


class MeshProbe:
    """The mesh side of the repair checks.

    vertices: (n, 3) float64; faces: (m, 3) int — closed, outward oriented;
    points: (k, 3) surface points tested for being outside (default: vertices).
    """

    def __init__(
        self, vertices: np.ndarray, faces: np.ndarray, points: np.ndarray | None = None,
        interior: np.ndarray | None = None,
    ) -> None:
        self.vertices = np.asarray(vertices, dtype=np.float64)
        self.faces = np.asarray(faces, dtype=np.int64)
        self.points = self.vertices if points is None else np.asarray(points, dtype=np.float64)
        self.edges, _, _ = undirected_edges(self.faces)
        self.scene = distance_scene(self.vertices, self.faces)
        self.interior = np.zeros((0, 3)) if interior is None else self.inside_mesh(interior)

    def inside_mesh(self, points: np.ndarray) -> np.ndarray:
        """The rows of ``points`` (k, 3) strictly inside the mesh (ray parity, 3 rays)."""
        import open3d as o3d

        p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        if len(p) == 0:
            return p
        inside = self.scene.compute_occupancy(o3d.core.Tensor(np.array(p, dtype=np.float32)), nsamples=3).numpy()
        return p[inside > 0.5]

    def offenders(self, cage_vertices: np.ndarray, cage_faces: np.ndarray) -> Offenders:
        """The (face, point) pairs that repair the cage (c, 3), (f, 3) where the mesh escapes it."""
        import open3d as o3d

        cv = np.asarray(cage_vertices, dtype=np.float64)
        cf = np.asarray(cage_faces, dtype=np.int64)
        cage_scene = distance_scene(cv, cf)
        faces, points = [], []

        # mesh edges through cage faces: the crossing point, to the crossed face
        a, b = self.vertices[self.edges[:, 0]], self.vertices[self.edges[:, 1]]
        seg, face, t = segment_hits(cage_scene, a, b)
        faces.append(face)
        points.append(a[seg] + t[:, None] * (b[seg] - a[seg]))

        # cage edges through mesh triangles: the crossing point, to both faces of the edge
        ce, ef = edge_faces(cf)
        ca, cb = cv[ce[:, 0]], cv[ce[:, 1]]
        seg2, _, t2 = segment_hits(self.scene, ca, cb)
        q = ca[seg2] + t2[:, None] * (cb[seg2] - ca[seg2])
        for side in (0, 1):
            fs = ef[seg2, side]
            ok = fs >= 0
            faces.append(fs[ok])
            points.append(q[ok])

        # surface points outside the cage: to the faces of the nearest cage feature
        query = o3d.core.Tensor(np.array(self.points, dtype=np.float32))
        inside = cage_scene.compute_occupancy(query, nsamples=3).numpy() > 0.5
        outside = np.flatnonzero(~inside)
        if len(outside):
            pairs = nearest_face_pairs(cv, cf, self.points[outside])
            faces.append(pairs[:, 0])
            points.append(self.points[outside][pairs[:, 1]])

        # points inside the mesh outside the cage: a cavity of the cage
        cavity = np.zeros(0, dtype=np.int64)
        if len(self.interior):
            occ = cage_scene.compute_occupancy(
                o3d.core.Tensor(np.array(self.interior, dtype=np.float32)), nsamples=3
            ).numpy()
            cavity = np.flatnonzero(occ < 0.5)
            if len(cavity):
                pairs = nearest_face_pairs(cv, cf, self.interior[cavity])
                faces.append(pairs[:, 0])
                points.append(self.interior[cavity][pairs[:, 1]])

        return Offenders(
            faces=np.concatenate(faces).astype(np.int64), points=np.concatenate(points).reshape(-1, 3),
            mesh_edge_hits=int(len(seg)), cage_edge_hits=int(len(seg2)), outside_points=int(len(outside)),
            cavity_points=int(len(cavity)),
        )


def cage_self_crossings(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """(p, 2) int64 pairs of cage faces that cross (touching excluded)."""
    v = np.asarray(vertices, dtype=np.float64)
    scale = float(np.linalg.norm(v.max(axis=0) - v.min(axis=0)))
    return self_intersecting_pairs(v, faces, eps=1e-9 * max(scale, 1e-12))
