"""A uniform grid over a fixed point set, for picking the points near a few boxes.

The local tests of the mesh collapses ask, per round, which mesh points and
edges lie near the stars that changed.  Testing every mesh point each round
costs a ray query per point; the grid marks the cells the boxes touch (a
compiled loop over each box's range of cells) and looks each point's
precomputed cell up — a superset of the points in the boxes, found in a few
milliseconds.  Items with an extent (mesh edges) are picked by the cell of a
point within ``pad`` of all of them and then compared with the boxes over that
cell (:meth:`CellGrid.items_meeting`): exactly the items whose boxes meet a box.
"""
from __future__ import annotations

import numba
import numpy as np

from o3dcage.geometry.octahedron import octahedron, octahedron_boxes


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
        lo, hi = np.minimum(lo, hi), np.maximum(lo, hi)
        return _mark_cells(self._index(lo), self._index(hi), self.dims.astype(np.int64))

    def items_meeting(
        self, item_cell: np.ndarray, item_lo: np.ndarray, item_hi: np.ndarray, lo: np.ndarray, hi: np.ndarray,
        pad: float,
    ) -> np.ndarray:
        """Indices of the items whose boxes (k, 3) item_lo..item_hi meet any box (b, 3)
        lo..hi (closed boxes), ascending.  ``item_cell`` (k,): each item's cell
        (:meth:`cell_of`) of a point within ``pad`` on every axis of every point of
        its box (an edge: its midpoint, pad its largest half-length); only the boxes
        over that cell, grown by ``pad``, are compared with it (clamped as in
        :meth:`touched`; lo > hi as there)."""
        lo, hi = np.minimum(lo, hi), np.maximum(lo, hi)
        return _items_meeting(
            np.asarray(item_cell, dtype=np.int64), np.asarray(item_lo, dtype=np.float64),
            np.asarray(item_hi, dtype=np.float64), self._index(lo - pad), self._index(hi + pad),
            np.asarray(lo, dtype=np.float64), np.asarray(hi, dtype=np.float64), self.dims.astype(np.int64),
        )

    def box_max(self, lo: np.ndarray, hi: np.ndarray, values: np.ndarray) -> np.ndarray:
        """(cells,) float64: per cell, the largest of ``values`` (b,) over the boxes
        (b, 3) lo..hi that overlap it (clamped as in :meth:`touched`); -inf where none does."""
        lo, hi = np.minimum(lo, hi), np.maximum(lo, hi)
        return _max_cells(self._index(lo), self._index(hi), np.asarray(values, dtype=np.float64),
                          self.dims.astype(np.int64))


@numba.njit(cache=True)
def _max_cells(first: np.ndarray, last: np.ndarray, values: np.ndarray, dims: np.ndarray) -> np.ndarray:
    """(cells,) the largest value of the index boxes first..last (b, 3), inclusive, over each cell."""
    out = np.full(dims[0] * dims[1] * dims[2], -np.inf)
    for k in range(len(first)):
        val = values[k]
        for x in range(first[k, 0], last[k, 0] + 1):
            for y in range(first[k, 1], last[k, 1] + 1):
                row = (x * dims[1] + y) * dims[2]
                for z in range(first[k, 2], last[k, 2] + 1):
                    if val > out[row + z]:
                        out[row + z] = val
    return out


@numba.njit(cache=True)
def _mark_cells(first: np.ndarray, last: np.ndarray, dims: np.ndarray) -> np.ndarray:
    """(cells,) bool: the cells of the index boxes first..last (b, 3), inclusive."""
    out = np.zeros(dims[0] * dims[1] * dims[2], dtype=np.bool_)
    for k in range(len(first)):
        for x in range(first[k, 0], last[k, 0] + 1):
            for y in range(first[k, 1], last[k, 1] + 1):
                row = (x * dims[1] + y) * dims[2]
                for z in range(first[k, 2], last[k, 2] + 1):
                    out[row + z] = True
    return out


@numba.njit(cache=True)
def _items_meeting(
    item_cell: np.ndarray, item_lo: np.ndarray, item_hi: np.ndarray, first: np.ndarray, last: np.ndarray,
    lo: np.ndarray, hi: np.ndarray, dims: np.ndarray,
) -> np.ndarray:
    """Indices of the items (boxes item_lo..item_hi (k, 3) in cells item_cell (k,))
    meeting any box lo..hi (b, 3); box k is listed in the cells first[k]..last[k]."""
    start = np.zeros(dims[0] * dims[1] * dims[2] + 1, dtype=np.int64)
    for k in range(len(first)):  # the boxes over each cell, as one sorted list (counts, then fill)
        for x in range(first[k, 0], last[k, 0] + 1):
            for y in range(first[k, 1], last[k, 1] + 1):
                row = (x * dims[1] + y) * dims[2]
                for z in range(first[k, 2], last[k, 2] + 1):
                    start[row + z + 1] += 1
    for c in range(1, len(start)):
        start[c] += start[c - 1]
    fill = start[:-1].copy()
    boxes = np.empty(start[-1], dtype=np.int64)
    for k in range(len(first)):
        for x in range(first[k, 0], last[k, 0] + 1):
            for y in range(first[k, 1], last[k, 1] + 1):
                row = (x * dims[1] + y) * dims[2]
                for z in range(first[k, 2], last[k, 2] + 1):
                    boxes[fill[row + z]] = k
                    fill[row + z] += 1
    out = np.empty(len(item_cell), dtype=np.int64)
    count = 0
    for e in range(len(item_cell)):
        c = item_cell[e]
        for j in range(start[c], start[c + 1]):
            k = boxes[j]
            if (item_lo[e, 0] <= hi[k, 0] and item_hi[e, 0] >= lo[k, 0] and item_lo[e, 1] <= hi[k, 1]
                    and item_hi[e, 1] >= lo[k, 1] and item_lo[e, 2] <= hi[k, 2] and item_hi[e, 2] >= lo[k, 2]):
                out[count] = e
                count += 1
                break
    return out[:count]


def warm_up() -> None:
    """Compile (or load from numba's cache) this module's kernels on a tiny input."""
    v, f = octahedron()
    lo, hi = octahedron_boxes()
    CellGrid(v, 4).touched(lo[:2], hi[:2])
    CellGrid(v, 4).box_max(lo[:2], hi[:2], np.ones(2))
    grid = CellGrid(v, 4)
    grid.items_meeting(grid.cell_of(v[f].mean(axis=1)), lo, hi, lo[:2], hi[:2], 1.0)
