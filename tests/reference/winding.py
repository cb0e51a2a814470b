"""An enclosure check independent of ``o3dcage.verify``: generalised winding numbers.

The winding number of a closed, outward-oriented triangle mesh about a point is the sum of the
solid angles its triangles subtend there (Van Oosterom & Strackee), over 4π: 1 inside, 0 outside,
and near 1/2 on the surface. A cage encloses a mesh when every mesh vertex and every sample of the
mesh's faces has winding number 1 with respect to the cage.
"""
from __future__ import annotations

import numpy as np

#: point-triangle pairs evaluated at once
CHUNK_PAIRS = 4_000_000


def winding_numbers(cage_vertices: np.ndarray, cage_faces: np.ndarray, points: np.ndarray) -> np.ndarray:
    """(k,) float64 winding numbers of the cage (c, 3) / (f, 3) about the points (k, 3)."""
    tri = np.asarray(cage_vertices, dtype=np.float64)[np.asarray(cage_faces, dtype=np.int64)]  # (f, 3, 3)
    pts = np.asarray(points, dtype=np.float64)
    out = np.empty(len(pts))
    step = max(1, CHUNK_PAIRS // max(1, len(tri)))
    for start in range(0, len(pts), step):
        rel = tri[None, :, :, :] - pts[start:start + step, None, None, :]  # (p, f, 3, 3)
        a, b, c = rel[:, :, 0], rel[:, :, 1], rel[:, :, 2]
        la, lb, lc = (np.linalg.norm(r, axis=2) for r in (a, b, c))
        det = np.einsum("pfi,pfi->pf", a, np.cross(b, c))
        dots = (np.einsum("pfi,pfi->pf", a, b) * lc + np.einsum("pfi,pfi->pf", b, c) * la
                + np.einsum("pfi,pfi->pf", c, a) * lb)
        out[start:start + step] = (2.0 * np.arctan2(det, la * lb * lc + dots)).sum(axis=1) / (4.0 * np.pi)
    return out


def face_samples(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """(4m, 3) float64: the centroid of every face and a point near each of its corners."""
    tri = np.asarray(vertices, dtype=np.float64)[np.asarray(faces, dtype=np.int64)]
    centroid = tri.mean(axis=1)
    near_corners = 0.8 * tri + 0.2 * centroid[:, None, :]
    return np.concatenate([centroid, near_corners.reshape(-1, 3)])


def encloses(cage_vertices: np.ndarray, cage_faces: np.ndarray, vertices: np.ndarray, faces: np.ndarray,
             tolerance: float = 0.5) -> bool:
    """Every vertex and face sample of the mesh (n, 3) / (m, 3) has a winding number within
    ``tolerance`` of 1 with respect to the cage."""
    points = np.concatenate([np.asarray(vertices, dtype=np.float64), face_samples(vertices, faces)])
    return bool(np.all(np.abs(winding_numbers(cage_vertices, cage_faces, points) - 1.0) < tolerance))
