"""Bending a cage at a joint, and how well the bound mesh follows.

One rule picks the cage vertices that move, whatever built the cage: the
vertices on the far side of the joint's plane (through the joint, normal =
the bone direction pointing distally) that are reached from the joint along
the distal branch, i.e. the connected component (through cage edges between
far-side vertices) that the distal branch's points fall nearest to. A far-side
vertex of another limb that merely lies beyond the plane is in another
component and stays; when the rest of the skeleton is given, far-side
vertices nearer to it than to the distal branch are dropped before the
components are formed (fingers whose cages meet beyond a knuckle's plane).
The picked vertices rotate by the bend's angle about an axis through the
joint perpendicular to the bone.

The measures of a bent mesh (rest -> deformed vertices):

* rigidity: RMS residual of the distal part after its best rigid fit, divided
  by the part's bounding-box diagonal;
* leak: RMS displacement of the proximal vertices farther than two joint radii
  from the joint, divided by the mesh's bounding-box diagonal;
* angle error: |angle of that rigid fit - requested angle|, degrees.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from o3dcage.errors import InvalidMeshError
from o3dcage.mesh.topology import undirected_edges
from o3dcage.deform.rigid import rigid_fit

#: a cage vertex within this fraction of the cage diagonal of the joint's plane is on the near side
PLANE_TOLERANCE = 1e-9


def _unit(vector: np.ndarray, name: str) -> np.ndarray:
    v = np.asarray(vector, dtype=np.float64).reshape(3)
    length = float(np.linalg.norm(v))
    if not (math.isfinite(length) and length > 0.0):
        raise InvalidMeshError(f"{name} has length {length:.6g}: not a direction")
    return v / length


def rotation_matrix(axis: np.ndarray, angle_deg: float) -> np.ndarray:
    """(3, 3) float64 rotation by ``angle_deg`` degrees about the unit ``axis`` (3,) (Rodrigues)."""
    a = _unit(axis, "rotation axis")
    k = np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])
    t = math.radians(angle_deg)
    return np.eye(3) + math.sin(t) * k + (1.0 - math.cos(t)) * (k @ k)


@dataclass(frozen=True, eq=False, slots=True)
class Bend:
    """A rotation of some cage vertices about an axis through a joint.

    joint_center: (3,) float64; axis: (3,) float64 unit, perpendicular to the
    bone; distal: (c,) bool, the cage vertices that move; angle_deg: float.
    """

    joint_center: np.ndarray
    axis: np.ndarray
    distal: np.ndarray
    angle_deg: float

    def rotation(self) -> np.ndarray:
        """(3, 3) float64 rotation of the bend."""
        return rotation_matrix(self.axis, self.angle_deg)

    def apply(self, cage_vertices: np.ndarray) -> np.ndarray:
        """(c, 3) float64 cage vertices with the distal ones rotated about the joint."""
        v = np.array(cage_vertices, dtype=np.float64)
        if len(v) != len(self.distal):
            raise InvalidMeshError(f"cage has {len(v)} vertices, the bend's mask {len(self.distal)}")
        c = self.joint_center
        v[self.distal] = (v[self.distal] - c) @ self.rotation().T + c
        return v


def bend_axis(bone_direction: np.ndarray, hint: np.ndarray | None = None) -> np.ndarray:
    """(3,) unit axis perpendicular to the bone: ``hint`` (3,) made perpendicular, or,
    when it is None or (nearly) along the bone, bone x the world axis least aligned with it."""
    d = _unit(bone_direction, "bone direction")
    if hint is not None:
        h = np.asarray(hint, dtype=np.float64).reshape(3)
        h = h - (h @ d) * d
        if np.linalg.norm(h) > 1e-6 * max(1.0, float(np.linalg.norm(hint))):
            return h / np.linalg.norm(h)
    e = np.zeros(3)
    e[int(np.argmin(np.abs(d)))] = 1.0
    a = np.cross(d, e)
    return a / np.linalg.norm(a)


def far_side_components(cage_vertices: np.ndarray, cage_faces: np.ndarray, joint_center: np.ndarray,
                        bone_direction: np.ndarray, keep: np.ndarray | None = None) -> np.ndarray:
    """(c,) int64 component label of every far-side cage vertex (through cage edges whose two
    ends are both on the far side), -1 for the vertices on the joint's plane or its near side
    and for those ``keep`` (c,) bool (None: all) leaves out."""
    v = np.asarray(cage_vertices, dtype=np.float64)
    d = _unit(bone_direction, "bone direction")
    diagonal = float(np.linalg.norm(v.max(axis=0) - v.min(axis=0))) if len(v) else 0.0
    far = (v - np.asarray(joint_center, dtype=np.float64).reshape(3)) @ d > PLANE_TOLERANCE * diagonal
    if keep is not None:
        far &= np.asarray(keep, dtype=bool)
    labels = np.full(len(v), -1, dtype=np.int64)
    if not far.any():
        return labels
    edges, _, _ = undirected_edges(cage_faces)
    keep = edges[far[edges[:, 0]] & far[edges[:, 1]]]
    idx = np.flatnonzero(far)
    local = np.full(len(v), -1, dtype=np.int64)
    local[idx] = np.arange(len(idx))
    graph = coo_matrix((np.ones(len(keep)), (local[keep[:, 0]], local[keep[:, 1]])), shape=(len(idx), len(idx)))
    _, comp = connected_components(graph, directed=False)
    labels[idx] = comp
    return labels


def distal_cage_vertices(cage_vertices: np.ndarray, cage_faces: np.ndarray, joint_center: np.ndarray,
                         bone_direction: np.ndarray, distal_points: np.ndarray,
                         other_points: np.ndarray | None = None) -> np.ndarray:
    """(c,) bool: the cage vertices a bend at the joint moves (the module's one rule).

    cage_vertices: (c, 3) float64; cage_faces: (f, 3) int; joint_center: (3,);
    bone_direction: (3,) pointing from the joint into the distal branch;
    distal_points: (k, 3) float64, k >= 1, points of the distal branch (its
    skeleton nodes); other_points: (o, 3) float64 or None, the rest of the
    skeleton (without the joint): a far-side vertex nearer to one of them than
    to every distal point belongs to another branch and is dropped first, so
    that limbs joined beyond the plane (fingers over a palm) come apart. Each
    distal point then votes for the component of its nearest remaining
    far-side vertex; the component with most votes (ties: the smaller summed
    distance) is returned, or no vertex when no cage vertex lies beyond the plane.
    """
    v = np.asarray(cage_vertices, dtype=np.float64)
    pts = np.asarray(distal_points, dtype=np.float64).reshape(-1, 3)
    if len(pts) == 0:
        raise InvalidMeshError("no distal points given: the distal branch cannot be told apart")
    d = _unit(bone_direction, "bone direction")
    center = np.asarray(joint_center, dtype=np.float64).reshape(3)
    keep = None
    if other_points is not None and len(other_points):
        near_distal, _ = cKDTree(pts).query(v)
        near_other, _ = cKDTree(np.asarray(other_points, dtype=np.float64).reshape(-1, 3)).query(v)
        keep = near_distal <= near_other
    labels = far_side_components(v, cage_faces, center, d, keep)
    far = np.flatnonzero(labels >= 0)
    if len(far) == 0:
        return np.zeros(len(labels), dtype=bool)
    dist, nearest = cKDTree(v[far]).query(pts)
    vote = labels[far[nearest]]
    count = np.bincount(vote, minlength=int(labels.max()) + 1).astype(np.float64)
    total = np.bincount(vote, weights=dist, minlength=len(count))
    best = max(range(len(count)), key=lambda k: (count[k], -total[k]))
    return labels == best


@dataclass(frozen=True, eq=False, slots=True)
class BendMeasures:
    """How well a deformed mesh follows a bend.

    rigidity: RMS residual of the distal part's best rigid fit / the part's bbox diagonal;
    leak: RMS displacement of the proximal vertices beyond two joint radii / the mesh's
    bbox diagonal (nan when there is no such vertex); angle_error_deg: |fitted - requested|;
    fitted_angle_deg: the rigid fit's rotation angle; distal, proximal: vertex counts used.
    """

    rigidity: float
    leak: float
    angle_error_deg: float
    fitted_angle_deg: float
    distal: int
    proximal: int


def measure_bend(rest: np.ndarray, deformed: np.ndarray, distal: np.ndarray, proximal: np.ndarray,
                 joint_center: np.ndarray, joint_radius: float, angle_deg: float) -> BendMeasures:
    """Rigidity, leak and angle error of a bent mesh.

    rest, deformed: (n, 3) float64 mesh vertices; distal, proximal: (n,) bool
    (disjoint; a seam vertex may be in neither); joint_center (3,); joint_radius > 0;
    angle_deg: the requested rotation angle.
    """
    a, b = np.asarray(rest, dtype=np.float64), np.asarray(deformed, dtype=np.float64)
    distal, proximal = np.asarray(distal, dtype=bool), np.asarray(proximal, dtype=bool)
    if a.shape != b.shape or len(distal) != len(a) or len(proximal) != len(a):
        raise InvalidMeshError(f"rest {a.shape}, deformed {b.shape}, masks {len(distal)}, {len(proximal)} differ")
    if not distal.any():
        raise InvalidMeshError("the distal part has no vertex")
    fit = rigid_fit(a[distal], b[distal])
    part = a[distal]
    size = float(np.linalg.norm(part.max(axis=0) - part.min(axis=0)))
    far = proximal & (np.linalg.norm(a - np.asarray(joint_center).reshape(3), axis=1) > 2.0 * joint_radius)
    diagonal = float(np.linalg.norm(a.max(axis=0) - a.min(axis=0)))
    moved = np.linalg.norm(b[far] - a[far], axis=1)
    leak = float(np.sqrt((moved**2).mean())) / diagonal if len(moved) else float("nan")
    return BendMeasures(
        rigidity=fit.rms / size if size > 0.0 else float("nan"),
        leak=leak,
        angle_error_deg=abs(fit.angle_deg - abs(angle_deg)),
        fitted_angle_deg=fit.angle_deg,
        distal=int(distal.sum()),
        proximal=int(far.sum()),
    )
