"""Render the README's picture: the built-in T-pose character and its default cage.

    python scripts/readme_image.py [--out docs/images/tpose_cage.png]
"""
from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

import o3dcage
from o3dcage.mesh.io import write_bytes
from o3dcage.report.render import View, render_cage_views

#: front, oblique and side views of a Y-up character
README_VIEWS = (
    View("front", (0.0, 0.0, -1.0), (0.0, 1.0, 0.0)),
    View("oblique", (-0.55, -0.35, -0.76), (0.0, 1.0, 0.0)),
    View("side", (-1.0, 0.0, 0.0), (0.0, 1.0, 0.0)),
)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", type=Path, default=Path("docs/images/tpose_cage.png"))
    args = ap.parse_args(argv)
    result = o3dcage.generate_cage(None)
    if not result.verification.ok:
        raise SystemExit("the default cage of the T-pose character did not verify")
    mesh_vertices = result.shape.normalization.from_unit(result.shape.vertices)  # input coordinates
    mesh_faces = result.shape.faces
    png = render_cage_views(np.asarray(mesh_vertices), np.asarray(mesh_faces),
                            np.asarray(result.cage.vertices), np.asarray(result.cage.faces),
                            views=README_VIEWS, panel_inches=3.2, dpi=110,
                            title=f"{len(result.cage.faces)}-face cage, c/v {result.verification.volume_ratio:.2f}")
    write_bytes(args.out, png)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
