"""``generate_cage``: the only place where the stages are chained.

Stages never write files; this module times each of them and returns a
:class:`~o3dcage.records.CageResult` in the input's own coordinates.
"""
from __future__ import annotations

import os
import time
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Iterator, Sequence, Union

import numpy as np

from o3dcage.config import CageMethod, Config, InputMode, compose, to_object
from o3dcage.errors import ConfigError, StageError
from o3dcage.records import (
    CageResult,
    Cage,
    CoarseCage,
    Joints,
    MedialAxis,
    Normalization,
    Section,
    Shape,
    Skeleton,
    Soup,
)
from o3dcage.kernels import load_kernels
from o3dcage.limits import check_memory, deadline
from o3dcage.mesh.input import LoadedInput, load_arrays, load_input
from o3dcage.verify.checks import verify_arrays, with_input_enclosure

#: what ``generate_cage`` accepts as its source
Source = Union[str, os.PathLike, Shape, tuple, None]


class StageTimer:
    """Collects seconds per stage name (no global state): wall-clock by
    default, or of another ``clock`` (e.g. ``time.process_time``); a stage
    entered again adds to its total."""

    def __init__(self, clock: Callable[[], float] = time.perf_counter) -> None:
        self.timings: dict[str, float] = {}
        self.clock = clock
        #: the stage running now (None between stages) and the last one entered
        self.current: str | None = None
        self.last: str | None = None

    def where(self) -> str:
        """The running stage, else where between the stages the run is."""
        if self.current is not None:
            return self.current
        return "start" if self.last is None else f"after {self.last}"

    @contextmanager
    def stage(self, name: str) -> Iterator[None]:
        start = self.clock()
        outer, self.current, self.last = self.current, name, name
        try:
            yield
        finally:
            self.current = outer
            self.timings[name] = self.timings.get(name, 0.0) + self.clock() - start


def resolve_config(cfg: Any = None, overrides: Sequence[str] = ()) -> Config:
    """A typed Config from a Config, a DictConfig, or overrides on the defaults."""
    if cfg is None:
        return to_object(compose(overrides))
    if overrides:
        raise ConfigError("pass either cfg or overrides, not both")
    return to_object(cfg)


def load_source(source: Source, cfg: Config) -> LoadedInput:
    """Path, Shape, (vertices, faces) tuple, or None (the built-in character) -> LoadedInput
    (a closed mesh, or a soup and its proxy, by ``input.mode``)."""
    if isinstance(source, Shape):
        return LoadedInput(shape=source, mode=InputMode.closed)
    if source is None:
        source = cfg.input.path
    if source is None:
        from data_synth.character import tpose_character

        character = tpose_character(seed=cfg.seed)
        return load_arrays(character.vertices, character.faces, cfg.input, name=character.name)
    if isinstance(source, tuple) and len(source) == 2:
        return load_arrays(np.asarray(source[0]), np.asarray(source[1]), cfg.input, name="arrays")
    if isinstance(source, (str, os.PathLike)):
        return load_input(Path(source), cfg.input)
    raise ConfigError(f"cannot make a mesh from a {type(source).__name__}")


def _build_cage(source: Source, config: Config, timer: StageTimer) -> tuple[LoadedInput, Cage, MatOutputs | None]:
    """Load the source and build its cage in unit space by ``config.cage.method``; the mesh is
    checked against ``run.max_memory_gb`` before the heavy stages."""
    with timer.stage("kernels"):  # numba's cache load (a compile on an install's first run)
        load_kernels()
    with timer.stage("load"):
        loaded = load_source(source, config)
    shape = loaded.shape
    method = CageMethod(config.cage.method)
    samples = config.sampling.points if method == CageMethod.mat else 0
    check_memory(len(shape.faces), samples, config.run)
    if method == CageMethod.hull:
        from o3dcage.baselines import hull_cage

        with timer.stage("cage"):
            return loaded, hull_cage(shape, config.cage.offset * shape.bbox_diagonal), None
    if method == CageMethod.obb:
        from o3dcage.baselines import obb_cage

        with timer.stage("cage"):
            return loaded, obb_cage(shape, config.cage.offset * shape.bbox_diagonal), None
    mat = _mat_cage(shape, config, timer, loaded.soup)
    return loaded, mat.cage, mat


def generate_cage(source: Source = None, cfg: Any = None, overrides: Sequence[str] = ()) -> CageResult:
    """Build and verify a cage around ``source``.

    source: a mesh path, a :class:`Shape`, a ``(vertices (n, 3), faces (m, 3))``
    tuple, or None for ``input.path`` (the built-in T-pose character when that
    is null too). ``cfg``: a Config / DictConfig; or ``overrides``: Hydra
    override strings applied to the default config, e.g. ``["cage=obb"]``.
    """
    config = resolve_config(cfg, overrides)
    timer = StageTimer()
    total_start = time.perf_counter()
    # extension modules whose import an alarm must not cut short: a half-initialised
    # module cannot be imported again in this process
    import manifold3d  # noqa: F401
    import open3d  # noqa: F401

    with deadline(config.run.timeout_s, timer.where):
        loaded, unit_cage, mat = _build_cage(source, config, timer)
        shape = loaded.shape
        norm = shape.normalization
        cage = unit_cage.transformed(norm)
        with timer.stage("verify"):
            verification = verify_arrays(
                shape.input_vertices(), shape.faces, cage.vertices, cage.faces, config.verify
            )
            if loaded.soup is not None:
                verification = with_input_enclosure(
                    verification, loaded.soup.vertices, loaded.soup.faces, cage.vertices, cage.faces)
    timer.timings["total"] = time.perf_counter() - total_start
    method = CageMethod(config.cage.method)
    input_facts = loaded.facts()
    if mat is None:
        return CageResult(
            cage=cage, verification=verification, shape=shape, method=method.value, timings=dict(timer.timings),
            input_facts=input_facts,
        )
    return CageResult(
        cage=cage,
        verification=verification,
        shape=shape,
        method=method.value,
        input_facts=input_facts,
        skeleton=skeleton_to_input(mat.skeleton, norm),
        joints=Joints(
            centers=norm.from_unit(mat.joints.centers), radii=mat.joints.radii * norm.scale, source=mat.joints.source
        ),
        sections=tuple(section_to_input(sec, norm) for sec in mat.sections),
        timings=dict(timer.timings),
        stats=mat.stats,
        medial=MedialAxis(
            centers=norm.from_unit(mat.medial.centers), radii=mat.medial.radii * norm.scale,
            contacts=mat.medial.contacts,
        ),
        coarse_cage=mat.coarse.cage.transformed(norm),
        symmetry_plane=None if mat.plane is None else plane_to_input(mat.plane, norm),
    )


def skeleton_to_input(skeleton: Skeleton, norm: Normalization) -> Skeleton:
    """A unit-space skeleton in the input's coordinates."""
    return Skeleton(nodes=norm.from_unit(skeleton.nodes), radii=skeleton.radii * norm.scale, edges=skeleton.edges)


def section_to_input(section: Section, norm: Normalization) -> Section:
    """A unit-space section in the input's coordinates (normals keep their direction)."""
    return Section(
        node=section.node,
        kind=section.kind,
        origin=norm.from_unit(section.origin),
        normal=section.normal,
        quad=norm.from_unit(section.quad),
    )


def plane_to_input(plane: np.ndarray, norm: Normalization) -> np.ndarray:
    """(4,) plane [n, d] (n.x = d) in unit space -> the same plane in input coordinates."""
    n, d = np.asarray(plane[:3], dtype=np.float64), float(plane[3])
    return np.concatenate([n, [d * norm.scale + float(n @ norm.center)]])


@dataclass(frozen=True)
class SkeletonStages:
    """Unit-space products of stages 2-5 (sampling, medial axis, skeleton, joints).

    worker: the joint regressor's helper process (closed) or None; skipped: why none was started.
    """

    samples: Any
    medial: MedialAxis
    skeleton: Skeleton
    joints: Joints
    worker: Any
    skipped: str | None


def _skeleton_stages(shape: Shape, config: Config, timer: StageTimer) -> SkeletonStages:
    """Surface samples, medial axis, curve skeleton and joints of ``shape``, in unit space."""
    from o3dcage.joints import predict_joints
    from o3dcage.joints.worker import start_model_worker
    from o3dcage.medial.shrinking_ball import compute_medial_axis
    from o3dcage.mesh.sampling import sample_surface
    from o3dcage.skeleton.reeb import build_skeleton

    seed = config.seed
    worker, skipped = start_model_worker(config.joints)
    try:
        with timer.stage("sampling"):
            samples = sample_surface(shape, config.sampling, seed)
        with timer.stage("medial"):
            medial = compute_medial_axis(shape, samples, config.medial)
        with timer.stage("skeleton"):
            skeleton = build_skeleton(medial, shape, config.skeleton, seed)
        with timer.stage("joints"):
            joints, skeleton = predict_joints(shape, skeleton, medial, config.joints, seed, worker)
    finally:
        if worker is not None:
            worker.close()
    return SkeletonStages(samples=samples, medial=medial, skeleton=skeleton, joints=joints, worker=worker,
                          skipped=skipped)


@dataclass(frozen=True, eq=False)
class SkeletonResult:
    """The curve skeleton and joints of a mesh without a cage, in the input's own coordinates.

    shape: the validated input (unit space, with its normalisation); timings: seconds per stage.
    """

    shape: Shape
    skeleton: Skeleton
    joints: Joints
    timings: dict[str, float]


def skeleton_and_joints(source: Source = None, cfg: Any = None, overrides: Sequence[str] = ()) -> SkeletonResult:
    """Stages 1-5 of ``generate_cage`` (load, sampling, medial axis, skeleton, joints) and no cage.

    ``source``, ``cfg`` and ``overrides`` as in :func:`generate_cage`.
    """
    config = resolve_config(cfg, overrides)
    timer = StageTimer()
    with timer.stage("kernels"):
        load_kernels()
    with timer.stage("load"):
        shape = load_source(source, config).shape
    stages = _skeleton_stages(shape, config, timer)
    norm = shape.normalization
    joints = Joints(centers=norm.from_unit(stages.joints.centers), radii=stages.joints.radii * norm.scale,
                    source=stages.joints.source)
    return SkeletonResult(shape=shape, skeleton=skeleton_to_input(stages.skeleton, norm), joints=joints,
                          timings=dict(timer.timings))


@dataclass(frozen=True)
class MatOutputs:
    """Unit-space products of the medial-axis pipeline."""

    cage: Cage
    medial: MedialAxis
    skeleton: Skeleton
    joints: Joints
    sections: tuple[Section, ...]
    coarse: CoarseCage
    plane: np.ndarray | None
    stats: dict[str, Any]


@dataclass(frozen=True, eq=False)
class MatPlan:
    """Unit-space products of the medial-axis stages up to the coarse cage
    (stages 2-6): surface samples, medial axis, the cage plan (skeleton,
    joints, sections, symmetry plane, coarse cage) and the joint helper's facts."""

    samples: Any
    medial: MedialAxis
    plan: Any
    joint_facts: dict[str, Any]


def plan_mat(shape: Shape, config: Config, timer: StageTimer) -> MatPlan:
    """The medial-axis pipeline up to the coarse cage, in unit space."""
    import importlib.util

    needed = ("mesh.sampling", "medial", "skeleton", "joints", "sections", "symmetry", "coarse", "inflate")
    missing = [name for name in needed if importlib.util.find_spec(f"o3dcage.{name}") is None]
    if missing:
        raise StageError(
            "cage",
            f"cage=mat is not available in this build (stages missing: {', '.join(missing)}); "
            "use cage=hull or cage=obb",
        )
    from o3dcage.coarse.plan import sections_and_coarse

    seed = config.seed
    stages = _skeleton_stages(shape, config, timer)
    samples, medial, skeleton, joints, worker, skipped = (
        stages.samples, stages.medial, stages.skeleton, stages.joints, stages.worker, stages.skipped)
    joint_facts: dict[str, Any] = {}
    if worker is not None:
        joint_facts = {"helper": worker.failure is None,
                       **({"helper_failure": worker.failure} if worker.failure else {})}
    elif skipped is not None:
        joint_facts = {"helper": False, "helper_skipped": skipped}
    plan = sections_and_coarse(
        shape, skeleton, joints, config.sections, config.symmetry, config.cage, seed, timer
    )
    return MatPlan(samples=samples, medial=medial, plan=plan, joint_facts=joint_facts)


def _mat_cage(shape: Shape, config: Config, timer: StageTimer, soup: Soup | None = None) -> MatOutputs:
    """The medial-axis pipeline, stages 2-7, in unit space; the cage of a soup's proxy (``shape``)
    is shrunk toward the soup's own triangles at the end."""
    from o3dcage.inflate.driver import inflate_cage
    from o3dcage.verify.rings import check_rings

    mat = plan_mat(shape, config, timer)
    plan, samples, medial = mat.plan, mat.samples, mat.medial
    skeleton, joints, sections, plane, coarse = plan.skeleton, plan.joints, plan.sections, plan.plane, plan.coarse
    with timer.stage("inflate"):
        inflation = inflate_cage(shape, coarse, config.inflate, config.verify, sections=sections)
    planned = len(sections)
    gone = {d.index for d in inflation.dropped}
    sections = tuple(sec for k, sec in enumerate(sections) if k not in gone)  # dropped for the face budget
    cage, soup_facts = inflation.cage, None
    if soup is not None:
        from o3dcage.inflate.soup_shrink import shrink_to_soup

        with timer.stage("soup_shrink"):
            shrunk = shrink_to_soup(cage, shape.normalization.to_unit(soup.vertices), soup.faces, config.inflate)
        cage, soup_facts = shrunk.cage, shrunk.facts
    stats: dict[str, Any] = {
        "sections": {
            "count": len(sections),
            "planned": planned,
            "dropped": [d.to_dict() for d in inflation.dropped],
            "symmetry_plane": None if plane is None else plane_to_input(plane, shape.normalization).tolist(),
            "exact_mirror": plan.facts["exact_mirror"],
            **check_rings(cage.vertices, sections).to_dict(),
            "coarse": check_rings(coarse.cage.vertices, sections).to_dict(),
        },
        "coarse_cage": {
            "faces": int(len(coarse.cage.faces)), "vertices": int(len(coarse.cage.vertices)),
            "mirrored": plan.facts["coarse_mirrored"],
            **({"mirror_refused": plan.facts["mirror_refused"]} if "mirror_refused" in plan.facts else {}),
        },
        "inflation": {
            "iterations": int(inflation.iterations),
            "repair_rounds": int(inflation.repair_rounds),
            **{k: v for k, v in inflation.stats.items() if isinstance(v, (int, float, str, bool))},
            **({"soup_shrink": soup_facts} if soup_facts is not None else {}),
        },
        "medial": {"samples": int(len(samples.points)), "balls": int(len(medial.centers))},
    }
    if mat.joint_facts:
        stats["joints"] = mat.joint_facts
    if config.skeleton_metrics:
        from o3dcage.skeleton.metrics import skeleton_quality

        with timer.stage("skeleton_metrics"):
            stats["skeleton"] = skeleton_quality(shape, skeleton, seed=config.seed)
    return MatOutputs(
        cage=cage, medial=medial, skeleton=skeleton, joints=joints, sections=tuple(sections),
        coarse=coarse, plane=plane, stats=stats,
    )
