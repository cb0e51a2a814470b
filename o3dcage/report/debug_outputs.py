"""``output.debug=true`` files, all in the input's own coordinates.

medial.npz (centers, radii) + medial.ply; skeleton.npz (nodes, radii, edges) +
skeleton.ply (points with edge elements); joints.npz (centers, radii);
sections.ply (each quad as two triangles); coarse_cage.<fmt>.
"""
from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from o3dcage.mesh.io import write_mesh, write_npz, write_points
from o3dcage.records import CageResult


def write_debug_outputs(out_dir: Path, result: CageResult, config: Any) -> list[Path]:
    """Write the debug files that ``result`` has data for; returns their paths."""
    out_dir = Path(out_dir)
    written: list[Path] = []
    if result.medial is not None:
        m = result.medial
        written.append(write_npz(out_dir / "medial.npz", centers=m.centers, radii=m.radii, contacts=m.contacts))
        written.append(write_points(out_dir / "medial.ply", m.centers))
    if result.skeleton is not None:
        s = result.skeleton
        written.append(write_npz(out_dir / "skeleton.npz", nodes=s.nodes, radii=s.radii, edges=s.edges))
        written.append(write_points(out_dir / "skeleton.ply", s.nodes, edges=s.edges))
    if result.joints is not None:
        j = result.joints
        written.append(write_npz(out_dir / "joints.npz", centers=j.centers, radii=j.radii, source=np.array(j.source)))
    if result.sections:
        quads = np.stack([sec.quad for sec in result.sections])  # (k, 4, 3)
        vertices = quads.reshape(-1, 3)
        base = 4 * np.arange(len(quads))[:, None]
        faces = np.concatenate([base + [0, 1, 2], base + [0, 2, 3]])
        written.append(write_mesh(out_dir / "sections.ply", vertices, faces))
    if result.coarse_cage is not None:
        fmt = config.output.format.value
        c = result.coarse_cage
        written.append(write_mesh(out_dir / f"coarse_cage.{fmt}", c.vertices, c.faces))
    return written
