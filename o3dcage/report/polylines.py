"""Polylines for plotly's line traces: many lines in one array, a NaN row between them.

plotly draws a ``Scatter3d`` line through its points and leaves a gap at a
NaN row, so a whole wireframe is one trace. :func:`edge_strips` chains the
edges of a mesh into few long strips, each edge once, so a wireframe needs
about one point per edge instead of three (two ends and the gap): the pose
frames of :mod:`o3dcage.report.bend_frames` repeat the cage's edges once per
frame.
"""
from __future__ import annotations

import numpy as np


def polyline_xyz(points: np.ndarray, paths: np.ndarray, closed: bool = False) -> np.ndarray:
    """Points of many polylines in one array, a NaN row after each (plotly draws a gap there).

    points: (p, 3) float64; paths: (l, k) int indices, k points per polyline;
    closed repeats the first point at the end. Returns (l * (k + 1 + closed), 3) float64.
    """
    paths = np.asarray(paths, dtype=np.int64)
    if closed:
        paths = np.concatenate([paths, paths[:, :1]], axis=1)
    xyz = np.asarray(points, dtype=np.float64)[paths]
    gap = np.full((len(paths), 1, 3), np.nan)
    return np.concatenate([xyz, gap], axis=1).reshape(-1, 3)


def edge_strips(edges: np.ndarray) -> np.ndarray:
    """The edges (e, 2) int chained into strips that walk each edge once.

    Returns (q,) int64 vertex indices, the strips one after the other with -1
    after each. A strip starts at a vertex with an odd number of unwalked
    edges while there is one (a walk can only end at such a vertex) and walks
    on until it is stuck, so there are about as many strips as odd vertices / 2.
    """
    e = np.asarray(edges, dtype=np.int64).reshape(-1, 2)
    neighbours: dict[int, list[int]] = {}
    for a, b in e.tolist():
        neighbours.setdefault(a, []).append(b)
        neighbours.setdefault(b, []).append(a)
    left = {v: set(ns) for v, ns in neighbours.items()}
    odd = {v for v, ns in left.items() if len(ns) % 2}
    pending = sorted(left, reverse=True)  # vertices that may still have edges to walk
    out: list[int] = []
    while True:
        while pending and not left[pending[-1]]:
            pending.pop()
        if not pending:
            break
        current = min(odd) if odd else pending[-1]
        out.append(current)
        while left[current]:
            step = min(left[current])
            left[current].discard(step)
            left[step].discard(current)
            odd ^= {current, step}  # a walked edge flips the parity of both its ends
            out.append(step)
            current = step
        out.append(-1)
    return np.asarray(out, dtype=np.int64)


def strips_xyz(points: np.ndarray, strips: np.ndarray) -> np.ndarray:
    """(q, 3) float64: the points of :func:`edge_strips`'s indices (q,), NaN rows at the -1s.

    points: (p, 3) float64."""
    strips = np.asarray(strips, dtype=np.int64)
    xyz = np.asarray(points, dtype=np.float64)[np.maximum(strips, 0)]
    xyz[strips < 0] = np.nan
    return xyz
