"""Symmetry of sections and coarse cages on exactly mirror-symmetric shapes (issue 5).

Each input (the built-in T-pose character and ``--seeds`` shapes per
data_synth family) is made exactly mirror-symmetric about x = 0, vertex for
vertex (``tests/synth_cases.mirror_exact``).  Then, for each skeleton source:

- ``gt``: the ground-truth skeleton and joints, for the T-pose only (it is
  symmetric by construction; a family shape's ground truth belongs to the
  unmirrored shape, whose halves differ);
- ``pipeline``: the project's own sampling -> medial -> skeleton -> joints
  (pointnet2) stages, as the default run chains them;

sections are cut, the plane is detected (``symmetry=auto``), the sections are
symmetrised (with the skeleton, as the pipeline does) and the coarse cage is
built.  Measured: ``section_asymmetry`` (largest distance from a mirrored
section quad to the nearest quad, as corner sets) of the raw and the
symmetrised sections, ``cage_asymmetry`` (largest distance from a mirrored
cage vertex / face point to the cage) of the coarse cage, and whether a
plane was found.  The issue's bound is 1e-6.  Prints a JSON object and a
markdown table.

    .venv/bin/python scripts/bench_symmetry.py --seeds 2
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests"))
sys.path.insert(0, str(ROOT / "scripts"))

from o3dcage.coarse import build_coarse_cage  # noqa: E402
from o3dcage.pipeline import resolve_config  # noqa: E402
from o3dcage.sections import cut_sections  # noqa: E402
from o3dcage.symmetry import detect_plane, symmetrize  # noqa: E402
from bench_coarse import _skeleton_and_joints  # noqa: E402  (the pipeline's sampling -> joints chain)
from synth_cases import cage_asymmetry, from_synth, mirror_exact, section_asymmetry  # noqa: E402


def measure(name: str, shape, skel, joints, cfg) -> dict:
    """Asymmetry facts of one mirror-symmetric shape with one skeleton."""
    raw = cut_sections(shape, skel, joints, cfg.sections)
    plane = detect_plane(shape, cfg.symmetry, cfg.seed)
    row = {"name": name, "plane": None if plane is None else np.round(plane, 9).tolist()}
    if plane is None:
        return row
    sym = symmetrize(raw, plane, skel)
    cage = build_coarse_cage(shape, skel, sym, cfg.cage).cage
    row.update(sections=len(raw), raw=section_asymmetry(raw, plane), sections_sym=section_asymmetry(sym, plane),
               cage=cage_asymmetry(cage, plane), faces=int(len(cage.faces)))
    return row


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=2, help="shapes per data_synth family (seeds 0..N-1)")
    ap.add_argument("--skeleton", choices=["gt", "pipeline", "both"], default="both")
    args = ap.parse_args(argv)
    from data_synth.character import tpose_character
    from data_synth.families import FAMILIES, make_shape

    cfg = resolve_config(overrides=[])
    inputs = [("tpose", tpose_character())] + [
        (f"{fam}_{seed}", make_shape(fam, seed)) for fam in FAMILIES for seed in range(args.seeds)
    ]
    sources = ["gt", "pipeline"] if args.skeleton == "both" else [args.skeleton]
    rows = []
    for name, synth in inputs:
        shape, gt_skel, gt_joints = from_synth(synth)
        shape = mirror_exact(shape)
        for source in sources:
            if source == "gt" and name != "tpose":
                continue
            skel, joints = (gt_skel, gt_joints) if source == "gt" else _skeleton_and_joints(shape, cfg, cfg.joints)
            row = measure(name, shape, skel, joints, cfg)
            row["skeleton"] = source
            rows.append(row)
            print(json.dumps(row), file=sys.stderr, flush=True)
    summary = {}
    for source in sources:
        got = [r for r in rows if r["skeleton"] == source and r["plane"] is not None]
        summary[source] = {
            "shapes": sum(r["skeleton"] == source for r in rows),  # gt: the T-pose alone
            "with_plane": len(got),
            "sections_within_1e-6": sum(r["sections_sym"] <= 1e-6 for r in got),
            "cages_within_1e-6": sum(r["cage"] <= 1e-6 for r in got),
            "median_cage_asymmetry": float(np.median([r["cage"] for r in got])) if got else None,
        }
    print(json.dumps({"rows": rows, "summary": summary}, indent=1))
    print("\n| shape | skeleton | raw sections | symmetrised sections | coarse cage |")
    print("| --- | --- | --- | --- | --- |")
    for r in rows:
        if r["plane"] is None:
            print(f"| {r['name']} | {r['skeleton']} | no plane | | |")
        else:
            print(f"| {r['name']} | {r['skeleton']} | {r['raw']:.2e} | {r['sections_sym']:.2e} | {r['cage']:.2e} |")
    for source, s in summary.items():
        print(f"\n{source}: {s['cages_within_1e-6']} of {s['with_plane']} coarse cages symmetric to 1e-6 "
              f"({s['sections_within_1e-6']} section sets); {s['shapes'] - s['with_plane']} without a plane")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
