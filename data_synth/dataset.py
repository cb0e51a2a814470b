"""Dataset writer: labelled synthetic shapes (+ medial balls) on disk.

Layout of ``output.dir``::

    manifest.json               config and one entry per shape (in plan order)
    meshes/<name>.<format>      closed mesh, the shape's own coordinates (``output.format``, ply by default)
    labels/<name>.json          joints, skeleton, parts; input and unit coordinates
    labels/<name>.npz           the same as arrays, plus medial balls (unit space)

Shape ``i`` of a plan has family ``families[i % len(families)]`` and seed
``seed + i``; every file depends only on the config, never on timing or on
the number of workers.  Unit coordinates use ``SynthShape.normalization()``
(bounding-box centre, farthest vertex at radius 1), the same map as
``records.Normalization``.
"""
from __future__ import annotations

import concurrent.futures as cf
import json
import multiprocessing
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Iterable, Iterator

import numpy as np

from o3dcage.config import MedialConfig, SamplingConfig
from o3dcage.errors import ConfigError
from o3dcage.mesh.io import write_json, write_mesh, write_npz, write_text
from o3dcage.records import Normalization, Shape

from .config import SynthConfig, SynthMedialConfig
from .families import make_shape
from .labels import SynthShape, check_shape, is_valid

#: file-format version of the labels
FORMAT_VERSION = 1


def shape_plan(n: int, families: Iterable[str], seed: int) -> list[tuple[str, int]]:
    """(family, shape seed) of every shape: round-robin families, seeds ``seed + i``."""
    fams = list(families)
    return [(fams[i % len(fams)], int(seed) + i) for i in range(int(n))]


def medial_functions() -> tuple[Callable[..., Any], Callable[..., Any]]:
    """``(sample_surface, compute_medial_axis)`` from o3dcage; ConfigError when missing."""
    try:
        from o3dcage.medial.shrinking_ball import compute_medial_axis
        from o3dcage.mesh.sampling import sample_surface
    except ImportError as exc:
        raise ConfigError(
            f"medial=true needs o3dcage.mesh.sampling.sample_surface and o3dcage.medial.shrinking_ball.compute_medial_axis, "
            f"which cannot be imported ({exc}); run with medial=false to skip the medial stage"
        ) from exc
    return sample_surface, compute_medial_axis


def unit_shape(shape: SynthShape, normalization: Normalization) -> Shape:
    """The synthetic shape as a pipeline :class:`Shape` in unit-sphere space."""
    return Shape(
        vertices=normalization.to_unit(shape.vertices),
        faces=shape.faces,
        normalization=normalization,
        name=shape.name,
    )


def medial_balls(
    shape: SynthShape,
    normalization: Normalization,
    sampling: SamplingConfig,
    medial: MedialConfig,
    keep: int,
    seed: int,
) -> tuple[np.ndarray, np.ndarray]:
    """Medial balls in unit space: ((p, 3) float64 centres, (p,) float64 radii).

    At most ``keep`` balls (0 = all), a seeded subsample in index order.
    """
    sample_surface, compute_medial_axis = medial_functions()
    unit = unit_shape(shape, normalization)
    samples = sample_surface(unit, sampling, seed)
    axis = compute_medial_axis(unit, samples, medial)
    centers, radii = np.asarray(axis.centers), np.asarray(axis.radii)
    if keep and len(radii) > keep:
        rng = np.random.default_rng(np.random.SeedSequence([int(seed), 0x3ED1A1]))
        idx = np.sort(rng.choice(len(radii), size=keep, replace=False))
        centers, radii = centers[idx], radii[idx]
    return centers, radii


@dataclass(frozen=True)
class ShapeJob:
    """Everything one worker needs to make and write one shape."""

    family: str
    seed: int
    out: str
    #: mesh file suffix without the dot (ply, obj, off)
    mesh_format: str
    rotate: bool
    pose: float
    segments: int | None
    sampling: SamplingConfig
    medial: SynthMedialConfig


def label_arrays(
    shape: SynthShape, normalization: Normalization, medial: tuple[np.ndarray, np.ndarray] | None
) -> dict[str, np.ndarray]:
    """The NPZ payload: labels in input and unit coordinates (+ medial balls, unit)."""
    s = normalization.scale
    arrays: dict[str, np.ndarray] = {
        "joints": shape.joints,
        "joint_radii": shape.joint_radii,
        "joints_unit": normalization.to_unit(shape.joints).reshape(-1, 3),
        "joint_radii_unit": shape.joint_radii / s,
        "joint_names": np.array(shape.joint_names, dtype=str),
        "joint_types": np.array(shape.joint_types, dtype=str),
        "joint_nodes": shape.joint_nodes,
        "skeleton_nodes": shape.skeleton_nodes,
        "skeleton_radii": shape.skeleton_radii,
        "skeleton_nodes_unit": normalization.to_unit(shape.skeleton_nodes),
        "skeleton_radii_unit": shape.skeleton_radii / s,
        "skeleton_edges": shape.skeleton_edges,
        "face_part": shape.face_part,
        "part_names": np.array(shape.part_names, dtype=str),
        "norm_center": normalization.center,
        "norm_scale": np.array(s),
    }
    if medial is not None:
        arrays["medial_centers"] = medial[0].astype(np.float32)
        arrays["medial_radii"] = medial[1].astype(np.float32)
    return arrays


def label_document(
    shape: SynthShape, normalization: Normalization, facts: dict[str, Any], medial_count: int | None
) -> dict[str, Any]:
    """The JSON labels of one shape."""
    unit = shape.labels(normalization)
    raw = shape.labels(None)
    for j_in, j_un in zip(raw["joints"], unit["joints"]):
        j_in["center_unit"] = j_un["center"]
        j_in["radius_unit"] = j_un["radius"]
    return {
        "format": FORMAT_VERSION,
        "name": shape.name,
        "family": shape.family,
        "seed": shape.seed,
        "normalization": {"center": normalization.center.tolist(), "scale": normalization.scale},
        "vertices": int(len(shape.vertices)),
        "faces": int(len(shape.faces)),
        "part_names": list(shape.part_names),
        "part_faces": np.bincount(shape.face_part, minlength=len(shape.part_names)).tolist(),
        "joints": raw["joints"],
        "skeleton": raw["skeleton"],
        "skeleton_unit": unit["skeleton"],
        "medial_balls": medial_count,
        "checks": facts,
    }


def build_and_write(job: ShapeJob) -> dict[str, Any]:
    """Make, check, (medial) and write one shape; returns its manifest entry.

    Raises RuntimeError when the generated shape fails its checks.
    """
    shape = make_shape(job.family, job.seed, rotate=job.rotate, pose=job.pose, segments=job.segments)
    facts = check_shape(shape)
    if not is_valid(facts):
        raise RuntimeError(f"{shape.name}: generated shape failed its checks: {facts}")
    norm = shape.normalization()
    medial = (
        medial_balls(shape, norm, job.sampling, job.medial, job.medial.keep, job.seed)
        if job.medial.enabled
        else None
    )
    out = Path(job.out)
    mesh_rel = f"meshes/{shape.name}.{job.mesh_format}"
    json_rel = f"labels/{shape.name}.json"
    npz_rel = f"labels/{shape.name}.npz"
    write_mesh(out / mesh_rel, shape.vertices, shape.faces)
    write_npz(out / npz_rel, **label_arrays(shape, norm, medial))
    doc = label_document(shape, norm, facts, None if medial is None else len(medial[1]))
    write_text(out / json_rel, json.dumps(doc, allow_nan=False) + "\n")
    return {
        "name": shape.name,
        "family": shape.family,
        "seed": shape.seed,
        "mesh": mesh_rel,
        "labels_json": json_rel,
        "labels_npz": npz_rel,
        "faces": int(len(shape.faces)),
        "joints": int(len(shape.joints)),
        "medial_balls": None if medial is None else int(len(medial[1])),
    }


def jobs_for(cfg: SynthConfig) -> list[ShapeJob]:
    return [
        ShapeJob(
            family=fam,
            seed=seed,
            out=str(cfg.output.dir),
            mesh_format=str(getattr(cfg.output.format, "value", cfg.output.format)),
            rotate=bool(cfg.rotate),
            pose=float(cfg.pose),
            segments=cfg.segments,
            sampling=cfg.sampling,
            medial=cfg.medial,
        )
        for fam, seed in shape_plan(cfg.n, cfg.families, cfg.seed)
    ]


def _run(jobs: list[ShapeJob], workers: int) -> Iterator[dict[str, Any]]:
    if workers <= 1:
        for job in jobs:
            yield build_and_write(job)
        return
    ctx = multiprocessing.get_context("spawn")
    with cf.ProcessPoolExecutor(max_workers=workers, mp_context=ctx) as pool:
        yield from pool.map(build_and_write, jobs, chunksize=1)


def write_dataset(cfg: SynthConfig) -> dict[str, Any]:
    """Write the whole dataset described by ``cfg``; returns the manifest (also written).

    Raises ConfigError up front when ``cfg.medial`` is set and the medial stage
    is not importable.
    """
    from dataclasses import asdict

    if cfg.medial.enabled:
        medial_functions()
    jobs = jobs_for(cfg)
    out = Path(cfg.output.dir)
    out.mkdir(parents=True, exist_ok=True)
    results = _run(jobs, cfg.workers)
    if cfg.progress:
        from tqdm import tqdm

        results = tqdm(results, total=len(jobs), desc="o3dcage-synth", unit="shape")
    entries = list(results)
    # record what shapes the output: not where it went, nor how many workers made it
    recorded = {k: v for k, v in asdict(cfg).items() if k not in ("output", "workers", "progress")}
    recorded["output"] = {"format": jobs[0].mesh_format}
    manifest = {
        "format": FORMAT_VERSION,
        "config": recorded,
        "count": len(entries),
        "families": {f: sum(e["family"] == f for e in entries) for f in cfg.families},
        "shapes": entries,
    }
    write_json(out / "manifest.json", manifest)
    return manifest
