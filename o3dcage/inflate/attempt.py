"""One method's attempt: build the cage, cut it at the section planes, refine it, verify it.

:func:`run_method` tries one method and returns a frozen :class:`Attempt`: the
cage as built (:mod:`o3dcage.inflate.built`), refined by the decimation ladder
(:func:`o3dcage.inflate.refine.refine_cage`) and verified — or why it stopped
(the builder's error, or a competitor that could not win).  A parts / split
cage that fails because it crosses itself (manifold3d's hull of a
near-degenerate piece can fold) is built once more with qhull-triangulated
piece hulls (``cfg.parts.robust_hulls``;
:func:`o3dcage.geometry.hulls.hull_manifold`); the first try is kept in the
attempt.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from o3dcage.config import InflateConfig, InflateMethod
from o3dcage.errors import StageError
from o3dcage.inflate.built import Builder, BuiltCage, InflationInputs
from o3dcage.inflate.refine import ExactCheck, Refined, refine_cage
from o3dcage.inflate.section_cuts import cut_at_sections
from o3dcage.records import Cage, Verification, mesh_volume
from o3dcage.verify.rings import RingRule


@dataclass(frozen=True, eq=False, slots=True)
class Attempt:
    """One try of one method (unit space).

    method: the method; time: seconds to build its cage (or to find it need
    not be built); built: the cage as built with its method's facts (None when
    the builder failed or the hull competitor was not built);
    volume_ratio_built: its c/v; refined: the decimation ladder's result (None
    when it did not run); refine_time: its seconds; cage / verification: the
    cage that counts (refined when the ladder verified one, else as built) and
    its exact verification (None when the attempt stopped before it: ``error``
    or ``skipped`` says why); time_verify: seconds of that last verification;
    convex_hull_ratio: the mesh's convex hull c/v (the hull competitor's bound);
    first_try: the failed try this one repeated with robust hulls; ringed: the
    sections its cage rings (:func:`o3dcage.verify.rings.check_rings`'s rule).
    """

    method: InflateMethod
    time: float
    built: BuiltCage | None = None
    volume_ratio_built: float | None = None
    refined: Refined | None = None
    refine_time: float = 0.0
    cage: Cage | None = None
    verification: Verification | None = None
    time_verify: float = 0.0
    error: str | None = None
    skipped: str | None = None
    convex_hull_ratio: float | None = None
    first_try: "Attempt | None" = None
    ringed: int = 0

    @property
    def ok(self) -> bool:
        """Its cage is verified."""
        return self.verification is not None and self.verification.ok

    @property
    def repair_rounds(self) -> int:
        return 0 if self.built is None else self.built.repair_rounds

    @property
    def outcome(self) -> "Attempt | None":
        """The try whose cage and verification count: this one when it has them,
        else the first try it repeated (when that has them), else None."""
        if self.verification is not None:
            return self
        if self.first_try is not None and self.first_try.verification is not None:
            return self.first_try
        return None

    def score(self, max_faces: int) -> tuple[bool, int, float, int]:
        """A cage within ``max_faces`` first, then the one that rings more sections, then the
        tighter one, then fewer faces."""
        assert self.verification is not None
        ver = self.verification
        return ver.faces > max_faces, -self.ringed, ver.volume_ratio, ver.faces

    def to_dict(self) -> dict[str, Any]:
        """The attempt's facts as JSON (``InflationResult.stats[method]``)."""
        out = self._own_dict()
        if self.first_try is not None and self.first_try.verification is not None:
            first = self.first_try.verification
            out["first_try"] = {"ok": False, "self_intersecting": True, "volume_ratio": first.volume_ratio,
                                "faces": first.faces, "time": self.first_try.time}
        return out

    def _own_dict(self) -> dict[str, Any]:
        if self.built is None:
            if self.error is not None:
                return {"ok": False, "error": self.error, "time": self.time}
            return {"ok": False, "time": self.time, "convex_hull_ratio": self.convex_hull_ratio,
                    "skipped": self.skipped}
        out: dict[str, Any] = self.built.facts.to_dict()
        out.update(time=self.time, faces_built=int(len(self.built.cage.faces)),
                   volume_ratio_built=self.volume_ratio_built)
        if self.verification is None:
            out.update(ok=False, skipped=self.skipped)
            return out
        if self.refined is not None:
            out["decimate"] = {**self.refined.to_dict(), "ok": self.refined.verification is not None,
                               "time": self.refine_time}
        ver = self.verification
        out.update(time_verify=self.time_verify, ok=ver.ok, volume_ratio=ver.volume_ratio, faces=ver.faces,
                   ringed=self.ringed)
        return out


def convex_hull_ratio(shape) -> float:
    """Volume of the mesh's convex hull over the mesh's (qhull): no cage holding it is tighter."""
    from scipy.spatial import QhullError

    from o3dcage.geometry.hulls import qhull_volume

    try:
        return qhull_volume(np.asarray(shape.vertices, dtype=np.float64)) / abs(shape.volume)
    except (QhullError, ValueError):
        return 0.0


def try_method(
    method: InflateMethod, inputs: InflationInputs, cfg: InflateConfig, check: ExactCheck, builder: Builder,
    beat: float = np.inf,
) -> Attempt:
    """Build, refine and verify one method's cage (no retry).

    A competitor whose cage as built is already at least as loose as ``beat``
    (the c/v to beat) stops there: decimation only grows a cage, and the
    shrink after it barely moves the vertices of a hull (they sit on the
    mesh's extreme points).  The hull is not even built when the mesh's convex
    hull (which it holds) is already that loose."""
    shape = inputs.shape
    t1 = time.perf_counter()
    if method is InflateMethod.hull and np.isfinite(beat):
        bound = convex_hull_ratio(shape)
        if bound >= beat * (1.0 + 1e-4):
            return Attempt(method, time.perf_counter() - t1, convex_hull_ratio=bound,
                           skipped=f"convex hull c/v {bound:.3f} >= {beat:.3f} to beat")
    try:
        built = builder(inputs, cfg)
    except StageError as exc:  # this method could not build a cage: the caller tries the next one
        return Attempt(method, time.perf_counter() - t1, error=exc.message)
    t2 = time.perf_counter()
    cage = built.cage
    if len(inputs.guard):
        # vertices on every section plane (the surface is unchanged), kept by the refinement
        cage = cut_at_sections(cage, inputs.guard)
    built_ratio = mesh_volume(cage.vertices, cage.faces) / abs(shape.volume)
    if built_ratio >= beat:
        return Attempt(method, t2 - t1, built, built_ratio,
                       skipped=f"built c/v {built_ratio:.3f} >= {beat:.3f} to beat")
    verification = None
    refined = None
    refine_time = 0.0
    if method is InflateMethod.mesh:
        # an offset mesh may cross itself: verify before refining it
        verification = check(cage.vertices, cage.faces)
    if (verification is None or verification.ok) and (len(cage.faces) > cfg.max_faces or cfg.shrink.sweeps > 0):
        verification = None
        # decimate / shrink first and verify the result; the cage as built is verified
        # only when that fails (it is then the fallback)
        refined = refine_cage(cage, shape, inputs.probe, cfg, check, guard=inputs.guard)
        if refined.verification is not None:
            cage, verification = refined.cage, refined.verification
        refine_time = time.perf_counter() - t2
    t3 = time.perf_counter()
    if verification is None:
        verification = check(cage.vertices, cage.faces)
    ringed = int(np.count_nonzero(replace(inputs.guard, rule=RingRule()).ringed(cage.vertices)))
    return Attempt(method, t2 - t1, built, built_ratio, refined, refine_time, cage, verification,
                   time.perf_counter() - t3, ringed=ringed)


def _needs_robust_hulls(attempt: Attempt, cfg: InflateConfig) -> bool:
    """A parts / split cage that failed crossing itself, built with manifold3d's hulls."""
    ver = attempt.verification
    return (ver is not None and not ver.ok and ver.self_intersecting and not cfg.parts.robust_hulls
            and attempt.method in (InflateMethod.parts, InflateMethod.split))


def run_method(
    method: InflateMethod, inputs: InflationInputs, cfg: InflateConfig, check: ExactCheck, builder: Builder,
    beat: float = np.inf,
) -> Attempt:
    """:func:`try_method`, repeated with robust hulls when its parts / split cage
    failed crossing itself (module doc); the repeat keeps the first try."""
    first = try_method(method, inputs, cfg, check, builder, beat)
    if not _needs_robust_hulls(first, cfg):
        return first
    robust = replace(cfg, parts=replace(cfg.parts, robust_hulls=True))
    return replace(try_method(method, inputs, robust, check, builder, beat), first_try=first)
