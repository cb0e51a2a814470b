"""Buried tubes: a cage rebuilt with clipped junctions where a branch owns no face.

A tube can lie wholly inside its neighbours (a junction hull bulging past the
tube's quad plane, a short tube between two junctions, a tapered tube beside a
wider limb) and own no face of the union.  The cage is then built again with
the junctions next to it *clipped*: each junction's hull cut back to its own
side of its quad planes, reaching ``CLIP_OVERLAPS`` past them into the tubes
(:func:`o3dcage.coarse.junctions.clipped_junction`, :func:`expose_buried_tubes`);
the first rebuild that is valid, one shell and buries no branch is kept (else
the one burying the fewest, when fewer).  A branch counts as buried when none of
its tubes owns a face.  A cone junction is first clipped only where its clipped
hull swallows no section, and anyway only when no such rebuild keeps every
branch.  Cages that bury no branch are untouched.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from o3dcage.coarse.junctions import CLIP_OVERLAPS, clipped_junction, swallows
from o3dcage.coarse.labels import FaceLabels, face_parts
from o3dcage.coarse.parts import Mesh, Part
from o3dcage.coarse.union import collapse_union, unite
from o3dcage.records import Section


@dataclass(frozen=True, eq=False, slots=True)
class RebuiltCage:
    """A coarse cage rebuilt with clipped junctions: vertices (n, 3) float64, faces
    (m, 3) int, the part meshes it was made of, and its face labels."""

    vertices: np.ndarray
    faces: np.ndarray
    meshes: list[Mesh | None]
    labels: FaceLabels


@dataclass(frozen=True, slots=True)
class _ClipTrial:
    """One way to clip the junctions next to the buried tubes.

    strict: a junction to keep whole is left unclipped where its clipped hull swallows
    a section; overlap: how far the clipped hull reaches into the tubes; only: the quad
    planes to clip by (None: every quad plane of the junction); spare: planes that
    would cut another of the junction's quads are not cut."""

    strict: bool
    overlap: float
    only: frozenset[int] | None
    spare: bool


@dataclass(frozen=True, eq=False, slots=True)
class _Clipper:
    """Clipped junction meshes, each built once: a later trial with the same key
    (junction, overlap, planes, sparing) reuses the mesh and its swallow test."""

    parts: list[Part]
    sections: tuple[Section, ...]
    keep: set[int] | frozenset[int]
    cache: dict[tuple, tuple[Mesh | None, bool]]

    def clip(self, k: int, trial: _ClipTrial) -> tuple[Mesh | None, bool]:
        """(junction k clipped as ``trial`` asks, or None; whether it is one to keep
        whole and its clipped hull swallows a section)."""
        key = (k, trial.overlap, trial.only is None, trial.spare)
        if key not in self.cache:
            mesh = clipped_junction(self.parts[k], self.sections, trial.only, trial.overlap, trial.spare)
            self.cache[key] = (
                mesh, mesh is not None and k in self.keep and swallows(self.parts[k], self.sections, mesh[0])
            )
        return self.cache[key]


def buried_tubes(parts: list[Part], face_part: np.ndarray) -> list[int]:
    """The tube parts of the skeleton branches none of whose tubes owns a face of
    the cage ((f,) ``face_part``; buried in their neighbours).  A branch that keeps
    one tube keeps its control sections: its other tubes' faces went to that tube or
    a neighbour."""
    alive = set(np.unique(face_part).tolist())
    kept = {p.branch for k, p in enumerate(parts) if p.kind == "tube" and k in alive}
    return [k for k, p in enumerate(parts) if p.kind == "tube" and p.branch not in kept]


def expose_buried_tubes(
    parts: list[Part], meshes: list[Mesh | None], sections: tuple[Section, ...], merge_tolerance: float,
    jitter: float, buried: list[int], keep: set[int] | frozenset[int] = frozenset(),
) -> RebuiltCage | None:
    """Rebuild a cage whose ``buried`` tubes own no face with the junctions next to
    them clipped.  Tried in turn, for each overlap of ``CLIP_OVERLAPS``: clipped by
    the buried tubes' own quad planes, sparing the planes that cut through a
    junction's other quads; the same without sparing; by every quad plane of those
    junctions, without sparing (a trial whose clipped junctions equal an earlier
    one's is skipped).  A rebuild counts when its union is one shell and, as in
    :func:`o3dcage.coarse.union.assemble`, closed and free of crossings after the
    collapses.  Returns the first that buries no tube, else the one burying the
    fewest (then with the fewest faces) when that is fewer than ``buried``, else
    None.  A junction of ``keep`` (a cone junction: its hull would swallow a
    section) is first clipped only where the clipped hull swallows none; the same
    trials with it clipped all the same come last, when none of those keeps every
    branch (a tube of its own for the buried branch weighs more than a section
    corner inside the junction, and a branch the clipped hull would bury counts
    against the rebuild).

    The order puts the larger overlap first (fewer faces: the union's cut faces
    merge with their neighbours more often) and the shell test before the
    collapses (the costly half of a rebuild, which cannot join shells)."""
    planes = frozenset(i for k in buried for i, _ in parts[k].borders)
    near = [k for k, p in enumerate(parts)
            if p.kind == "junction" and not p.apexes and any(i in planes for i, _ in p.borders)]
    clipper = _Clipper(parts, sections, keep, {})
    best = None
    seen: list[list[Mesh | None]] = []
    for trial in _clip_trials(planes, bool(keep)):
        clipped = list(meshes)
        for k in near:
            mesh, swallowing = clipper.clip(k, trial)
            if mesh is not None and not (trial.strict and swallowing):
                clipped[k] = mesh
        if all(clipped[k] is meshes[k] for k in near) or any(_same_meshes(clipped, t, near) for t in seen):
            continue  # no junction could be clipped, or clipped as before
        seen.append(clipped)
        rebuilt = _rebuild(parts, clipped, sections, merge_tolerance, jitter)
        if rebuilt is None:
            continue
        rank = (len(buried_tubes(parts, rebuilt.labels.face_part)), len(rebuilt.faces))
        if rank[0] < len(buried) and (best is None or rank < best[0]):
            best = (rank, rebuilt)
        if rank[0] == 0:
            return best[1]
    return None if best is None else best[1]


def _clip_trials(planes: frozenset[int], keep_any: bool) -> list[_ClipTrial]:
    """The trials of :func:`expose_buried_tubes`, in order (the non-strict round only
    when there are junctions to keep)."""
    return [
        _ClipTrial(strict, overlap, only, spare)
        for strict in ((True, False) if keep_any else (True,))
        for overlap in CLIP_OVERLAPS
        for only, spare in ((planes, True), (planes, False), (None, False))
    ]


def _rebuild(
    parts: list[Part], meshes: list[Mesh | None], sections: tuple[Section, ...], merge_tolerance: float,
    jitter: float,
) -> RebuiltCage | None:
    """The cage on ``meshes``; None when not closed, not one shell (clipped junctions
    that no longer hold on to a neighbour) or still crossing after the collapses."""
    united = unite(parts, meshes, sections, merge_tolerance, jitter)
    if united is None or united.shells != 1:
        return None
    result = collapse_union(parts, sections, united.vertices, united.faces, united.crossing, jitter)
    if result is None:
        return None
    vertices, faces = result
    return RebuiltCage(vertices, faces, meshes, face_parts(parts, meshes, sections, vertices, faces, jitter))


def _same_meshes(a: list[Mesh | None], b: list[Mesh | None], indices: list[int]) -> bool:
    """Whether the part meshes ``a[k]`` and ``b[k]`` are equal for every k of ``indices``."""
    return all(
        a[k] is b[k]
        or (a[k] is not None and b[k] is not None and all(np.array_equal(x, y) for x, y in zip(a[k], b[k])))
        for k in indices
    )
