"""Combinatorial facts about triangle meshes, vectorised.

All functions take ``faces`` as (m, 3) integer arrays and return numpy arrays.
"""
from __future__ import annotations

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components


def face_edges(faces: np.ndarray) -> np.ndarray:
    """(m, 3) faces -> (3m, 2) directed edges (a->b, b->c, c->a), face-major."""
    f = np.asarray(faces, dtype=np.int64)
    return np.stack([f, np.roll(f, -1, axis=1)], axis=2).reshape(-1, 2)


def undirected_edges(faces: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Unique undirected edges.

    Returns ``(edges (u, 2) int64 sorted pairs, counts (u,) int64 faces per edge,
    inverse (3m,) int64 edge id of each directed face edge)``.
    """
    directed = face_edges(faces)
    key = np.sort(directed, axis=1)
    n = int(key.max()) + 1 if len(key) else 1
    code = key[:, 0] * n + key[:, 1]  # one int64 per edge: far faster than unique(axis=0)
    uniq, inverse, counts = np.unique(code, return_inverse=True, return_counts=True)
    edges = np.stack([uniq // n, uniq % n], axis=1)
    return edges, counts, inverse.ravel()


def cut_vertex_components(edges: np.ndarray, n_vertices: int, cut: np.ndarray) -> tuple[int, np.ndarray]:
    """Connected components of the vertex graph of ``edges`` (u, 2) int64 sorted
    pairs (as from :func:`undirected_edges`) without the edges in ``cut`` (k, 2)
    (either orientation): ``(count, (n_vertices,) label)``."""
    n = int(n_vertices)
    cut = np.asarray(cut, dtype=np.int64).reshape(-1, 2)
    keys = np.minimum(cut[:, 0], cut[:, 1]) * n + np.maximum(cut[:, 0], cut[:, 1])
    keep = ~np.isin(edges[:, 0] * n + edges[:, 1], keys)
    graph = coo_matrix((np.ones(int(keep.sum())), (edges[keep, 0], edges[keep, 1])), shape=(n, n))
    count, labels = connected_components(graph, directed=False)
    return int(count), labels


def boundary_loops(edges: np.ndarray, counts: np.ndarray) -> int:
    """Number of connected loops formed by boundary edges (edges with one face)."""
    b = edges[counts == 1]
    if len(b) == 0:
        return 0
    nodes, inv = np.unique(b.ravel(), return_inverse=True)
    inv = inv.reshape(-1, 2)
    g = coo_matrix((np.ones(len(inv)), (inv[:, 0], inv[:, 1])), shape=(len(nodes), len(nodes)))
    n, _ = connected_components(g, directed=False)
    return int(n)


def face_components(faces: np.ndarray) -> np.ndarray:
    """(m,) int64 label of the edge-connected component of every face."""
    m = len(faces)
    if m == 0:
        return np.zeros(0, dtype=np.int64)
    _, _, inverse = undirected_edges(faces)
    face_of = np.repeat(np.arange(m), 3)
    # faces sharing an edge id are adjacent: connect each face to its edge node
    g = coo_matrix(
        (np.ones(3 * m), (face_of, m + inverse)), shape=(m + inverse.max() + 1, m + inverse.max() + 1)
    )
    _, labels = connected_components(g, directed=False)
    _, labels = np.unique(labels[:m], return_inverse=True)
    return labels.ravel().astype(np.int64)


def vertex_fans(faces: np.ndarray, n_vertices: int) -> np.ndarray:
    """(n_vertices,) int64 number of separate face fans around each vertex.

    A manifold vertex has one fan; a pinched (non-manifold) vertex has more;
    an unreferenced vertex has zero.  Corners of the same vertex in two faces
    that share an edge through that vertex belong to the same fan.
    """
    f = np.asarray(faces, dtype=np.int64)
    m = len(f)
    if m == 0:
        return np.zeros(n_vertices, dtype=np.int64)
    corner_vertex = f.ravel()  # corner id = 3*face + k
    directed = face_edges(f)  # edge j of face i starts at corner 3i+j, ends at corner 3i+(j+1)%3
    start_corner = np.arange(3 * m)
    end_corner = (np.arange(3 * m) // 3) * 3 + (np.arange(3 * m) % 3 + 1) % 3
    key = np.sort(directed, axis=1)
    order = np.lexsort((key[:, 1], key[:, 0]))
    ks = key[order]
    same = np.all(ks[1:] == ks[:-1], axis=1)
    a_idx, b_idx = order[:-1][same], order[1:][same]  # directed face-edges that share an undirected edge
    rows, cols = [], []
    for ia, ib in ((a_idx, b_idx),):
        # match corners by vertex: the shared edge's endpoints
        for ca in (start_corner[ia], end_corner[ia]):
            for cb in (start_corner[ib], end_corner[ib]):
                match = corner_vertex[ca] == corner_vertex[cb]
                rows.append(ca[match])
                cols.append(cb[match])
    r = np.concatenate(rows) if rows else np.zeros(0, dtype=np.int64)
    c = np.concatenate(cols) if cols else np.zeros(0, dtype=np.int64)
    g = coo_matrix((np.ones(len(r)), (r, c)), shape=(3 * m, 3 * m))
    _, labels = connected_components(g, directed=False)
    pairs = np.unique(np.stack([corner_vertex, labels], axis=1), axis=0)
    return np.bincount(pairs[:, 0], minlength=n_vertices).astype(np.int64)


def orientation_consistent(faces: np.ndarray) -> bool:
    """True when every interior edge is traversed once in each direction."""
    directed = face_edges(faces)
    uniq, counts = np.unique(directed, axis=0, return_counts=True)
    return bool(np.all(counts == 1))
