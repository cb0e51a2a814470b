"""Curve skeleton from the medial axis: a level-set (Reeb) graph placed on medial balls.

Method, per connected component of the surface:

1. **Geodesic field.**  The mesh is midpoint-subdivided until its edges are
   shorter than a third of the band width (bounded in size), and the graph
   distance along mesh edges is computed from a root found by a double sweep
   (the vertex farthest from the vertex farthest from an arbitrary start): the
   root is an extremity (a foot, a finger tip), so it is a genuine leaf.
2. **Bands.**  The distance range is cut into bands of width ``band_width``
   (unit space); the vertices of one band split into edge-connected pieces.
   Each piece is one skeleton node; two pieces in consecutive bands joined by
   a mesh edge are joined by a skeleton edge.  This is a discrete Reeb graph:
   a tube gives a chain, a junction of k tubes a node of degree k, a handle a
   cycle (a genus-g surface gives g independent cycles), and a sheet (a chair
   seat, a wing) gives curves across it, because its bands are loops around
   the sheet.
3. **Placement on the medial axis.**  Each medial ball is attached to the piece
   of the mesh vertex nearest its first contact sample.  A node sits at the mean
   centre of its balls with their median radius, i.e. on the medial axis between
   the two sides of its band; a node whose mean lies outside the shape takes the
   ball centre nearest that mean; a piece without balls (very thin) takes its
   vertex centroid and the distance from there to the surface.
4. **Cleaning.**  A branch node joined to another branch node by a path
   shorter than their larger radius is merged with it (a junction spread over
   two bands); a leaf branch shorter than ``prune_ratio`` times the radius of
   the node it hangs from is removed (bumps, tessellation noise, the root cap
   of a torus); both repeat until nothing changes.

Everything is deterministic (no randomness; ``seed`` is accepted for the
common stage signature).
"""
from __future__ import annotations

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components, dijkstra
from scipy.spatial import cKDTree

from .config import SkeletonConfig
from .errors import StageError
from .records import MedialAxis, Shape, Skeleton
from .topology import face_components, undirected_edges


def build_skeleton(medial: MedialAxis, shape: Shape, cfg: SkeletonConfig, seed: int = 0) -> Skeleton:
    """Curve skeleton of ``shape`` placed on ``medial`` (both unit space).

    Returns a Skeleton with one connected component per surface component.
    """
    if cfg.band_width <= 0:
        raise StageError("skeleton", f"skeleton.band_width must be > 0, got {cfg.band_width}")
    v, f = _refine(np.asarray(shape.vertices), np.asarray(shape.faces, dtype=np.int64), cfg)
    edges, _, _ = undirected_edges(f)
    lengths = np.linalg.norm(v[edges[:, 0]] - v[edges[:, 1]], axis=1)
    n = len(v)
    graph = coo_matrix((lengths, (edges[:, 0], edges[:, 1])), shape=(n, n)).tocsr()
    vertex_comp = _vertex_components(f, n)

    distance = np.full(n, np.inf)
    for c in range(int(vertex_comp.max()) + 1):
        members = np.flatnonzero(vertex_comp == c)
        if len(members) == 0:
            continue
        far = _farthest(graph, int(members[0]), members)
        root = _farthest(graph, far, members)
        distance[members] = dijkstra(graph, directed=False, indices=root)[members]
    if not np.all(np.isfinite(distance)):
        raise StageError("skeleton", "geodesic field did not reach every vertex")

    band = np.floor(distance / cfg.band_width).astype(np.int64)
    # pieces: edge-connected vertices of one band (and one surface component)
    same = band[edges[:, 0]] == band[edges[:, 1]]
    e_same = edges[same]
    g_same = coo_matrix((np.ones(len(e_same)), (e_same[:, 0], e_same[:, 1])), shape=(n, n))
    _, piece = connected_components(g_same, directed=False)
    n_pieces = int(piece.max()) + 1

    cross = edges[~same]
    pa, pb = piece[cross[:, 0]], piece[cross[:, 1]]
    pair = np.unique(np.sort(np.stack([pa, pb], axis=1), axis=1), axis=0)
    pair = pair[pair[:, 0] != pair[:, 1]]

    nodes, radii, has_balls = _place_nodes(v, piece, n_pieces, medial, shape)
    skeleton = _merge_slivers(Skeleton(nodes=nodes, radii=radii, edges=pair), has_balls)
    skeleton = _collapse_spurious_cycles(skeleton, _genus(v, f, edges))
    skeleton = _clean(skeleton, cfg)
    return skeleton


def _merge_slivers(sk: Skeleton, has_balls: np.ndarray) -> Skeleton:
    """Merge each piece that caught no medial ball and is thinner than half its
    thickest neighbour into that neighbour: such pieces are slivers of a band
    cut at a saddle, not parts of the shape."""
    neighbors = sk.neighbors()
    roots = np.arange(len(sk.nodes))
    for i in np.flatnonzero(~has_balls).tolist():
        if not neighbors[i]:
            continue
        best = max(neighbors[i], key=lambda j: (sk.radii[j], -j))
        if sk.radii[i] < 0.5 * sk.radii[best] and has_balls[best]:
            roots[i] = best
    if np.all(roots == np.arange(len(sk.nodes))):
        return sk
    return _contract_into(sk, roots)


def _contract_into(sk: Skeleton, roots: np.ndarray) -> Skeleton:
    """Merge nodes into their root keeping the root's position and radius."""
    uniq, label = np.unique(roots, return_inverse=True)
    label = label.ravel()
    e = label[sk.edges]
    e = np.unique(np.sort(e, axis=1), axis=0)
    e = e[e[:, 0] != e[:, 1]]
    return Skeleton(nodes=sk.nodes[uniq], radii=sk.radii[uniq], edges=e)


def _genus(v: np.ndarray, f: np.ndarray, edges: np.ndarray) -> int:
    """Total genus of a closed surface: sum over components of (2 - χ) / 2."""
    comp = _vertex_components(f, len(v))
    n_comp = int(comp.max()) + 1
    chi = len(np.unique(f)) - len(edges) + len(f)
    return max(0, (2 * n_comp - chi) // 2)


def _cycle_rank(sk: Skeleton) -> int:
    return int(len(sk.edges) - len(sk.nodes) + (sk.components().max() + 1 if len(sk.nodes) else 0))


def _collapse_spurious_cycles(sk: Skeleton, genus: int) -> Skeleton:
    """Contract the shortest cycles until the skeleton has as many as the surface's genus.

    Level sets that briefly split and rejoin near a junction (a saddle of the
    discrete distance) leave small loops that are not handles; they are the
    shortest cycles, and each is merged into one node.
    """
    while _cycle_rank(sk) > genus:
        cycle = _shortest_cycle(sk)
        roots = np.arange(len(sk.nodes))
        roots[cycle] = cycle[0]
        sk = _contract(sk, roots)
    return sk


def _shortest_cycle(sk: Skeleton) -> np.ndarray:
    """Nodes of the shortest fundamental cycle of a shortest-path forest.

    Each edge u-v outside the forest closes a cycle; its length is the shortest
    path u->v avoiding the edge plus the edge. Only those few edges are tried.
    """
    from scipy.sparse.csgraph import minimum_spanning_tree

    q = len(sk.nodes)
    e = sk.edges.astype(np.int64)
    w = np.linalg.norm(sk.nodes[e[:, 0]] - sk.nodes[e[:, 1]], axis=1) + 1e-12
    full = coo_matrix((w, (e[:, 0], e[:, 1])), shape=(q, q)).tocsr()
    tree = minimum_spanning_tree(full).tocoo()
    in_tree = set(zip(np.minimum(tree.row, tree.col).tolist(), np.maximum(tree.row, tree.col).tolist()))
    best = (np.inf, None)
    for i, (a, b) in enumerate(e.tolist()):
        if (min(a, b), max(a, b)) in in_tree:
            continue
        mask = np.ones(len(e), dtype=bool)
        mask[i] = False
        g = coo_matrix((w[mask], (e[mask, 0], e[mask, 1])), shape=(q, q)).tocsr()
        dist, pred = dijkstra(g, directed=False, indices=a, return_predecessors=True)
        if np.isfinite(dist[b]) and dist[b] + w[i] < best[0]:
            path = [b]
            while path[-1] != a:
                path.append(int(pred[path[-1]]))
            best = (dist[b] + w[i], np.array(path))
    if best[1] is None:
        raise StageError("skeleton", "cycle rank above genus but no cycle found")
    return best[1]


def _refine(v: np.ndarray, f: np.ndarray, cfg: SkeletonConfig) -> tuple[np.ndarray, np.ndarray]:
    """Midpoint-subdivide until edges < band_width / 3 (at most ``cfg.max_refined_faces`` faces)."""
    import open3d as o3d

    edges, _, _ = undirected_edges(f)
    longest = float(np.linalg.norm(v[edges[:, 0]] - v[edges[:, 1]], axis=1).max())
    target = cfg.band_width / 3.0
    levels = 0
    while longest / 2**levels > target and len(f) * 4 ** (levels + 1) <= cfg.max_refined_faces:
        levels += 1
    if levels == 0:
        return v, f
    mesh = o3d.geometry.TriangleMesh(
        o3d.utility.Vector3dVector(np.array(v, dtype=np.float64, copy=True)),
        o3d.utility.Vector3iVector(np.array(f, dtype=np.int32, copy=True)),
    )
    mesh = mesh.subdivide_midpoint(number_of_iterations=levels)
    return np.asarray(mesh.vertices, dtype=np.float64), np.asarray(mesh.triangles, dtype=np.int64)


def _vertex_components(f: np.ndarray, n: int) -> np.ndarray:
    labels = face_components(f)
    comp = np.full(n, -1, dtype=np.int64)
    comp[f.ravel()] = np.repeat(labels, 3)
    return comp


def _farthest(graph, start: int, members: np.ndarray) -> int:
    d = dijkstra(graph, directed=False, indices=start)[members]
    d[~np.isfinite(d)] = -1.0
    return int(members[int(np.argmax(d))])


def _place_nodes(
    v: np.ndarray, piece: np.ndarray, n_pieces: int, medial: MedialAxis, shape: Shape
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(q, 3) node positions, (q,) radii and (q,) bool "has medial balls" per piece."""
    import open3d as o3d

    counts_v = np.bincount(piece, minlength=n_pieces).astype(np.float64)
    centroid = np.stack([np.bincount(piece, weights=v[:, k], minlength=n_pieces) for k in range(3)], axis=1)
    centroid /= np.maximum(counts_v, 1.0)[:, None]

    nodes = centroid.copy()
    radii = np.zeros(n_pieces)
    has_balls = np.zeros(n_pieces, dtype=bool)
    scene = _scene(shape)
    if len(medial.centers):
        # a ball's nearest surface point is one of its contacts: it names the ball's piece
        q = o3d.core.Tensor(np.array(medial.centers, dtype=np.float32, copy=True))
        closest = scene.compute_closest_points(q)["points"].numpy().astype(np.float64)
        _, nearest_vertex = cKDTree(v).query(closest)
        ball_piece = piece[nearest_vertex]
        counts_b = np.bincount(ball_piece, minlength=n_pieces).astype(np.float64)
        has_balls = counts_b > 0
        mean = np.stack(
            [np.bincount(ball_piece, weights=medial.centers[:, k], minlength=n_pieces) for k in range(3)], axis=1
        ) / np.maximum(counts_b, 1.0)[:, None]
        nodes[has_balls] = mean[has_balls]
        order = np.lexsort((medial.radii, ball_piece))
        sorted_piece = ball_piece[order]
        starts = np.searchsorted(sorted_piece, np.arange(n_pieces))
        ends = np.searchsorted(sorted_piece, np.arange(n_pieces), side="right")
        mid = (starts + ends - 1) // 2
        ok = ends > starts
        radii[ok] = medial.radii[order][mid[ok]]
    query = o3d.core.Tensor(np.array(nodes, dtype=np.float32, copy=True))
    inside = scene.compute_occupancy(query, nsamples=3).numpy() > 0.5
    outside = np.flatnonzero(~inside & has_balls)
    if len(outside):
        _, idx = cKDTree(medial.centers).query(nodes[outside])
        nodes[outside] = medial.centers[idx]
    missing = ~has_balls
    if np.any(missing):
        query = o3d.core.Tensor(np.array(nodes[missing], dtype=np.float32, copy=True))
        radii[missing] = scene.compute_distance(query).numpy().astype(np.float64)
    radii = np.maximum(radii, 1e-6)
    return nodes, radii, has_balls


def _scene(shape: Shape):  # -> o3d.t.geometry.RaycastingScene
    import open3d as o3d

    scene = o3d.t.geometry.RaycastingScene()
    scene.add_triangles(
        o3d.core.Tensor(np.array(shape.vertices, dtype=np.float32, copy=True)),
        o3d.core.Tensor(np.array(shape.faces, dtype=np.uint32, copy=True)),
    )
    return scene


def _clean(skeleton: Skeleton, cfg: SkeletonConfig) -> Skeleton:
    """Merge close branch nodes and prune short leaf branches until stable."""
    for _ in range(cfg.max_clean_rounds):
        merged = _merge_branch_nodes(skeleton)
        pruned = _prune_leaves(merged, cfg.prune_ratio)
        changed = len(pruned.nodes) != len(skeleton.nodes) or len(pruned.edges) != len(skeleton.edges)
        skeleton = pruned
        if not changed:
            break
    return skeleton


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
            a = parent[a]
        return a

    merged_any = False
    for path in sk.branches():
        a, b = path[0], path[-1]
        if a == b or deg[a] < 3 or deg[b] < 3:
            continue
        if _path_length(sk.nodes, path) < max(sk.radii[a], sk.radii[b]):
            for node in path[1:]:
                parent[find(node)] = find(a)
            merged_any = True
    if not merged_any:
        return sk
    roots = np.array([find(i) for i in range(len(sk.nodes))])
    return _contract(sk, roots)


def _contract(sk: Skeleton, roots: np.ndarray) -> Skeleton:
    """Merge nodes with the same root label: mean position, max radius; drop self-loops."""
    uniq, label = np.unique(roots, return_inverse=True)
    label = label.ravel()
    k = len(uniq)
    counts = np.bincount(label, minlength=k).astype(np.float64)
    nodes = np.stack([np.bincount(label, weights=sk.nodes[:, j], minlength=k) for j in range(3)], axis=1)
    nodes /= counts[:, None]
    radii = np.zeros(k)
    np.maximum.at(radii, label, sk.radii)
    e = label[sk.edges]
    e = np.unique(np.sort(e, axis=1), axis=0)
    e = e[e[:, 0] != e[:, 1]]
    return Skeleton(nodes=nodes, radii=radii, edges=e)


def _prune_leaves(sk: Skeleton, ratio: float) -> Skeleton:
    """Remove leaf branches shorter than ``ratio`` × the radius of their attachment node."""
    deg = sk.degree
    drop = np.zeros(len(sk.nodes), dtype=bool)
    for path in sk.branches():
        a, b = path[0], path[-1]
        for leaf, attach, p in ((a, b, path), (b, a, path[::-1])):
            if deg[leaf] == 1 and deg[attach] >= 3:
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
