"""Refinement of a built cage: the decimation ladder, checked.

Every candidate cage goes through rounds of enclosing decimation down to
``cfg.max_faces`` (:mod:`o3dcage.inflate.decimate`: edge collapses that only
grow the cage, each capped at ``cfg.decimate.max_cost`` × the mesh volume, the
cap growing when the collapses stall above the target), each followed by a
shrink (:mod:`o3dcage.inflate.shrink`: vertices moved back towards the mesh
while the swept region stays free of it; ``cfg.shrink.sweeps`` sweeps,
``cfg.shrink.sweeps_between`` while the cage is still above the target).  A
cage stuck above ``cfg.max_faces`` at a cap level (from
``cfg.mesh_collapse.level`` on) first gets collapses tested against the mesh
rather than the old cage (:mod:`o3dcage.inflate.mesh_collapse`; they may cut
into the old cage, so they cost far less volume) and a shrink of its own,
before the cap is raised; a cage still above the target after the last level
gets the full ``cfg.shrink.sweeps`` shrink too.

With a ring guard (:mod:`o3dcage.inflate.ring_guard`) every collapse and every
shrink move keeps the guarded sections ringed.  The guard first gives up the
sections beyond what ``cfg.max_faces`` has room for
(:func:`o3dcage.inflate.ring_budget.ring_capacity`), then, from cap level
``cfg.rings.release_level`` on, a ladder stalled above the target gives up
more (the next ones of the release order) before the cap grows; a cage still
above the target after the last level gets one level without a cap
(``cfg.decimate.uncapped_last``).  The sections given up are in the facts
(``released``).

:func:`refine_cage` first runs this ladder with its intermediate cages
presumed verified (:class:`PresumedCheck`) and verifies the cage it ends with
exactly (:class:`ExactCheck`); when that one fails, the ladder runs again with
every round's cage verified: a shrunk cage the mesh pokes out of gets the
vertices around the leak (the parts of ``mesh - cage``) put back and is
verified again (``cfg.shrink.repairs`` times), after that the decimated cage it
came from is verified instead; the last one that verifies is kept (a failing
round stops the refinement).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable, Literal, Protocol, Union

import numpy as np

from o3dcage.config import InflateConfig, VerifyConfig
from o3dcage.inflate.decimate import DecimationFacts, decimate_enclosing
from o3dcage.inflate.mesh_collapse import MeshCollapseFacts, collapse_against_mesh
from o3dcage.inflate.probe import MeshProbe
from o3dcage.inflate.ring_budget import ring_capacity
from o3dcage.inflate.ring_guard import RingGuard
from o3dcage.inflate.shrink import MeshSide, ShrinkFacts, ShrinkResult, revert_near, shrink_cage
from o3dcage.records import Cage, Shape, Verification, mesh_volume
from o3dcage.verify.checks import outside_points, verify_arrays

#: the shrink the ladder runs (signature of :func:`o3dcage.inflate.shrink.shrink_cage`)
Shrink = Callable[..., ShrinkResult]


class Check(Protocol):
    """``check(vertices (c, 3), faces (f, 3)) -> Verification`` of cages against one mesh;
    ``manifold``: the mesh's manifold3d solid (None when the check never fails)."""

    manifold: Any

    def __call__(self, v: np.ndarray, f: np.ndarray) -> Verification: ...


class ExactCheck:
    """Exact verification of cages against one mesh (its manifold3d object and
    Open3D scene built once)."""

    def __init__(self, mv: np.ndarray, mf: np.ndarray, verify_cfg: VerifyConfig, scene) -> None:
        from o3dcage.geometry.manifold_ops import to_manifold

        self.mv, self.mf, self.cfg, self.scene = mv, mf, verify_cfg, scene
        self.manifold = to_manifold(mv, mf)

    def __call__(self, v: np.ndarray, f: np.ndarray) -> Verification:
        return verify_arrays(self.mv, self.mf, v, f, self.cfg, mesh_manifold=self.manifold, mesh_scene=self.scene)


class PresumedCheck:
    """Stand-in for :class:`ExactCheck` on the intermediate cages of the decimation
    ladder: every cage is taken as verified (its c/v measured, nothing else), so
    leaks are neither found nor repaired; :func:`refine_cage` checks the result."""

    manifold = None

    def __init__(self, volume: float) -> None:
        self.mesh_volume = float(volume)

    def __call__(self, v: np.ndarray, f: np.ndarray) -> Verification:
        cage_volume = mesh_volume(v, f)
        return Verification(
            watertight=True, enclosing=True, self_intersecting=False, cage_volume=cage_volume,
            mesh_volume=self.mesh_volume, volume_ratio=cage_volume / self.mesh_volume, faces=int(len(f)),
            outside_volume=0.0, max_outside_distance=0.0, min_gap=float("nan"), vertices=int(len(v)),
            details={"presumed": True},
        )


def _presumed(ver: Verification) -> bool:
    return bool(ver.details.get("presumed"))


@dataclass(frozen=True, eq=False, slots=True)
class CheckedRound:
    """A ladder round's cage after its shrink: faces, c/v, whether it verified (or
    was presumed to), and whether the shrink was undone because its cage failed."""

    faces: int
    volume_ratio: float
    ok: bool
    presumed: bool
    shrink_rejected: bool

    @staticmethod
    def of(faces: int, ver: Verification, shrink_rejected: bool) -> "CheckedRound":
        return CheckedRound(int(faces), ver.volume_ratio, ver.ok, _presumed(ver), shrink_rejected)

    def to_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {"faces": self.faces, "volume_ratio": self.volume_ratio, "ok": self.ok}
        if self.presumed:
            out["presumed"] = True
        if self.shrink_rejected:
            out["shrink_rejected"] = True
        return out


@dataclass(frozen=True, eq=False, slots=True)
class DecimateRound:
    """A ladder round's decimation at cap level ``level``."""

    level: int
    facts: DecimationFacts

    def to_dict(self) -> dict[str, Any]:
        return {**self.facts.to_dict(), "level": self.level}


@dataclass(frozen=True, eq=False, slots=True)
class ShrinkRun:
    """One shrink of the ladder and the leak repairs its cage needed."""

    facts: ShrinkFacts
    repairs: int

    def to_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = self.facts.to_dict()
        if self.repairs:
            out["repairs"] = self.repairs
        return out


@dataclass(frozen=True, eq=False, slots=True)
class MeshCollapseRun:
    """Collapses tested against the mesh at cap level ``level``; when they left
    fewer faces, the cage's faces, its check after the shrink and whether the
    shrink was undone (else ``verification`` is None)."""

    level: int
    facts: MeshCollapseFacts
    faces: int = 0
    verification: Verification | None = None
    shrink_rejected: bool = False

    def to_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {**self.facts.to_dict(), "level": self.level}
        ver = self.verification
        if ver is None:
            return out
        out.update(faces=self.faces, volume_ratio=ver.volume_ratio, ok=ver.ok, shrink_rejected=self.shrink_rejected)
        if _presumed(ver):
            out["presumed"] = True
        if not ver.ok:
            out.update(watertight=ver.watertight, enclosing=ver.enclosing, self_intersecting=ver.self_intersecting,
                       outside_volume=ver.outside_volume, max_outside_distance=ver.max_outside_distance)
        return out


@dataclass(frozen=True, eq=False, slots=True)
class FinalShrink:
    """The full shrink of a cage the ladder left above the target, and whether it was undone."""

    verification: Verification
    rejected: bool

    def to_dict(self) -> dict[str, Any]:
        ver = self.verification
        out: dict[str, Any] = {"ok": ver.ok, "rejected": self.rejected, "volume_ratio": ver.volume_ratio}
        if _presumed(ver):
            out["presumed"] = True
        return out


LadderRound = Union[DecimateRound, CheckedRound]


@dataclass(frozen=True, eq=False, slots=True)
class LadderFacts:
    """What one run of the ladder did, in order: its rounds (decimations and the
    checked cages after them), the shrinks, the mesh collapses, the final shrink,
    and the guarded sections it released for the face budget (their ids, in order)."""

    rounds: tuple[LadderRound, ...]
    shrinks: tuple[ShrinkRun, ...]
    mesh_collapses: tuple[MeshCollapseRun, ...]
    final_shrink: FinalShrink | None
    released: tuple[int, ...] = ()

    @property
    def checks(self) -> tuple[CheckedRound, ...]:
        return tuple(r for r in self.rounds if isinstance(r, CheckedRound))

    def to_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {"rounds": [r.to_dict() for r in self.rounds],
                               "shrink": [s.to_dict() for s in self.shrinks]}
        if self.mesh_collapses:
            out["mesh_collapse"] = [m.to_dict() for m in self.mesh_collapses]
        if self.final_shrink is not None:
            out["final_shrink"] = self.final_shrink.to_dict()
        if self.released:
            out["released"] = list(self.released)
        return out


@dataclass(frozen=True, eq=False, slots=True)
class LadderRun:
    """The ladder's cage (its input when no round's cage verified: then
    ``verification`` is None) and what the run did."""

    cage: Cage
    verification: Verification | None
    facts: LadderFacts


@dataclass(frozen=True, eq=False, slots=True)
class Refined:
    """The result of :func:`refine_cage`: the refined cage and its exact check
    (None: no cage of the ladder verified, ``cage`` is the input), the facts
    of the ladder run that gave it, which run that was (``last``: the presumed
    one, its last cage verified; ``every``: the one verifying every cage), and
    the exact check of the presumed run's failing last cage (else None)."""

    cage: Cage
    verification: Verification | None
    facts: LadderFacts
    verified: Literal["last", "every"]
    presumed_failed: Verification | None

    def to_dict(self) -> dict[str, Any]:
        failed = self.presumed_failed
        return {**self.facts.to_dict(), "verified": self.verified, "presumed_failed": None if failed is None else {
            "faces": failed.faces, "volume_ratio": failed.volume_ratio, "watertight": failed.watertight,
            "enclosing": failed.enclosing, "self_intersecting": failed.self_intersecting}}


@dataclass(frozen=True, eq=False, slots=True)
class _Step:
    """A cage of the ladder that verified (or was presumed to)."""

    vertices: np.ndarray
    faces: np.ndarray
    verification: Verification


class _Ladder:
    """One run of :func:`decimation_ladder`; collects its facts as it goes."""

    def __init__(
        self, shape: Shape, probe: MeshProbe, cfg: InflateConfig, check: Check, shrink: Shrink, guard: RingGuard
    ) -> None:
        self.cfg, self.check, self.shrink, self.guard = cfg, check, shrink, guard
        self.mv = np.asarray(shape.vertices, dtype=np.float64)
        self.mf = np.asarray(shape.faces, dtype=np.int64)
        diag = shape.bbox_diagonal
        self.cap = cfg.decimate.max_cost * abs(shape.volume)
        self.clearance = cfg.delta * diag
        self.tidy = cfg.clean.tidy_tolerance * diag
        self.points = probe.points
        self.side = MeshSide(self.mv, self.mf, probe.points, probe.scene)  # the shrink / mesh-collapse tests
        self.rounds: list[LadderRound] = []
        self.shrinks: list[ShrinkRun] = []
        self.mesh_collapses: list[MeshCollapseRun] = []
        self.final_shrink: FinalShrink | None = None
        self.released: list[int] = []  # the guarded sections released for the face budget, in order

    def facts(self) -> LadderFacts:
        return LadderFacts(tuple(self.rounds), tuple(self.shrinks), tuple(self.mesh_collapses), self.final_shrink,
                           tuple(self.released))

    @property
    def top_level(self) -> int:
        """The last cap level: decimate.cap_levels, one more (uncapped) with decimate.uncapped_last."""
        return self.cfg.decimate.cap_levels + int(self.cfg.decimate.uncapped_last)

    def level_cap(self, level: int) -> float:
        """The most volume one collapse may add at cap level ``level`` (none above decimate.cap_levels)."""
        if level > self.cfg.decimate.cap_levels:
            return np.inf
        return self.cap * self.cfg.decimate.cap_growth**level

    def shrink_and_check(
        self, v2: np.ndarray, f2: np.ndarray, sweeps: int | None = None
    ) -> tuple[np.ndarray, Verification, bool]:
        """Shrink (``sweeps``; by default cfg.shrink.sweeps, cfg.shrink.sweeps_between while
        above max_faces) and check; the shrink's tests are local (float32 rays), so when
        its cage fails the unshrunk one is checked instead (then True)."""
        cfg = self.cfg
        if sweeps is None:
            sweeps = cfg.shrink.sweeps if len(f2) <= cfg.max_faces else cfg.shrink.sweeps_between
        if cfg.shrink.sweeps <= 0 or sweeps <= 0:
            return v2, self.check(v2, f2), False
        shrunk = self.shrink(v2, f2, self.mv, self.mf, self.points, self.clearance, sweeps=sweeps,
                             mesh_side=self.side, guard=self.guard)
        v3 = shrunk.vertices
        ver = self.check(v3, f2)
        repairs = 0
        for _ in range(cfg.shrink.repairs):
            if ver.ok or not ver.watertight or ver.self_intersecting:
                break
            # the mesh pokes out somewhere: the vertices around it go back, the rest stay shrunk
            leaks = outside_points(self.mv, self.mf, v3, f2, self.check.manifold)
            if len(leaks) == 0:
                break
            v3 = revert_near(v3, v2, f2, leaks, rings=1)
            ver = self.check(v3, f2)
            repairs += 1
        self.shrinks.append(ShrinkRun(shrunk.facts, repairs))
        if ver.ok:
            return v3, ver, False
        return v2, self.check(v2, f2), True

    def collapse_on_mesh(self, v0: np.ndarray, f0: np.ndarray, level: int) -> _Step | None:
        """Collapses tested against the mesh (this level's cap), shrink, check: the
        cage when it verifies with fewer faces, else None."""
        collapsed = collapse_against_mesh(v0, f0, self.side, self.cfg.max_faces, self.clearance,
                                          max_cost=self.level_cap(level), guard=self.guard)
        v2, f2 = collapsed.vertices, collapsed.faces
        if len(f2) >= len(f0):
            self.mesh_collapses.append(MeshCollapseRun(level, collapsed.facts))
            return None
        v2, ver, rejected = self.shrink_and_check(v2, f2)
        self.mesh_collapses.append(MeshCollapseRun(level, collapsed.facts, int(len(f2)), ver, rejected))
        return _Step(v2, f2, ver) if ver.ok else None

    def level_rounds(self, v: np.ndarray, f: np.ndarray, level: int, best: _Step | None) -> tuple[_Step | None, bool]:
        """The decimate + shrink rounds at one cap level (at most cfg.shrink.rounds) from
        the cage (v, f): (the last cage that verified, whether the ladder is done: the
        target is met or a cage failed its check)."""
        cfg = self.cfg
        for _ in range(max(1, cfg.shrink.rounds)):
            if len(f) > cfg.max_faces:
                dec = decimate_enclosing(
                    v, f, cfg.max_faces, clearance=self.tidy, max_cost=self.level_cap(level),
                    lp_planes=cfg.decimate.lp_planes, lp_faces_factor=cfg.decimate.lp_faces,
                    max_rounds=cfg.decimate.rounds, guard=self.guard,
                )
                self.rounds.append(DecimateRound(level, dec.facts))
                v2, f2 = dec.vertices, dec.faces
            else:
                v2, f2 = v, f  # already at the target: shrink it once
            v2, ver, rejected = self.shrink_and_check(v2, f2)
            self.rounds.append(CheckedRound.of(len(f2), ver, rejected))
            if not ver.ok:
                return best, True
            progress = len(f2) < len(f)
            v, f = v2, f2
            best = _Step(v, f, ver)
            if len(f) <= cfg.max_faces:
                return best, True
            if not progress:
                break
        return best, False

    def release(self, count: int) -> bool:
        """Release the ``count`` first guarded sections of the release order; whether any was."""
        if count <= 0 or not len(self.guard):
            return False
        self.guard, ids = self.guard.released(count)
        self.released.extend(int(i) for i in ids)
        return len(ids) > 0

    def fit_rings(self, v: np.ndarray, f: np.ndarray) -> None:
        """Release the guarded sections beyond what ``cfg.max_faces`` has room for
        (:func:`o3dcage.inflate.ring_budget.ring_capacity`, the genus of the cage (v, f))."""
        used = len(np.unique(f))
        genus = max(int(round((2 - used + len(f) / 2) / 2)), 0)  # V - E + F = 2 - 2g, E = 3F / 2
        room = ring_capacity(self.cfg.max_faces, genus, self.cfg.rings.vertices_per_ring)
        self.release(len(self.guard) - room)

    def run(self, cage: Cage) -> LadderRun:
        cfg = self.cfg
        best: _Step | None = None
        v, f = np.asarray(cage.vertices, dtype=np.float64), np.asarray(cage.faces, dtype=np.int64)
        self.fit_rings(v, f)
        level = 0
        while True:  # the cap grows by decimate.cap_growth per level
            best, done = self.level_rounds(v, f, level, best)
            if done:
                break
            if best is not None:
                v, f = best.vertices, best.faces
            # stuck at this level: collapses tested against the mesh rather than the old cage
            # (from cfg.mesh_collapse.level on), then dearer enclosing collapses
            if cfg.mesh_collapse.enabled and level >= cfg.mesh_collapse.level:
                got = self.collapse_on_mesh(v, f, level)
                if got is not None:
                    best = got
                    v, f = got.vertices, got.faces
                    if len(f) <= cfg.max_faces:
                        break
            # stuck: from rings.release_level on, the rings that cost the faces above the target
            # go before the cap grows; the last level without a cap (decimate.uncapped_last)
            excess = cfg.rings.release_share * (len(f) - cfg.max_faces) / (2.0 * cfg.rings.vertices_per_ring)
            if level >= cfg.rings.release_level and self.release(max(int(np.ceil(excess)), 1)):
                continue
            if level >= self.top_level:
                break
            level += 1
        if best is None:
            return LadderRun(cage, None, self.facts())
        v, f, ver = best.vertices, best.faces, best.verification
        if len(f) > cfg.max_faces and cfg.shrink.sweeps > cfg.shrink.sweeps_between:
            # stalled above the target: the last cage gets the full shrink too
            v3, ver3, rejected = self.shrink_and_check(v, f, sweeps=cfg.shrink.sweeps)
            self.final_shrink = FinalShrink(ver3, rejected)
            if ver3.ok:
                v, ver = v3, ver3
        return LadderRun(_relabelled(cage, v, f), ver, self.facts())


def _relabelled(cage: Cage, v: np.ndarray, f: np.ndarray) -> Cage:
    """The cage (v, f) with the part of the input cage's face nearest to each face."""
    from scipy.spatial import cKDTree

    _, nearest = cKDTree(np.asarray(cage.vertices)[np.asarray(cage.faces)].mean(axis=1)).query(v[f].mean(axis=1))
    return Cage(vertices=v, faces=f, face_part=np.asarray(cage.face_part)[nearest])


def decimation_ladder(
    cage: Cage, shape: Shape, probe: MeshProbe, cfg: InflateConfig, check: Check, shrink: Shrink = shrink_cage,
    guard: RingGuard | None = None,
) -> LadderRun:
    """Enclosing decimation of a verified cage down to ``cfg.max_faces``,
    interleaved with shrinking back onto the mesh (module doc).

    Rounds of (decimate with each collapse adding at most the level's cap,
    then shrink, then check; at most ``cfg.shrink.rounds`` per level) run until
    the target is met; a level whose rounds stall above it first gets
    collapses tested against the mesh (from ``cfg.mesh_collapse.level`` on),
    then the cap grows by ``cfg.decimate.cap_growth`` (at most
    ``cfg.decimate.cap_levels`` times), so a shape that cannot be wrapped in
    ``max_faces`` faces without a large bulge keeps more faces.  Every
    intermediate cage that verifies is a fallback; the last verified one is
    returned with its verification; a round whose cage fails stops the
    refinement.  Face parts follow the nearest face of the input cage.
    ``check``: an :class:`ExactCheck` or a :class:`PresumedCheck`; ``shrink``: the
    shrink to run (:func:`o3dcage.inflate.shrink.shrink_cage`); ``guard``: the sections
    whose rings every step keeps (:mod:`o3dcage.inflate.ring_guard`; None: no rings kept)."""
    guard = RingGuard.empty() if guard is None else guard.holding(cage.vertices)
    return _Ladder(shape, probe, cfg, check, shrink, guard).run(cage)


def refine_cage(
    cage: Cage, shape: Shape, probe: MeshProbe, cfg: InflateConfig, check: ExactCheck, shrink: Shrink = shrink_cage,
    guard: RingGuard | None = None,
) -> Refined:
    """The decimation ladder with its intermediate cages presumed verified and
    the last one verified exactly; when that one fails, the ladder runs again
    verifying every cage (each one that verifies is then a fallback, a failing
    one stops the refinement).  The shrink and the mesh collapses test locally
    and the decimation encloses the cage it simplifies, so an intermediate cage
    rarely fails, and the exact checks would cost a good part of the ladder's
    time.  The cage returned is always verified exactly; it is the eager
    ladder's cage whenever no intermediate cage would fail (one that would is
    not repaired on the presumed run: when the cages after it still end
    verified, those are kept).  ``guard``: the sections whose rings every step
    keeps (None: none)."""
    first = decimation_ladder(cage, shape, probe, cfg, PresumedCheck(shape.volume), shrink, guard)
    failed = None
    if first.verification is not None:
        exact = check(first.cage.vertices, first.cage.faces)
        if exact.ok:
            return Refined(first.cage, exact, first.facts, "last", None)
        failed = exact
    again = decimation_ladder(cage, shape, probe, cfg, check, shrink, guard)
    return Refined(again.cage, again.verification, again.facts, "every", failed)
