"""The sides of a labelled shape's ground-truth joints (data_synth shapes: joints, parts, skeleton).

A :class:`~data_synth.labels.SynthShape` carries its rig: skeleton edges run
parent -> child, every joint sits on a skeleton node and every face belongs
to a part. For joint k:

* the distal skeleton nodes are the subtree below the joint's node; the bone
  is the mean unit direction to its children, the parent direction the
  direction of the edge into it (the bone itself at a root);
* a mesh part is distal when most of its area (faces by their centroids)
  lies nearest to a skeleton segment whose child end is distal; a vertex is
  distal (proximal) when all its faces are (seam vertices are in neither set).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from o3dcage.deform.joint_branch import JointBranch

#: points per block of the nearest-segment search (bounds its (block, edges, 3) scratch array)
SEGMENT_BLOCK = 4096


@dataclass(frozen=True, eq=False, slots=True)
class TruthSides:
    """A ground-truth joint: its branch (as the bend rule takes it) and the mesh's sides.

    distal, proximal: (n,) bool mesh vertices of the distal parts / of the other parts.
    """

    branch: JointBranch
    distal: np.ndarray
    proximal: np.ndarray


def subtree(edges: np.ndarray, node: int) -> np.ndarray:
    """(q,) int64 sorted nodes strictly below ``node`` in the directed (parent, child) edges (e, 2)."""
    children: dict[int, list[int]] = {}
    for a, b in np.asarray(edges, dtype=np.int64).tolist():
        children.setdefault(a, []).append(b)
    out, stack = [], list(children.get(node, []))
    while stack:
        k = stack.pop()
        out.append(k)
        stack.extend(children.get(k, []))
    return np.array(sorted(out), dtype=np.int64)


def nearest_segment(points: np.ndarray, nodes: np.ndarray, edges: np.ndarray) -> np.ndarray:
    """(n,) int64 index of the skeleton segment (edges (e, 2) of nodes (q, 3)) nearest to each point (n, 3)."""
    a, b = nodes[edges[:, 0]], nodes[edges[:, 1]]
    ab = b - a
    length2 = np.maximum((ab * ab).sum(axis=1), 1e-300)
    out = np.empty(len(points), dtype=np.int64)
    for s in range(0, len(points), SEGMENT_BLOCK):
        p = points[s:s + SEGMENT_BLOCK, None, :] - a[None]  # (k, e, 3)
        t = np.clip((p * ab[None]).sum(axis=2) / length2, 0.0, 1.0)
        d2 = ((p - t[..., None] * ab[None]) ** 2).sum(axis=2)
        out[s:s + SEGMENT_BLOCK] = np.argmin(d2, axis=1)
    return out


@dataclass(frozen=True, eq=False, slots=True)
class FaceSegments:
    """Per face of a shape: ``segment`` (m,) int64 the skeleton segment nearest to its centroid,
    ``area`` (m,) float64."""

    segment: np.ndarray
    area: np.ndarray


def face_segments(shape: Any) -> FaceSegments:
    """The :class:`FaceSegments` of a SynthShape (computed once, shared by its joints)."""
    tri = shape.vertices[shape.faces]
    area = 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)
    segment = nearest_segment(tri.mean(axis=1), shape.skeleton_nodes, shape.skeleton_edges.astype(np.int64))
    return FaceSegments(segment=segment, area=area)


def _directions(shape: Any, node: int) -> tuple[np.ndarray, np.ndarray]:
    """(bone (3,), parent (3,)) unit directions of a skeleton node of a SynthShape."""
    edges, nodes = shape.skeleton_edges.astype(np.int64), shape.skeleton_nodes
    steps = nodes[edges[edges[:, 0] == node, 1]] - nodes[node]
    bone = (steps / np.linalg.norm(steps, axis=1)[:, None]).sum(axis=0)
    bone /= np.linalg.norm(bone)
    up = edges[edges[:, 1] == node, 0]
    if not len(up):
        return bone, bone
    parent = nodes[node] - nodes[up[0]]
    return bone, parent / np.linalg.norm(parent)


def truth_sides(shape: Any, k: int, segments: FaceSegments) -> TruthSides:
    """The sides of ground-truth joint ``k`` of a SynthShape (see the module doc)."""
    edges, nodes = shape.skeleton_edges.astype(np.int64), shape.skeleton_nodes
    node = int(shape.joint_nodes[k])
    below = np.zeros(len(nodes), dtype=bool)
    below[subtree(edges, node)] = True
    parts = len(shape.part_names)
    distal_area = np.bincount(shape.face_part, weights=segments.area * below[edges[segments.segment, 1]],
                              minlength=parts)
    share = distal_area / np.maximum(np.bincount(shape.face_part, weights=segments.area, minlength=parts), 1e-300)
    face_distal = share[shape.face_part] > 0.5
    count = np.bincount(shape.faces.ravel(), minlength=len(shape.vertices))
    hits = np.bincount(shape.faces.ravel(), weights=np.repeat(face_distal, 3).astype(float),
                       minlength=len(shape.vertices))
    bone, parent = _directions(shape, node)
    branch = JointBranch(node=node, center=np.asarray(shape.joints[k], dtype=np.float64),
                         radius=float(shape.joint_radii[k]), distal_nodes=nodes[below],
                         other_nodes=nodes[~below & (np.arange(len(nodes)) != node)], bone=bone, parent=parent)
    return TruthSides(branch=branch, distal=(hits == count) & (count > 0), proximal=(hits == 0) & (count > 0))


def part_edges(faces: np.ndarray, face_part: np.ndarray, part: int) -> np.ndarray:
    """(e, 2) int64 sorted undirected edges of the faces (m, 3) labelled ``part`` in face_part (m,)."""
    f = np.asarray(faces, dtype=np.int64)[np.asarray(face_part) == part]
    e = np.sort(np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]]), axis=1)
    return np.unique(e, axis=0)


@dataclass(frozen=True, eq=False, slots=True)
class TruthBend:
    """A labelled shape's joint as bent on a deformed copy of the mesh.

    fitted_angle_deg: rotation angle of the best rigid fit of the joint's distal part;
    rigidity: RMS residual of that fit / the part's bbox diagonal; part_edge_change:
    median |l' / l - 1| over the edges of the faces of the named part.
    """

    fitted_angle_deg: float
    rigidity: float
    part_edge_change: float
    part_edges: int


def measure_truth_bend(shape: Any, deformed: np.ndarray, joint_name: str, part_name: str) -> TruthBend:
    """How the ground-truth joint ``joint_name`` of a SynthShape bent on ``deformed`` (n, 3), the
    shape's vertices moved, and how much the part ``part_name`` stretched."""
    from o3dcage.deform.rigid import rigid_fit

    if joint_name not in shape.joint_names or part_name not in shape.part_names:
        raise KeyError(f"{shape.name} has no joint {joint_name!r} or no part {part_name!r}")
    sides = truth_sides(shape, shape.joint_names.index(joint_name), face_segments(shape))
    rest, moved = np.asarray(shape.vertices), np.asarray(deformed, dtype=np.float64)
    fit = rigid_fit(rest[sides.distal], moved[sides.distal])
    part = rest[sides.distal]
    edges = part_edges(shape.faces, shape.face_part, shape.part_names.index(part_name))
    before = np.linalg.norm(rest[edges[:, 0]] - rest[edges[:, 1]], axis=1)
    after = np.linalg.norm(moved[edges[:, 0]] - moved[edges[:, 1]], axis=1)
    return TruthBend(fitted_angle_deg=fit.angle_deg, rigidity=fit.rms / float(np.linalg.norm(np.ptp(part, axis=0))),
                     part_edge_change=float(np.median(np.abs(after / before - 1.0))), part_edges=len(edges))
