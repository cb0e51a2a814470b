"""Triangle soups: inputs taken as a set of triangles, whatever their topology.

:func:`make_soup` keeps every triangle of a checked input (finite, indices in
range, non-zero extent) except those that repeat a vertex, and refuses an
input with no area: a point cloud or a set of degenerate faces cannot be
wrapped.
"""
from __future__ import annotations

import numpy as np

from o3dcage.errors import InvalidMeshError
from o3dcage.geometry.normals import face_areas
from o3dcage.mesh.shape import checked_arrays
from o3dcage.records import Soup


def make_soup(
    vertices: np.ndarray, faces: np.ndarray, name: str = "soup", reason: str = "", degenerate_area: float = 1e-14
) -> Soup:
    """A Soup of raw arrays: vertices (n, 3) float, faces (m, 3) int, input coordinates.

    degenerate_area: a face below this fraction of the bounding-box diagonal squared has no area;
    an input whose every face is so raises InvalidMeshError naming the largest area measured.
    """
    v, f = checked_arrays(vertices, faces)
    diagonal = float(np.linalg.norm(v.max(axis=0) - v.min(axis=0)))
    distinct = (f[:, 0] != f[:, 1]) & (f[:, 1] != f[:, 2]) & (f[:, 0] != f[:, 2])
    largest = float(face_areas(v, f[distinct]).max()) if distinct.any() else 0.0
    if largest <= degenerate_area * diagonal**2:
        raise InvalidMeshError(
            f"mesh has {len(f)} faces and no area (largest face area {largest:.3g}, "
            f"bounding-box diagonal {diagonal:.3g}): nothing to wrap",
            faces=int(len(f)), largest_face_area=largest, diagonal=diagonal,
        )
    kept = f[distinct]
    used = np.unique(kept)
    remap = np.full(len(v), -1, dtype=np.int64)
    remap[used] = np.arange(len(used))
    return Soup(vertices=v[used], faces=remap[kept], name=name, reason=reason,
                dropped_faces=int(np.count_nonzero(~distinct)))
