"""Small closed meshes the parts are made of: quad faces, convex hulls, the validity test."""
from __future__ import annotations

import numpy as np

from o3dcage.coarse.parts import Mesh
from o3dcage.geometry.hulls import manifold_hull
from o3dcage.geometry.intersect import self_intersecting_pairs
from o3dcage.geometry.manifold_ops import from_manifold, status_name, to_manifold
from o3dcage.records import Section


def quad_faces(section: Section, outward_sign: int, offset: int) -> np.ndarray:
    """(2, 3) triangles of a quad (vertex ids offset..offset+3) facing ``outward_sign × normal``."""
    f = np.array([[0, 1, 2], [0, 2, 3]]) + offset
    return f if outward_sign > 0 else f[:, ::-1]


def hull_mesh(points: np.ndarray) -> Mesh | None:
    """Convex hull of (k, 3) points; a flat point set is thickened slightly; None if hopeless."""
    pts = np.array(points, dtype=np.float64, copy=True)
    hull = manifold_hull(pts)
    if hull.is_empty() or hull.volume() <= 1e-12:
        centred = pts - pts.mean(axis=0)
        _, sv, vt = np.linalg.svd(centred, full_matrices=False)
        if len(sv) < 3 or sv[0] <= 1e-12:
            return None
        eps = 1e-3 * float(sv[0]) / np.sqrt(len(pts))
        hull = manifold_hull(np.concatenate([pts + eps * vt[-1], pts - eps * vt[-1]]))
        if hull.is_empty():
            return None
    return from_manifold(hull)


def valid(mesh: Mesh) -> bool:
    """Closed, oriented, positive volume and free of crossing triangles."""
    v, f = mesh
    m = to_manifold(v, f)
    if status_name(m) != "NoError" or m.is_empty() or m.volume() <= 0:
        return False
    return len(self_intersecting_pairs(v, f, eps=1e-9)) == 0
