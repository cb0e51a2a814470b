"""Pairs of overlapping axis-aligned boxes (the broad phase of the
triangle–triangle tests), on a uniform grid.

A sweep along one axis enumerates every pair whose x-intervals overlap: on a
cage of a few thousand thin faces that is hundreds of times the pairs that
overlap in 3-D.  Here every box is entered into the grid cells it covers
(cell size: twice the median box extent); pairs are formed within each cell
and kept in the one cell holding the low corner of their overlap, so each
overlapping pair comes out once.  Boxes spanning more than a few cells per
axis (long slivers, big faces) are tested against the boxes whose interval
on the big box's narrowest axis can meet its own (a sorted range).
"""
from __future__ import annotations

import numba
import numpy as np

from o3dcage.geometry.octahedron import octahedron_boxes

_MAX_SPAN = 6  # boxes covering more cells than this along an axis are tested directly
_CELL_QUANTILE = 50.0
_CELL_FACTOR = 2.0
_MARKED_GRID = 0.5  # at most this fraction of the boxes marked: bin the marked ones only


def overlapping_pairs(
    lo: np.ndarray, hi: np.ndarray, marked: np.ndarray | None = None, *, marked_grid: float = _MARKED_GRID
) -> np.ndarray:
    """(c, 2) int64 pairs (i, j), i < j, of boxes that overlap (closed
    intervals on all three axes) with at least one of them ``marked``.

    lo, hi: (m, 3) float64 box corners; marked: (m,) bool or None (all).
    ``marked_grid``: up to this fraction of the boxes marked, only the marked
    ones are binned and the others look them up; above it every box is binned
    (the same pairs either way).
    Rows come sorted (lexicographically), so the output is deterministic."""
    lo = np.ascontiguousarray(lo, dtype=np.float64)
    hi = np.ascontiguousarray(hi, dtype=np.float64)
    m = len(lo)
    mk = np.ones(m, dtype=bool) if marked is None else np.ascontiguousarray(marked, dtype=bool)
    if lo.shape != (m, 3) or hi.shape != (m, 3) or mk.shape != (m,):
        raise ValueError(f"overlapping_pairs: lo {lo.shape}, hi {hi.shape} and marked {mk.shape} do not match (m, 3), (m,)")
    if m:
        # one pass each: a NaN makes its array's largest magnitude NaN, an infinity inf
        if not (float(np.abs(lo).max()) < 1e300 and float(np.abs(hi).max()) < 1e300):
            raise ValueError("box corners must be finite (and below 1e300 in magnitude)")
    if m < 2 or not mk.any():
        return np.zeros((0, 2), dtype=np.int64)
    ext = (hi - lo).max(axis=1)
    h = _CELL_FACTOR * float(np.percentile(ext, _CELL_QUANTILE))
    origin = lo.min(axis=0)
    span_all = float((hi.max(axis=0) - origin).max())
    if not np.isfinite(h) or h <= 1e-12 * max(span_all, 1e-300):
        h = max(span_all, 1e-300) / 64.0
    h = max(h, span_all / 2.0**20)  # at most ~2^20 cells per axis: cell keys fit in int64
    c0 = np.floor((lo - origin) / h).astype(np.int64)
    c1 = np.floor((hi - origin) / h).astype(np.int64)
    span = c1 - c0 + 1  # (m, 3) cells covered per axis
    big = np.any(span > _MAX_SPAN, axis=1)
    out = [_grid_pairs(lo, hi, mk, c0, span, ~big, origin, h, marked_grid)]
    if np.any(big):
        out.append(_direct_pairs(lo, hi, mk, big))
    pairs = np.concatenate(out)
    if len(pairs) == 0:
        return pairs
    key = np.sort(pairs[:, 0] * m + pairs[:, 1])  # lexicographic order of (i, j), j < m
    return np.stack([key // m, key % m], axis=1)


def _grid_pairs(
    lo: np.ndarray, hi: np.ndarray, mk: np.ndarray, c0: np.ndarray, span: np.ndarray, small: np.ndarray,
    origin: np.ndarray, h: float, marked_grid: float,
) -> np.ndarray:
    """(c, 2) overlapping pairs among the ``small`` boxes (cell-binned)."""
    ids = np.flatnonzero(small)
    if len(ids) < 2:
        return np.zeros((0, 2), dtype=np.int64)
    dims = c0[ids].max(axis=0) + _MAX_SPAN + 1
    args = (lo, hi, mk, c0, span, ids.astype(np.int64), origin, float(h), dims.astype(np.int64))
    if np.count_nonzero(mk[ids]) <= marked_grid * len(ids):
        return _marked_pairs_kernel(*args)  # few marked: only they are binned, the others look them up
    return _cell_pairs_kernel(*args)


@numba.njit(cache=True)
def _cell_key(cx: int, cy: int, cz: int, dims: np.ndarray) -> int:
    return (cx * dims[1] + cy) * dims[2] + cz


@numba.njit(cache=True)
def _boxes_meet(lo: np.ndarray, hi: np.ndarray, i: int, j: int) -> bool:
    for ax in range(3):
        if lo[i, ax] > hi[j, ax] or lo[j, ax] > hi[i, ax]:
            return False
    return True


@numba.njit(cache=True)
def _binned(
    ids: np.ndarray, take: np.ndarray, c0: np.ndarray, span: np.ndarray, dims: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """((r,) cell keys, (r,) boxes), sorted by key: every box of ``ids`` with
    ``take`` entered into each cell it covers."""
    total = 0
    for t in range(len(ids)):
        i = ids[t]
        if take[i]:
            total += span[i, 0] * span[i, 1] * span[i, 2]
    key = np.empty(total, dtype=np.int64)
    box = np.empty(total, dtype=np.int64)
    r = 0
    for t in range(len(ids)):
        i = ids[t]
        if not take[i]:
            continue
        for x in range(span[i, 0]):
            for y in range(span[i, 1]):
                for z in range(span[i, 2]):
                    key[r] = _cell_key(c0[i, 0] + x, c0[i, 1] + y, c0[i, 2] + z, dims)
                    box[r] = i
                    r += 1
    order = np.argsort(key)
    return key[order], box[order]


@numba.njit(cache=True)
def _owner_cell(lo: np.ndarray, i: int, j: int, origin: np.ndarray, h: float, dims: np.ndarray) -> int:
    """The key of the cell holding the low corner of the overlap of boxes i and j."""
    return _cell_key(
        int(np.floor((max(lo[i, 0], lo[j, 0]) - origin[0]) / h)),
        int(np.floor((max(lo[i, 1], lo[j, 1]) - origin[1]) / h)),
        int(np.floor((max(lo[i, 2], lo[j, 2]) - origin[2]) / h)),
        dims,
    )


@numba.njit(cache=True)
def _append_pair(out: np.ndarray, count: int, i: int, j: int) -> np.ndarray:
    """``out`` (c, 2) with row ``count`` set to (min, max) of i, j; doubled first when full."""
    if count == len(out):
        grown = np.empty((2 * len(out), 2), dtype=np.int64)
        grown[:count] = out[:count]
        out = grown
    out[count, 0], out[count, 1] = min(i, j), max(i, j)
    return out


@numba.njit(cache=True)
def _cell_pairs_kernel(
    lo: np.ndarray, hi: np.ndarray, mk: np.ndarray, c0: np.ndarray, span: np.ndarray, ids: np.ndarray,
    origin: np.ndarray, h: float, dims: np.ndarray,
) -> np.ndarray:
    """Every box of ``ids`` entered into the cells it covers; within each cell
    its pairs that overlap (and have a marked box), kept in the one cell that
    holds the low corner of the overlap: (c, 2) int64, i < j per row."""
    key, box = _binned(ids, np.ones(len(mk), dtype=np.bool_), c0, span, dims)
    total = len(key)
    out = np.empty((max(64, total), 2), dtype=np.int64)  # grown by doubling
    count = 0
    s = 0
    while s < total:
        e = s + 1
        any_marked = mk[box[s]]
        while e < total and key[e] == key[s]:
            any_marked = any_marked or mk[box[e]]
            e += 1
        if any_marked:  # a cell of unmarked boxes only holds no pair to report
            for p in range(s, e):
                i = box[p]
                for q in range(p + 1, e):
                    j = box[q]
                    if not (mk[i] or mk[j]) or not _boxes_meet(lo, hi, i, j):
                        continue
                    if _owner_cell(lo, i, j, origin, h, dims) != key[s]:
                        continue
                    out = _append_pair(out, count, i, j)
                    count += 1
        s = e
    return out[:count].copy()


@numba.njit(cache=True)
def _marked_pairs_kernel(
    lo: np.ndarray, hi: np.ndarray, mk: np.ndarray, c0: np.ndarray, span: np.ndarray, ids: np.ndarray,
    origin: np.ndarray, h: float, dims: np.ndarray,
) -> np.ndarray:
    """The pairs of :func:`_cell_pairs_kernel` with only the marked boxes of
    ``ids`` entered into their cells: every box of ``ids`` looks up the marked
    boxes in each cell it covers (a marked-marked pair from its larger index),
    and a pair is kept in the cell holding the low corner of its overlap."""
    key, box = _binned(ids, mk, c0, span, dims)
    total = len(key)
    out = np.empty((max(64, total), 2), dtype=np.int64)  # grown by doubling
    count = 0
    for t in range(len(ids)):
        j = ids[t]
        for x in range(span[j, 0]):
            for y in range(span[j, 1]):
                for z in range(span[j, 2]):
                    cell = _cell_key(c0[j, 0] + x, c0[j, 1] + y, c0[j, 2] + z, dims)
                    a, b = 0, total  # first entry of the cell (bisection)
                    while a < b:
                        mid = (a + b) // 2
                        if key[mid] < cell:
                            a = mid + 1
                        else:
                            b = mid
                    p = a
                    while p < total and key[p] == cell:
                        i = box[p]
                        p += 1
                        if i == j or (mk[j] and i > j) or not _boxes_meet(lo, hi, i, j):
                            continue
                        if _owner_cell(lo, i, j, origin, h, dims) != cell:
                            continue
                        out = _append_pair(out, count, i, j)
                        count += 1
    return out[:count].copy()


def _direct_pairs(lo: np.ndarray, hi: np.ndarray, mk: np.ndarray, big: np.ndarray) -> np.ndarray:
    """(c, 2) overlapping pairs with at least one ``big`` box: each big box
    against the boxes whose interval overlaps its own along its narrowest axis
    (a sorted range), then on all axes."""
    width = hi - lo
    small_width = width[~big].max(axis=0) if np.any(~big) else np.zeros(3)
    orders = np.stack([np.argsort(lo[:, ax], kind="stable") for ax in range(3)])
    sorted_lo = [lo[o, ax] for ax, o in enumerate(orders)]
    big_ids = np.flatnonzero(big)
    narrow = np.argmin(width[big_ids], axis=1)
    max_width = width[big].max(axis=0)
    first = np.zeros(len(big_ids), dtype=np.int64)
    last = np.zeros(len(big_ids), dtype=np.int64)
    for ax in range(3):
        sel = narrow == ax
        b = big_ids[sel]
        if len(b) == 0:
            continue
        # boxes j with lo_j <= hi_b and hi_j >= lo_b: lo_j in [lo_b - widest box, hi_b]
        reach = max(float(small_width[ax]), float(max_width[ax]))
        # widened by a few ulps: lo_b - reach rounded up must not pass a box that touches b
        start = lo[b, ax] - reach
        start -= 4.0 * np.spacing(np.maximum(np.abs(start), np.abs(lo[b, ax])) + reach)
        first[sel] = np.searchsorted(sorted_lo[ax], start, side="left")
        last[sel] = np.searchsorted(sorted_lo[ax], hi[b, ax], side="right")
    return _range_pairs_kernel(lo, hi, mk, big, big_ids.astype(np.int64), narrow.astype(np.int64), orders, first, last)


@numba.njit(cache=True)
def _range_pairs_kernel(
    lo: np.ndarray, hi: np.ndarray, mk: np.ndarray, big: np.ndarray, big_ids: np.ndarray, narrow: np.ndarray,
    orders: np.ndarray, first: np.ndarray, last: np.ndarray,
) -> np.ndarray:
    """Big box big_ids[t] against the boxes orders[narrow[t], first[t]:last[t]]:
    the overlapping pairs with a marked box, a big-big pair only from its
    smaller index; (c, 2) int64, i < j per row."""
    out = np.empty((64, 2), dtype=np.int64)  # grown by doubling
    count = 0
    for t in range(len(big_ids)):
        i = big_ids[t]
        for p in range(first[t], last[t]):
            j = orders[narrow[t], p]
            if i == j or (big[j] and j < i) or not (mk[i] or mk[j]) or not _boxes_meet(lo, hi, i, j):
                continue
            out = _append_pair(out, count, i, j)
            count += 1
    return out[:count].copy()


def warm_up() -> None:
    """Compile (or load from numba's cache) this module's kernels on a tiny input."""
    lo, hi = octahedron_boxes()
    overlapping_pairs(lo, hi)
    overlapping_pairs(lo, hi, np.arange(len(lo)) == 0)  # few marked: the marked-boxes grid
