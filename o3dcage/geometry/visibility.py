"""Which points a triangle set encloses, by the fraction of rays from them that hit it.

Orientation plays no part: a point is enclosed when at least ``fraction`` of
``rays`` fixed directions hit a triangle (Open3D RaycastingScene, first hits).
Rays are cast in rounds and a point stops as soon as too many have escaped
for it to reach the fraction, so points in open space cost one or two rays.
"""
from __future__ import annotations

import math

import numpy as np


def sphere_directions(count: int) -> np.ndarray:
    """(count, 3) float64 unit directions spread over the sphere (a Fibonacci spiral, turned off
    the coordinate axes so that no ray runs along the faces of an axis-aligned model)."""
    k = np.arange(count, dtype=np.float64) + 0.5
    z = 1.0 - 2.0 * k / count
    phi = k * math.pi * (3.0 - math.sqrt(5.0)) + 0.3
    r = np.sqrt(np.maximum(0.0, 1.0 - z * z))
    d = np.stack([r * np.cos(phi), r * np.sin(phi), z], axis=1)
    a, b = 0.37, 0.61  # a fixed turn about x then y
    rx = np.array([[1, 0, 0], [0, math.cos(a), -math.sin(a)], [0, math.sin(a), math.cos(a)]])
    ry = np.array([[math.cos(b), 0, math.sin(b)], [0, 1, 0], [-math.sin(b), 0, math.cos(b)]])
    return d @ (ry @ rx).T


def enclosed_mask(scene, points: np.ndarray, rays: int, fraction: float) -> np.ndarray:
    """(k,) bool: at least ``fraction`` of ``rays`` directions from each of ``points`` (k, 3)
    hit a triangle of ``scene`` (an Open3D RaycastingScene)."""
    import open3d as o3d

    pts = np.asarray(points, dtype=np.float32)
    directions = sphere_directions(rays).astype(np.float32)
    allowed = rays - math.ceil(fraction * rays - 1e-9)  # escapes a point may have and stay enclosed
    escaped = np.zeros(len(pts), dtype=np.int64)
    alive = np.arange(len(pts))
    for d in directions:
        if len(alive) == 0:
            break
        query = np.hstack([pts[alive], np.broadcast_to(d, (len(alive), 3))])
        hits = scene.cast_rays(o3d.core.Tensor(np.ascontiguousarray(query)))["t_hit"].numpy()
        escaped[alive] += ~np.isfinite(hits)
        alive = alive[escaped[alive] <= allowed]
    return escaped <= allowed
