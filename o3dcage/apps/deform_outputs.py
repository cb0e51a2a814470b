"""The files of a cage deformation, shared by ``o3dcage-deform`` and ``o3dcage-bend``.

Into the output folder: ``deformed.<fmt>`` (the mesh in its input's vertex
order and faces), ``deformed_cage.<fmt>``, ``binding.npz``,
``before_after.png`` and ``report.json``; ``o3dcage-bend`` adds the rest
``cage.<fmt>`` it built and ``report.html`` with bend sliders. Everything is
computed before the first file is written, and every file is written to a
temporary name and renamed.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from o3dcage.deform.binding import Binding
from o3dcage.mesh.io import write_bytes, write_json, write_mesh, write_text


@dataclass(frozen=True, eq=False, slots=True)
class Deformation:
    """A mesh deformed through its cage.

    rest, deformed: (n, 3) float64 mesh vertices; faces: (m, 3) int64;
    cage_rest, cage_deformed: (c, 3) float64; cage_faces: (f, 3) int64;
    binding: the coordinates used; report: facts for report.json;
    write_rest_cage: also write the rest cage as ``cage.<fmt>`` (a cage the command built).
    """

    rest: np.ndarray
    deformed: np.ndarray
    faces: np.ndarray
    cage_rest: np.ndarray
    cage_deformed: np.ndarray
    cage_faces: np.ndarray
    binding: Binding
    report: dict[str, Any] = field(default_factory=dict)
    write_rest_cage: bool = False


def before_after_png(d: Deformation, title: str) -> bytes:
    """The rest mesh and cage above, the deformed ones below (three views)."""
    from o3dcage.report.render import render_before_after

    return render_before_after(d.rest, d.deformed, d.faces, d.cage_rest, d.cage_deformed, d.cage_faces, title=title)


def write_deformation(out_dir: Path, d: Deformation, fmt: str, title: str, png: bool = True,
                      protect: tuple[Path, ...] = (), page: str | None = None) -> dict[str, str]:
    """Write the files of ``d`` into ``out_dir``; returns {kind: path}. ``protect``: input files
    never to overwrite; ``page``: the text of a ``report.html`` to write too."""
    image = before_after_png(d, title) if png else None
    files = {"deformed": write_mesh(out_dir / f"deformed.{fmt}", d.deformed, d.faces, protect=protect),
             "deformed_cage": write_mesh(out_dir / f"deformed_cage.{fmt}", d.cage_deformed, d.cage_faces,
                                         protect=protect),
             "binding": d.binding.save(out_dir / "binding.npz")}
    if d.write_rest_cage:
        files["cage"] = write_mesh(out_dir / f"cage.{fmt}", d.cage_rest, d.cage_faces, protect=protect)
    if image is not None:
        files["before_after"] = write_bytes(out_dir / "before_after.png", image)
    if page is not None:
        files["report_html"] = write_text(out_dir / "report.html", page)
    shown = {kind: str(path) for kind, path in files.items()}
    report = {**d.report, "files": {**shown, "report": str(out_dir / "report.json")}}
    write_json(out_dir / "report.json", report)
    return {**shown, "report": str(out_dir / "report.json")}


def displacement_facts(d: Deformation) -> dict[str, float]:
    """Largest and RMS vertex displacement of the mesh and of the cage, input units."""
    mesh = np.linalg.norm(d.deformed - d.rest, axis=1)
    cage = np.linalg.norm(d.cage_deformed - d.cage_rest, axis=1)
    return {"mesh_max_displacement": float(mesh.max(initial=0.0)),
            "mesh_rms_displacement": float(np.sqrt((mesh**2).mean())) if len(mesh) else 0.0,
            "cage_max_displacement": float(cage.max(initial=0.0))}
