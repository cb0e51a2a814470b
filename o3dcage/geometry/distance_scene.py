"""Open3D RaycastingScene of a triangle mesh, for distance, closest-point and
occupancy queries (Embree ray casting for the medial axis is in raycast.py)."""
from __future__ import annotations

import numpy as np


def distance_scene(vertices: np.ndarray, faces: np.ndarray):  # -> o3d.t.geometry.RaycastingScene
    """Scene of (n, 3) vertices and (m, 3) faces (float32 / uint32 copies: records are read-only)."""
    import open3d as o3d

    scene = o3d.t.geometry.RaycastingScene()
    scene.add_triangles(
        o3d.core.Tensor(np.array(vertices, dtype=np.float32, copy=True)),
        o3d.core.Tensor(np.array(faces, dtype=np.uint32, copy=True)),
    )
    return scene


def outside_mask(scene, points: np.ndarray) -> np.ndarray:
    """(k,) True for points (k, 3) float32 outside the closed surface of ``scene``.

    One ray per point first; the points it calls outside are confirmed by a
    three-ray majority vote (a single ray grazing an edge miscounts).  Used
    by the local tests of the shrink and the mesh collapses, whose results
    are verified exactly afterwards."""
    import open3d as o3d

    pts = np.asarray(points, dtype=np.float32)
    out = scene.compute_occupancy(o3d.core.Tensor(pts), nsamples=1).numpy() < 0.5
    idx = np.flatnonzero(out)
    if len(idx):
        out[idx] = scene.compute_occupancy(o3d.core.Tensor(pts[idx]), nsamples=3).numpy() < 0.5
    return out
