"""The compiled (numba) kernels, loaded before the timed stages.

numba compiles a kernel on its first call and keeps the machine code in its
on-disk cache (``__pycache__`` beside the module, or ``NUMBA_CACHE_DIR``), so
the first run of an install compiles (a few seconds per kernel), every later
process only loads (~0.3 s in all, most of it numba's own start-up).
:func:`load_kernels` calls each kernel once on a tiny input (the slicing one
also on read-only faces, as a Shape holds them: numba compiles each argument
type apart) so that this cost is the pipeline's ``kernels`` stage instead of
hiding in whichever stage happens to call a kernel first.
"""
from __future__ import annotations

import time

import numpy as np


def load_kernels() -> float:
    """Compile or load every compiled kernel of the package; returns the seconds it took."""
    from o3dcage.geometry.box_pairs import overlapping_pairs
    from o3dcage.inflate.solve import incident_table
    from o3dcage.geometry.cell_grid import CellGrid
    from o3dcage.coarse.collapse import _clear_of_others, _Fans
    from o3dcage.inflate.decimate import (
        _lp_refine,
        apply_collapses,
        collapse_candidates,
        face_normals,
        independent_collapses,
    )
    from o3dcage.geometry.intersect import triangle_pairs_intersect
    from o3dcage.geometry.slicing import plane_loops
    from o3dcage.mesh.topology import undirected_edges
    from o3dcage.geometry.tridist import point_triangle_distance, point_triangle_pairs

    start = time.perf_counter()
    # an octahedron: every vertex of degree 4
    v = np.array([[1.0, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]])
    f = np.array([[0, 2, 4], [2, 1, 4], [1, 3, 4], [3, 0, 4], [2, 0, 5], [1, 2, 5], [3, 1, 5], [0, 3, 5]])
    tri = v[f]
    triangle_pairs_intersect(tri[:4], tri[4:], 1e-9)
    point_triangle_distance(v, tri)
    point_triangle_pairs(v[:2], tri[:2])
    lo, hi = tri.min(axis=1), tri.max(axis=1)
    hi[0] += 100.0  # one long box: the range kernel too
    overlapping_pairs(lo, hi)
    overlapping_pairs(lo, hi, np.arange(len(lo)) == 0)  # few marked: the marked-boxes grid
    CellGrid(v, 4).touched(lo[:2], hi[:2])
    CellGrid(v, 4).box_max(lo[:2], hi[:2], np.ones(2))
    grid = CellGrid(v, 4)
    grid.items_meeting(grid.cell_of(tri.mean(axis=1)), lo, hi, lo[:2], hi[:2], 1.0)
    plane_loops(v, f, np.zeros(3), np.array([0.0, 0.0, 1.0]))
    frozen = f.copy()
    frozen.setflags(write=False)  # a Shape's faces are read-only: numba compiles that type apart
    plane_loops(v, frozen, np.zeros(3), np.array([0.0, 0.0, 1.0]))
    table = incident_table(f, len(v))
    normals, _ = face_normals(v, f)
    edges, _, _ = undirected_edges(f)
    pos, cost = collapse_candidates(v, f, edges, table, normals, 0.0)
    _lp_refine(v, f, edges, table, normals, 0.0, pos, cost)
    _clear_of_others(v, f, np.ones(len(f), dtype=bool), _Fans(v, f), 0, 2, 1e-9)
    chosen = independent_collapses(np.argsort(cost, kind="stable"), edges, f, table, 2)
    apply_collapses(f, v, edges[chosen], pos[chosen], table)
    return time.perf_counter() - start
