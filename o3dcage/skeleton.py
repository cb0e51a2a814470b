"""Curve skeleton from the medial axis: a geodesic level-set (Reeb) graph on the medial balls.

Method, per connected component of the surface:

1. **Surface graph.**  ``cfg.graph_points`` even samples of the surface
   (:func:`o3dcage.sampling.sample_surface_with_faces`, seeded) are joined to
   their ``cfg.neighbors`` nearest neighbours when they lie on the same mesh
   component, closer than ``cfg.link_factor`` times the mean spacing, and
   their normals are less than 120° apart (so the two faces of a thin plate or
   two fingers that nearly touch are not linked through the gap, while sharp
   convex edges are).  Pieces of a component the links leave apart are joined
   by their closest pair, so every surface component is one connected graph.
2. **Level sets.**  Graph-geodesic distance from a root found by a double
   sweep (the sample farthest from the sample farthest from an arbitrary one:
   an extremity such as a foot or a fingertip).  The distance range is cut
   into bands ``cfg.band_width`` wide (unit space); the samples of one band
   split into graph-connected *pieces*; each piece is a node, and pieces in
   consecutive bands that share a graph edge are joined.  This is a discrete
   Reeb graph: a tube gives a chain, a junction of k tubes a node of degree k,
   a handle a cycle, and a sheet (a chair seat, a wing) a curve, because its
   bands are loops around the sheet's rim — sheets collapse to curves.
3. **Placement on the medial axis.**  Every sample takes its nearest medial
   ball centre (medial centres lie on a 1-D or 2-D set, so these queries are
   cheap); a node sits at the mean of its samples' centres, with the median of
   their radii — the medial axis between the two sides of its band.  When the
   mean falls farther than half the radius from every one of those centres
   (a strongly curved band) the node takes the nearest of them instead, so
   nodes always lie inside the shape.
4. **Cleaning**, repeated until nothing changes:
   (a) cycles beyond the surface's genus are contracted, shortest first
   (level sets that split and rejoin around a saddle leave small loops that
   are not handles); (b) two branch nodes joined by a path shorter than their
   larger radius are merged (a junction spread over two bands); (c) leaf
   branches shorter than ``cfg.prune_ratio`` times the radius of the node they
   hang from are removed (bumps, tessellation noise, the root cap of a torus);
   (d) a component left as a single node keeps it.

Branch nodes have degree > 2, leaves degree 1.  The skeleton has exactly one
connected component per surface component.  Same input and ``seed`` give the
same skeleton.
"""
from __future__ import annotations

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components, dijkstra, minimum_spanning_tree
from scipy.spatial import cKDTree

from .config import SamplingConfig, SkeletonConfig
from .errors import StageError
from .records import MedialAxis, Shape, Skeleton
from .sampling import sample_surface_with_faces
from .topology import face_components, undirected_edges


def build_skeleton(medial: MedialAxis, shape: Shape, cfg: SkeletonConfig, seed: int = 0) -> Skeleton:
    """Curve skeleton of ``shape`` placed on ``medial`` (both in unit-sphere space).

    Returns a :class:`Skeleton` with one connected component per surface
    component; raises :class:`StageError` when there are no medial balls.
    """
    if len(medial.centers) == 0:
        raise StageError("skeleton", "no medial balls to build a skeleton from")
    if cfg.band_width <= 0:
        raise StageError("skeleton", f"skeleton.band_width must be > 0, got {cfg.band_width}")
    samples, tri = sample_surface_with_faces(
        shape, SamplingConfig(points=cfg.graph_points, oversample=2, smooth_angle_deg=0.0), seed
    )
    points = np.asarray(samples.points)
    comp = face_components(np.asarray(shape.faces))[tri]
    graph, lengths_edges = _surface_graph(points, np.asarray(samples.normals), comp, cfg)
    distance = _geodesic_from_extremity(graph, comp)

    band = np.floor(distance / cfg.band_width).astype(np.int64)
    e = lengths_edges
    same = band[e[:, 0]] == band[e[:, 1]]
    n = len(points)
    within = coo_matrix((np.ones(int(same.sum())), (e[same, 0], e[same, 1])), shape=(n, n))
    n_pieces, piece = connected_components(within, directed=False)
    cross = e[~same]
    pair = np.sort(np.stack([piece[cross[:, 0]], piece[cross[:, 1]]], axis=1), axis=1)
    pair = np.unique(pair[pair[:, 0] != pair[:, 1]], axis=0)

    nodes, radii = _place_nodes(points, piece, n_pieces, medial)
    skeleton = Skeleton(nodes=nodes, radii=radii, edges=pair)
    genus = _genus(np.asarray(shape.faces))
    return _clean(skeleton, genus, cfg)


# ---------------------------------------------------------------- surface graph
def _surface_graph(
    points: np.ndarray, normals: np.ndarray, comp: np.ndarray, cfg: SkeletonConfig
) -> tuple[object, np.ndarray]:
    """Sparse symmetric graph of the samples and its (e, 2) int64 edges (i < j)."""
    n = len(points)
    tree = cKDTree(points)
    k = min(cfg.neighbors + 1, n)
    dist, idx = tree.query(points, k=k)
    spacing = float(np.median(dist[:, 1])) if k > 1 else 1.0
    rows = np.repeat(np.arange(n), k - 1)
    cols = idx[:, 1:].ravel()
    d = dist[:, 1:].ravel()
    ok = (
        (comp[rows] == comp[cols])
        & (d < cfg.link_factor * spacing)
        & (np.einsum("ij,ij->i", normals[rows], normals[cols]) > -0.5)
    )
    e = np.sort(np.stack([rows[ok], cols[ok]], axis=1), axis=1)
    e = np.unique(e, axis=0)
    e = _join_pieces(points, comp, e)
    w = np.linalg.norm(points[e[:, 0]] - points[e[:, 1]], axis=1) + 1e-12
    graph = coo_matrix((w, (e[:, 0], e[:, 1])), shape=(n, n)).tocsr()
    return graph, e


def _join_pieces(points: np.ndarray, comp: np.ndarray, e: np.ndarray) -> np.ndarray:
    """Add closest-pair edges until each surface component is one graph component."""
    n = len(points)
    for _ in range(n):
        g = coo_matrix((np.ones(len(e)), (e[:, 0], e[:, 1])), shape=(n, n))
        _, part = connected_components(g, directed=False)
        added = []
        for c in np.unique(comp).tolist():
            members = np.flatnonzero(comp == c)
            parts, sizes = np.unique(part[members], return_counts=True)
            if len(parts) < 2:
                continue
            main = parts[int(np.argmax(sizes))]
            inside = members[part[members] == main]
            tree = cKDTree(points[inside])
            for p in parts.tolist():
                if p == main:
                    continue
                others = members[part[members] == p]
                d, j = tree.query(points[others])
                best = int(np.argmin(d))
                added.append((int(others[best]), int(inside[j[best]])))
        if not added:
            return e
        extra = np.sort(np.array(added, dtype=np.int64), axis=1)
        e = np.unique(np.vstack([e, extra]), axis=0)
    return e


def _geodesic_from_extremity(graph: object, comp: np.ndarray) -> np.ndarray:
    """(n,) graph distance from a double-sweep root, per component."""
    distance = np.full(len(comp), np.inf)
    for c in np.unique(comp).tolist():
        members = np.flatnonzero(comp == c)
        start = int(members[0])
        d = dijkstra(graph, directed=False, indices=start)
        far = int(members[np.argmax(np.where(np.isfinite(d[members]), d[members], -1.0))])
        d = dijkstra(graph, directed=False, indices=far)
        root = int(members[np.argmax(np.where(np.isfinite(d[members]), d[members], -1.0))])
        distance[members] = dijkstra(graph, directed=False, indices=root)[members]
    if not np.all(np.isfinite(distance)):
        raise StageError("skeleton", "surface graph does not reach every sample")
    return distance


def _genus(faces: np.ndarray) -> int:
    """Total genus of a closed surface: sum over components of (2 - χ) / 2."""
    edges, _, _ = undirected_edges(faces)
    n_comp = int(face_components(faces).max()) + 1
    chi = len(np.unique(faces)) - len(edges) + len(faces)
    return max(0, (2 * n_comp - chi) // 2)


# ---------------------------------------------------------------- placement
def _place_nodes(
    points: np.ndarray, piece: np.ndarray, n_pieces: int, medial: MedialAxis
) -> tuple[np.ndarray, np.ndarray]:
    """(q, 3) node positions and (q,) radii, one per piece."""
    centres = np.asarray(medial.centers)
    radii = np.asarray(medial.radii)
    _, ball = cKDTree(centres).query(points)
    count = np.bincount(piece, minlength=n_pieces).astype(np.float64)
    mean = np.stack([np.bincount(piece, weights=centres[ball, k], minlength=n_pieces) for k in range(3)], axis=1)
    mean /= np.maximum(count, 1.0)[:, None]
    # median radius per piece
    order = np.lexsort((radii[ball], piece))
    starts = np.searchsorted(piece[order], np.arange(n_pieces))
    ends = np.searchsorted(piece[order], np.arange(n_pieces), side="right")
    node_r = radii[ball[order[(starts + ends - 1) // 2]]]
    # snap means that left the medial axis to the nearest centre of their own piece
    offset = np.linalg.norm(centres[ball] - mean[piece], axis=1)
    nearest = np.full(n_pieces, np.inf)
    np.minimum.at(nearest, piece, offset)
    far = np.flatnonzero(nearest > 0.5 * node_r)
    nodes = mean.copy()
    if len(far):
        is_best = offset == nearest[piece]
        pick = np.full(n_pieces, -1, dtype=np.int64)
        pick[piece[is_best]] = ball[is_best]
        nodes[far] = centres[pick[far]]
        node_r[far] = radii[pick[far]]
    return nodes, node_r


# ---------------------------------------------------------------- cleaning
def _clean(sk: Skeleton, genus: int, cfg: SkeletonConfig) -> Skeleton:
    for _ in range(cfg.max_clean_rounds):
        before = (len(sk.nodes), len(sk.edges))
        sk = _collapse_cycles(sk, genus)
        sk = _merge_branch_nodes(sk)
        sk = _prune_leaves(sk, cfg.prune_ratio)
        if (len(sk.nodes), len(sk.edges)) == before:
            break
    return sk


def _n_components(sk: Skeleton) -> int:
    return int(sk.components().max()) + 1 if len(sk.nodes) else 0


def _collapse_cycles(sk: Skeleton, genus: int) -> Skeleton:
    """Contract the shortest cycle while the cycle rank exceeds the genus."""
    while len(sk.edges) - len(sk.nodes) + _n_components(sk) > genus:
        cycle = _shortest_cycle(sk)
        roots = np.arange(len(sk.nodes))
        roots[cycle] = cycle[0]
        sk = _contract(sk, roots)
    return sk


def _edge_lengths(sk: Skeleton) -> np.ndarray:
    e = sk.edges
    return np.linalg.norm(sk.nodes[e[:, 0]] - sk.nodes[e[:, 1]], axis=1) + 1e-12


def _shortest_cycle(sk: Skeleton) -> np.ndarray:
    """Nodes of the shortest cycle closed by an edge outside a minimum spanning forest."""
    q = len(sk.nodes)
    e = sk.edges.astype(np.int64)
    w = _edge_lengths(sk)
    full = coo_matrix((w, (e[:, 0], e[:, 1])), shape=(q, q)).tocsr()
    forest = minimum_spanning_tree(full).tocoo()
    in_forest = set(zip(np.minimum(forest.row, forest.col).tolist(), np.maximum(forest.row, forest.col).tolist()))
    best_len, best_path = np.inf, None
    for i, (a, b) in enumerate(e.tolist()):
        if (a, b) in in_forest:
            continue
        mask = np.ones(len(e), dtype=bool)
        mask[i] = False
        g = coo_matrix((w[mask], (e[mask, 0], e[mask, 1])), shape=(q, q)).tocsr()
        dist, pred = dijkstra(g, directed=False, indices=a, return_predecessors=True)
        if np.isfinite(dist[b]) and dist[b] + w[i] < best_len:
            path = [b]
            while path[-1] != a:
                path.append(int(pred[path[-1]]))
            best_len, best_path = dist[b] + w[i], np.array(path)
    if best_path is None:
        raise StageError("skeleton", "cycle rank above the genus but no cycle found")
    return best_path


def _contract(sk: Skeleton, roots: np.ndarray) -> Skeleton:
    """Merge nodes sharing a root label: mean position, largest radius; drop self-loops."""
    uniq, label = np.unique(roots, return_inverse=True)
    label = label.ravel()
    k = len(uniq)
    count = np.bincount(label, minlength=k).astype(np.float64)
    nodes = np.stack([np.bincount(label, weights=sk.nodes[:, j], minlength=k) for j in range(3)], axis=1)
    nodes /= count[:, None]
    radii = np.zeros(k)
    np.maximum.at(radii, label, sk.radii)
    e = label[sk.edges]
    e = np.unique(np.sort(e, axis=1), axis=0)
    e = e[e[:, 0] != e[:, 1]]
    return Skeleton(nodes=nodes, radii=radii, edges=e)


def _path_length(nodes: np.ndarray, path: list[int]) -> float:
    p = nodes[path]
    return float(np.linalg.norm(np.diff(p, axis=0), axis=1).sum())


def _merge_branch_nodes(sk: Skeleton) -> Skeleton:
    """Contract paths between two branch nodes shorter than the larger of their radii."""
    deg = sk.degree
    parent = np.arange(len(sk.nodes))

    def find(a: int) -> int:
        while parent[a] != a:
            parent[a] = parent[parent[a]]
            a = int(parent[a])
        return a

    merged = False
    for path in sk.branches():
        a, b = path[0], path[-1]
        if a == b or deg[a] < 3 or deg[b] < 3:
            continue
        if _path_length(sk.nodes, path) < max(sk.radii[a], sk.radii[b]):
            for node in path[1:]:
                parent[find(node)] = find(a)
            merged = True
    if not merged:
        return sk
    return _contract(sk, np.array([find(i) for i in range(len(sk.nodes))]))


def _prune_leaves(sk: Skeleton, ratio: float) -> Skeleton:
    """Remove leaf branches shorter than ``ratio`` × the radius of their branch node."""
    deg = sk.degree
    drop = np.zeros(len(sk.nodes), dtype=bool)
    for path in sk.branches():
        for leaf_end, p in ((path[0], path), (path[-1], path[::-1])):
            attach = p[-1]
            if deg[leaf_end] == 1 and deg[attach] >= 3:
                if _path_length(sk.nodes, p) < ratio * sk.radii[attach]:
                    drop[p[:-1]] = True
                break
    if not np.any(drop):
        return sk
    keep = np.flatnonzero(~drop)
    remap = np.full(len(sk.nodes), -1, dtype=np.int64)
    remap[keep] = np.arange(len(keep))
    e = remap[sk.edges]
    e = e[np.all(e >= 0, axis=1)]
    return Skeleton(nodes=sk.nodes[keep], radii=sk.radii[keep], edges=e)
