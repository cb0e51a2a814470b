"""``generate_cage``: the only place where the stages are chained.

Stages never write files; this module times each of them and returns a
:class:`~o3dcage.records.CageResult` in the input's own coordinates.
"""
from __future__ import annotations

import os
import time
from contextlib import contextmanager
from pathlib import Path
from typing import Any, Iterator, Sequence, Union

import numpy as np

from .config import CageMethod, Config, compose, to_object
from .errors import ConfigError, StageError
from .records import Cage, CageResult, Shape
from .shape import load_shape, make_shape
from .verify import verify_arrays

#: what ``generate_cage`` accepts as its source
Source = Union[str, os.PathLike, Shape, tuple, None]


class StageTimer:
    """Collects wall-clock seconds per stage name (no global state)."""

    def __init__(self) -> None:
        self.timings: dict[str, float] = {}

    @contextmanager
    def stage(self, name: str) -> Iterator[None]:
        start = time.perf_counter()
        try:
            yield
        finally:
            self.timings[name] = self.timings.get(name, 0.0) + time.perf_counter() - start


def resolve_config(cfg: Any = None, overrides: Sequence[str] = ()) -> Config:
    """A typed Config from a Config, a DictConfig, or overrides on the defaults."""
    if cfg is None:
        return to_object(compose(overrides))
    if overrides:
        raise ConfigError("pass either cfg or overrides, not both")
    return to_object(cfg)


def load_source(source: Source, cfg: Config) -> Shape:
    """Path, Shape, (vertices, faces) tuple, or None (the built-in character) -> Shape."""
    if isinstance(source, Shape):
        return source
    if source is None:
        source = cfg.input.path
    if source is None:
        from data_synth.character import tpose_character

        character = tpose_character(seed=cfg.seed)
        return make_shape(character.vertices, character.faces, cfg.input, name=character.name)
    if isinstance(source, tuple) and len(source) == 2:
        return make_shape(np.asarray(source[0]), np.asarray(source[1]), cfg.input, name="arrays")
    if isinstance(source, (str, os.PathLike)):
        return load_shape(Path(source), cfg.input)
    raise ConfigError(f"cannot make a mesh from a {type(source).__name__}")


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
    with timer.stage("load"):
        shape = load_source(source, config)

    method = CageMethod(config.cage.method)
    stats: dict[str, Any] = {}
    skeleton = joints = None
    sections: tuple = ()
    if method == CageMethod.hull:
        from .baselines import hull_cage

        with timer.stage("cage"):
            unit_cage = hull_cage(shape, config.cage.offset * shape.bbox_diagonal)
    elif method == CageMethod.obb:
        from .baselines import obb_cage

        with timer.stage("cage"):
            unit_cage = obb_cage(shape, config.cage.offset * shape.bbox_diagonal)
    else:
        unit_cage, skeleton, joints, sections, stats = _mat_cage(shape, config, timer)

    cage = unit_cage.transformed(shape.normalization)
    with timer.stage("verify"):
        verification = verify_arrays(
            shape.input_vertices(), shape.faces, cage.vertices, cage.faces, config.verify
        )
    timer.timings["total"] = time.perf_counter() - total_start
    return CageResult(
        cage=cage,
        verification=verification,
        shape=shape,
        method=method.value,
        skeleton=_skeleton_to_input(skeleton, shape),
        joints=joints,
        sections=sections,
        timings=dict(timer.timings),
        stats=stats,
    )


def _skeleton_to_input(skeleton: Any, shape: Shape) -> Any:
    if skeleton is None:
        return None
    from .records import Skeleton

    return Skeleton(
        nodes=shape.normalization.from_unit(skeleton.nodes),
        radii=skeleton.radii * shape.normalization.scale,
        edges=skeleton.edges,
    )


def _mat_cage(shape: Shape, config: Config, timer: StageTimer) -> tuple[Cage, Any, Any, tuple, dict]:
    """The medial-axis pipeline: stages 2-7. Raises StageError while a stage is missing."""
    import importlib.util

    needed = ("sampling", "medial", "skeleton", "joints", "sections", "symmetry", "coarse", "inflate")
    missing = [name for name in needed if importlib.util.find_spec(f"o3dcage.{name}") is None]
    if missing:
        raise StageError(
            "cage",
            f"cage=mat is not available in this build (stages missing: {', '.join(missing)}); "
            "use cage=hull or cage=obb",
        )
    raise StageError("cage", "cage=mat is not wired into the pipeline yet; use cage=hull or cage=obb")
