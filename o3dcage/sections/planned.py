"""The records of section planning: a planned section, and a planned section with its cut."""
from __future__ import annotations

from dataclasses import dataclass

from o3dcage.records import NodeKind, Section

#: planning-only kinds: sections added for bends / to split a cycle (both reported as BEND)
BEND = "bend"
FILL = "fill"
#: which section of two crossing ones is dropped first (lowest rank)
RANK = {BEND: 0, FILL: 0, NodeKind.JUNCTION_ARM: 1, NodeKind.JOINT: 2, NodeKind.LEAF: 3}


@dataclass(frozen=True, slots=True)
class PlannedSection:
    """A planned section: branch (or -1 for an isolated node), arc position, kind, node.

    ``kind`` is a NodeKind or one of the planning-only kinds ``BEND`` / ``FILL``.
    """

    branch: int
    s: float
    kind: object
    node: int

    @property
    def node_kind(self) -> NodeKind:
        return NodeKind.BEND if self.kind in (BEND, FILL) else NodeKind(self.kind)


@dataclass(frozen=True, eq=False, slots=True)
class CutSection:
    """A planned section and the section its plane cut from the mesh."""

    plan: PlannedSection
    section: Section
