"""Union-find whose every set is rooted at its smallest member."""
from __future__ import annotations

from typing import Hashable, Iterable


class DisjointSets:
    """Disjoint sets over ``keys`` (path halving; the root of a set is its smallest key)."""

    __slots__ = ("_parent",)

    def __init__(self, keys: Iterable[Hashable]) -> None:
        self._parent = {k: k for k in keys}

    def find(self, x: Hashable) -> Hashable:
        """The root (smallest member) of the set holding ``x``."""
        parent = self._parent
        while parent[x] != x:
            parent[x] = parent[parent[x]]
            x = parent[x]
        return x

    def union(self, a: Hashable, b: Hashable) -> None:
        """Join the sets holding ``a`` and ``b``."""
        ra, rb = self.find(a), self.find(b)
        if ra != rb:
            self._parent[max(ra, rb)] = min(ra, rb)
