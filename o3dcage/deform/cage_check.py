"""Checks on a cage and on the points bound to it, and the cage's hash.

Every check raises :class:`~o3dcage.errors.InvalidMeshError` with a message
naming what was measured; the functions return clean C-contiguous copies.
"""
from __future__ import annotations

import hashlib
from dataclasses import dataclass

import numpy as np

from o3dcage.errors import InvalidMeshError
from o3dcage.records import mesh_volume
from o3dcage.mesh.topology import face_edges, undirected_edges

#: a face whose area is below this fraction of the cage's squared bbox diagonal is degenerate
DEGENERATE_AREA = 1e-14


@dataclass(frozen=True, eq=False, slots=True)
class CheckedCage:
    """A closed, consistently outward-oriented triangle cage.

    vertices: (c, 3) float64 C-contiguous; faces: (f, 3) int64 C-contiguous;
    diagonal: float, the bounding-box diagonal of the vertices (> 0).
    """

    vertices: np.ndarray
    faces: np.ndarray
    diagonal: float


def cage_hash(vertices: np.ndarray, faces: np.ndarray) -> str:
    """sha256 hex digest of the float64 vertex bytes followed by the int64 face bytes.

    vertices: (c, 3); faces: (f, 3). Both are converted to C-contiguous
    little-endian float64 / int64 first, so the digest names the geometry,
    not the caller's dtype or memory layout.
    """
    v = np.ascontiguousarray(vertices, dtype="<f8")
    f = np.ascontiguousarray(faces, dtype="<i8")
    return hashlib.sha256(v.tobytes() + f.tobytes()).hexdigest()


def _as_array(values: object, dtype: type, name: str) -> np.ndarray:
    try:
        return np.array(values, dtype=dtype, copy=True, order="C")
    except (TypeError, ValueError) as exc:
        raise InvalidMeshError(f"{name} cannot be read as {np.dtype(dtype).name} numbers: {exc}") from exc


def check_points(points: object, name: str = "points") -> np.ndarray:
    """(n, 3) finite float64 copy of ``points``; InvalidMeshError otherwise."""
    p = _as_array(points, np.float64, name)
    if p.ndim != 2 or p.shape[1] != 3:
        raise InvalidMeshError(f"{name} have shape {p.shape}, expected (n, 3)", shape=list(p.shape))
    bad = int((~np.isfinite(p)).any(axis=1).sum())
    if bad:
        raise InvalidMeshError(f"{name}: {bad} of {len(p)} rows are not finite", non_finite=bad)
    return p


def _check_faces(faces: object, n_vertices: int) -> np.ndarray:
    f = _as_array(faces, np.int64, "cage faces")
    if f.ndim != 2 or f.shape[1] != 3 or len(f) == 0:
        raise InvalidMeshError(f"cage faces have shape {f.shape}, expected (f, 3) with f >= 4", shape=list(f.shape))
    lo, hi = int(f.min()), int(f.max())
    if lo < 0 or hi >= n_vertices:
        raise InvalidMeshError(f"cage face indices span [{lo}, {hi}] but the cage has {n_vertices} vertices")
    repeated = int(((f[:, 0] == f[:, 1]) | (f[:, 1] == f[:, 2]) | (f[:, 2] == f[:, 0])).sum())
    if repeated:
        raise InvalidMeshError(f"{repeated} cage faces repeat a vertex", repeated=repeated)
    return f


def _check_closed(faces: np.ndarray) -> None:
    _, counts, _ = undirected_edges(faces)
    open_edges = int((counts == 1).sum())
    shared = int((counts > 2).sum())
    if open_edges or shared:
        raise InvalidMeshError(
            f"cage is not closed: {open_edges} boundary edges, {shared} edges in more than two faces",
            boundary_edges=open_edges, non_manifold_edges=shared,
        )
    directed = face_edges(faces)
    n = int(faces.max()) + 1
    _, dup = np.unique(directed[:, 0] * n + directed[:, 1], return_counts=True)
    flipped = int((dup > 1).sum())
    if flipped:
        raise InvalidMeshError(f"cage faces are not consistently oriented: {flipped} edges run twice the same way",
                               inconsistent_edges=flipped)


def check_cage(vertices: object, faces: object) -> CheckedCage:
    """Validate a cage: (c, 3) finite vertices, (f, 3) faces, closed, outward, no degenerate face."""
    v = check_points(vertices, "cage vertices")
    if len(v) < 4:
        raise InvalidMeshError(f"cage has {len(v)} vertices, at least 4 needed", vertices=len(v))
    f = _check_faces(faces, len(v))
    _check_closed(f)
    diagonal = float(np.linalg.norm(v.max(axis=0) - v.min(axis=0)))
    e1, e2 = v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]]
    area = 0.5 * np.linalg.norm(np.cross(e1, e2), axis=1)
    tiny = int((area <= DEGENERATE_AREA * diagonal**2).sum())
    if tiny:
        raise InvalidMeshError(f"{tiny} cage faces have (near) zero area (below {DEGENERATE_AREA:g} x diagonal^2)",
                               degenerate_faces=tiny)
    volume = mesh_volume(v, f)
    if not volume > 0.0:
        raise InvalidMeshError(f"cage volume is {volume:.6g}: faces must be oriented outward", volume=volume)
    return CheckedCage(vertices=v, faces=f, diagonal=diagonal)
