"""The grid broad phase finds exactly the overlapping box pairs."""
from __future__ import annotations

import numpy as np
import pytest

from o3dcage.geometry.box_pairs import overlapping_pairs


def _brute(lo: np.ndarray, hi: np.ndarray, marked: np.ndarray) -> set[tuple[int, int]]:
    hit = np.all((lo[:, None] <= hi[None]) & (lo[None] <= hi[:, None]), axis=2)
    i, j = np.nonzero(np.triu(hit, 1))
    keep = marked[i] | marked[j]
    return set(zip(i[keep].tolist(), j[keep].tolist()))


@pytest.mark.parametrize("seed", range(6))
def test_grid_pairs_equal_the_brute_force_pairs(seed: int) -> None:
    rng = np.random.default_rng(seed)
    m = 400
    lo = rng.uniform(-1, 1, (m, 3))
    size = rng.exponential(0.05, (m, 3))
    size[rng.random(m) < 0.05] *= 20.0  # a few long boxes (tested directly)
    size[rng.random(m) < 0.05] = 0.0  # points
    hi = lo + size
    hi[:7] = lo[:7]  # duplicates of one box
    lo[1:7], hi[1:7] = lo[0], hi[0]
    # all marked / 30 %: the all-boxes grid and the marked-boxes grid (at most half marked)
    marked = rng.random(m) < (0.3 if seed % 2 else 1.0)
    got = overlapping_pairs(lo, hi, marked)
    assert got.dtype == np.int64 and np.all(got[:, 0] < got[:, 1])
    assert len(np.unique(got, axis=0)) == len(got)  # each pair once
    assert set(map(tuple, got.tolist())) == _brute(lo, hi, marked)
    assert np.array_equal(got, got[np.lexsort((got[:, 1], got[:, 0]))])


@pytest.mark.parametrize("fraction", [0.02, 0.3, 0.5, 0.51])
def test_both_grid_kernels_give_the_same_pairs(fraction: float) -> None:
    """The grid of the marked boxes only (at most half marked) and the grid of
    every box give the same pairs, also for touching and duplicate boxes."""
    rng = np.random.default_rng(int(fraction * 100))
    m = 600
    lo = np.round(rng.uniform(-1, 1, (m, 3)), 2)  # on a lattice: many touching boxes
    hi = lo + np.round(rng.exponential(0.04, (m, 3)), 2)
    lo[5:9], hi[5:9] = lo[4], hi[4]
    marked = np.zeros(m, dtype=bool)
    marked[rng.permutation(m)[: int(round(fraction * m))]] = True
    got = overlapping_pairs(lo, hi, marked)
    assert set(map(tuple, got.tolist())) == _brute(lo, hi, marked)
    for limit in (0.0, 1.0):  # force the all-boxes grid, then the marked-boxes grid
        assert np.array_equal(overlapping_pairs(lo, hi, marked, marked_grid=limit), got)


def test_a_long_box_finds_a_box_that_touches_it_to_the_last_bit() -> None:
    # lo_b - width_j rounds above lo_j in floats: the range search must still reach j
    lo = np.array([[1.0, 0, 0], [-1e-20, 0, 0]] + [[0.0, 0, 0]] * 4)
    hi = np.array([[2.0, 9, 9], [1.0, 1, 1]] + [[0.01] * 3] * 4)
    got = set(map(tuple, overlapping_pairs(lo, hi).tolist()))
    assert got == _brute(lo, hi, np.ones(len(lo), dtype=bool))
    assert (0, 1) in got
    for bad in (np.nan, np.inf, -np.inf, 2e300):
        with pytest.raises(ValueError, match="finite"):
            overlapping_pairs(np.array([[0.0, 0, bad]] * 2), np.ones((2, 3)))
        with pytest.raises(ValueError, match="finite"):  # in hi alone too
            overlapping_pairs(np.zeros((2, 3)), np.array([[1.0, 1, 1], [1, bad, 1]]))
    assert len(overlapping_pairs(np.zeros((0, 3)), np.zeros((0, 3)))) == 0


def test_touching_boxes_overlap_and_nothing_marked_gives_no_pairs() -> None:
    lo = np.array([[0.0, 0, 0], [1.0, 0, 0], [2.0, 0.5, 0], [3.5, 0, 0]])
    hi = lo + 1.0
    assert overlapping_pairs(lo, hi).tolist() == [[0, 1], [1, 2]]
    assert len(overlapping_pairs(lo, hi, np.zeros(4, dtype=bool))) == 0
    assert len(overlapping_pairs(lo[:1], hi[:1])) == 0


def test_cell_grid_marks_every_point_inside_a_box() -> None:
    from o3dcage.geometry.cell_grid import CellGrid

    rng = np.random.default_rng(3)
    pts = rng.uniform(-1, 1, (5000, 3))
    grid = CellGrid(pts, 24)
    lo = rng.uniform(-1.2, 0.9, (40, 3))
    hi = lo + rng.uniform(0, 0.3, (40, 3))
    picked = grid.touched(lo, hi)[grid.cell_of(pts)]
    inside = np.any(np.all((pts[:, None] >= lo[None]) & (pts[:, None] <= hi[None]), axis=2), axis=1)
    assert inside.sum() > 0 and np.all(picked[inside])
    assert picked.sum() < 0.5 * len(pts)  # local: far fewer than all points
    assert not grid.touched(lo[:0], hi[:0]).any()


def test_cell_grid_marks_exactly_the_cells_of_the_boxes() -> None:
    """touched() marks a cell iff some box's (clamped) cell range holds it: the
    same cells as a direct count of every cell's overlapping boxes."""
    from o3dcage.geometry.cell_grid import CellGrid

    rng = np.random.default_rng(8)
    grid = CellGrid(rng.uniform(-1, 1, (2000, 3)), 9)
    lo = rng.uniform(-1.5, 1.2, (25, 3))
    hi = lo + rng.uniform(-0.2, 0.6, (25, 3))  # some reversed on an axis, some off the grid
    got = grid.touched(lo, hi).reshape(tuple(grid.dims))
    a = grid._index(np.minimum(lo, hi))
    b = grid._index(np.maximum(lo, hi))
    cells = np.stack(np.meshgrid(*[np.arange(d) for d in grid.dims], indexing="ij"), axis=-1)  # (X, Y, Z, 3)
    want = np.any(np.all((cells[..., None, :] >= a) & (cells[..., None, :] <= b), axis=-1), axis=-1)
    assert got.any() and not got.all()
    assert np.array_equal(got, want)


def test_cell_grid_box_max_is_the_largest_value_over_each_cell() -> None:
    """box_max() gives every cell the largest value of the boxes whose (clamped)
    cell range holds it, -inf elsewhere: the same as a direct scan."""
    from o3dcage.geometry.cell_grid import CellGrid

    rng = np.random.default_rng(9)
    grid = CellGrid(rng.uniform(-1, 1, (2000, 3)), 9)
    lo = rng.uniform(-1.5, 1.2, (25, 3))
    hi = lo + rng.uniform(-0.2, 0.6, (25, 3))
    val = rng.uniform(-1, 1, 25)
    got = grid.box_max(lo, hi, val).reshape(tuple(grid.dims))
    a = grid._index(np.minimum(lo, hi))
    b = grid._index(np.maximum(lo, hi))
    cells = np.stack(np.meshgrid(*[np.arange(d) for d in grid.dims], indexing="ij"), axis=-1)
    holds = np.all((cells[..., None, :] >= a) & (cells[..., None, :] <= b), axis=-1)  # (X, Y, Z, boxes)
    want = np.where(holds, val, -np.inf).max(axis=-1)
    assert np.isfinite(got).any() and not np.isfinite(got).all()
    assert np.array_equal(got, want)
    assert np.array_equal(np.isfinite(got), grid.touched(lo, hi).reshape(tuple(grid.dims)))


def test_boxes_and_marks_of_other_lengths_are_refused() -> None:
    lo = np.zeros((4, 3))
    with pytest.raises(ValueError, match="do not match"):
        overlapping_pairs(lo, lo + 1.0, np.ones(3, dtype=bool))
    with pytest.raises(ValueError, match="do not match"):
        overlapping_pairs(lo, np.ones((5, 3)))
