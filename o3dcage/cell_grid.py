"""A uniform grid over a fixed point set, for picking the points near a few boxes.

The local tests of the mesh collapses ask, per round, which mesh points and
edges lie near the stars that changed.  Testing every mesh point each round
costs a ray query per point; the grid marks the cells the boxes touch (a 3-D
difference array: eight ±1 updates per box, then three cumulative sums) and
looks each point's precomputed cell up — a superset of the points in the
boxes, found in a few milliseconds.
"""
from __future__ import annotations

import numpy as np


class CellGrid:
    """``cells`` cells along the longest side of the bounding box of points (n, 3)."""

    def __init__(self, points: np.ndarray, cells: int = 48) -> None:
        pts = np.asarray(points, dtype=np.float64)
        self.lo = pts.min(axis=0)
        span = pts.max(axis=0) - self.lo
        self.h = (float(span.max()) or 1.0) / cells * (1.0 + 1e-9)
        self.dims = np.maximum(np.ceil(span / self.h).astype(np.int64), 1)

    def _index(self, x: np.ndarray) -> np.ndarray:
        cell = np.floor((np.asarray(x, dtype=np.float64) - self.lo) / self.h).astype(np.int64)
        return np.clip(cell, 0, self.dims - 1)

    def cell_of(self, points: np.ndarray) -> np.ndarray:
        """(k,) int64 flat cell of points (k, 3); points off the grid go to its border cells."""
        i = self._index(points)
        return (i[:, 0] * self.dims[1] + i[:, 1]) * self.dims[2] + i[:, 2]

    def touched(self, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
        """(cells,) bool: the cells that any box (b, 3) lo..hi overlaps (boxes off the grid
        are clamped to it, so a point is marked whenever its clamped cell is); a box with
        lo > hi on an axis is read as the box between the two."""
        d = self.dims
        lo, hi = np.minimum(lo, hi), np.maximum(lo, hi)
        a, b = self._index(lo), self._index(hi) + 1
        acc = np.zeros((d[0] + 1, d[1] + 1, d[2] + 1), dtype=np.int64)
        for corner in range(8):  # +1 / -1 at the eight corners of every box
            pick = [(a, b)[(corner >> k) & 1][:, k] for k in range(3)]
            np.add.at(acc, (pick[0], pick[1], pick[2]), (-1) ** bin(corner).count("1"))
        return (acc.cumsum(0).cumsum(1).cumsum(2)[: d[0], : d[1], : d[2]] > 0).ravel()
