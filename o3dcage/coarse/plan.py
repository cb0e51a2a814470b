"""Stages 6–7 on a skeleton and its joints: symmetry plane, sections, coarse cage.

:func:`sections_and_coarse` is the one chain of these stages, used by the
pipeline and by the benchmarks (``scripts/bench_coarse.py``,
``scripts/bench_symmetry.py``):

1. the symmetry plane is detected (``symmetry``); when the mesh is its own
   mirror image vertex for vertex under it (:func:`o3dcage.symmetry.mirror.mirror_mismatch`
   at most ``symmetry.exact_tolerance``), the skeleton and joints become one
   half and its mirror image (:func:`o3dcage.symmetry.mirror.mirror_half`): the
   positive half, else the negative one, with nodes within 0.5, else 1, else
   2 radii of the plane projected onto it — the first that has no more
   connected components than the skeleton (an edge to a dropped node can be
   what linked the half together).  When none does, or the sections or the
   coarse cage cannot be built on it, nothing is mirrored and the chain runs
   on the skeleton as it is (``mirror_refused`` says why);
2. sections are cut (:func:`o3dcage.sections.cut.cut_sections`); for an exact
   mirror, those of the negative side are replaced by the mirror images of
   the positive side's (:func:`o3dcage.symmetry.mirror.mirror_sections`);
3. the sections are symmetrised (Type I / II, :func:`o3dcage.symmetry.detect.symmetrize`);
4. the coarse cage is built (:func:`o3dcage.coarse.build.build_coarse_cage`); for an
   exact mirror it is replaced by its positive half glued to that half's
   mirror image (:func:`o3dcage.symmetry.mirror.mirror_coarse_cage`).  When that
   glued cage is not a valid cage (one shell, no crossings) the whole chain
   runs on the skeleton as it is, as in step 1.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from o3dcage.config import CageConfig, SectionsConfig, SymmetryConfig
from o3dcage.errors import StageError
from o3dcage.records import CoarseCage, Joints, Section, Shape, Skeleton


@dataclass(frozen=True, eq=False, slots=True)
class CagePlan:
    """What :func:`sections_and_coarse` made (unit space).

    skeleton, joints: those the sections were cut on (one half mirrored for an
    exact mirror); sections: symmetrised; plane: (4,) [n, d] or None;
    coarse: the coarse cage; facts: ``exact_mirror`` (the mirrored half was
    used: skeleton, joints, sections), ``coarse_mirrored`` (the same, for the
    glued coarse cage), ``mirror_mismatch`` (None without a plane) and, for a
    mirror image the mirroring failed on, ``mirror_refused`` (why).
    """

    skeleton: Skeleton
    joints: Joints
    sections: tuple[Section, ...]
    plane: np.ndarray | None
    coarse: CoarseCage
    facts: dict[str, Any] = field(default_factory=dict)


#: bands (× node radius) about the plane within which nodes are projected onto it, tried in turn
_MIRROR_BANDS = (0.5, 1.0, 2.0)


class _NoTimer:
    """A stand-in for :class:`o3dcage.pipeline.StageTimer` that measures nothing."""

    def stage(self, name: str):
        from contextlib import nullcontext

        return nullcontext()


def sections_and_coarse(
    shape: Shape, skeleton: Skeleton, joints: Joints, sections_cfg: SectionsConfig, symmetry_cfg: SymmetryConfig,
    cage_cfg: CageConfig, seed: int, timer=None,
) -> CagePlan:
    """The chain of the module docstring; ``timer`` (a ``StageTimer``, or
    None) gets the stages ``symmetry``, ``sections`` and ``coarse``."""
    from o3dcage.coarse.build import build_coarse_cage
    from o3dcage.symmetry.mirror import mirror_coarse_cage, mirror_half, mirror_mismatch, mirror_sections
    from o3dcage.sections.cut import cut_sections
    from o3dcage.symmetry.detect import detect_plane, symmetrize

    timer = timer if timer is not None else _NoTimer()
    facts: dict[str, Any] = {"exact_mirror": False, "mirror_mismatch": None, "coarse_mirrored": False}
    with timer.stage("symmetry"):
        plane = detect_plane(shape, symmetry_cfg, seed)
        exact = False
        if plane is not None:
            mismatch = mirror_mismatch(shape, plane)
            facts["mirror_mismatch"] = mismatch
            exact = bool(symmetry_cfg.exact_tolerance > 0 and mismatch <= symmetry_cfg.exact_tolerance)
        if exact:
            # the positive half first, then the negative one, then with the nodes within a wider band
            # projected onto the plane: the first half skeleton that does not fall apart (an edge to a
            # dropped node on the other side can be what linked, e.g., the legs to the pelvis)
            pieces = int(skeleton.components().max(initial=-1)) + 1
            exact, worst = False, pieces
            for near in _MIRROR_BANDS:
                for half_plane in (plane, -plane):
                    half_skeleton, half_joints = mirror_half(skeleton, joints, half_plane, near=near)
                    got = int(half_skeleton.components().max(initial=-1)) + 1
                    if got <= pieces:
                        exact = True
                        break
                    worst = max(worst, got)
                if exact:
                    break
            if not exact:
                facts["mirror_refused"] = (f"every mirrored half skeleton falls apart (up to {worst} components, "
                                           f"not {pieces})")
    if exact:
        try:
            with timer.stage("sections"):
                sections = cut_sections(shape, half_skeleton, half_joints, sections_cfg)
            with timer.stage("symmetry"):
                sections = symmetrize(mirror_sections(sections, half_skeleton, half_plane), plane, half_skeleton)
            with timer.stage("coarse"):
                coarse = mirror_coarse_cage(build_coarse_cage(shape, half_skeleton, sections, cage_cfg), half_plane)
            skeleton, joints = half_skeleton, half_joints
            facts["exact_mirror"] = facts["coarse_mirrored"] = True
        except StageError as exc:  # the chain on the skeleton as it is
            exact = False
            facts["mirror_refused"] = f"on the mirrored half skeleton: {exc.message}"
    if not exact:
        with timer.stage("sections"):
            sections = cut_sections(shape, skeleton, joints, sections_cfg)
        with timer.stage("symmetry"):
            if plane is not None:
                sections = symmetrize(sections, plane, skeleton)
        with timer.stage("coarse"):
            coarse = build_coarse_cage(shape, skeleton, sections, cage_cfg)
    return CagePlan(skeleton=skeleton, joints=joints, sections=tuple(sections), plane=plane, coarse=coarse,
                    facts=facts)
