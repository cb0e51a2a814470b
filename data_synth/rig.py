"""A small articulated rig: a tree of skeleton nodes carrying primitives.

A family generator places nodes (with a parent each), hangs capsules between
nodes and other solids on nodes, labels some nodes as joints, then poses the
rig (``bend`` rotates the whole distal subtree about a joint, ``transform``
moves everything) and finally ``build`` unions the primitives into one closed
mesh with exact labels.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from o3dcage.geometry.manifold_ops import status_name

from .labels import SynthShape
from .primitives import Capsule, Primitive, build_solids, close_pairs, union_solids


class PoseError(ValueError):
    """A posed rig whose parts collide or whose union is not one genus-0 solid."""


def rotation_about(axis: np.ndarray, angle: float) -> np.ndarray:
    """(3, 3) float64 rotation by ``angle`` radians about ``axis`` (Rodrigues)."""
    a = np.asarray(axis, dtype=np.float64)
    a = a / np.linalg.norm(a)
    k = np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])
    return np.eye(3) + np.sin(angle) * k + (1.0 - np.cos(angle)) * (k @ k)


def random_rotation(rng: np.random.Generator) -> np.ndarray:
    """(3, 3) float64 uniformly random rotation (unit quaternion from a Gaussian)."""
    q = rng.normal(size=4)
    q /= np.linalg.norm(q)
    w, x, y, z = q
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def perpendicular(direction: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """(3,) unit vector perpendicular to ``direction``, uniformly random around it."""
    d = np.asarray(direction, dtype=np.float64)
    d = d / np.linalg.norm(d)
    helper = np.array([1.0, 0.0, 0.0]) if abs(d[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    u = np.cross(d, helper)
    u /= np.linalg.norm(u)
    w = np.cross(d, u)
    t = rng.uniform(0.0, 2.0 * np.pi)
    return np.cos(t) * u + np.sin(t) * w


@dataclass(frozen=True, slots=True)
class _Limb:
    name: str
    i: int
    j: int
    ri: float
    rj: float


@dataclass(frozen=True, slots=True)
class _Solid:
    name: str
    prim: Primitive
    owner: int


class Rig:
    """Mutable builder of one articulated shape (used inside a generator only)."""

    def __init__(self) -> None:
        self._pos: list[np.ndarray] = []
        self._parent: list[int] = []
        self._radius: list[float] = []
        self._names: list[str] = []
        self._limbs: list[_Limb] = []
        self._solids: list[_Solid] = []
        self._parts: list[tuple[str, int]] = []  # (kind, index) in part order
        self._joints: list[tuple[str, str, int, float]] = []

    # -- construction -------------------------------------------------------
    def node(self, name: str, pos: np.ndarray, parent: int | None, radius: float) -> int:
        """Add a skeleton node; returns its index. ``parent`` None makes a root."""
        self._pos.append(np.asarray(pos, dtype=np.float64).reshape(3).copy())
        self._parent.append(-1 if parent is None else int(parent))
        self._radius.append(float(radius))
        self._names.append(name)
        return len(self._pos) - 1

    def limb(self, name: str, i: int, j: int, ri: float | None = None, rj: float | None = None) -> None:
        """Capsule from node ``i`` to node ``j`` (radii default to the nodes' radii)."""
        ri = self._radius[i] if ri is None else float(ri)
        rj = self._radius[j] if rj is None else float(rj)
        self._parts.append(("limb", len(self._limbs)))
        self._limbs.append(_Limb(name, i, j, ri, rj))

    def solid(self, name: str, prim: Primitive, owner: int) -> None:
        """A solid that moves with node ``owner``."""
        self._parts.append(("solid", len(self._solids)))
        self._solids.append(_Solid(name, prim, int(owner)))

    def joint(self, name: str, kind: str, node: int, radius: float | None = None) -> None:
        """Label node ``node`` as a joint of type ``kind`` (radius defaults to the node's)."""
        self._joints.append((name, kind, int(node), self._radius[node] if radius is None else float(radius)))

    # -- queries -------------------------------------------------------------
    def pos(self, i: int) -> np.ndarray:
        return self._pos[i].copy()

    def name(self, i: int) -> str:
        return self._names[i]

    def index(self, name: str) -> int:
        return self._names.index(name)

    def subtree(self, i: int) -> list[int]:
        """Nodes strictly below ``i`` (descendants)."""
        children: dict[int, list[int]] = {}
        for k, p in enumerate(self._parent):
            children.setdefault(p, []).append(k)
        out, stack = [], list(children.get(i, []))
        while stack:
            k = stack.pop()
            out.append(k)
            stack.extend(children.get(k, []))
        return sorted(out)

    # -- posing --------------------------------------------------------------
    def bend(self, i: int, axis: np.ndarray, angle: float) -> None:
        """Rotate every descendant of node ``i`` (and the solids they own) about node ``i``."""
        rot = rotation_about(axis, angle)
        c = self._pos[i]
        moved = set(self.subtree(i))
        for k in moved:
            self._pos[k] = c + rot @ (self._pos[k] - c)
        t = c - rot @ c
        self._solids = [
            _Solid(s.name, s.prim.transformed(rot, t), s.owner) if s.owner in moved else s for s in self._solids
        ]

    def transform(self, rotation: np.ndarray, translation: np.ndarray | None = None) -> None:
        """Apply x -> rotation @ x + translation to the whole rig."""
        t = np.zeros(3) if translation is None else np.asarray(translation, dtype=np.float64)
        self._pos = [rotation @ p + t for p in self._pos]
        self._solids = [_Solid(s.name, s.prim.transformed(rotation, t), s.owner) for s in self._solids]

    def scale(self, factor: float) -> None:
        """Uniform scaling about the origin (positions, radii and solids)."""
        f = float(factor)
        self._pos = [p * f for p in self._pos]
        self._radius = [r * f for r in self._radius]
        self._limbs = [_Limb(lb.name, lb.i, lb.j, lb.ri * f, lb.rj * f) for lb in self._limbs]
        self._solids = [_Solid(s.name, s.prim.scaled(f), s.owner) for s in self._solids]
        self._joints = [(n, t, k, r * f) for n, t, k, r in self._joints]

    def flex(self, i: int, axis: np.ndarray, angle: float, toward: np.ndarray) -> None:
        """Bend at node ``i`` by ``|angle|`` about ``axis``, in the sense that moves
        its first child toward the direction ``toward``."""
        kids = [k for k, p in enumerate(self._parent) if p == i]
        if not kids or angle == 0.0:
            return
        c, x = self._pos[i], self._pos[kids[0]]
        moved = rotation_about(axis, abs(angle)) @ (x - c) - (x - c)
        sign = 1.0 if float(np.dot(moved, toward)) >= 0.0 else -1.0
        self.bend(i, axis, sign * abs(angle))

    # -- output --------------------------------------------------------------
    def primitives(self) -> list[tuple[str, Primitive]]:
        """(name, primitive) of every part, in part order."""
        out: list[tuple[str, Primitive]] = []
        for kind, k in self._parts:
            if kind == "limb":
                lb = self._limbs[k]
                out.append((lb.name, Capsule(self._pos[lb.i].copy(), self._pos[lb.j].copy(), lb.ri, lb.rj)))
            else:
                s = self._solids[k]
                out.append((s.name, s.prim))
        return out

    def skeleton(self, spacing: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Tree edges subdivided so no edge is longer than ``spacing``.

        Returns ``(nodes (q, 3) float64, radii (q,) float64, edges (e, 2) int32)``;
        the rig's own nodes come first, in order, so joint node indices stay valid.
        """
        nodes = [p.copy() for p in self._pos]
        radii = list(self._radius)
        edges: list[tuple[int, int]] = []
        for j, i in enumerate(self._parent):
            if i < 0:
                continue
            a, b = self._pos[i], self._pos[j]
            pieces = max(1, int(np.ceil(np.linalg.norm(b - a) / spacing))) if spacing > 0 else 1
            prev = i
            for s in range(1, pieces):
                t = s / pieces
                nodes.append(a + t * (b - a))
                radii.append((1 - t) * self._radius[i] + t * self._radius[j])
                edges.append((prev, len(nodes) - 1))
                prev = len(nodes) - 1
            edges.append((prev, j))
        return np.array(nodes), np.array(radii), np.array(edges, dtype=np.int32).reshape(-1, 2)

    def part_anchors(self) -> list[set[int]]:
        """Nodes each part hangs on: a limb its two nodes, a solid its owner and the owner's parent."""
        out: list[set[int]] = []
        for kind, k in self._parts:
            if kind == "limb":
                out.append({self._limbs[k].i, self._limbs[k].j})
            else:
                o = self._solids[k].owner
                out.append({o} | ({self._parent[o]} if self._parent[o] >= 0 else set()))
        return out

    def non_adjacent_pairs(self) -> list[tuple[int, int]]:
        """Part pairs that must stay apart: no shared node and no parent-child node pair."""
        anchors = self.part_anchors()
        near = [a | {self._parent[n] for n in a if self._parent[n] >= 0} for a in anchors]
        pairs = []
        for i in range(len(anchors)):
            for j in range(i + 1, len(anchors)):
                if not (anchors[i] & near[j] or anchors[j] & near[i]):
                    pairs.append((i, j))
        return pairs

    def bone_length(self) -> float:
        """Sum of the tree's edge lengths (invariant under bends and rotations)."""
        return float(sum(np.linalg.norm(self._pos[j] - self._pos[i]) for j, i in enumerate(self._parent) if i >= 0))

    def extent(self) -> float:
        """Diagonal of the bounding box of the nodes."""
        p = np.array(self._pos)
        return float(np.linalg.norm(p.max(axis=0) - p.min(axis=0)))

    def build(
        self,
        name: str,
        family: str,
        seed: int,
        segments: int = 32,
        spacing: float = 0.0,
        margin: float | None = None,
    ) -> SynthShape:
        """Union the parts into one mesh and attach the labels.

        ``margin`` (absolute; default 0.005 x the node extent): parts that are not
        neighbours in the rig must stay at least this far apart, else PoseError.
        PoseError also when the union is not one closed genus-0 surface.
        """
        named = self.primitives()
        solids = build_solids([p for _, p in named], segments)
        gap = 0.005 * self.extent() if margin is None else float(margin)
        hits = close_pairs(solids, self.non_adjacent_pairs(), gap)
        if hits:
            i, j, g = hits[0]
            raise PoseError(f"{name}: parts {named[i][0]} and {named[j][0]} are {g:.4g} apart (< {gap:.4g})")
        vertices, faces, face_part, merged = union_solids(solids)
        status = status_name(merged)
        comps = len(merged.decompose()) if status == "NoError" else 0
        genus = merged.genus() if status == "NoError" else None
        if status != "NoError" or comps != 1 or genus != 0:
            raise PoseError(f"{name}: union has status {status}, {comps} components, genus {genus}")
        nodes, radii, edges = self.skeleton(spacing)
        return SynthShape(
            name=name,
            vertices=vertices,
            faces=faces,
            joints=np.array([self._pos[k] for _, _, k, _ in self._joints]).reshape(-1, 3),
            joint_radii=np.array([r for *_, r in self._joints]),
            joint_names=tuple(n for n, _, _, _ in self._joints),
            joint_types=tuple(t for _, t, _, _ in self._joints),
            joint_nodes=np.array([k for _, _, k, _ in self._joints], dtype=np.int32),
            skeleton_nodes=nodes,
            skeleton_radii=radii,
            skeleton_edges=edges,
            face_part=face_part,
            part_names=tuple(n for n, _ in named),
            family=family,
            seed=int(seed),
        )
