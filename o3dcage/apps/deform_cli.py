"""``o3dcage-deform mesh=PATH cage=PATH deformed_cage=PATH output.dir=DIR``: move a mesh with its cage.

Binds the mesh's vertices to the rest cage (``deform=mvc``, the default, or
``deform=green``), or reuses ``binding=PATH`` (a ``binding.npz`` made for this
cage; another cage is refused), moves them with the deformed cage (the same
faces, new vertex positions) and writes into ``output.dir``
``deformed.<fmt>`` (the mesh's own vertex order and faces; ``output.format``,
default obj), ``deformed_cage.<fmt>``, ``binding.npz``, ``before_after.png``
(unless ``output.html=false``) and ``report.json``. ``input=`` is another
spelling of ``mesh=``. Exit 0 when written; 2 on a bad input or
configuration (one line on stderr, no file written); 1 on an internal error.
"""
from __future__ import annotations

import sys
import time
from pathlib import Path
from typing import Any

import hydra
import numpy as np

from o3dcage.apps.cli import EXIT_FAILED, EXIT_INVALID, EXIT_OK, error_line, run_output_dir, release_stderr, run_app
from o3dcage.apps.deform_outputs import Deformation, displacement_facts, write_deformation
from o3dcage.apps.overrides import CommandLine, KeyAlias, prepare_argv
from o3dcage.config import CONFIG_PATH, DeformAppConfig, register_configs, to_object
from o3dcage.deform.binding import Binding, bind, load
from o3dcage.errors import ConfigError, InvalidMeshError, O3dcageError
from o3dcage.mesh.io import read_mesh

PROG = "o3dcage-deform"


def _deformed_cage(path: str, rest_faces: np.ndarray) -> np.ndarray:
    """(c, 3) vertices of the deformed cage file, whose faces must be the rest cage's."""
    vertices, faces = read_mesh(path)
    if faces.shape != rest_faces.shape or not np.array_equal(faces, rest_faces):
        raise InvalidMeshError(f"{path}: the deformed cage's {len(faces)} faces are not the rest cage's "
                               f"{len(rest_faces)} faces in the same order", path=path)
    return vertices


def _binding(config: DeformAppConfig, cage_v: np.ndarray, cage_f: np.ndarray, mesh_v: np.ndarray) -> Binding:
    """``binding=PATH`` loaded for this cage and mesh, else the mesh bound anew."""
    if config.binding is None:
        return bind(cage_v, cage_f, mesh_v, config.deform.method.value)
    binding = load(config.binding, cage_v, cage_f)
    if len(binding.weights) != len(mesh_v):
        raise ConfigError(f"{config.binding} binds {len(binding.weights)} points, the mesh has {len(mesh_v)} vertices")
    return binding


def deformation(config: DeformAppConfig) -> Deformation:
    """Read the three meshes, bind (or load the binding) and deform; ConfigError / InvalidMeshError."""
    if not (config.mesh and config.cage_path and config.deformed_cage):
        raise ConfigError(f"{PROG} needs mesh=PATH, cage=PATH and deformed_cage=PATH")
    mesh_v, mesh_f = read_mesh(config.mesh)
    cage_v, cage_f = read_mesh(config.cage_path)
    moved = _deformed_cage(config.deformed_cage, cage_f)
    start = time.perf_counter()
    binding = _binding(config, cage_v, cage_f, mesh_v)
    bound = time.perf_counter()
    deformed = binding.deform(moved)
    report = {
        "status": "ok", "mesh": {"path": config.mesh, "vertices": len(mesh_v), "faces": len(mesh_f)},
        "cage": {"path": config.cage_path, "vertices": len(cage_v), "faces": len(cage_f),
                 "hash": binding.cage_hash},
        "deformed_cage": {"path": config.deformed_cage},
        "deform": {"method": binding.method, "binding_reused": config.binding},
        "timings": {"bind": bound - start, "deform": time.perf_counter() - bound},
    }
    d = Deformation(rest=mesh_v, deformed=deformed, faces=mesh_f, cage_rest=cage_v, cage_deformed=moved,
                    cage_faces=cage_f, binding=binding, report=report)
    report["deformation"] = displacement_facts(d)
    return d


def run_deform(cfg: Any) -> int:
    """The body of ``o3dcage-deform``: the exit code (one line on stderr when not 0)."""
    try:
        config: DeformAppConfig = to_object(cfg)
        d = deformation(config)
        protect = tuple(Path(p) for p in (config.mesh, config.cage_path, config.deformed_cage))
        files = write_deformation(run_output_dir(config.output.dir), d, config.output.format.value,
                                  title=f"{Path(config.mesh).name} deformed by its cage ({d.binding.method})",
                                  png=config.output.html, protect=protect)
    except O3dcageError as error:
        error_line(PROG, error)
        return EXIT_INVALID
    except Exception as error:  # a bug: one line, the exit code says so
        error_line(PROG, RuntimeError(f"internal error {type(error).__name__}: {error}"))
        return EXIT_FAILED
    facts = d.report["deformation"]
    print(f"{PROG}: ok: {files['deformed']} ({d.binding.method}, {len(d.rest)} vertices, "
          f"largest displacement {facts['mesh_max_displacement']:.4g})")
    return EXIT_OK


@hydra.main(config_path=CONFIG_PATH, config_name="deform_app", version_base=None)
def _deform_app(cfg: Any) -> int:
    release_stderr()
    code = run_deform(cfg)
    if code != EXIT_OK:
        sys.exit(code)
    return code


#: ``input=`` is ``mesh=``; ``cage=`` stands for ``cage_path`` (as in o3dcage-verify)
DEFORM_COMMAND_LINE = CommandLine(
    PROG, aliases=(KeyAlias("input", "mesh", deprecated=False), KeyAlias("cage", "cage_path", deprecated=False)))


def main() -> None:
    """Console script ``o3dcage-deform``."""
    register_configs()
    prepare_argv(DEFORM_COMMAND_LINE)
    run_app(PROG, _deform_app)


if __name__ == "__main__":
    main()
