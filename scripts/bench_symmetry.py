"""Symmetry of sections and coarse cages on exactly mirror-symmetric shapes.

Each input (the built-in T-pose character and ``--seeds`` shapes per
data_synth family) is made exactly mirror-symmetric about x = 0, vertex for
vertex (``o3dcage.testing.synth_cases.mirror_exact``).  Then, for each skeleton source:

- ``gt``: the ground-truth skeleton and joints, for the T-pose only (it is
  symmetric by construction; a family shape's ground truth belongs to the
  unmirrored shape, whose halves differ);
- ``pipeline``: the project's own sampling -> medial -> skeleton -> joints
  (pointnet2) stages, as the default run chains them;

the pipeline's chain of the symmetry, sections and coarse stages runs
(:func:`o3dcage.coarse.plan.sections_and_coarse`: plane detection, for an
exact mirror the mirrored half skeleton / sections / coarse cage, Type I / II
symmetrisation) with ``symmetry=auto``, and with ``symmetry=off`` for
comparison.  Measured: ``section_asymmetry`` (largest distance from a
mirrored section quad to the nearest quad, as corner sets) of the sections
cut on the given skeleton before any symmetry step (``raw``) and of the
chain's sections, ``cage_asymmetry`` (largest distance from a mirrored cage
vertex / face point to the cage) of the coarse cage, and whether a plane was
found.  The issue's bound is 1e-6.  Prints a JSON object and a markdown
table.

    .venv/bin/python scripts/bench_symmetry.py --seeds 2
"""
from __future__ import annotations

import argparse
import json
import sys

import numpy as np

from bench_coarse import _skeleton_and_joints  # the pipeline's sampling -> joints chain
from o3dcage.coarse.plan import sections_and_coarse
from o3dcage.config import SymmetryConfig, SymmetryMode
from o3dcage.pipeline import resolve_config
from o3dcage.sections.cut import cut_sections
from o3dcage.testing.synth_cases import cage_asymmetry, from_synth, mirror_exact, section_asymmetry


def measure(name: str, shape, skel, joints, cfg) -> dict:
    """Asymmetry facts of one mirror-symmetric shape with one skeleton."""
    plan = sections_and_coarse(shape, skel, joints, cfg.sections, cfg.symmetry, cfg.cage, cfg.seed)
    plane = plan.plane
    row = {"name": name, "plane": None if plane is None else np.round(plane, 9).tolist()}
    if plane is None:
        return row
    raw = cut_sections(shape, skel, joints, cfg.sections)
    off = sections_and_coarse(shape, skel, joints, cfg.sections, SymmetryConfig(mode=SymmetryMode.off), cfg.cage,
                              cfg.seed)
    row.update(sections=len(plan.sections), raw=section_asymmetry(raw, plane),
               sections_sym=section_asymmetry(plan.sections, plane), cage=cage_asymmetry(plan.coarse.cage, plane),
               faces=int(len(plan.coarse.cage.faces)), exact_mirror=plan.facts["exact_mirror"],
               coarse_mirrored=plan.facts["coarse_mirrored"],
               off_sections=section_asymmetry(off.sections, plane), off_cage=cage_asymmetry(off.coarse.cage, plane),
               off_faces=int(len(off.coarse.cage.faces)))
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
            "off_cages_within_1e-6": sum(r["off_cage"] <= 1e-6 for r in got),
            "median_cage_asymmetry": float(np.median([r["cage"] for r in got])) if got else None,
        }
    print(json.dumps({"rows": rows, "summary": summary}, indent=1))
    print("\n| shape | skeleton | raw sections | sections | coarse cage | faces "
          "| off: sections | off: cage | off: faces |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    for r in rows:
        if r["plane"] is None:
            print(f"| {r['name']} | {r['skeleton']} | no plane | | | | | | |")
        else:
            print(f"| {r['name']} | {r['skeleton']} | {r['raw']:.2e} | {r['sections_sym']:.2e} | {r['cage']:.2e} "
                  f"| {r['faces']} | {r['off_sections']:.2e} | {r['off_cage']:.2e} | {r['off_faces']} |")
    for source, s in summary.items():
        print(f"\n{source}: {s['cages_within_1e-6']} of {s['with_plane']} coarse cages symmetric to 1e-6 "
              f"({s['sections_within_1e-6']} section sets), {s['off_cages_within_1e-6']} with symmetry=off; "
              f"{s['shapes'] - s['with_plane']} without a plane")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
