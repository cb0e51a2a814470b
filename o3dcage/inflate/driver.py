"""Cage inflation: anchors (Eq. 3–4), vertex solve (Eq. 5), iterations, repair.

:func:`inflate_cage` takes the coarse cage (built inside / on the mesh) and
pushes it out until it encloses the mesh.  The coarse cage is first cleaned
(manifold3d simplification within ``cfg.clean.coarse_simplify``,
near-coincident vertices welded: the slivers of a welded union otherwise fold
in the solve).  Then the methods of ``cfg.methods`` are tried in order
(default: mesh, split, parts, eq5, hull — eq5 folds on most real coarse cages
and, where it verifies, is looser than split):

- **mesh** (:func:`o3dcage.inflate.methods.build_mesh`): a mesh of at most
  ``cfg.mesh.max_faces`` faces offset by Δd;
- **eq5** (:mod:`o3dcage.inflate.eq5`): the paper's Sec. 3.6 on the coarse
  cage's own faces, with repair rounds;
- **split / parts** (:mod:`o3dcage.inflate.pieces`): every convex piece of
  the coarse cage pushed out to its mesh points and the pieces re-welded by a
  manifold3d union, concave pieces cut first (split);
- **hull** (:func:`o3dcage.inflate.methods.build_hull`): the last resort, one
  coarse convex hull pushed out by Δd.

Given the sections (``inflate_cage(..., sections=)``, with
``cfg.rings.keep``), every method's cage as built is cut along the section
planes and its refinement keeps the rings of the sections
(:mod:`o3dcage.inflate.section_cuts`, :mod:`o3dcage.inflate.ring_guard`);
the sections whose rings were given up for the face budget and that the
returned cage does not ring are :attr:`InflationResult.dropped`.

Each method's attempt (:mod:`o3dcage.inflate.attempt`) builds its cage,
refines it by the decimation ladder down to ``cfg.max_faces``
(:mod:`o3dcage.inflate.refine`: enclosing decimation, shrink, collapses tested
against the mesh) and verifies it exactly
(:func:`o3dcage.verify.checks.verify_arrays`); when no cage of the ladder
verifies, the cage as built is verified instead.  The first method whose cage
verifies within ``cfg.max_faces`` is kept; the methods of ``cfg.compete``
(cheap ones: the decimated hull wins on blobby shapes) then run too — the
hull not at all when the mesh's convex hull (which it holds) is already at
least as loose as the best, any one whose cage as built is already that
loose stops before its decimation — and the best verified cage (within the
face budget, then ringing the most sections, then lowest c/v, then fewest
faces) is returned.  When no method verifies, the last cage is returned with its
failing facts (``verification.ok`` False) — the pipeline reports it, never
silently.
"""
from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any, Callable, Mapping, Sequence

import numpy as np

from o3dcage.config import InflateConfig, InflateMethod, VerifyConfig
from o3dcage.errors import StageError
from o3dcage.inflate.anchors import resolve_face_parts
from o3dcage.inflate.attempt import Attempt, run_method
from o3dcage.inflate.built import Builder, InflationInputs
from o3dcage.inflate.clean import clean_cage, weld_close_vertices
from o3dcage.inflate.methods import BUILDERS
from o3dcage.inflate.probe import MeshProbe
from o3dcage.inflate.refine import ExactCheck
from o3dcage.inflate.solve import face_frames
from o3dcage.mesh.surface_points import surface_points
from o3dcage.inflate.ring_budget import DroppedSection, dropped_sections, release_order
from o3dcage.inflate.ring_guard import RingGuard
from o3dcage.records import Cage, CoarseCage, Section, Shape, Verification
from o3dcage.verify.rings import RingRule, check_rings, section_frame


@dataclass(frozen=True, eq=False, slots=True)
class SetupFacts:
    """The shared inputs of the attempts: coarse-cage faces before and after its
    clean-up, whether close vertices were welded, surface points, seconds."""

    coarse_faces_in: int
    coarse_faces: int
    coarse_welded: bool
    points: int
    time_setup: float

    def to_dict(self) -> dict[str, Any]:
        return {"coarse_faces_in": self.coarse_faces_in, "coarse_faces": self.coarse_faces,
                "coarse_welded": self.coarse_welded, "points": self.points, "time_setup": self.time_setup}


@dataclass(frozen=True, eq=False, slots=True)
class InflationResult:
    """The inflated cage (unit space) and what it took.

    cage: the inflated cage (eq5 keeps the coarse faces and face_part; parts
    re-welds them); verification: facts of the final cage against the shape;
    iterations: Eq. 5 least-squares passes per solve; repair_rounds: repair
    rounds of the returned method; method: the method of the returned cage;
    setup: the shared inputs' facts; attempts: every method tried, in order;
    time_total / cpu_total: wall and CPU seconds of the whole inflation;
    dropped: the sections whose rings were given up for the face budget and that
    the cage does not ring (:mod:`o3dcage.inflate.ring_budget`).
    """

    cage: Cage
    verification: Verification
    iterations: int
    repair_rounds: int
    method: InflateMethod
    setup: SetupFacts
    attempts: tuple[Attempt, ...]
    time_total: float
    cpu_total: float
    dropped: tuple[DroppedSection, ...] = ()

    @property
    def stats(self) -> dict[str, Any]:
        """The facts as JSON: the setup's, per method tried its attempt's
        (:meth:`Attempt.to_dict`), then ``method``, ``time_total``, ``cpu_total``."""
        out = self.setup.to_dict()
        out.update({a.method.value: a.to_dict() for a in self.attempts})
        out.update(method=self.method.value, time_total=self.time_total, cpu_total=self.cpu_total)
        return out


def prepare_inputs(
    shape: Shape, coarse: CoarseCage, cfg: InflateConfig, sections: Sequence[Section] = ()
) -> tuple[InflationInputs, bool]:
    """The inputs every method shares, and whether close coarse vertices were welded;
    ``sections`` (unit space): those whose rings the cage keeps."""
    mv = np.asarray(shape.vertices, dtype=np.float64)
    mf = np.asarray(shape.faces, dtype=np.int64)
    diag = float(np.linalg.norm(mv.max(axis=0) - mv.min(axis=0)))
    vpart = np.asarray(coarse.vertex_part, dtype=np.int64)
    cleaned = clean_cage(coarse.cage, cfg.clean.coarse_simplify * diag)
    welded = weld_close_vertices(cleaned.vertices, cleaned.faces, cleaned.face_part, cfg.clean.tie_tolerance * diag)
    if welded is not None:
        cleaned = welded
    coarse = CoarseCage(cage=cleaned, vertex_part=vpart, part_kind=coarse.part_kind)
    points, labels = surface_points(mv, mf, vpart, cfg.points.spacing * diag, cfg.points.budget)
    _, centroids, _ = face_frames(coarse.cage.vertices, coarse.cage.faces)
    n_parts = int(max(vpart.max(initial=-1), np.asarray(coarse.cage.face_part).max(initial=-1))) + 1
    counts = np.bincount(labels[labels >= 0], minlength=n_parts)
    face_part = resolve_face_parts(
        coarse.cage.face_part, centroids, mv, vpart, [np.zeros((c, 3)) for c in counts]
    )
    probe = MeshProbe(mv, mf, points, interior=coarse.cage.vertices)
    guard = RingGuard.empty()
    if cfg.rings.keep and len(sections):
        order = [release.index for release in release_order(sections)]
        rule = RingRule(slab=cfg.rings.slab, reach=cfg.rings.reach, min_vertices=cfg.rings.min_vertices,
                        max_gap_deg=cfg.rings.max_gap_deg)
        guard = RingGuard.of([section_frame(sec) for sec in sections], order, rule)
    inputs = InflationInputs(shape=shape, coarse=coarse, face_part=face_part, points=points, labels=labels,
                             probe=probe, delta=cfg.delta * diag, diag=diag, guard=guard)
    return inputs, welded is not None


def _pick(
    methods: list[InflateMethod], compete: list[InflateMethod], run: Callable[[InflateMethod, float], Attempt],
    max_faces: int,
) -> tuple[Attempt | None, dict[InflateMethod, Attempt]]:
    """Run the methods in order until one verifies within ``max_faces``, then the
    competitors; the best verified attempt (:meth:`Attempt.score`; else the last one
    with a cage), and every attempt by method.  ``run(method, beat) -> Attempt``;
    while the best cage is above the budget, no competitor is stopped early."""
    attempts: dict[InflateMethod, Attempt] = {}
    result = None

    def better(got: Attempt) -> bool:
        if result is None or not result.ok:
            return True
        return got.ok and got.score(max_faces) < result.score(max_faces)

    for method in methods:
        attempts[method] = run(method, np.inf)
        got = attempts[method].outcome
        if got is None or not better(got):
            continue
        result = got
        if got.ok and got.verification.faces <= max_faces:
            break
    if result is not None and result.ok:
        # cheap competitors (cfg.compete) also run; the best verified cage wins
        for method in compete:
            if method in attempts:
                continue
            within = result.verification.faces <= max_faces
            attempts[method] = run(method, result.verification.volume_ratio if within else np.inf)
            got = attempts[method].outcome
            if got is not None and got.ok and better(got):
                result = got
    return result, attempts


def inflate_cage(
    shape: Shape, coarse: CoarseCage, cfg: InflateConfig, verify_cfg: VerifyConfig,
    builders: Mapping[InflateMethod, Builder] = BUILDERS, sections: Sequence[Section] = (),
) -> InflationResult:
    """Inflate ``coarse`` around ``shape`` (both in unit space); see module doc.
    ``sections`` (unit space): the sections whose rings the cage keeps (none: no rings kept).

    ``builders``: the builder of each method (default
    :data:`o3dcage.inflate.methods.BUILDERS`); a caller may swap one, e.g. to
    wrap it with a check of its own."""
    t0 = time.perf_counter()
    c0 = time.process_time()
    coarse_faces_in = int(len(coarse.cage.faces))
    inputs, welded = prepare_inputs(shape, coarse, cfg, sections)
    check = ExactCheck(inputs.probe.vertices, inputs.probe.faces, verify_cfg, inputs.probe.scene)
    setup = SetupFacts(coarse_faces_in, int(len(inputs.coarse.cage.faces)), welded, int(len(inputs.points)),
                       time.perf_counter() - t0)
    methods = [InflateMethod(m) for m in cfg.methods] or [InflateMethod.eq5]
    compete = [InflateMethod(m) for m in cfg.compete]

    def run(method: InflateMethod, beat: float) -> Attempt:
        return run_method(method, inputs, cfg, check, builders[method], beat)

    result, attempts = _pick(methods, compete, run, cfg.max_faces)
    if result is None:
        raise StageError(
            "inflate", "no inflation method produced a cage: "
            + "; ".join(f"{m}: {attempts[m].error if attempts[m].error is not None else '?'}" for m in methods),
        )
    return InflationResult(
        cage=result.cage, verification=result.verification, iterations=cfg.eq5.iterations,
        repair_rounds=result.repair_rounds, method=result.method, setup=setup, attempts=tuple(attempts.values()),
        time_total=time.perf_counter() - t0, cpu_total=time.process_time() - c0,
        dropped=_dropped(sections, result),
    )


def _dropped(sections: Sequence[Section], result: Attempt) -> tuple[DroppedSection, ...]:
    """The sections the returned attempt released for the face budget and its cage does not ring."""
    refined = result.refined
    if not sections or refined is None or refined.verification is None or result.cage is not refined.cage:
        return ()
    ringed = check_rings(result.cage.vertices, sections).ringed
    return dropped_sections(sections, release_order(sections), refined.facts.released, ringed)
