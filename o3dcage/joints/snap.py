"""Merge near-duplicate joints and snap them onto the skeleton, splitting edges.

Given joint spheres (unit space) and a :class:`~o3dcage.records.Skeleton`:

1. **Merge.**  Joints closer than ``merge_distance`` are linked (single
   linkage, a kd-tree pair query) and each linked group becomes one joint at
   the mean centre (radius: mean of the given radii).
2. **Project.**  Every merged joint moves to its closest point on the skeleton
   polyline (closest point over all edge segments; over nodes when there are no
   edges).
3. **Snap or split.**  When that point is within ``merge_distance`` of the
   nearer end node of its edge the joint takes that node; otherwise the edge is
   split there: a new node (radius interpolated linearly along the edge)
   replaces the edge ``(a, b)`` by ``(a, new)`` and ``(new, b)``; several joints
   on one edge split it in order along the edge.
4. **Dedupe.**  Joints that ended on the same node become one.

The returned joints sit exactly on skeleton nodes (``centers[i] ==
skeleton.nodes[node[i]]``); a joint's radius is its own when given, the
skeleton radius at its node otherwise.  Nothing is random; output order is by
node index.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from ..errors import StageError
from ..records import Skeleton


@dataclass(frozen=True, slots=True)
class Snapped:
    """Result of :func:`snap_to_skeleton`.

    skeleton: the skeleton with split edges; nodes: (j,) int64 node of each joint;
    centers: (j, 3) float64 (= skeleton.nodes[nodes]); radii: (j,) float64;
    distance: (j,) float64 distance each merged joint moved while snapping.
    """

    skeleton: Skeleton
    nodes: np.ndarray
    centers: np.ndarray
    radii: np.ndarray
    distance: np.ndarray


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


def snap_to_skeleton(
    skeleton: Skeleton, centers: np.ndarray, radii: np.ndarray | None, merge_distance: float
) -> Snapped:
    """Merge, project and snap joints onto ``skeleton`` (see the module docstring).

    centers: (j, 3) float64 unit space; radii: (j,) float64 or None (nan entries
    = take the skeleton radius).  Raises StageError when joints are given but the
    skeleton has no node.
    """
    centers = np.asarray(centers, dtype=np.float64).reshape(-1, 3)
    radii = np.full(len(centers), np.nan) if radii is None else np.asarray(radii, dtype=np.float64).reshape(-1)
    if len(radii) != len(centers):
        raise ValueError(f"{len(centers)} joint centres but {len(radii)} radii")
    if len(centers) == 0:
        empty = np.zeros(0)
        return Snapped(skeleton, np.zeros(0, dtype=np.int64), np.zeros((0, 3)), empty, empty)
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
    else:
        edge, t, dist = closest_on_edges(merged, nodes, edges)
        a, b = edges[edge, 0], edges[edge, 1]
        length = np.linalg.norm(nodes[b] - nodes[a], axis=1)
        # distance along the edge to either end node
        to_a, to_b = t * length, (1.0 - t) * length
        node_of = np.full(len(merged), -1, dtype=np.int64)
        at_a = (to_a <= merge_distance) & (to_a <= to_b)
        at_b = (to_b <= merge_distance) & ~at_a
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
            last_t = -1.0
            for k in on.tolist():
                if chain[-1] != ea and (t[k] - last_t) * length[k] <= merge_distance:
                    node_of[k] = chain[-1]  # two joints very close on one edge: share the node
                    continue
                tk = float(t[k])
                add_pos.append(nodes[ea] + tk * (nodes[eb] - nodes[ea]))
                add_r.append(float(node_r[ea] + tk * (node_r[eb] - node_r[ea])))
                node_of[k] = next_id
                chain.append(next_id)
                next_id += 1
                last_t = tk
            chain.append(eb)
            keep_edge[e] = False
            extra_edges.extend(zip(chain[:-1], chain[1:]))
        new_nodes = np.vstack([nodes] + [p[None, :] for p in add_pos]) if add_pos else nodes
        new_r = np.concatenate([node_r, np.asarray(add_r)]) if add_r else node_r
        new_edges = np.vstack([edges[keep_edge], np.asarray(extra_edges, dtype=np.int64).reshape(-1, 2)])
    out_skeleton = Skeleton(nodes=new_nodes, radii=new_r, edges=new_edges)
    uniq, inverse = np.unique(node_of, return_inverse=True)
    inverse = inverse.ravel()
    known = np.isfinite(merged_r)
    rsum = np.bincount(inverse[known], weights=merged_r[known], minlength=len(uniq))
    rcnt = np.bincount(inverse[known], minlength=len(uniq))
    jr = np.where(rcnt > 0, rsum / np.maximum(rcnt, 1), new_r[uniq])
    moved = np.zeros(len(uniq))
    np.maximum.at(moved, inverse, np.asarray(dist, dtype=np.float64))
    return Snapped(out_skeleton, uniq.astype(np.int64), new_nodes[uniq].copy(), jr, moved)
