"""Face normals, areas and area-weighted vertex normals of triangle meshes.

Every normal starts from :func:`face_cross`, the cross product of a face's two
edges out of its first corner (direction: the face's right-handed normal;
length: twice its area), so every stage gets the same floats for the same face.
"""
from __future__ import annotations

import numpy as np

from o3dcage.geometry.vec3 import cross

#: floor of the length a unit normal is divided by (``clamp`` mode)
_TINY = 1e-300


def face_cross(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """(m, 3) float64: (v1 - v0) x (v2 - v0) of faces (m, 3) int over vertices (n, 3) float64."""
    v, f = vertices, faces
    return cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])


def face_areas(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """(m,) float64 triangle areas of faces (m, 3) int over vertices (n, 3) float64."""
    return 0.5 * np.linalg.norm(face_cross(vertices, faces), axis=1)


def face_normals(
    vertices: np.ndarray, faces: np.ndarray, zero_degenerate: bool = False
) -> tuple[np.ndarray, np.ndarray]:
    """((m, 3) float64 unit normals, (m,) float64 twice the areas) of faces (m, 3) int
    over vertices (n, 3) float64.

    A face of zero doubled area gets the zero normal with ``zero_degenerate``;
    otherwise its cross product is divided by ``max(length, 1e-300)`` (the same
    for every face whose length is at least that floor).
    """
    cprod = face_cross(vertices, faces)
    double_area = np.linalg.norm(cprod, axis=1)
    if zero_degenerate:
        normals = np.divide(cprod, double_area[:, None], out=np.zeros_like(cprod), where=double_area[:, None] > 0)
    else:
        normals = cprod / np.maximum(double_area, _TINY)[:, None]
    return normals, double_area


def vertex_normals(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """(n, 3) float64 unit area-weighted vertex normals (each face adds its :func:`face_cross`)."""
    cprod = face_cross(vertices, faces)
    out = np.zeros_like(vertices)
    for k in range(3):
        np.add.at(out, faces[:, k], cprod)
    return out / np.maximum(np.linalg.norm(out, axis=1, keepdims=True), _TINY)
