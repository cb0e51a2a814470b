"""Training / evaluation examples for the joint regressor, built from ``data_synth``.

One example is one procedural shape (``data_synth.families.make_shape``) in
unit-sphere space with

* ``medial_centers`` (p, 3) float32 and ``medial_radii`` (p,) float32 — the
  shrinking-ball medial axis (:func:`o3dcage.medial.shrinking_ball.compute_medial_axis`) of
  surface samples (:func:`o3dcage.mesh.sampling.sample_surface`), at most
  ``keep`` balls (seeded subsample, index order);
* ``surface`` (s, 3) float32 — a seeded subsample of those surface samples
  (used by the sphere-point term of the loss, never by inference);
* ``joints`` (j, 3) float32 and ``joint_radii`` (j,) float32 — the exact labels;
* ``joint_types`` (j,) str, ``family`` str, ``seed`` int.

Examples are cached as one ``.npz`` per shape under a cache directory (never
in the repository); :func:`build_examples` skips files that already exist,
so an interrupted run resumes.  Everything is deterministic from
``(family, seed)`` and the configs.  Each example records ``generator``, a
digest of the ``data_synth`` sources that made its mesh and labels
(:func:`generator_digest`); :func:`build_examples` regenerates a cached example
whose digest differs from the current one (or that has none), so a changed
generator can never leave stale shapes/labels in a training set.
"""
from __future__ import annotations

import concurrent.futures as cf
import functools
import multiprocessing
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterable, Sequence

import numpy as np

from o3dcage.config import MedialConfig, SamplingConfig

#: version of the cached example format (part of the file name)
CACHE_VERSION = 1


@dataclass(frozen=True)
class ExampleSpec:
    """How examples are made: the sampling / medial settings and subsample sizes."""

    points: int = 10000
    oversample: int = 2
    keep: int = 4096
    surface: int = 2048
    medial: MedialConfig = field(default_factory=MedialConfig)


@dataclass(frozen=True, slots=True)
class Example:
    """One loaded example (see the module docstring for the arrays)."""

    name: str
    family: str
    seed: int
    medial_centers: np.ndarray
    medial_radii: np.ndarray
    surface: np.ndarray
    joints: np.ndarray
    joint_radii: np.ndarray
    joint_types: tuple[str, ...]


#: o3dcage modules whose code decides an example's medial balls: a change to any
#: of them changes the network's input distribution, so cached examples go stale
MEDIAL_SOURCES = ("mesh/sampling.py", "medial/shrinking_ball.py", "medial/surface_tree.py", "geometry/raycast.py")


@functools.lru_cache(maxsize=1)
def generator_digest() -> str:
    """16 hex digits of SHA-256 over the sources that make an example (file names + bytes, sorted).

    These are the ``data_synth`` package (shapes and labels) and the o3dcage
    stages that turn a shape into medial balls (:data:`MEDIAL_SOURCES`): the
    pipeline feeds the network the balls of the *current* medial code, so
    examples made by an older one no longer match what it sees at run time.
    Computed once per process (the sources do not change while it runs).
    """
    import hashlib

    import data_synth

    h = hashlib.sha256()
    package = Path(__file__).resolve().parents[2]
    sources = sorted(Path(data_synth.__file__).resolve().parent.glob("*.py")) + [package / n for n in MEDIAL_SOURCES]
    for path in sources:
        h.update(path.name.encode())
        h.update(path.read_bytes())
    return h.hexdigest()[:16]


def cached_generator(path: str | Path) -> str:
    """The ``generator`` digest stored in a cached example ("" when it has none or is unreadable)."""
    try:
        with np.load(path, allow_pickle=False) as z:
            return str(z["generator"]) if "generator" in z.files else ""
    except (OSError, ValueError):
        return ""


def example_name(family: str, seed: int) -> str:
    return f"{family}_{int(seed):07d}_v{CACHE_VERSION}"


def make_example(family: str, seed: int, spec: ExampleSpec) -> dict[str, np.ndarray]:
    """Generate one example's arrays (raises data_synth's PoseError when no valid shape exists)."""
    from data_synth.dataset import unit_shape
    from data_synth.families import make_shape

    from o3dcage.medial.shrinking_ball import compute_medial_axis
    from o3dcage.mesh.sampling import sample_surface

    shape = make_shape(family, int(seed))
    norm = shape.normalization()
    unit = unit_shape(shape, norm)
    samples = sample_surface(unit, SamplingConfig(points=spec.points, oversample=spec.oversample), int(seed))
    axis = compute_medial_axis(unit, samples, spec.medial)
    rng = np.random.default_rng(np.random.SeedSequence([int(seed), 0x7A1E]))
    centers, radii = np.asarray(axis.centers), np.asarray(axis.radii)
    if spec.keep and len(radii) > spec.keep:
        idx = np.sort(rng.choice(len(radii), size=spec.keep, replace=False))
        centers, radii = centers[idx], radii[idx]
    pts = np.asarray(samples.points)
    sidx = np.sort(rng.choice(len(pts), size=min(spec.surface, len(pts)), replace=False))
    return {
        "medial_centers": centers.astype(np.float32),
        "medial_radii": radii.astype(np.float32),
        "surface": pts[sidx].astype(np.float32),
        "joints": norm.to_unit(shape.joints).reshape(-1, 3).astype(np.float32),
        "joint_radii": (np.asarray(shape.joint_radii) / norm.scale).astype(np.float32),
        "joint_types": np.array(shape.joint_types, dtype=str),
        "family": np.array(family),
        "seed": np.array(int(seed)),
        "generator": np.array(generator_digest()),
    }


def _job(args: tuple[str, int, str, ExampleSpec]) -> tuple[str, str]:
    """Worker: write one example; returns (name, status)."""
    family, seed, out, spec = args
    # one thread per worker: the machine is shared
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    name = example_name(family, seed)
    path = Path(out) / f"{name}.npz"
    if path.exists() and cached_generator(path) == generator_digest():
        return name, "cached"
    try:
        arrays = make_example(family, seed, spec)
    except Exception as exc:  # a shape the generator cannot pose, or a medial failure: skip it
        return name, f"skipped: {type(exc).__name__}: {exc}"
    tmp = path.with_suffix(".tmp.npz")
    np.savez_compressed(tmp, **arrays)
    os.replace(tmp, path)
    return name, "written"


def build_examples(
    families: Sequence[str],
    seeds: Iterable[int],
    out: str | Path,
    spec: ExampleSpec = ExampleSpec(),
    workers: int = 1,
    progress: bool = True,
) -> dict[str, str]:
    """Generate (or reuse) the examples of every family x seed under ``out``.

    Returns {example name: "cached" | "written" | "skipped: reason"}.  A cached
    file made by another version of ``data_synth`` (see :func:`generator_digest`)
    is rewritten.
    """
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    seeds = list(seeds)
    jobs = [(f, int(s), str(out), spec) for s in seeds for f in families]
    status: dict[str, str] = {}
    if workers <= 1:
        results: Iterable[tuple[str, str]] = map(_job, jobs)
        if progress:
            from tqdm import tqdm

            results = tqdm(results, total=len(jobs), desc="examples", unit="shape")
        for name, st in results:
            status[name] = st
        return status
    ctx = multiprocessing.get_context("spawn")
    with cf.ProcessPoolExecutor(max_workers=workers, mp_context=ctx) as pool:
        results = pool.map(_job, jobs, chunksize=4)
        if progress:
            from tqdm import tqdm

            results = tqdm(results, total=len(jobs), desc="examples", unit="shape")
        for name, st in results:
            status[name] = st
    return status


def load_example(path: str | Path) -> Example:
    """Load one cached example; raises ValueError naming the file when it is unreadable."""
    path = Path(path)
    try:
        with np.load(path, allow_pickle=False) as z:
            return Example(
                name=path.stem,
                family=str(z["family"]),
                seed=int(z["seed"]),
                medial_centers=np.array(z["medial_centers"], dtype=np.float32),
                medial_radii=np.array(z["medial_radii"], dtype=np.float32),
                surface=np.array(z["surface"], dtype=np.float32),
                joints=np.array(z["joints"], dtype=np.float32).reshape(-1, 3),
                joint_radii=np.array(z["joint_radii"], dtype=np.float32),
                joint_types=tuple(str(t) for t in z["joint_types"]),
            )
    except (OSError, KeyError, ValueError) as exc:
        raise ValueError(f"cannot read example {path}: {exc}") from exc


def load_examples(out: str | Path, families: Sequence[str], seeds: Iterable[int]) -> list[Example]:
    """The cached examples of ``families`` x ``seeds`` that exist (skipped shapes are absent)."""
    out = Path(out)
    found = []
    for s in seeds:
        for f in families:
            path = out / f"{example_name(f, s)}.npz"
            if path.exists():
                found.append(load_example(path))
    return found
