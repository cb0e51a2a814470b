"""First-hit ray queries against a triangle mesh with Embree (``embreex``).

A thin, stateless wrapper: :class:`RayScene` owns one Embree scene built from
a shape's triangles (float32, as Embree stores them) and answers batched
first-hit queries.  Nothing is cached globally; build one scene per shape and
let it go with the caller.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from embreex import rtcore_scene as rtcs
from embreex.mesh_construction import TriangleMesh

from o3dcage.geometry.normals import face_cross


@dataclass(frozen=True, slots=True)
class Hits:
    """Result of a batched first-hit query.

    distance: (k,) float64 ray parameter of the first hit (``inf`` on a miss);
    triangle: (k,) int64 index of the hit triangle (-1 on a miss);
    backface: (k,) bool — the ray met the triangle from behind, i.e. it was
    travelling *with* the triangle's outward normal (it was leaving the solid).
    """

    distance: np.ndarray
    triangle: np.ndarray
    backface: np.ndarray

    @property
    def hit(self) -> np.ndarray:
        """(k,) bool — the ray met a triangle."""
        return self.triangle >= 0


class RayScene:
    """Embree scene over the triangles of a closed mesh.

    vertices: (n, 3) float64; faces: (m, 3) int.  Face normals (outward for an
    outward-oriented mesh) are kept in float64 to classify hits.
    """

    def __init__(self, vertices: np.ndarray, faces: np.ndarray) -> None:
        v = np.asarray(vertices, dtype=np.float64)
        f = np.asarray(faces, dtype=np.int64)
        if len(f) == 0:
            raise ValueError("cannot build a ray scene without triangles")
        tri = v[f]
        self._normals = face_cross(v, f)
        self._scene = rtcs.EmbreeScene()
        # the scene keeps its own copy of the geometry
        TriangleMesh(self._scene, np.ascontiguousarray(tri, dtype=np.float32))

    def first_hits(self, origins: np.ndarray, directions: np.ndarray) -> Hits:
        """First hit of every ray.

        origins: (k, 3) float; directions: (k, 3) float, unit length.
        Returns :class:`Hits` with distances along the (unit) directions.
        """
        o = np.ascontiguousarray(origins, dtype=np.float32)
        d = np.ascontiguousarray(directions, dtype=np.float32)
        if len(o) == 0:
            empty = np.zeros(0)
            return Hits(empty, np.zeros(0, dtype=np.int64), np.zeros(0, dtype=bool))
        res = self._scene.run(o, d, output=1)
        tri = np.asarray(res["primID"], dtype=np.int64)
        geom = np.asarray(res["geomID"], dtype=np.int64)
        tri = np.where(geom >= 0, tri, -1)
        hit = tri >= 0
        dist = np.where(hit, np.asarray(res["tfar"], dtype=np.float64), np.inf)
        backface = np.zeros(len(tri), dtype=bool)
        backface[hit] = np.einsum("ij,ij->i", self._normals[tri[hit]], np.asarray(directions)[hit]) > 0.0
        return Hits(distance=dist, triangle=tri, backface=backface)
