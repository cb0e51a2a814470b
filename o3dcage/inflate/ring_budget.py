"""The face budget of the rings: which sections give up their ring first.

A ring costs vertices (about ``vertices_per_ring`` of them), and a genus-g cage
of V vertices has 2V + 4g - 4 faces, so ``max_faces`` leaves room for a limited
number of rings.  When the guarded sections do not fit, the least important
ones are released from the guard, in the order :func:`release_order` gives:

1. one section of each pair that overlaps (centre distance below ``overlap`` × the
   sum of their radii: their rings would compete for the same vertices), the
   closest pair first;
2. leaf tips, the thinnest first (a tip needs no ring: nothing bends beyond it);
3. then, repeatedly, one section of the closest pair left (centre distance over
   the sum of their radii).

Of a pair, the less important kind goes (bend, branch, junction arm, joint — the
joint is kept longest), else the thinner one.

A released section whose ring the final cage still has is kept; one whose ring
is gone is dropped from the cage's sections and reported with its reason
(:class:`DroppedSection`).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Sequence

import numpy as np

from o3dcage.records import NodeKind, Section
from o3dcage.verify.rings import section_frame

#: how long a kind keeps its ring when the closest pairs are thinned (higher: longer)
_KIND_RANK = {NodeKind.BEND: 0, NodeKind.BRANCH: 1, NodeKind.LEAF: 1, NodeKind.JUNCTION_ARM: 2, NodeKind.JOINT: 3}


@dataclass(frozen=True, eq=False, slots=True)
class Release:
    """One section in the release order: its index in the section list and why it goes."""

    index: int
    reason: str


@dataclass(frozen=True, eq=False, slots=True)
class DroppedSection:
    """A section dropped for the face budget: its index in the planned sections, its
    skeleton node and kind, and the reason."""

    index: int
    node: int
    kind: str
    reason: str

    def to_dict(self) -> dict[str, Any]:
        return {"index": self.index, "node": self.node, "kind": self.kind, "reason": self.reason}


def ring_capacity(max_faces: int, genus: int, vertices_per_ring: float) -> int:
    """How many rings of ``vertices_per_ring`` vertices a genus-``genus`` cage of at
    most ``max_faces`` faces has room for (its 2V + 4g - 4 faces bound V)."""
    vertices = (max_faces + 4 - 4 * max(genus, 0)) // 2
    return max(int(vertices // max(vertices_per_ring, 1e-9)), 0)


def _closest_pair_victim(centers: np.ndarray, radii: np.ndarray, ranks: np.ndarray, alive: list[int]) -> tuple[int, int, float]:
    """(victim, partner, distance over radii) of the closest pair among ``alive`` indices."""
    idx = np.asarray(alive)
    gap = np.linalg.norm(centers[idx, None] - centers[None, idx], axis=2) / (radii[idx, None] + radii[None, idx])
    np.fill_diagonal(gap, np.inf)
    i, j = np.unravel_index(int(np.argmin(gap)), gap.shape)
    a, b = int(idx[i]), int(idx[j])
    key_a, key_b = (ranks[a], radii[a], a), (ranks[b], radii[b], b)
    victim, partner = (a, b) if key_a < key_b else (b, a)
    return victim, partner, float(gap[i, j])


def release_order(sections: Sequence[Section], overlap: float = 1.0) -> tuple[Release, ...]:
    """Every section in the order it gives up its ring (module doc), with its reason;
    ``overlap``: pairs closer than this (centre distance over the sum of the radii) go first."""
    frames = [section_frame(sec) for sec in sections]
    if not frames:
        return ()
    centers = np.array([fr.center for fr in frames])
    radii = np.array([fr.radius for fr in frames])
    ranks = np.array([_KIND_RANK.get(sec.kind, 1) for sec in sections])
    order: list[Release] = []
    alive = list(range(len(sections)))
    while len(alive) > 1:  # sections closer than their radii first: their rings would share the vertices
        victim, partner, gap = _closest_pair_victim(centers, radii, ranks, alive)
        if gap >= overlap:
            break
        order.append(Release(victim, f"overlaps section {partner} (centre distance {gap:.2f} x their radii): "
                                     "no room for both rings within inflate.max_faces"))
        alive.remove(victim)
    leaves = sorted((k for k in alive if sections[k].kind is NodeKind.LEAF), key=lambda k: (radii[k], k))
    order += [Release(k, "leaf tip: no room for its ring within inflate.max_faces") for k in leaves]
    alive = [k for k in alive if sections[k].kind is not NodeKind.LEAF]
    while len(alive) > 1:
        victim, partner, gap = _closest_pair_victim(centers, radii, ranks, alive)
        order.append(Release(victim, f"closest pair with section {partner} (centre distance {gap:.2f} x their "
                                     "radii): no room for both rings within inflate.max_faces"))
        alive.remove(victim)
    order += [Release(k, "last section: no room for its ring within inflate.max_faces") for k in alive]
    return tuple(order)


def dropped_sections(
    sections: Sequence[Section], order: Sequence[Release], released: Sequence[int], ringed: np.ndarray
) -> tuple[DroppedSection, ...]:
    """The sections released from the guard (indices ``released``) whose ring the final cage
    lacks (``ringed`` (s,) bool per section), in release order, with their reasons."""
    gone = set(int(k) for k in released)
    return tuple(
        DroppedSection(r.index, int(sections[r.index].node), sections[r.index].kind.value, r.reason)
        for r in order if r.index in gone and not ringed[r.index]
    )
