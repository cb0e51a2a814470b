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
