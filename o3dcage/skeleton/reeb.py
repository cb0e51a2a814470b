"""Curve skeleton from the medial axis: a geodesic level-set (Reeb) graph on the medial balls.

Method, per connected component of the surface:

1. **Surface graph.**  ``cfg.graph_points`` even samples of the surface
   (:func:`o3dcage.mesh.sampling.sample_surface_with_faces`, seeded) are joined to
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
   are not handles); (b) two branch nodes joined by a path shorter than the sum
   of their radii are merged (one junction spread over several bands); (c) leaf
   branches whose spheres stick out of the ball of the node they hang from by
   less than ``cfg.prune_ratio`` times their own thickness are removed (bumps,
   tessellation noise, the root cap inside a torus), whatever their length;
   (d) a component left as a single node keeps it.  Once this is stable,
   every branch node moves to the largest medial ball overlapping its own
   ball (the core of the junction: a piece centroid leans toward the arms
   that split last) and (a)-(c) run again.
5. **Section radii.**  Cleaning uses the inscribed radii (distance from the
   node to the surface).  The final radius of a node is the
   ``cfg.radius_quantile`` quantile of the distances to the surface samples
   nearest to it (at least the inscribed radius): the tube radius on limbs,
   and on flattened blobs a radius between their half-thickness and
   half-width, so that the union of node spheres follows the shape.

Branch nodes have degree > 2, leaves degree 1.  The skeleton has exactly one
connected component per surface component.  Same input and ``seed`` give the
same skeleton.
"""
from __future__ import annotations

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components, dijkstra, minimum_spanning_tree
from scipy.spatial import cKDTree

from o3dcage.config import SamplingConfig, SkeletonConfig
from o3dcage.errors import StageError
from o3dcage.geometry.raycast import RayScene
from o3dcage.records import MedialAxis, Shape, Skeleton
from o3dcage.mesh.sampling import sample_surface_with_faces
from o3dcage.mesh.topology import face_components, undirected_edges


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
    graph, edges = _surface_graph(points, np.asarray(samples.normals), comp, cfg)
    distance = _geodesic_from_extremity(graph, comp)

    piece, n_pieces, pair = _mapper(distance, edges, cfg.band_width)
    points2 = np.repeat(points, 2, axis=0)
    valid = piece >= 0
    nodes, radii = _place_nodes(points2[valid], piece[valid], n_pieces, medial, shape, points)
    skeleton = Skeleton(nodes=nodes, radii=radii, edges=pair)
    genus = _genus(np.asarray(shape.faces))
    skeleton = _clean(skeleton, genus, cfg, medial)
    return _section_radii(skeleton, points, cfg.radius_quantile)


def _section_radii(sk: Skeleton, surface: np.ndarray, quantile: float) -> Skeleton:
    """Radii that describe each node's cross-section, not only its inscribed ball.

    Every surface sample goes to its nearest node; a node's radius becomes the
    ``quantile`` of its samples' distances (never less than its inscribed
    radius).  On a tube both are the tube's radius; on a flattened blob the
    quantile follows the wider cross-section, as the sphere-union shape of the
    skeleton (CD-Con / HD-Con) needs.  ``quantile <= 0`` keeps the inscribed radii.
    """
    if quantile <= 0.0 or len(sk.nodes) == 0:
        return sk
    d, owner = cKDTree(sk.nodes).query(surface)
    order = np.lexsort((d, owner))
    q = len(sk.nodes)
    starts = np.searchsorted(owner[order], np.arange(q))
    ends = np.searchsorted(owner[order], np.arange(q), side="right")
    has = ends > starts
    pos = starts + np.floor(quantile * np.maximum(ends - starts - 1, 0)).astype(np.int64)
    radii = np.array(sk.radii, copy=True)
    radii[has] = np.maximum(radii[has], d[order][np.minimum(pos[has], len(d) - 1)])
    return Skeleton(nodes=sk.nodes, radii=radii, edges=sk.edges)


def _mapper(distance: np.ndarray, edges: np.ndarray, width: float) -> tuple[np.ndarray, int, np.ndarray]:
    """Level-set pieces over half-overlapping intervals (the Mapper construction).

    Interval ``b`` covers distances ``[b w, (b + 2) w)``; every sample lies in
    two intervals.  A piece is a connected component of the samples of one
    interval (graph edges with both ends in it); pieces of consecutive
    intervals that share a sample are joined.  The overlap keeps a piece
    connected even where a band is only a few samples wide.
    Returns ((2n,) int64 piece of copy ``2i + s`` of sample ``i`` in interval
    ``band_i - 1 + s`` (-1 where that interval does not exist), number of
    pieces, (e, 2) int64 piece adjacency).
    """
    n = len(distance)
    band = np.floor(distance / width).astype(np.int64)
    a, b = edges[:, 0], edges[:, 1]
    lo = np.where(band[a] <= band[b], a, b)
    hi = np.where(band[a] <= band[b], b, a)
    step = band[hi] - band[lo]
    flat = step == 0
    up = step == 1
    # copy 0 of a sample is its interval band-1, copy 1 its interval band
    la = np.concatenate([2 * lo[flat], 2 * lo[flat] + 1, 2 * lo[up] + 1])
    lb = np.concatenate([2 * hi[flat], 2 * hi[flat] + 1, 2 * hi[up]])
    exists = np.ones(2 * n, dtype=bool)
    exists[0::2] = band >= 1
    keep = exists[la] & exists[lb]
    lifted = coo_matrix((np.ones(int(keep.sum())), (la[keep], lb[keep])), shape=(2 * n, 2 * n))
    _, label = connected_components(lifted, directed=False)
    label = np.where(exists, label, -1)
    used, piece = np.unique(label[exists], return_inverse=True)
    out = np.full(2 * n, -1, dtype=np.int64)
    out[exists] = piece.ravel()
    both = np.flatnonzero(band >= 1)
    pair = np.stack([out[2 * both], out[2 * both + 1]], axis=1)
    pair = _unique_pairs(pair[pair[:, 0] != pair[:, 1]], max(len(used), 1))
    return out, len(used), pair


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
    e = _unique_pairs(np.stack([rows[ok], cols[ok]], axis=1), n)
    e = _join_pieces(points, comp, e)
    w = np.linalg.norm(points[e[:, 0]] - points[e[:, 1]], axis=1) + 1e-12
    graph = coo_matrix((w, (e[:, 0], e[:, 1])), shape=(n, n)).tocsr()
    return graph, e


def _unique_pairs(pairs: np.ndarray, n: int) -> np.ndarray:
    """(e, 2) int64 unique undirected pairs (i < j) of ``pairs`` (k, 2) over n items."""
    lo = np.minimum(pairs[:, 0], pairs[:, 1]).astype(np.int64)
    hi = np.maximum(pairs[:, 0], pairs[:, 1]).astype(np.int64)
    code = np.unique(lo * n + hi)
    return np.stack([code // n, code % n], axis=1)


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
        e = _unique_pairs(np.vstack([e, np.array(added, dtype=np.int64)]), n)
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
#: medial balls used to place nodes (an even subset of them beyond this)
_MAX_PLACEMENT_BALLS = 8000


def _place_nodes(
    points: np.ndarray,
    piece: np.ndarray,
    n_pieces: int,
    medial: MedialAxis,
    shape: Shape,
    surface: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """(q, 3) node positions and (q,) radii, one per piece.

    points: (s, 3) samples (with repeats) and piece: (s,) their piece; surface:
    (n, 3) the graph samples, used for distances to the surface.
    A node sits at the centroid of its piece — the centre of a level-set loop,
    on the axis of a tube — unless that centroid is outside the shape or much
    closer to the surface than the piece's medial balls, in which case it
    takes the mean of the medial centres nearest to the piece's samples (or
    the nearest such centre).  Its radius is its distance to the surface.
    """
    centres = np.asarray(medial.centers)
    radii = np.asarray(medial.radii)
    if len(centres) > _MAX_PLACEMENT_BALLS:
        # an even stride keeps the medial axis' shape; queries to a dense axis
        # (a long cylinder's) are slow and gain nothing
        keep = np.linspace(0, len(centres) - 1, _MAX_PLACEMENT_BALLS).astype(np.int64)
        centres, radii = centres[keep], radii[keep]
    _, ball = cKDTree(centres).query(points)
    count = np.maximum(np.bincount(piece, minlength=n_pieces).astype(np.float64), 1.0)[:, None]

    def per_piece_mean(values: np.ndarray) -> np.ndarray:
        return np.stack([np.bincount(piece, weights=values[:, k], minlength=n_pieces) for k in range(3)], axis=1) / count

    centroid = per_piece_mean(points)
    medial_mean = per_piece_mean(centres[ball])
    # median radius of the piece's balls
    order = np.lexsort((radii[ball], piece))
    starts = np.searchsorted(piece[order], np.arange(n_pieces))
    ends = np.searchsorted(piece[order], np.arange(n_pieces), side="right")
    ball_r = radii[ball[order[(starts + ends - 1) // 2]]]

    surface_tree = cKDTree(surface)
    d_centroid, _ = surface_tree.query(centroid)
    inside = _inside(shape, centroid)
    use_centroid = inside & (d_centroid >= 0.5 * ball_r)
    nodes = np.where(use_centroid[:, None], centroid, medial_mean)
    # medial means that left the medial axis take the nearest centre of their own piece
    offset = np.linalg.norm(centres[ball] - nodes[piece], axis=1)
    nearest = np.full(n_pieces, np.inf)
    np.minimum.at(nearest, piece, offset)
    far = np.flatnonzero(~use_centroid & (nearest > 0.5 * ball_r))
    if len(far):
        is_best = offset == nearest[piece]
        pick = np.full(n_pieces, -1, dtype=np.int64)
        pick[piece[is_best]] = ball[is_best]
        nodes[far] = centres[pick[far]]
    node_r, _ = surface_tree.query(nodes)
    return nodes, np.maximum(node_r, 1e-6)


def _inside(shape: Shape, x: np.ndarray) -> np.ndarray:
    """(k,) bool — majority of three axis rays from ``x`` leave the solid through a back face."""
    scene = RayScene(shape.vertices, shape.faces)
    votes = np.zeros(len(x), dtype=np.int64)
    for direction in ((0.57735, 0.57735, 0.57735), (-0.8, 0.6, 0.0), (0.0, -0.6, -0.8)):
        d = np.broadcast_to(np.asarray(direction, dtype=np.float64), x.shape)
        hits = scene.first_hits(x, d / np.linalg.norm(d, axis=1, keepdims=True))
        votes += (hits.hit & hits.backface).astype(np.int64)
    return votes >= 2


# ---------------------------------------------------------------- cleaning
def _clean(sk: Skeleton, genus: int, cfg: SkeletonConfig, medial: MedialAxis) -> Skeleton:
    """Cycle collapse, junction merging and leaf pruning until stable; junctions are
    centred once in between, then merging and pruning run again."""
    centres, radii = np.asarray(medial.centers), np.asarray(medial.radii)
    for centre in (False, True):
        if centre:
            sk = _centre_junctions(sk, centres, radii)
        for _ in range(cfg.max_clean_rounds):
            before = (len(sk.nodes), len(sk.edges))
            sk = _collapse_cycles(sk, genus)
            sk = _merge_branch_nodes(sk)
            sk = _prune_leaves(sk, cfg.prune_ratio)
            if (len(sk.nodes), len(sk.edges)) == before:
                break
    return sk


def _centre_junctions(sk: Skeleton, centres: np.ndarray, radii: np.ndarray) -> Skeleton:
    """Move every branch node to the largest medial ball that overlaps its own ball.

    A junction piece's centroid leans toward the arms that split last; the
    largest ball of the junction is its core, the point the arms and the
    pruning test refer to.
    """
    branch = sk.branch_nodes
    if len(branch) == 0:
        return sk
    nodes = np.array(sk.nodes, copy=True)
    node_r = np.array(sk.radii, copy=True)
    reach = sk.radii[branch] + float(radii.max())
    for i, near in zip(branch.tolist(), cKDTree(centres).query_ball_point(sk.nodes[branch], reach)):
        if not near:
            continue
        near = np.asarray(near)
        near = near[np.linalg.norm(centres[near] - sk.nodes[i], axis=1) < sk.radii[i] + radii[near]]
        if len(near):
            best = near[int(np.argmax(radii[near]))]
            if radii[best] > node_r[i]:
                nodes[i], node_r[i] = centres[best], radii[best]
    return Skeleton(nodes=nodes, radii=node_r, edges=sk.edges)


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
    """Contract paths between two branch nodes whose inscribed balls overlap along the path.

    (path length below the sum of their radii: one junction split over
    consecutive level sets)."""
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
        if _path_length(sk.nodes, path) < sk.radii[a] + sk.radii[b]:
            for node in path[1:]:
                parent[find(node)] = find(a)
            merged = True
    if not merged:
        return sk
    return _contract(sk, np.array([find(i) for i in range(len(sk.nodes))]))


def _prune_leaves(sk: Skeleton, ratio: float) -> Skeleton:
    """Remove leaf branches that do not stick out of their branch node's ball.

    A leaf branch (leaf ... branch node ``a``) is kept when its spheres reach
    beyond the ball of ``a`` by at least ``ratio`` times the branch's own
    thickness: ``max_i(|n_i - a| + r_i) - r_a >= ratio · max_i r_i``.  Limbs
    pass whatever their length (a pig's short legs stick out of its body);
    bumps, tessellation noise and the root cap inside a torus do not.
    """
    deg = sk.degree
    drop = np.zeros(len(sk.nodes), dtype=bool)
    for path in sk.branches():
        for leaf_end, p in ((path[0], path), (path[-1], path[::-1])):
            attach = p[-1]
            if deg[leaf_end] == 1 and deg[attach] >= 3:
                own = np.asarray(p[:-1])
                reach = np.linalg.norm(sk.nodes[own] - sk.nodes[attach], axis=1) + sk.radii[own]
                if reach.max() - sk.radii[attach] < ratio * sk.radii[own].max():
                    drop[own] = True
                break
    if not np.any(drop):
        return sk
    keep = np.flatnonzero(~drop)
    remap = np.full(len(sk.nodes), -1, dtype=np.int64)
    remap[keep] = np.arange(len(keep))
    e = remap[sk.edges]
    e = e[np.all(e >= 0, axis=1)]
    return Skeleton(nodes=sk.nodes[keep], radii=sk.radii[keep], edges=e)
