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

import numpy as np

_MAX_SPAN = 6  # boxes covering more cells than this along an axis are tested directly
_CELL_QUANTILE = 50.0
_CELL_FACTOR = 2.0


def overlapping_pairs(lo: np.ndarray, hi: np.ndarray, marked: np.ndarray | None = None) -> np.ndarray:
    """(c, 2) int64 pairs (i, j), i < j, of boxes that overlap (closed
    intervals on all three axes) with at least one of them ``marked``.

    lo, hi: (m, 3) float64 box corners; marked: (m,) bool or None (all).
    Rows come sorted (lexicographically), so the output is deterministic."""
    lo = np.asarray(lo, dtype=np.float64)
    hi = np.asarray(hi, dtype=np.float64)
    if not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi)) and np.all(np.abs(np.r_[lo, hi]) < 1e300)):
        raise ValueError("box corners must be finite (and below 1e300 in magnitude)")
    m = len(lo)
    mk = np.ones(m, dtype=bool) if marked is None else np.asarray(marked, dtype=bool)
    if m < 2 or not np.any(mk):
        return np.zeros((0, 2), dtype=np.int64)
    ext = (hi - lo).max(axis=1)
    h = _CELL_FACTOR * float(np.percentile(ext, _CELL_QUANTILE))
    span_all = float((hi.max(axis=0) - lo.min(axis=0)).max())
    if not np.isfinite(h) or h <= 1e-12 * max(span_all, 1e-300):
        h = max(span_all, 1e-300) / 64.0
    h = max(h, span_all / 2.0**20)  # at most ~2^20 cells per axis: cell keys fit in int64
    origin = lo.min(axis=0)
    c0 = np.floor((lo - origin) / h).astype(np.int64)
    c1 = np.floor((hi - origin) / h).astype(np.int64)
    span = c1 - c0 + 1  # (m, 3) cells covered per axis
    big = np.any(span > _MAX_SPAN, axis=1)
    out = [_grid_pairs(lo, hi, mk, c0, span, ~big, origin, h)]
    if np.any(big):
        out.append(_direct_pairs(lo, hi, mk, big))
    pairs = np.concatenate(out)
    if len(pairs) == 0:
        return pairs
    return pairs[np.lexsort((pairs[:, 1], pairs[:, 0]))]


def _rank_in_run(counts: np.ndarray) -> np.ndarray:
    """(sum(counts),) int64: 0, 1, ..., counts[0] - 1, 0, 1, ..., counts[1] - 1, ...
    (the position of each repeated element within its run)."""
    counts = np.asarray(counts, dtype=np.int64)
    return np.arange(int(counts.sum())) - np.repeat(np.cumsum(counts) - counts, counts)


def _grid_pairs(
    lo: np.ndarray, hi: np.ndarray, mk: np.ndarray, c0: np.ndarray, span: np.ndarray, small: np.ndarray,
    origin: np.ndarray, h: float,
) -> np.ndarray:
    """(c, 2) overlapping pairs among the ``small`` boxes (cell-binned)."""
    ids = np.flatnonzero(small)
    if len(ids) < 2:
        return np.zeros((0, 2), dtype=np.int64)
    sp = span[ids]
    ncell = sp.prod(axis=1)
    # every (box, cell) entry: entry r of a box is its cell (r // (sy sz), r // sz mod sy, r mod sz)
    box = np.repeat(np.arange(len(ids)), ncell)
    r = _rank_in_run(ncell)
    sy, sz = sp[box, 1], sp[box, 2]
    cell = c0[ids][box] + np.stack([r // (sy * sz), (r // sz) % sy, r % sz], axis=1)
    dims = c0[ids].max(axis=0) + _MAX_SPAN + 1
    key = (cell[:, 0] * dims[1] + cell[:, 1]) * dims[2] + cell[:, 2]
    order = np.argsort(key, kind="stable")
    key, member = key[order], ids[box[order]]
    # pairs within each cell: entry k with the later entries of its cell
    starts = np.flatnonzero(np.r_[True, key[1:] != key[:-1]])
    ends = np.r_[starts[1:], len(key)]
    counts = np.repeat(ends, ends - starts) - np.arange(len(key)) - 1
    first = np.repeat(np.arange(len(key)), counts)
    second = first + 1 + _rank_in_run(counts)
    i, j = member[first], member[second]
    keep = mk[i] | mk[j]
    i, j, cell_key = i[keep], j[keep], key[first[keep]]
    keep = _overlap_1d(lo, hi, i, j)
    i, j, cell_key = i[keep], j[keep], cell_key[keep]
    # each pair once: in the cell of the low corner of the two boxes' overlap
    corner = np.floor((np.maximum(lo[i], lo[j]) - origin) / h).astype(np.int64)
    own = (corner[:, 0] * dims[1] + corner[:, 1]) * dims[2] + corner[:, 2] == cell_key
    i, j = i[own], j[own]
    return np.stack([np.minimum(i, j), np.maximum(i, j)], axis=1)


def _overlap_1d(lo: np.ndarray, hi: np.ndarray, i: np.ndarray, j: np.ndarray) -> np.ndarray:
    """(c,) bool: boxes i and j overlap on all three axes (axis by axis, on the survivors)."""
    keep = np.ones(len(i), dtype=bool)
    alive = np.arange(len(i))
    for ax in range(3):
        l, u = lo[:, ax], hi[:, ax]
        ok = (l[i[alive]] <= u[j[alive]]) & (l[j[alive]] <= u[i[alive]])
        keep[alive[~ok]] = False
        alive = alive[ok]
    return keep


def _direct_pairs(lo: np.ndarray, hi: np.ndarray, mk: np.ndarray, big: np.ndarray) -> np.ndarray:
    """(c, 2) overlapping pairs with at least one ``big`` box: each big box
    against the boxes whose interval overlaps its own along its narrowest axis
    (a sorted range), then on all axes."""
    out = []
    width = hi - lo
    small_width = width[~big].max(axis=0) if np.any(~big) else np.zeros(3)
    orders = [np.argsort(lo[:, ax], kind="stable") for ax in range(3)]
    sorted_lo = [lo[o, ax] for ax, o in enumerate(orders)]
    big_ids = np.flatnonzero(big)
    narrow = np.argmin(width[big_ids], axis=1)
    max_width = width[big].max(axis=0)
    for ax in range(3):
        b = big_ids[narrow == ax]
        if len(b) == 0:
            continue
        # boxes j with lo_j <= hi_b and hi_j >= lo_b: lo_j in [lo_b - widest box, hi_b]
        reach = max(float(small_width[ax]), float(max_width[ax]))
        # widened by a few ulps: lo_b - reach rounded up must not pass a box that touches b
        start = lo[b, ax] - reach
        start -= 4.0 * np.spacing(np.maximum(np.abs(start), np.abs(lo[b, ax])) + reach)
        first = np.searchsorted(sorted_lo[ax], start, side="left")
        last = np.searchsorted(sorted_lo[ax], hi[b, ax], side="right")
        counts = last - first
        bi = np.repeat(np.arange(len(b)), counts)
        j = orders[ax][np.repeat(first, counts) + _rank_in_run(counts)]
        i = b[bi]
        # not with itself; a big-big pair only from its smaller index
        keep = (i != j) & (~big[j] | (i < j)) & (mk[i] | mk[j])
        i, j = i[keep], j[keep]
        keep = _overlap_1d(lo, hi, i, j)
        out.append(np.stack([np.minimum(i[keep], j[keep]), np.maximum(i[keep], j[keep])], axis=1))
    return np.concatenate(out) if out else np.zeros((0, 2), dtype=np.int64)
