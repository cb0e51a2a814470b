"""Vertex welding: which vertices of a mesh become one.

"Weld" names the two vertex merges of the package; the two unions of solids
carry other names:

- :func:`snap_vertex_map` (mesh loading, ``input.weld_tolerance``): vertices on
  the same grid cell of side ``tol`` (or equal, for ``tol = 0``) merge into the
  first of them; not transitive across cells;
- :func:`vertex_clusters` (cage cleaning, :func:`o3dcage.inflate.clean.weld_close_vertices`):
  vertices closer than ``tol``, transitively, form a cluster (merged into its mean there);
- :func:`o3dcage.inflate.parts.unite_pieces`: the boolean union of the inflated convex pieces;
- :func:`o3dcage.coarse.glue.glue_parts`: coarse parts joined along their shared quads.
"""
from __future__ import annotations

import numpy as np


def snap_vertex_map(vertices: np.ndarray, tol: float) -> tuple[np.ndarray, np.ndarray]:
    """((k,) int64 index of the first vertex of each merged group, (n,) int64 group of
    every vertex) for vertices (n, 3) float64 snapped to a grid of side ``tol``
    (``tol <= 0``: only equal vertices merge)."""
    key = np.round(vertices / tol).astype(np.int64) if tol > 0 else vertices
    _, first, inverse = np.unique(key, axis=0, return_index=True, return_inverse=True)
    return first, inverse.ravel()


def vertex_clusters(vertices: np.ndarray, tolerance: float) -> np.ndarray:
    """(c,) int64 cluster id per vertex: vertices closer than ``tolerance``
    (transitively) share a cluster; ids are 0..k-1 in order of first vertex."""
    from scipy.sparse import coo_matrix as _coo
    from scipy.sparse.csgraph import connected_components
    from scipy.spatial import cKDTree

    v = np.asarray(vertices, dtype=np.float64)
    if tolerance <= 0 or len(v) < 2:
        return np.arange(len(v), dtype=np.int64)
    pairs = cKDTree(v).query_pairs(float(tolerance), output_type="ndarray")
    g = _coo((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(len(v), len(v)))
    _, labels = connected_components(g, directed=False)
    _, first = np.unique(labels, return_index=True)
    rank = np.empty(len(first), dtype=np.int64)
    rank[np.argsort(first)] = np.arange(len(first))
    return rank[labels]
