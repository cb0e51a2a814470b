"""Random star-shaped triangle cages, points inside them, and an independent winding number.

A star-shaped cage here is the convex hull triangulation of random unit
directions, each vertex then pushed out to its own radius: every ray from the
origin crosses the surface once, so the cage is closed, outward and (for a
spread above zero) not convex. :func:`star_cage_points` places points inside
it at a chosen fraction of the surface's radius along random rays.
"""
from __future__ import annotations

import numpy as np
from scipy.spatial import ConvexHull


def star_cage(n_vertices: int, rng: np.random.Generator, spread: float = 0.3) -> tuple[np.ndarray, np.ndarray]:
    """``(vertices (n, 3) float64, faces (2n - 4, 3) int64 outward)``: radii 1 + U(0, spread)."""
    directions = rng.normal(size=(n_vertices, 3))
    directions /= np.linalg.norm(directions, axis=1)[:, None]
    faces = ConvexHull(directions).simplices.astype(np.int64)
    normal = np.cross(directions[faces[:, 1]] - directions[faces[:, 0]],
                      directions[faces[:, 2]] - directions[faces[:, 0]])
    flip = np.einsum("ij,ij->i", normal, directions[faces].mean(axis=1)) < 0
    faces[flip] = faces[flip][:, ::-1]
    return directions * (1.0 + spread * rng.uniform(size=n_vertices))[:, None], faces


def surface_radius(vertices: np.ndarray, faces: np.ndarray, directions: np.ndarray) -> np.ndarray:
    """(k,) float64 distance from the origin to a star-shaped cage (c, 3) / (f, 3) along each
    unit direction (k, 3): the face whose cone holds the ray, hit at 1 / sum of the ray's
    coordinates in that face's corner basis."""
    corners = np.asarray(vertices, dtype=np.float64)[np.asarray(faces)]  # (f, 3, 3) rows = corners
    inverse = np.linalg.inv(np.transpose(corners, (0, 2, 1)))  # corner basis -> (f, 3, 3)
    d = np.asarray(directions, dtype=np.float64)
    out = np.empty(len(d))
    for s in range(0, len(d), 2048):
        coords = np.einsum("fij,kj->kfi", inverse, d[s:s + 2048])  # (k, f, 3)
        face = np.argmax(coords.min(axis=2), axis=1)
        out[s:s + 2048] = 1.0 / coords[np.arange(len(face)), face].sum(axis=1)
    return out


def star_cage_points(vertices: np.ndarray, faces: np.ndarray, count: int, rng: np.random.Generator,
                     depth: tuple[float, float] = (0.0, 0.95)) -> np.ndarray:
    """(count, 3) float64 points on random rays at U(depth) x the surface's radius there."""
    d = rng.normal(size=(count, 3))
    d /= np.linalg.norm(d, axis=1)[:, None]
    return d * (surface_radius(vertices, faces, d) * rng.uniform(*depth, size=count))[:, None]


def winding_numbers(vertices: np.ndarray, faces: np.ndarray, points: np.ndarray) -> np.ndarray:
    """(k,) float64 winding number of a closed outward mesh (c, 3) / (f, 3) about each point
    (k, 3): the faces' solid angles (Van Oosterom & Strackee) summed over 4π; 1 inside, 0 outside."""
    v, p = np.asarray(vertices, dtype=np.float64), np.asarray(points, dtype=np.float64)
    tri = v[np.asarray(faces)]
    out = np.empty(len(p))
    for k, x in enumerate(p):
        a, b, c = tri[:, 0] - x, tri[:, 1] - x, tri[:, 2] - x
        la, lb, lc = (np.linalg.norm(r, axis=1) for r in (a, b, c))
        det = np.einsum("ij,ij->i", a, np.cross(b, c))
        dots = (np.einsum("ij,ij->i", a, b) * lc + np.einsum("ij,ij->i", b, c) * la
                + np.einsum("ij,ij->i", c, a) * lb)
        out[k] = (2.0 * np.arctan2(det, la * lb * lc + dots)).sum() / (4.0 * np.pi)
    return out
