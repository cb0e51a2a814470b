"""Which way a joint bends: its skeleton branch gives the distal side, the bone and the axis.

A joint sits on a node of the curve skeleton. Cutting the skeleton graph at
that node leaves one piece per side; the distal side is the lightest piece
(the smallest sum of edge length x mean radius², about its volume), so the
forearm and hand are distal to an elbow and the body is not. The bone points
from the joint along the distal branch, the parent direction along the
heaviest other piece into the joint; both are chords over about two joint
radii of branch (or up to the next branch or leaf node).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from o3dcage.errors import InvalidMeshError
from o3dcage.records import Skeleton

#: a bent joint (bone and parent direction further than this from a straight line, degrees)
#: bends on about its flexion axis
STRAIGHT_DEG = 10.0
#: the bone and parent chords span this multiple of the joint radius along the branch
CHORD_RADII = 2.0
#: the axis a straight joint bends about when no hint is given: +z (the front view's line of sight)
DEFAULT_HINT = (0.0, 0.0, 1.0)


@dataclass(frozen=True, eq=False, slots=True)
class JointBranch:
    """The two sides of a joint on a skeleton.

    node: the joint's skeleton node; center: (3,) float64; radius: float;
    distal_nodes: (k, 3) float64 skeleton nodes of the distal side; other_nodes:
    (o, 3) float64 the rest but the joint's node; bone: (3,) unit, into the
    distal side; parent: (3,) unit direction of the proximal branch into the joint.
    """

    node: int
    center: np.ndarray
    radius: float
    distal_nodes: np.ndarray
    other_nodes: np.ndarray
    bone: np.ndarray
    parent: np.ndarray

    def axis_hint(self, hint: np.ndarray | None = None) -> np.ndarray:
        """(3,) the hint to make perpendicular to the bone: ``hint`` when given, else the
        flexion axis parent x bone of a bent joint, else :data:`DEFAULT_HINT`."""
        if hint is not None:
            return np.asarray(hint, dtype=np.float64).reshape(3)
        flexion = np.cross(self.parent, self.bone)
        if np.linalg.norm(flexion) > np.sin(np.radians(STRAIGHT_DEG)):
            return flexion / np.linalg.norm(flexion)
        return np.array(DEFAULT_HINT)


def _side_labels(skeleton: Skeleton, node: int) -> np.ndarray:
    """(q,) int64 component of every node once ``node`` is cut out (-1 for ``node``)."""
    e = np.asarray(skeleton.edges, dtype=np.int64)
    keep = e[(e[:, 0] != node) & (e[:, 1] != node)]
    q = len(skeleton.nodes)
    graph = coo_matrix((np.ones(len(keep)), (keep[:, 0], keep[:, 1])), shape=(q, q))
    _, labels = connected_components(graph, directed=False)
    labels = labels.astype(np.int64)
    labels[node] = -1
    return labels


def _neighbours(skeleton: Skeleton, node: int) -> np.ndarray:
    """(d,) int64 the nodes joined to ``node`` by an edge."""
    e = np.asarray(skeleton.edges, dtype=np.int64)
    return np.concatenate([e[e[:, 0] == node, 1], e[e[:, 1] == node, 0]])


def _side_weights(skeleton: Skeleton, labels: np.ndarray, node: int) -> dict[int, float]:
    """Sum of edge length x mean radius² per side of ``node`` (the pieces its edges reach;
    an edge from the joint counts for its side; pieces the joint does not touch are no side)."""
    e = np.asarray(skeleton.edges, dtype=np.int64)
    p, r = skeleton.nodes, skeleton.radii
    weight = np.linalg.norm(p[e[:, 0]] - p[e[:, 1]], axis=1) * (0.5 * (r[e[:, 0]] + r[e[:, 1]])) ** 2
    side = np.where(e[:, 0] == node, labels[e[:, 1]], labels[e[:, 0]])
    sides = set(labels[_neighbours(skeleton, node)].tolist())
    out = {s: 0.0 for s in sides}
    for s, w in zip(side.tolist(), weight.tolist()):
        if s in out:
            out[s] += w
    return out


def _chord(skeleton: Skeleton, node: int, first: int, length: float) -> np.ndarray:
    """(3,) unit vector from ``node`` to the point reached by walking from it through its
    neighbour ``first`` along degree-2 nodes for ``length`` (or to a branch / leaf node)."""
    e = np.asarray(skeleton.edges, dtype=np.int64)
    neighbours: dict[int, list[int]] = {}
    for a, b in e.tolist():
        neighbours.setdefault(a, []).append(b)
        neighbours.setdefault(b, []).append(a)
    p = skeleton.nodes
    previous, current, walked = node, first, float(np.linalg.norm(p[first] - p[node]))
    while walked < length and len(neighbours[current]) == 2:
        step = next(k for k in neighbours[current] if k != previous)
        walked += float(np.linalg.norm(p[step] - p[current]))
        previous, current = current, step
    d = p[current] - p[node]
    return d / np.linalg.norm(d)


def joint_branch(skeleton: Skeleton, center: np.ndarray, radius: float) -> JointBranch:
    """The sides of the joint at ``center`` (3,) of ``radius`` on ``skeleton`` (the node nearest to it).

    InvalidMeshError when the node ends a branch (nothing lies beyond it).
    """
    c = np.asarray(center, dtype=np.float64).reshape(3)
    node = int(np.argmin(np.linalg.norm(skeleton.nodes - c, axis=1)))
    labels = _side_labels(skeleton, node)
    weights = _side_weights(skeleton, labels, node)
    if len(weights) < 2:
        raise InvalidMeshError(
            f"the joint at {np.round(c, 6).tolist()} lies on skeleton node {node}, which has "
            f"{len(weights)} side(s): nothing to bend it against", sides=len(weights))
    distal = min(weights, key=weights.get)
    proximal = max(weights, key=weights.get)
    ends = _neighbours(skeleton, node)
    length = CHORD_RADII * float(radius)
    first_distal = int(next(k for k in ends if labels[k] == distal))
    first_proximal = int(next(k for k in ends if labels[k] == proximal))
    others = (labels != distal) & (labels >= 0)  # every other node but the joint's
    return JointBranch(
        node=node, center=c, radius=float(radius),
        distal_nodes=skeleton.nodes[labels == distal], other_nodes=skeleton.nodes[others],
        bone=_chord(skeleton, node, first_distal, length),
        parent=-_chord(skeleton, node, first_proximal, length),
    )
