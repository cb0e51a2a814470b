"""The body-centred cubic grid on which ``manifold3d.Manifold.level_set`` samples a field.

``level_set(f, bounds, edge_length)`` evaluates ``f`` once at every point of two
cubic lattices: the corners ``lo + i * spacing`` (i = 0 .. n - 1 per axis) and
the cell centres ``lo + (j - 1/2) * spacing`` (j = 0 .. n), with
``n = int(extent / edge_length + 1)`` and ``spacing = extent / (n - 1)``.  A
field is evaluated here on those points in one vectorised pass, and
:meth:`BccGrid.lookup` hands ``level_set`` a callback that only reads it back.
Both lattices lie on one grid of half the spacing (corners at odd indices,
centres at even ones), which is what the callback indexes.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np


@dataclass(frozen=True, eq=False, slots=True)
class BccGrid:
    """lo: (3,) float64 lower corner of the bounds; spacing: (3,) float64 corner spacing per
    axis; counts: (3,) int64 corner points per axis (centres: counts + 1)."""

    lo: np.ndarray
    spacing: np.ndarray
    counts: np.ndarray

    @property
    def hi(self) -> np.ndarray:
        """(3,) float64 upper corner of the bounds."""
        return self.lo + self.spacing * (self.counts - 1)

    @property
    def bounds(self) -> list[float]:
        """[x0, y0, z0, x1, y1, z1], the ``bounds`` argument of ``level_set``."""
        return [*map(float, self.lo), *map(float, self.hi)]

    def corners(self) -> np.ndarray:
        """(n0, n1, n2, 3) float64 corner points."""
        return _lattice(self.lo, self.spacing, self.counts)

    def centres(self) -> np.ndarray:
        """(n0 + 1, n1 + 1, n2 + 1, 3) float64 cell-centre points (the outer ones lie outside the bounds)."""
        return _lattice(self.lo - 0.5 * self.spacing, self.spacing, self.counts + 1)

    def lookup(self, corner_values: np.ndarray, centre_values: np.ndarray) -> Callable[[float, float, float], float]:
        """A ``level_set`` callback returning the value stored at the grid point it is asked for.

        corner_values: (n0, n1, n2) float; centre_values: (n0 + 1, n1 + 1, n2 + 1) float.
        """
        half = 2 * self.counts + 1
        table = np.full(tuple(half), -1.0)
        table[1::2, 1::2, 1::2] = corner_values
        table[0::2, 0::2, 0::2] = centre_values
        flat = table.ravel().tolist()
        ox, oy, oz = (float(c) for c in self.lo - 0.5 * self.spacing)
        kx, ky, kz = (float(c) for c in 2.0 / self.spacing)
        sy, sz = int(half[1] * half[2]), int(half[2])
        nx, ny, nz = (int(h) for h in half)

        def value(x: float, y: float, z: float) -> float:
            # a point off the table (level_set may ask just past the bounds) is outside; an
            # exception raised here would reach manifold3d's C++ and end the process
            i, j, k = int((x - ox) * kx + 0.5), int((y - oy) * ky + 0.5), int((z - oz) * kz + 0.5)
            if 0 <= i < nx and 0 <= j < ny and 0 <= k < nz:
                return flat[i * sy + j * sz + k]
            return -1.0

        return value


def _lattice(origin: np.ndarray, spacing: np.ndarray, counts: np.ndarray) -> np.ndarray:
    axes = [origin[a] + spacing[a] * np.arange(int(counts[a])) for a in range(3)]
    return np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1)


def bcc_grid(lo: np.ndarray, hi: np.ndarray, edge_length: float) -> tuple[BccGrid, float]:
    """The grid ``level_set`` samples for bounds grown to whole cells of ``edge_length``.

    lo, hi: (3,) float64 the box to cover. Returns the grid and the
    ``edge_length`` to pass to ``level_set`` (a hair below the cell size, so
    that its count of corners per axis is the one stored here).
    """
    lo = np.asarray(lo, dtype=np.float64)
    hi = np.asarray(hi, dtype=np.float64)
    cells = np.maximum(np.ceil((hi - lo) / edge_length - 1e-9), 1).astype(np.int64)
    centre = 0.5 * (lo + hi)
    lo = centre - 0.5 * cells * edge_length
    extent = cells * edge_length
    passed = edge_length * (1.0 - 1e-7)
    counts = (extent / passed + 1.0).astype(np.int64)  # level_set's own count
    spacing = extent / (counts - 1)
    return BccGrid(lo=lo, spacing=spacing, counts=counts), passed
