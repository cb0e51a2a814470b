"""Stages 6–7 on a skeleton and its joints: symmetry plane, sections, coarse cage.

:func:`sections_and_coarse` is the one chain of these stages, used by the
pipeline and by the benchmarks (``scripts/bench_coarse.py``,
``scripts/bench_symmetry.py``):

1. the symmetry plane is detected (``symmetry``); when the mesh is its own
   mirror image vertex for vertex under it (:func:`o3dcage.mirror.mirror_mismatch`
   at most ``symmetry.exact_tolerance``), the skeleton and joints become one
   half and its mirror image (:func:`o3dcage.mirror.mirror_half`);
2. sections are cut (:func:`o3dcage.sections.cut_sections`); for an exact
   mirror, those of the negative side are replaced by the mirror images of
   the positive side's (:func:`o3dcage.mirror.mirror_sections`);
3. the sections are symmetrised (Type I / II, :func:`o3dcage.symmetry.symmetrize`);
4. the coarse cage is built (:func:`o3dcage.coarse.build_coarse_cage`); for an
   exact mirror it is replaced by its positive half glued to that half's
   mirror image (:func:`o3dcage.mirror.mirror_coarse_cage`) — when that glued
   cage is not a valid cage, the unmirrored one is kept and the facts say why.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .config import CageConfig, SectionsConfig, SymmetryConfig
from .errors import StageError
from .records import CoarseCage, Joints, Section, Shape, Skeleton


@dataclass(frozen=True, eq=False, slots=True)
class CagePlan:
    """What :func:`sections_and_coarse` made (unit space).

    skeleton, joints: those the sections were cut on (one half mirrored for an
    exact mirror); sections: symmetrised; plane: (4,) [n, d] or None;
    coarse: the coarse cage; facts: ``exact_mirror``, ``mirror_mismatch``
    (None without a plane), ``coarse_mirrored`` and, when the glued cage was
    refused, ``coarse_mirror_refused`` (why).
    """

    skeleton: Skeleton
    joints: Joints
    sections: tuple[Section, ...]
    plane: np.ndarray | None
    coarse: CoarseCage
    facts: dict[str, Any] = field(default_factory=dict)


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
    from .coarse import build_coarse_cage
    from .mirror import mirror_coarse_cage, mirror_half, mirror_mismatch, mirror_sections
    from .sections import cut_sections
    from .symmetry import detect_plane, symmetrize

    timer = timer if timer is not None else _NoTimer()
    facts: dict[str, Any] = {"exact_mirror": False, "mirror_mismatch": None, "coarse_mirrored": False}
    with timer.stage("symmetry"):
        plane = detect_plane(shape, symmetry_cfg, seed)
        if plane is not None:
            mismatch = mirror_mismatch(shape, plane)
            facts["mirror_mismatch"] = mismatch
            facts["exact_mirror"] = bool(symmetry_cfg.exact_tolerance > 0 and mismatch <= symmetry_cfg.exact_tolerance)
        if facts["exact_mirror"]:
            skeleton, joints = mirror_half(skeleton, joints, plane)
    with timer.stage("sections"):
        sections = cut_sections(shape, skeleton, joints, sections_cfg)
    with timer.stage("symmetry"):
        if facts["exact_mirror"]:
            sections = mirror_sections(sections, skeleton, plane)
        if plane is not None:
            sections = symmetrize(sections, plane, skeleton)
    with timer.stage("coarse"):
        coarse = build_coarse_cage(shape, skeleton, sections, cage_cfg)
        if facts["exact_mirror"]:
            try:
                coarse = mirror_coarse_cage(coarse, plane)
                facts["coarse_mirrored"] = True
            except StageError as exc:  # the unmirrored cage is still a valid cage
                facts["coarse_mirror_refused"] = exc.message
    return CagePlan(skeleton=skeleton, joints=joints, sections=tuple(sections), plane=plane, coarse=coarse,
                    facts=facts)
