"""Whether a closed surface encloses a set of triangles: every vertex inside, no triangle crossing it.

The triangles may be anything (open, overlapping, inconsistently oriented):
only the closed surface needs an inside.  Inside/outside is the majority of 5
ray parities of Open3D's RaycastingScene (the verification's count); a
crossing is a pair of the compiled separating-axis test of
:mod:`o3dcage.geometry.intersect` (touching is not crossing).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from o3dcage.geometry.box_pairs import overlapping_pairs
from o3dcage.geometry.distance_scene import distance_scene
from o3dcage.geometry.intersect import triangle_pairs_intersect


@dataclass(frozen=True, slots=True)
class Enclosure:
    """outside_vertices: triangle vertices outside the surface; crossing_pairs: (triangle, surface
    face) pairs that cross; max_outside_distance: largest distance of an outside vertex (0 if none)."""

    outside_vertices: int
    crossing_pairs: int
    max_outside_distance: float

    @property
    def encloses(self) -> bool:
        return self.outside_vertices == 0 and self.crossing_pairs == 0

    def to_dict(self) -> dict[str, float | int]:
        return {"outside_vertices": int(self.outside_vertices), "crossing_pairs": int(self.crossing_pairs),
                "max_outside_distance": float(self.max_outside_distance)}


def enclosure(
    surface_vertices: np.ndarray, surface_faces: np.ndarray, vertices: np.ndarray, faces: np.ndarray,
) -> Enclosure:
    """How the closed surface (surface_vertices (s, 3) float64, surface_faces (g, 3) int) holds the
    triangles (vertices (n, 3) float64, faces (m, 3) int), all in the same coordinates."""
    import open3d as o3d

    sv = np.asarray(surface_vertices, dtype=np.float64)
    sf = np.asarray(surface_faces, dtype=np.int64)
    mv = np.asarray(vertices, dtype=np.float64)
    mf = np.asarray(faces, dtype=np.int64)
    used = np.unique(mf)
    scene = distance_scene(sv, sf)
    outside = outside_mask(scene, mv[used])
    query = o3d.core.Tensor(np.array(mv[used][outside], dtype=np.float32))
    worst = float(scene.compute_distance(query).numpy().max()) if outside.any() else 0.0
    scale = float(np.linalg.norm(np.ptp(np.vstack([sv, mv[used]]), axis=0)))
    crossings = crossing_pairs(sv, sf, mv, mf, eps=1e-9 * max(scale, 1e-12))
    return Enclosure(outside_vertices=int(np.count_nonzero(outside)), crossing_pairs=int(len(crossings)),
                     max_outside_distance=worst)


def outside_mask(scene, points: np.ndarray) -> np.ndarray:
    """(k,) bool: which of ``points`` (k, 3) lie outside the closed surface of ``scene`` (an Open3D
    RaycastingScene): at most 2 of 5 ray parities say inside."""
    import open3d as o3d

    query = o3d.core.Tensor(np.array(points, dtype=np.float32))
    return scene.compute_occupancy(query, nsamples=5).numpy() <= 0.5


def crossing_pairs(
    a_vertices: np.ndarray, a_faces: np.ndarray, b_vertices: np.ndarray, b_faces: np.ndarray, eps: float
) -> np.ndarray:
    """(p, 2) int64 pairs (face of a, face of b) of triangles that cross by more than ``eps``.

    a_vertices (n, 3), a_faces (m, 3), b_vertices (k, 3), b_faces (l, 3); only pairs with
    overlapping bounding boxes are tested."""
    ta = np.asarray(a_vertices, dtype=np.float64)[np.asarray(a_faces, dtype=np.int64)]
    tb = np.asarray(b_vertices, dtype=np.float64)[np.asarray(b_faces, dtype=np.int64)]
    if len(ta) == 0 or len(tb) == 0:
        return np.zeros((0, 2), dtype=np.int64)
    tri = np.concatenate([ta, tb])
    marked = np.zeros(len(tri), dtype=bool)  # the smaller set: pairs within it are found and dropped
    if len(ta) <= len(tb):
        marked[: len(ta)] = True
    else:
        marked[len(ta):] = True
    pairs = overlapping_pairs(tri.min(axis=1) - eps, tri.max(axis=1) + eps, marked)
    pairs = pairs[(pairs[:, 0] < len(ta)) & (pairs[:, 1] >= len(ta))]
    hits = []
    for start in range(0, len(pairs), 200_000):
        chunk = pairs[start : start + 200_000]
        hits.append(chunk[triangle_pairs_intersect(tri[chunk[:, 0]], tri[chunk[:, 1]], eps)])
    found = np.concatenate(hits) if hits else np.zeros((0, 2), dtype=np.int64)
    return np.stack([found[:, 0], found[:, 1] - len(ta)], axis=1) if len(found) else found
