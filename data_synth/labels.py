"""The labelled synthetic shape record and the geometric checks on it."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from o3dcage.geometry.manifold_ops import status_name, to_manifold
from o3dcage.records import Normalization, _frozen, mesh_volume


@dataclass(frozen=True, eq=False, slots=True)
class SynthShape:
    """A closed procedural shape with exact labels (all in the shape's own units).

    vertices: (n, 3) float64; faces: (m, 3) int32, outward;
    joints: (j, 3) float64 joint centres; joint_radii: (j,) float64 local thickness;
    joint_names / joint_types: j strings each (types e.g. ``elbow``, ``knee``);
    joint_nodes: (j,) int32 skeleton node of each joint;
    skeleton_nodes: (q, 3) float64; skeleton_radii: (q,) float64;
    skeleton_edges: (e, 2) int32; face_part: (m,) int32 index into ``part_names``;
    family: generator family; seed: generator seed.
    """

    name: str
    vertices: np.ndarray
    faces: np.ndarray
    joints: np.ndarray
    joint_radii: np.ndarray
    joint_names: tuple[str, ...]
    joint_types: tuple[str, ...]
    joint_nodes: np.ndarray
    skeleton_nodes: np.ndarray
    skeleton_radii: np.ndarray
    skeleton_edges: np.ndarray
    face_part: np.ndarray
    part_names: tuple[str, ...]
    family: str = ""
    seed: int = 0

    def __post_init__(self) -> None:
        fz = object.__setattr__
        fz(self, "vertices", _frozen(self.vertices, np.float64, (None, 3), "vertices"))
        fz(self, "faces", _frozen(self.faces, np.int32, (None, 3), "faces"))
        fz(self, "joints", _frozen(self.joints, np.float64, (None, 3), "joints"))
        fz(self, "joint_radii", _frozen(self.joint_radii, np.float64, (None,), "joint_radii"))
        fz(self, "joint_nodes", _frozen(self.joint_nodes, np.int32, (None,), "joint_nodes"))
        fz(self, "skeleton_nodes", _frozen(self.skeleton_nodes, np.float64, (None, 3), "skeleton_nodes"))
        fz(self, "skeleton_radii", _frozen(self.skeleton_radii, np.float64, (None,), "skeleton_radii"))
        fz(self, "skeleton_edges", _frozen(self.skeleton_edges, np.int32, (None, 2), "skeleton_edges"))
        fz(self, "face_part", _frozen(self.face_part, np.int32, (None,), "face_part"))
        fz(self, "joint_names", tuple(str(s) for s in self.joint_names))
        fz(self, "joint_types", tuple(str(s) for s in self.joint_types))
        fz(self, "part_names", tuple(str(s) for s in self.part_names))
        j = len(self.joints)
        if not (len(self.joint_radii) == len(self.joint_names) == len(self.joint_types) == len(self.joint_nodes) == j):
            raise ValueError("joint arrays differ in length")
        if len(self.face_part) != len(self.faces):
            raise ValueError("face_part and faces differ in length")
        if len(self.skeleton_radii) != len(self.skeleton_nodes):
            raise ValueError("skeleton_radii and skeleton_nodes differ in length")

    def normalization(self) -> Normalization:
        """Map to the unit bounding sphere: centre of the bounding box, radius = farthest vertex."""
        lo, hi = self.vertices.min(axis=0), self.vertices.max(axis=0)
        center = 0.5 * (lo + hi)
        scale = float(np.linalg.norm(self.vertices - center, axis=1).max())
        return Normalization(center=center, scale=scale)

    def labels(self, normalization: Normalization | None = None) -> dict[str, Any]:
        """JSON-ready labels; in unit coordinates when ``normalization`` is given."""
        if normalization is None:
            tf, ln = (lambda x: x), (lambda d: d)
        else:
            tf, ln = normalization.to_unit, (lambda d: d / normalization.scale)
        return {
            "joints": [
                {"name": n, "type": t, "node": int(k), "center": tf(c).tolist(), "radius": float(ln(r))}
                for n, t, k, c, r in zip(
                    self.joint_names, self.joint_types, self.joint_nodes, self.joints, self.joint_radii
                )
            ],
            "skeleton": {
                "nodes": tf(self.skeleton_nodes).tolist(),
                "radii": ln(self.skeleton_radii).tolist(),
                "edges": self.skeleton_edges.tolist(),
            },
        }


def winding_numbers(vertices: np.ndarray, faces: np.ndarray, points: np.ndarray, chunk: int = 16) -> np.ndarray:
    """Generalised winding number of each point w.r.t. a closed mesh.

    vertices: (n, 3) float64; faces: (m, 3) int; points: (k, 3) float64 ->
    (k,) float64, ~1 inside an outward-oriented closed mesh, ~0 outside.
    Solid angles by Van Oosterom & Strackee, vectorised over faces.
    """
    v = np.asarray(vertices, dtype=np.float64)
    f = np.asarray(faces, dtype=np.int64)
    p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    out = np.empty(len(p), dtype=np.float64)
    tri = v[f]  # (m, 3, 3)
    dot = lambda x, y: np.einsum("...i,...i->...", x, y)  # noqa: E731
    for s in range(0, len(p), chunk):
        d = tri[None, :, :, :] - p[s : s + chunk, None, None, :]  # (c, m, 3, 3)
        a, b, c = d[..., 0, :], d[..., 1, :], d[..., 2, :]
        la, lb, lc = np.sqrt(dot(a, a)), np.sqrt(dot(b, b)), np.sqrt(dot(c, c))
        det = dot(a, np.cross(b, c))
        den = la * lb * lc + dot(a, b) * lc + dot(b, c) * la + dot(c, a) * lb
        out[s : s + chunk] = np.arctan2(det, den).sum(axis=1) / (2.0 * np.pi)
    return out


def _scene(vertices: np.ndarray, faces: np.ndarray):  # -> o3d.t.geometry.RaycastingScene
    import open3d as o3d

    scene = o3d.t.geometry.RaycastingScene()
    scene.add_triangles(
        o3d.core.Tensor(np.ascontiguousarray(vertices, dtype=np.float32)),
        o3d.core.Tensor(np.ascontiguousarray(faces, dtype=np.uint32)),
    )
    return scene


def _query(points: np.ndarray):
    import open3d as o3d

    return o3d.core.Tensor(np.ascontiguousarray(points, dtype=np.float32).reshape(-1, 3))


def surface_distance(vertices: np.ndarray, faces: np.ndarray, points: np.ndarray) -> np.ndarray:
    """(k,) float64 unsigned distance from each point to the triangle mesh (Open3D, float32)."""
    return _scene(vertices, faces).compute_distance(_query(points)).numpy().astype(np.float64)


def check_shape(shape: SynthShape, exact_nodes: bool = False) -> dict[str, Any]:
    """Measured facts about a synthetic shape (no verdict; see :func:`is_valid`).

    status (manifold3d), components, genus, volume, winding number at every
    joint (min), the same for the skeleton nodes (winding numbers when
    ``exact_nodes``, else the faster 5-ray occupancy vote), and the joints'
    clearance: distance to the surface divided by the labelled radius (min).
    """
    man = to_manifold(shape.vertices, shape.faces)
    status = status_name(man)
    comps = len(man.decompose()) if status == "NoError" else 0
    w_j = winding_numbers(shape.vertices, shape.faces, shape.joints) if len(shape.joints) else np.ones(0)
    scene = _scene(shape.vertices, shape.faces)
    if exact_nodes:
        w_n = winding_numbers(shape.vertices, shape.faces, shape.skeleton_nodes)
    else:
        w_n = scene.compute_occupancy(_query(shape.skeleton_nodes), nsamples=5).numpy().astype(np.float64)
    dist = scene.compute_distance(_query(shape.joints)).numpy().astype(np.float64) if len(shape.joints) else np.ones(0)
    ratio = dist / np.maximum(shape.joint_radii, 1e-12)
    return {
        "status": status,
        "components": comps,
        "genus": int(man.genus()) if status == "NoError" else None,
        "volume": mesh_volume(shape.vertices, shape.faces),
        "faces": int(len(shape.faces)),
        "min_joint_winding": float(w_j.min()) if len(w_j) else None,
        "min_node_winding": float(w_n.min()) if len(w_n) else None,
        "min_joint_clearance": float(ratio.min()) if len(ratio) else None,
        "unlabelled_faces": int((shape.face_part < 0).sum()),
    }


def is_valid(facts: dict[str, Any]) -> bool:
    """Closed, one component, genus 0, positive volume, all joints and nodes inside."""
    return bool(
        facts["status"] == "NoError"
        and facts["components"] == 1
        and facts["genus"] == 0
        and facts["volume"] > 0
        and (facts["min_joint_winding"] is None or facts["min_joint_winding"] > 0.5)
        and (facts["min_node_winding"] is None or facts["min_node_winding"] > 0.5)
        and facts["unlabelled_faces"] == 0
    )
