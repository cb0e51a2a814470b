"""Deterministic surface points of a mesh for the inflation supports.

The anchors of Eq. 3 are maxima over mesh points; with only the vertices, a
long triangle (a procedural capsule can have triangles spanning a whole limb)
is seen only at its ends, far from most of the cage faces it passes under.
:func:`surface_points` adds points on a regular barycentric grid inside every
triangle longer than ``spacing``, so every cage face sees the mesh beneath it.
No randomness: the same mesh gives the same points.
"""
from __future__ import annotations

import numpy as np


def _grid(k: int) -> np.ndarray:
    """(g, 3) barycentric coordinates of the interior + edge grid points of
    a triangle split k times per side, corners excluded."""
    i, j = np.meshgrid(np.arange(k + 1), np.arange(k + 1), indexing="ij")
    keep = (i + j) <= k
    a, b = i[keep], j[keep]
    c = k - a - b
    corner = ((a == k) | (b == k) | (c == k))
    bary = np.stack([a, b, c], axis=1)[~corner].astype(np.float64) / k
    return bary


def surface_points(
    vertices: np.ndarray,
    faces: np.ndarray,
    vertex_part: np.ndarray,
    spacing: float,
    budget: int = 150_000,
) -> tuple[np.ndarray, np.ndarray]:
    """Mesh vertices followed by grid points on long triangles.

    vertices: (n, 3) float64; faces: (m, 3) int; vertex_part: (n,) int part per
    vertex; spacing: target distance between points (unit space); budget: the
    spacing grows until at most this many extra points are made.  Returns
    ((n + e, 3) float64 points — the first n are the vertices —, (n + e,) int64
    part of each point: that of the triangle corner it is closest to in
    barycentric terms).
    """
    v = np.asarray(vertices, dtype=np.float64)
    f = np.asarray(faces, dtype=np.int64)
    lab = np.asarray(vertex_part, dtype=np.int64)
    tri = v[f]
    longest = np.max(np.linalg.norm(tri - np.roll(tri, -1, axis=1), axis=2), axis=1)
    h = float(spacing)
    while True:
        k = np.ceil(longest / h).astype(np.int64)
        count = int(np.sum(np.where(k >= 2, (k + 1) * (k + 2) // 2 - 3, 0)))
        if count <= budget:
            break
        h *= 1.25
    pts, parts = [v], [lab]
    for kk in np.unique(k[k >= 2]).tolist():  # one batch per grid size
        sel = np.flatnonzero(k == kk)
        bary = _grid(kk)  # (g, 3)
        p = np.einsum("gc,tcd->tgd", bary, tri[sel]).reshape(-1, 3)
        corner = np.argmax(bary, axis=1)  # (g,)
        part = lab[f[sel][:, corner]].reshape(-1)
        pts.append(p)
        parts.append(part)
    return np.concatenate(pts), np.concatenate(parts)
