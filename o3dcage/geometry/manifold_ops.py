"""Conversions between (vertices, faces) arrays and manifold3d objects."""
from __future__ import annotations

import manifold3d as m3d
import numpy as np


def to_manifold(vertices: np.ndarray, faces: np.ndarray) -> m3d.Manifold:
    """(n, 3) float64 vertices + (m, 3) int faces -> Manifold (float64 Mesh64).

    The result may be empty with a non-NoError ``status()`` when the input is
    not an oriented closed 2-manifold; callers check ``status()``.
    """
    mesh = m3d.Mesh64(
        vert_properties=np.array(vertices, dtype=np.float64, order="C", copy=True),
        tri_verts=np.array(faces, dtype=np.uint64, order="C", copy=True),
    )
    return m3d.Manifold(mesh)


def from_manifold(manifold: m3d.Manifold) -> tuple[np.ndarray, np.ndarray]:
    """Manifold -> ((n, 3) float64 vertices, (m, 3) int32 faces)."""
    mesh = manifold.to_mesh64()
    vertices = np.asarray(mesh.vert_properties, dtype=np.float64)[:, :3].copy()
    faces = np.asarray(mesh.tri_verts, dtype=np.int64).astype(np.int32)
    return vertices, faces


def status_name(manifold: m3d.Manifold) -> str:
    """Name of the manifold's status, e.g. ``NoError`` or ``NotManifold``.

    The enum member's name: ``str()`` of the status is ``Error.NoError`` in
    manifold3d 3.x but the message ``No error`` in 4.x.
    """
    status = manifold.status()
    name = getattr(status, "name", None)
    return str(name) if name is not None else str(status).rsplit(".", 1)[-1]
