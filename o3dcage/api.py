"""The public Python API (re-exported by ``o3dcage``)."""
from __future__ import annotations

import os
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from o3dcage.config import InputConfig, InputMode, VerifyConfig, compose, to_object
from o3dcage.errors import ConfigError, InvalidMeshError
from o3dcage.mesh.input import LoadedInput, load_arrays
from o3dcage.mesh.input import load_input as load_input_file
from o3dcage.mesh.io import read_mesh
from o3dcage.pipeline import generate_cage
from o3dcage.records import Cage, Shape, Verification
from o3dcage.report.summary import build_report, config_dict, input_facts
from o3dcage.mesh.shape import load_shape, make_shape
from o3dcage.verify.checks import verify_arrays, with_input_enclosure

__all__ = ["generate_cage", "load_input", "load_mesh", "verify_cage", "verification_report"]


def load_mesh(
    source: str | os.PathLike[str] | tuple, cfg: InputConfig | None = None, overrides: Sequence[str] = ()
) -> Shape:
    """Read (or take arrays), validate, repair and normalise a mesh -> Shape.

    ``overrides`` are Hydra overrides such as ``["input.components=largest"]``.
    """
    if cfg is None:
        cfg = to_object(compose(overrides)).input
    if isinstance(source, tuple):
        return make_shape(np.asarray(source[0]), np.asarray(source[1]), cfg, name="arrays")
    return load_shape(Path(source), cfg)


def load_input(
    source: str | os.PathLike[str] | tuple, cfg: InputConfig | None = None, overrides: Sequence[str] = ()
) -> LoadedInput:
    """Read (or take arrays) and take the mesh by ``input.mode``: a closed Shape, or a soup with
    its closed proxy (see :mod:`o3dcage.mesh.input`)."""
    if cfg is None:
        cfg = to_object(compose(overrides)).input
    if isinstance(source, tuple):
        return load_arrays(np.asarray(source[0]), np.asarray(source[1]), cfg, name="arrays")
    return load_input_file(Path(source), cfg)


def _cage_arrays(cage: Any) -> tuple[np.ndarray, np.ndarray]:
    if isinstance(cage, Cage):
        return np.asarray(cage.vertices), np.asarray(cage.faces)
    if isinstance(cage, tuple) and len(cage) == 2:
        return np.asarray(cage[0], dtype=np.float64), np.asarray(cage[1], dtype=np.int64)
    if isinstance(cage, (str, os.PathLike)):
        v, f = read_mesh(cage)
        if not np.all(np.isfinite(v)):
            raise InvalidMeshError(f"{cage}: cage has non-finite coordinates")
        return v, f
    raise ConfigError(f"cannot read a cage from a {type(cage).__name__}")


def verify_cage(
    mesh: Shape | LoadedInput | str | os.PathLike[str] | tuple,
    cage: Cage | str | os.PathLike[str] | tuple,
    verify_cfg: VerifyConfig | None = None,
    overrides: Sequence[str] = (),
) -> Verification:
    """Verify any cage against any mesh, in the mesh's own coordinates.

    The mesh is taken as an input is (``input.mode``, default auto): a closed
    mesh validated and safely repaired, or a soup, whose cage must hold its
    triangles (``enclosing_input``).  The cage is taken as it is (welding
    would hide defects). Returns the Verification.
    """
    if verify_cfg is None:
        verify_cfg = to_object(compose(overrides)).verify
    if isinstance(mesh, LoadedInput):
        loaded = mesh
    elif isinstance(mesh, Shape):
        loaded = LoadedInput(shape=mesh, mode=InputMode.closed)
    else:
        loaded = load_input(mesh)
    shape = loaded.shape
    cv, cf = _cage_arrays(cage)
    verification = verify_arrays(shape.input_vertices(), shape.faces, cv, cf, verify_cfg)
    if loaded.soup is not None:
        verification = with_input_enclosure(verification, loaded.soup.vertices, loaded.soup.faces, cv, cf)
    return verification


def verification_report(
    shape: Shape, mesh_path: Any, cage_path: Any, verification: Verification, cfg: Any,
    mode_facts: dict[str, Any] | None = None,
) -> dict[str, Any]:
    """report.json content of ``o3dcage-verify``; ``mode_facts``: :meth:`LoadedInput.facts` of the input."""
    report = build_report(cfg=None, input_path=str(mesh_path))
    report["status"] = "ok" if verification.ok else "failed"
    report["input"].update(input_facts(shape))
    report["input"].update(mode_facts or {"mode": "closed"})
    report["cage"] = {"path": str(cage_path), "vertices": verification.vertices, "faces": verification.faces,
                      "method": "external"}
    report["verification"] = verification.to_dict()
    if not verification.ok:
        from o3dcage.report.summary import verification_failure

        report["error"] = {"type": "VerificationFailed", "message": verification_failure(verification), "facts": {}}
    report["config"] = config_dict(cfg)
    return report
