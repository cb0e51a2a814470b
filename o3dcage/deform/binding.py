"""Bind points to a cage once, deform them with any pose of the cage by a matrix product.

A :class:`Binding` holds the coordinates of n points w.r.t. a rest cage (mean
value or Green coordinates), the rest cage itself and its hash; ``save``
writes them to a ``binding.npz`` and ``load`` reads one back, refusing it for
any other cage.
"""
from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from o3dcage.errors import ConfigError, InvalidMeshError
from o3dcage.mesh.io import write_npz
from o3dcage.deform.cage_check import cage_hash, check_cage, check_points
from o3dcage.deform.green import face_stretch, green_weights
from o3dcage.deform.mvc import mvc_weights

#: the coordinate methods ``bind`` knows
METHODS: tuple[str, ...] = ("mvc", "green")
#: a point whose Green vertex coordinates sum further than this from 1 is not inside the cage
INSIDE_TOLERANCE = 1e-6


def _read_only(array: np.ndarray) -> np.ndarray:
    out = np.ascontiguousarray(array, dtype=np.float64)
    out.setflags(write=False)
    return out


def _columns(weights: np.ndarray, normal_weights: np.ndarray | None) -> np.ndarray:
    """(c [+ f], n) float64 C-contiguous, read-only: the coordinates of each point in a column.

    A deformation is then one product (3, k) @ (k, n), which BLAS runs several
    times faster than (n, k) @ (k, 3) with its three-column result."""
    blocks = [np.asarray(weights, dtype=np.float64).T]
    if normal_weights is not None:
        blocks.append(np.asarray(normal_weights, dtype=np.float64).T)
    out = np.ascontiguousarray(np.vstack(blocks) if len(blocks) > 1 else blocks[0])
    out.setflags(write=False)
    return out


@dataclass(frozen=True, eq=False)
class Binding:
    """Coordinates of n points w.r.t. a rest cage.

    method: ``"mvc"`` or ``"green"``; weights: (n, c) float64 vertex coordinates;
    normal_weights: (n, f) float64 face-normal coordinates (green) or None (mvc);
    cage_vertices: (c, 3) float64 and cage_faces: (f, 3) int64, the rest cage;
    cage_hash: :func:`~o3dcage.deform.cage_check.cage_hash` of the rest cage.
    The coordinates are kept once, point per column (``weights`` and
    ``normal_weights`` become read-only views of that block).
    """

    method: str
    weights: np.ndarray
    cage_vertices: np.ndarray
    cage_faces: np.ndarray
    cage_hash: str
    normal_weights: np.ndarray | None = None
    columns: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        n, c = np.shape(self.weights)
        if c != len(self.cage_vertices) or (self.normal_weights is not None and np.shape(self.normal_weights) != (
                n, len(self.cage_faces))):
            raise InvalidMeshError(f"coordinates of shape {np.shape(self.weights)} / "
                                   f"{None if self.normal_weights is None else np.shape(self.normal_weights)} do not "
                                   f"fit a cage of {len(self.cage_vertices)} vertices and {len(self.cage_faces)} faces")
        columns = _columns(self.weights, self.normal_weights)
        object.__setattr__(self, "columns", columns)
        object.__setattr__(self, "weights", columns[:c].T)
        if self.normal_weights is not None:
            object.__setattr__(self, "normal_weights", columns[c:].T)

    def deform(self, new_cage_vertices: np.ndarray) -> np.ndarray:
        """(n, 3) float64 positions of the bound points under the deformed cage (c, 3)."""
        v = check_points(new_cage_vertices, "deformed cage vertices")
        if v.shape != self.cage_vertices.shape:
            raise InvalidMeshError(f"deformed cage has {len(v)} vertices, the binding's cage {len(self.cage_vertices)}")
        if self.normal_weights is not None:
            v = np.vstack([v, _scaled_normals(self.cage_vertices, v, self.cage_faces)])
        return np.ascontiguousarray((v.T @ self.columns).T)

    def deform_many(self, new_cages: np.ndarray) -> np.ndarray:
        """(p, n, 3) float64 positions of the bound points under each of p deformed cages (p, c, 3),
        in one matrix product (many poses cost little more than one)."""
        cages = np.asarray(new_cages, dtype=np.float64)
        if cages.ndim != 3 or cages.shape[1:] != self.cage_vertices.shape:
            raise InvalidMeshError(f"deformed cages of shape {cages.shape}, not (p, {len(self.cage_vertices)}, 3)")
        blocks = [check_points(v, "deformed cage vertices") for v in cages]
        if self.normal_weights is not None:
            blocks = [np.vstack([v, _scaled_normals(self.cage_vertices, v, self.cage_faces)]) for v in blocks]
        stacked = np.concatenate([v.T for v in blocks]) if blocks else np.zeros((0, len(self.columns)))
        n = self.columns.shape[1]
        return np.ascontiguousarray((stacked @ self.columns).reshape(len(blocks), 3, n).transpose(0, 2, 1))

    def save(self, path: str | os.PathLike[str]) -> Path:
        """Write ``binding.npz`` (weights, normal_weights for green, method, cage_hash) atomically;
        a directory ``path`` gets ``path/binding.npz``. Returns the file's path."""
        target = Path(path)
        if target.is_dir():
            target = target / "binding.npz"
        arrays = {"weights": self.weights, "method": np.array(self.method), "cage_hash": np.array(self.cage_hash)}
        if self.normal_weights is not None:
            arrays["normal_weights"] = self.normal_weights
        return write_npz(target, **arrays)


def _scaled_normals(rest: np.ndarray, new: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """(f, 3) s_j n'_j of the deformed cage: unit normals times the stretch factors."""
    n = np.cross(new[faces[:, 1]] - new[faces[:, 0]], new[faces[:, 2]] - new[faces[:, 0]])
    length = np.linalg.norm(n, axis=1)
    flat = int((length == 0.0).sum())
    if flat:
        raise InvalidMeshError(f"{flat} faces of the deformed cage have zero area: their normals are undefined")
    return n / length[:, None] * face_stretch(rest, new, faces)[:, None]


def _check_method(method: str) -> str:
    if method not in METHODS:
        raise ConfigError(f"unknown binding method {method!r}; choose from {', '.join(METHODS)}")
    return method


def bind(cage_vertices: np.ndarray, cage_faces: np.ndarray, points: np.ndarray, method: str = "mvc") -> Binding:
    """Coordinates of points (n, 3) w.r.t. the cage (c, 3) / (f, 3) -> Binding.

    ``mvc``: mean value coordinates, any point; ``green``: Green coordinates,
    points strictly inside the cage (InvalidMeshError names how many are not).
    """
    _check_method(method)
    cage = check_cage(cage_vertices, cage_faces)
    p = check_points(points)
    digest = cage_hash(cage.vertices, cage.faces)
    faces = cage.faces.copy()
    faces.setflags(write=False)
    rest = _read_only(cage.vertices)
    if method == "mvc":
        return Binding("mvc", mvc_weights(cage.vertices, cage.faces, p), rest, faces, digest)
    phi, psi = green_weights(cage.vertices, cage.faces, p)
    off = np.abs(phi.sum(axis=1) - 1.0) if len(p) else np.zeros(0)
    outside = int((off > INSIDE_TOLERANCE).sum())
    if outside:
        raise InvalidMeshError(
            f"{outside} of {len(p)} points are not inside the cage (Green vertex coordinates sum to "
            f"{phi.sum(axis=1)[np.argmax(off)]:.6g}, not 1)", outside=outside)
    return Binding("green", phi, rest, faces, digest, psi)


def _npz_arrays(path: Path) -> dict[str, np.ndarray]:
    try:
        with np.load(path, allow_pickle=False) as data:
            return {key: data[key] for key in data.files}
    except (OSError, ValueError) as exc:
        raise ConfigError(f"cannot read the binding {path}: {exc}") from exc


def load(path: str | os.PathLike[str], cage_vertices: np.ndarray, cage_faces: np.ndarray) -> Binding:
    """Read a ``binding.npz`` written by :meth:`Binding.save` for this cage (c, 3) / (f, 3).

    ConfigError when the file was made for another cage (naming both hashes) or
    does not hold a binding; InvalidMeshError for a bad cage.
    """
    source = Path(path)
    source = source / "binding.npz" if source.is_dir() else source
    data = _npz_arrays(source)
    missing = [key for key in ("weights", "method", "cage_hash") if key not in data]
    if missing:
        raise ConfigError(f"{source} is not a binding: it lacks {', '.join(missing)}")
    method, stored = _check_method(str(data["method"])), str(data["cage_hash"])
    cage = check_cage(cage_vertices, cage_faces)
    digest = cage_hash(cage.vertices, cage.faces)
    if digest != stored:
        raise ConfigError(f"{source} was bound to the cage {stored}, not to this cage {digest}",
                          stored_hash=stored, cage_hash=digest)
    weights = data["weights"]
    normal = data.get("normal_weights") if method == "green" else None
    if weights.ndim != 2 or weights.shape[1] != len(cage.vertices) or (
            method == "green" and (normal is None or normal.shape != (len(weights), len(cage.faces)))):
        raise ConfigError(f"{source}: weights of shape {weights.shape} do not fit the cage's "
                          f"{len(cage.vertices)} vertices and {len(cage.faces)} faces")
    faces = cage.faces.copy()
    faces.setflags(write=False)
    return Binding(method, weights, _read_only(cage.vertices), faces, digest, normal)
