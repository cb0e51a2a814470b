"""Merge near-duplicate joints and put them on the skeleton, splitting edges.

Given joint spheres (unit space) and a :class:`~o3dcage.records.Skeleton`:

1. **Merge.**  Joints closer than ``merge_distance`` are linked (single
   linkage, a kd-tree pair query) and each linked group becomes one joint at
   the mean centre (radius: mean of the given radii).
2. **Attach.**  Every merged joint is attached to its closest edge (closest
   point over all edge segments; over nodes when there are no edges).  When
   that closest point is an edge's end node shared by several edges, the edge
   pointing most towards the joint is taken (not simply the first one).
3. **Pull or project.**  A joint within ``pull_distance`` of the skeleton keeps
   its own position and the skeleton is pulled through it: the new node sits at
   the joint, not at its foot on the edge (see *Why pull* below).  A joint
   farther away, one whose foot is a leaf tip, and one whose pulled edges would
   leave the shape (the optional ``inside`` test on points along the new edges)
   is projected: its node is its foot on the edge, as with ``pull_distance = 0``.
4. **Snap or split.**  A joint within ``merge_distance`` of an end node of its
   edge takes that node; otherwise the edge is split at the joint's foot
   parameter ``t``: ``(a, b)`` becomes ``(a, new)``, ``(new, b)`` (several
   joints on one edge split it in the order of ``t``), the new node at the
   joint (pulled) or at the foot (projected); its radius is the joint's own
   radius for a pulled node (when known), else interpolated linearly along the edge.
5. **Dedupe.**  Joints that ended on the same node become one.

Contract: the returned joints sit exactly on skeleton nodes (``centers[i] ==
skeleton.nodes[node[i]]``); existing nodes never move, only split edges bend.
A joint's radius is its own when given, the skeleton radius at its node
otherwise.  Nothing is random; output order is by node index.

Why pull.  The joint labels of limbs attached to a body (hips and shoulders of
a quadruped, a chair's leg-seat and back-seat joints, a humanoid's hips) lie
0.04-0.14 (unit space) from the curve skeleton, whose branches cut the corner
through the body's middle; the network predicts them where they are.  Projecting
every joint onto the skeleton (the earlier rule, ``pull_distance = 0``) moved a
fifth of the correct joints beyond the 0.05 matching tolerance (held-out F1 0.85
raw -> 0.66 projected).  Pulling keeps both the joint and the "joints are
skeleton nodes" contract the section stage relies on: the branch bends locally
through the joint, which lies inside the shape (checked when ``inside`` is given).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from o3dcage.errors import StageError
from o3dcage.records import Shape, Skeleton

#: (k, 3) float64 points -> (k,) bool, True inside the shape
InsideTest = Callable[[np.ndarray], np.ndarray]

#: points tested along each pulled edge (both ends included)
EDGE_SAMPLES = 9


@dataclass(frozen=True, slots=True)
class Snapped:
    """Result of :func:`snap_to_skeleton`.

    skeleton: the skeleton with split edges; nodes: (j,) int64 node of each joint;
    centers: (j, 3) float64 (= skeleton.nodes[nodes]); radii: (j,) float64;
    distance: (j,) float64 largest distance a merged joint of each node moved;
    pulled: (j,) bool the node was placed at the joint (not at its foot).
    """

    skeleton: Skeleton
    nodes: np.ndarray
    centers: np.ndarray
    radii: np.ndarray
    distance: np.ndarray
    pulled: np.ndarray


def merge_close(centers: np.ndarray, radii: np.ndarray, distance: float) -> tuple[np.ndarray, np.ndarray]:
    """Single-linkage merge of points closer than ``distance``.

    centers: (j, 3) float64; radii: (j,) float64 (nan = unknown) ->
    ((g, 3) float64 group mean centres, (g,) float64 group mean radii, nan when all unknown),
    groups ordered by their smallest member index.
    """
    centers = np.asarray(centers, dtype=np.float64).reshape(-1, 3)
    radii = np.asarray(radii, dtype=np.float64).reshape(-1)
    j = len(centers)
    if j <= 1 or distance <= 0:
        return centers.copy(), radii.copy()
    pairs = cKDTree(centers).query_pairs(distance, output_type="ndarray")
    graph = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(j, j))
    _, label = connected_components(graph, directed=False)
    # relabel groups by their first member so the output order follows the input
    first = np.full(label.max() + 1, j)
    np.minimum.at(first, label, np.arange(j))
    order = np.argsort(first, kind="stable")
    rank = np.empty_like(order)
    rank[order] = np.arange(len(order))
    group = rank[label]
    g = len(order)
    count = np.bincount(group, minlength=g).astype(np.float64)
    mean = np.column_stack([np.bincount(group, weights=centers[:, a], minlength=g) for a in range(3)]) / count[:, None]
    known = np.isfinite(radii)
    rsum = np.bincount(group[known], weights=radii[known], minlength=g)
    rcnt = np.bincount(group[known], minlength=g)
    rmean = np.divide(rsum, rcnt, out=np.full(g, np.nan), where=rcnt > 0)
    return mean, rmean


def closest_on_edges(points: np.ndarray, nodes: np.ndarray, edges: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Closest point of each query on a set of segments.

    points: (j, 3); nodes: (q, 3); edges: (e, 2) with e >= 1 ->
    ((j,) int64 edge index, (j,) float64 parameter t in [0, 1] from edges[:, 0],
    (j,) float64 distance).  Ties go to the lowest edge index.
    """
    a = nodes[edges[:, 0]]
    d = nodes[edges[:, 1]] - a
    dd = np.einsum("ij,ij->i", d, d)
    rel = points[:, None, :] - a[None, :, :]  # (j, e, 3)
    t = np.einsum("jei,ei->je", rel, d) / np.where(dd > 0, dd, 1.0)[None, :]
    t = np.clip(np.where(dd[None, :] > 0, t, 0.0), 0.0, 1.0)
    foot = a[None, :, :] + t[..., None] * d[None, :, :]
    dist = np.linalg.norm(points[:, None, :] - foot, axis=2)
    best = np.argmin(dist, axis=1)
    rows = np.arange(len(points))
    return best.astype(np.int64), t[rows, best], dist[rows, best]


def attach_edges(points: np.ndarray, nodes: np.ndarray, edges: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`closest_on_edges`, but a foot on an end node shared by several edges
    goes to the incident edge pointing most towards the point.

    points: (j, 3); nodes: (q, 3); edges: (e, 2), e >= 1 -> ((j,) edge, (j,) t, (j,) distance).
    """
    edge, t, dist = closest_on_edges(points, nodes, edges)
    at_end = (t <= 0.0) | (t >= 1.0)
    if not at_end.any():
        return edge, t, dist
    end = np.where(t <= 0.0, edges[edge, 0], edges[edge, 1])
    # every (end node, incident edge) pair, as directions pointing away from the node
    src = np.concatenate([edges[:, 0], edges[:, 1]])
    dst = np.concatenate([edges[:, 1], edges[:, 0]])
    eid = np.concatenate([np.arange(len(edges)), np.arange(len(edges))])
    for k in np.flatnonzero(at_end).tolist():
        inc = np.flatnonzero(src == end[k])
        if len(inc) < 2:
            continue
        away = nodes[dst[inc]] - nodes[end[k]]
        away /= np.maximum(np.linalg.norm(away, axis=1, keepdims=True), 1e-12)
        off = points[k] - nodes[end[k]]
        pick = inc[int(np.argmax(away @ off))]
        e = int(eid[pick])
        edge[k] = e
        t[k] = 0.0 if edges[e, 0] == end[k] else 1.0
    return edge, t, dist


def shape_inside_test(shape: Shape, tolerance: float = 0.0) -> InsideTest:
    """Inside test of a closed unit-space ``shape``: points with signed distance below ``tolerance``
    (i.e. inside, or outside by less than ``tolerance``)."""
    from o3dcage.geometry.distance_scene import distance_scene
    import open3d as o3d

    scene = distance_scene(shape.vertices, shape.faces)

    def inside(points: np.ndarray) -> np.ndarray:
        query = o3d.core.Tensor(np.asarray(points, dtype=np.float32).reshape(-1, 3))
        return scene.compute_signed_distance(query).numpy() < tolerance

    return inside


def _segments_inside(inside: InsideTest, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(k, 3), (k, 3) segment ends -> (k,) bool every sample of the segment is inside."""
    s = np.linspace(0.0, 1.0, EDGE_SAMPLES)
    pts = a[:, None, :] + s[None, :, None] * (b - a)[:, None, :]
    return inside(pts.reshape(-1, 3)).reshape(len(a), EDGE_SAMPLES).all(axis=1)


def snap_to_skeleton(
    skeleton: Skeleton,
    centers: np.ndarray,
    radii: np.ndarray | None,
    merge_distance: float,
    pull_distance: float = 0.0,
    inside: InsideTest | None = None,
) -> Snapped:
    """Merge, attach and snap joints onto ``skeleton`` (see the module docstring).

    centers: (j, 3) float64 unit space; radii: (j,) float64 or None (nan entries
    = take the skeleton radius); pull_distance: joints at most this far from the
    skeleton keep their position (the skeleton bends through them), 0 = project
    every joint; inside: optional (k, 3) -> (k,) bool inside test of the shape
    that pulled edges must pass.  Raises StageError when joints are given but
    the skeleton has no node.
    """
    centers = np.asarray(centers, dtype=np.float64).reshape(-1, 3)
    radii = np.full(len(centers), np.nan) if radii is None else np.asarray(radii, dtype=np.float64).reshape(-1)
    if len(radii) != len(centers):
        raise ValueError(f"{len(centers)} joint centres but {len(radii)} radii")
    if len(centers) == 0:
        empty = np.zeros(0)
        return Snapped(skeleton, np.zeros(0, dtype=np.int64), np.zeros((0, 3)), empty, empty, np.zeros(0, bool))
    nodes = np.array(skeleton.nodes, dtype=np.float64)
    node_r = np.array(skeleton.radii, dtype=np.float64)
    edges = np.array(skeleton.edges, dtype=np.int64).reshape(-1, 2)
    if len(nodes) == 0:
        raise StageError("joints", f"cannot snap {len(centers)} joints: the skeleton has no node")

    merged, merged_r = merge_close(centers, radii, merge_distance)
    if len(edges) == 0:
        dist, node_of = cKDTree(nodes).query(merged, k=1)
        node_of = np.asarray(node_of, dtype=np.int64)
        new_nodes, new_r, new_edges = nodes, node_r, edges
        moved_by = np.asarray(dist, dtype=np.float64).reshape(-1)
        pulled = np.zeros(len(merged), dtype=bool)
    else:
        edge, t, dist = attach_edges(merged, nodes, edges)
        a, b = edges[edge, 0], edges[edge, 1]
        foot = nodes[a] + t[:, None] * (nodes[b] - nodes[a])
        degree = np.bincount(edges.ravel(), minlength=len(nodes))
        end_node = np.where(t <= 0.0, a, np.where(t >= 1.0, b, -1))
        at_leaf = (end_node >= 0) & (degree[np.maximum(end_node, 0)] == 1)
        pulled = (dist <= pull_distance) & (dist > 0.0) & ~at_leaf
        target = np.where(pulled[:, None], merged, foot)
        node_of, new_nodes, new_r, new_edges = _place(
            nodes, node_r, edges, edge, t, target, pulled, merged_r, merge_distance
        )
        if inside is not None and pulled.any():
            # pulled joints whose new edges leave the shape go back to their feet (repeat: neighbours change)
            for _ in range(len(merged)):
                bad = _leaving(inside, new_nodes, new_edges, node_of, pulled, len(nodes))
                if not bad.any():
                    break
                pulled &= ~bad
                target = np.where(pulled[:, None], merged, foot)
                node_of, new_nodes, new_r, new_edges = _place(
                    nodes, node_r, edges, edge, t, target, pulled, merged_r, merge_distance
                )
        moved_by = np.linalg.norm(new_nodes[node_of] - merged, axis=1)
        pulled = pulled & (node_of >= len(nodes))
    out_skeleton = Skeleton(nodes=new_nodes, radii=new_r, edges=new_edges)
    uniq, inverse = np.unique(node_of, return_inverse=True)
    inverse = inverse.ravel()
    known = np.isfinite(merged_r)
    rsum = np.bincount(inverse[known], weights=merged_r[known], minlength=len(uniq))
    rcnt = np.bincount(inverse[known], minlength=len(uniq))
    jr = np.where(rcnt > 0, rsum / np.maximum(rcnt, 1), new_r[uniq])
    moved = np.zeros(len(uniq))
    np.maximum.at(moved, inverse, moved_by)
    any_pulled = np.zeros(len(uniq), dtype=bool)
    np.logical_or.at(any_pulled, inverse, pulled)
    return Snapped(out_skeleton, uniq.astype(np.int64), new_nodes[uniq].copy(), jr, moved, any_pulled)


def _place(
    nodes: np.ndarray,
    node_r: np.ndarray,
    edges: np.ndarray,
    edge: np.ndarray,
    t: np.ndarray,
    target: np.ndarray,
    pulled: np.ndarray,
    joint_r: np.ndarray,
    merge_distance: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Snap each joint (its edge, foot parameter and target position) to an end node or split its edge.

    pulled: (j,) bool the target is the joint itself (such a joint never takes an
    existing node: it gets its own); joint_r: (j,) radius given to a pulled
    joint's new node (nan = interpolate along the edge, as for projected ones).

    Returns ((j,) int64 node of each joint, (q', 3) nodes, (q',) radii, (e', 2) edges).
    """
    a, b = edges[edge, 0], edges[edge, 1]
    to_a = np.linalg.norm(target - nodes[a], axis=1)
    to_b = np.linalg.norm(target - nodes[b], axis=1)
    node_of = np.full(len(target), -1, dtype=np.int64)
    at_a = (to_a <= merge_distance) & (to_a <= to_b) & ~pulled
    at_b = (to_b <= merge_distance) & ~at_a & ~pulled
    node_of[at_a] = a[at_a]
    node_of[at_b] = b[at_b]
    split = np.flatnonzero(node_of < 0)
    add_pos: list[np.ndarray] = []
    add_r: list[float] = []
    keep_edge = np.ones(len(edges), dtype=bool)
    extra_edges: list[tuple[int, int]] = []
    next_id = len(nodes)
    for e in np.unique(edge[split]).tolist():
        on = split[edge[split] == e]
        on = on[np.argsort(t[on], kind="stable")]
        ea, eb = int(edges[e, 0]), int(edges[e, 1])
        chain = [ea]
        for k in on.tolist():
            if chain[-1] != ea and np.linalg.norm(target[k] - add_pos[chain[-1] - len(nodes)]) <= merge_distance:
                node_of[k] = chain[-1]  # two joints very close on one edge: share the node
                continue
            tk = float(t[k])
            add_pos.append(np.array(target[k], dtype=np.float64))
            own = joint_r[k] if pulled[k] else np.nan
            add_r.append(float(own) if np.isfinite(own) else float(node_r[ea] + tk * (node_r[eb] - node_r[ea])))
            node_of[k] = next_id
            chain.append(next_id)
            next_id += 1
        chain.append(eb)
        keep_edge[e] = False
        extra_edges.extend(zip(chain[:-1], chain[1:]))
    new_nodes = np.vstack([nodes] + [p[None, :] for p in add_pos]) if add_pos else nodes
    new_r = np.concatenate([node_r, np.asarray(add_r)]) if add_r else node_r
    new_edges = np.vstack([edges[keep_edge], np.asarray(extra_edges, dtype=np.int64).reshape(-1, 2)])
    return node_of, new_nodes, new_r, new_edges


def _leaving(
    inside: InsideTest, nodes: np.ndarray, edges: np.ndarray, node_of: np.ndarray, pulled: np.ndarray, n_old: int
) -> np.ndarray:
    """(j,) bool: pulled joint ``k`` owns a new node with an incident edge that leaves the shape."""
    new = edges.max(axis=1) >= n_old  # only the edges made by splitting are new
    if not new.any():
        return np.zeros(len(node_of), dtype=bool)
    cand = edges[new]
    ok = _segments_inside(inside, nodes[cand[:, 0]], nodes[cand[:, 1]])
    bad_nodes = np.unique(cand[~ok].ravel())
    return pulled & np.isin(node_of, bad_nodes) & (node_of >= n_old)
