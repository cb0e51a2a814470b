"""What every inflation method starts from and what it returns.

:class:`InflationInputs` is prepared once per inflation (the cleaned coarse
cage, the mesh's surface points, the probe); a method's builder
(``Builder``: ``(inputs, cfg) -> BuiltCage``) turns it into a cage *as built*,
before any decimation or verification, with the facts of its own steps.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Callable, Union

import numpy as np

from o3dcage.config import InflateConfig
from o3dcage.inflate.probe import MeshProbe, Offenders
from o3dcage.inflate.ring_guard import RingGuard
from o3dcage.records import Cage, CoarseCage, Shape


@dataclass(frozen=True, eq=False, slots=True)
class InflationInputs:
    """The inputs every method shares (unit space).

    shape: the mesh; coarse: the coarse cage after its clean-up (simplified,
    close vertices welded); face_part: (f,) int64 the mesh part of every
    coarse face (unknown parts resolved); points: (k, 3) float64 the mesh's
    surface points (its vertices first), labels: (k,) their parts; probe: the
    mesh side of the repair checks; delta: Δd (absolute); diag: the mesh's
    bounding-box diagonal; guard: the sections whose rings the cage keeps
    (:mod:`o3dcage.inflate.ring_guard`; none by default).
    """

    shape: Shape
    coarse: CoarseCage
    face_part: np.ndarray
    points: np.ndarray
    labels: np.ndarray
    probe: MeshProbe
    delta: float
    diag: float
    guard: RingGuard = field(default_factory=RingGuard.empty)


@dataclass(frozen=True, eq=False, slots=True)
class RepairRound:
    """What the probe found in one repair round (:class:`o3dcage.inflate.probe.Offenders`
    counts); ``self_crossings``: crossing face pairs of the cage (eq5 only, else None)."""

    mesh_edge_hits: int
    cage_edge_hits: int
    outside_points: int
    cavity_points: int
    self_crossings: int | None = None

    @staticmethod
    def of(found: Offenders, self_crossings: int | None = None) -> "RepairRound":
        return RepairRound(found.mesh_edge_hits, found.cage_edge_hits, found.outside_points, found.cavity_points,
                           self_crossings)

    @property
    def misses(self) -> int:
        """All that is still wrong: crossings, edge hits of the mesh, points outside."""
        return (self.self_crossings or 0) + self.outside_points + self.mesh_edge_hits + self.cavity_points

    def to_dict(self) -> dict[str, int]:
        out = {"mesh_edge_hits": self.mesh_edge_hits, "cage_edge_hits": self.cage_edge_hits,
               "outside_points": self.outside_points, "cavity_points": self.cavity_points}
        if self.self_crossings is not None:
            out["self_crossings"] = self.self_crossings
        return out


def _history(rounds: tuple[RepairRound, ...]) -> list[dict[str, int]]:
    return [r.to_dict() for r in rounds]


@dataclass(frozen=True, eq=False, slots=True)
class Eq5Facts:
    """The eq5 solve: worst plane violation left, repair rounds, (face, point)
    support pairs, vertices tied to a neighbour, faces too thin for a plane."""

    plane_violation: float
    repair_history: tuple[RepairRound, ...]
    support_pairs: int
    tied_vertices: int
    planeless_faces: int

    def to_dict(self) -> dict[str, Any]:
        return {"plane_violation": self.plane_violation, "repair_history": _history(self.repair_history),
                "support_pairs": self.support_pairs, "tied_vertices": self.tied_vertices,
                "planeless_faces": self.planeless_faces}


@dataclass(frozen=True, eq=False, slots=True)
class PartsFacts:
    """The parts / split inflation: repair rounds, convex pieces welded, and the
    weld simplification when it had to be dropped (0.0; None = kept)."""

    repair_history: tuple[RepairRound, ...]
    pieces: int
    weld_simplify: float | None = None

    def to_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {"repair_history": _history(self.repair_history), "pieces": self.pieces}
        if self.weld_simplify is not None:
            out["weld_simplify"] = self.weld_simplify
        return out


@dataclass(frozen=True, eq=False, slots=True)
class HullFacts:
    """The hull method: the planes of its polytope (no repair rounds)."""

    planes: int

    def to_dict(self) -> dict[str, Any]:
        return {"repair_history": [], "planes": self.planes}


@dataclass(frozen=True, eq=False, slots=True)
class MeshFacts:
    """The mesh method (no repair rounds, nothing else to tell)."""

    def to_dict(self) -> dict[str, Any]:
        return {"repair_history": []}


MethodFacts = Union[Eq5Facts, PartsFacts, HullFacts, MeshFacts]


@dataclass(frozen=True, eq=False, slots=True)
class BuiltCage:
    """A method's cage as built (unit space), its repair rounds and facts."""

    cage: Cage
    repair_rounds: int
    facts: MethodFacts


#: a method's builder; raises :class:`o3dcage.errors.StageError` when it cannot build a cage
Builder = Callable[[InflationInputs, InflateConfig], BuiltCage]
