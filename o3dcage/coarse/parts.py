"""The part record of the coarse cage: one tube, junction or cap, before it is meshed."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

#: a closed triangle mesh: (n, 3) float64 vertices, (m, 3) int faces
Mesh = tuple[np.ndarray, np.ndarray]


@dataclass(frozen=True, slots=True)
class Part:
    """One piece of the coarse cage.

    kind: ``tube`` | ``junction`` | ``cap``; points: (k, 3) float64 the quad
    corners (plus apexes) it is made of; borders: (section index, side) pairs —
    the part lies on side ``side`` (+1: (x - origin) . normal >= 0) of each of
    those sections; branch: the skeleton branch of a tube (-1 otherwise);
    nodes: the skeleton node(s) of a junction / cap (the leaf of a tapered tube); center: (3,) the junction
    node (cluster mean); flat: a flat cap (no solid of its own).
    """

    kind: str
    points: np.ndarray
    borders: tuple[tuple[int, int], ...]
    branch: int = -1
    nodes: tuple[int, ...] = ()
    center: np.ndarray | None = None
    flat: bool = False
    #: a pyramid apex per side for caps / single-quad junctions / tapered tubes: ((section, side), apex (3,))
    apexes: tuple = field(default=())
