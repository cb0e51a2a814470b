"""Benchmark of the sections -> symmetry -> coarse-cage stages (issue 5 acceptance figures).

Synthetic shapes (data_synth families + the T-pose character) use their
ground-truth skeletons (node radii = distance to the surface) and joints.
Shared meshes (``../shared/meshes``) use the skeleton and joint stages when
they are available (``o3dcage.skeleton``), else they are skipped.

Prints one JSON object (per-shape rows and summaries) and a markdown table.

    .venv/bin/python scripts/bench_coarse.py --seeds 50            # all families, 50 shapes each
    .venv/bin/python scripts/bench_coarse.py --seeds 5 --meshes    # plus the shared meshes
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests"))

from o3dcage.coarse import build_coarse_cage, plan_parts  # noqa: E402
from o3dcage.config import SectionsConfig, SymmetryConfig  # noqa: E402
from o3dcage.intersect import self_intersecting_pairs  # noqa: E402
from o3dcage.manifold_ops import status_name, to_manifold  # noqa: E402
from o3dcage.sections import cut_sections  # noqa: E402
from o3dcage.skelpath import branch_paths  # noqa: E402
from o3dcage.symmetry import detect_plane, symmetrize  # noqa: E402


def run_case(name: str, shape, skeleton, joints, gt_joints=None, seed: int = 0) -> dict:
    """Run the three stages on one input and measure the acceptance facts.

    Times are CPU seconds of this process (the machine is shared); Open3D is
    imported beforehand, as the pipeline's earlier stages have done by then.
    """
    import open3d  # noqa: F401
    t0 = time.process_time()
    sections = cut_sections(shape, skeleton, joints, SectionsConfig())
    t1 = time.process_time()
    plane = detect_plane(shape, SymmetryConfig(), seed)
    sections = symmetrize(sections, plane)
    t2 = time.process_time()
    coarse = build_coarse_cage(shape, skeleton, sections)
    t3 = time.process_time()
    cage = coarse.cage
    m = to_manifold(cage.vertices, cage.faces)
    pairs = self_intersecting_pairs(cage.vertices, cage.faces, eps=1e-9)
    parts = plan_parts(skeleton, sections)
    n_branches = len(branch_paths(skeleton))
    alive = set(np.unique(cage.face_part).tolist())
    tube_branches = {p.branch for pid, p in enumerate(parts) if p.kind == "tube" and pid in alive}
    row = {
        "name": name,
        "faces": int(len(cage.faces)),
        "status": status_name(m),
        "volume": float(m.volume()),
        "shells": int(len(m.decompose())),
        "genus": int(m.genus()),
        "self_intersecting_pairs": int(len(pairs)),
        "sections": int(len(sections)),
        "branches": int(n_branches),
        "branches_with_tube": int(len(tube_branches)),
        "symmetry_plane": None if plane is None else [round(float(x), 6) for x in plane],
        "t_sections": t1 - t0,
        "t_symmetry": t2 - t1,
        "t_coarse": t3 - t2,
        "t_total": t3 - t0,
    }
    if gt_joints is not None and len(gt_joints):
        origins = np.array([s.origin for s in sections])
        d = np.linalg.norm(gt_joints[:, None, :] - origins[None, :, :], axis=2).min(axis=1)
        row["joint_max_distance"] = float(d.max())
        row["joints_within_0.05"] = float(np.mean(d <= 0.05))
    return row


def synthetic_rows(seeds: int) -> list[dict]:
    from data_synth.character import tpose_character
    from synth_cases import from_synth

    rows = []
    shape, skel, joints = from_synth(tpose_character())
    rows.append({"family": "tpose", **run_case("tpose_000000", shape, skel, joints, np.asarray(joints.centers))})
    try:
        from data_synth.families import FAMILIES, make_shape
    except ImportError:
        return rows
    for family in FAMILIES:
        for seed in range(seeds):
            synth = make_shape(family, seed)
            shape, skel, joints = from_synth(synth)
            rows.append({"family": family, **run_case(synth.name, shape, skel, joints, np.asarray(joints.centers), seed)})
    return rows


def mesh_rows(mesh_dir: Path, tpose_pipeline: bool = True) -> list[dict]:
    try:
        from o3dcage import skeleton as skeleton_stage  # noqa: F401
    except ImportError:
        print("o3dcage.skeleton not available: shared meshes skipped", file=sys.stderr)
        return []
    from o3dcage.config import compose, to_object
    from o3dcage.shape import load_shape, make_shape

    try:
        cfg = to_object(compose())  # the CLI's default configuration
    except Exception as exc:  # a config group being edited elsewhere: fall back to the schema defaults
        from o3dcage.config import Config

        print(f"config composition failed ({exc}); using the schema defaults", file=sys.stderr)
        cfg = Config()
    rows = []
    for path in sorted(p for p in mesh_dir.iterdir() if p.suffix in {".obj", ".off", ".ply", ".stl"}):
        shape = load_shape(path, cfg.input)
        skel, joints = _skeleton_and_joints(shape, cfg)
        rows.append({"family": "mesh", **run_case(path.name, shape, skel, joints, None, cfg.seed)})
    if tpose_pipeline:
        from data_synth.character import tpose_character

        synth = tpose_character()
        shape = make_shape(synth.vertices, synth.faces, cfg.input, name="tpose")
        skel, joints = _skeleton_and_joints(shape, cfg)
        gt = shape.normalization.to_unit(np.asarray(synth.joints))
        rows.append({"family": "tpose_pipeline", **run_case("tpose_000000", shape, skel, joints, gt, cfg.seed)})
    return rows


def _skeleton_and_joints(shape, cfg):
    """Skeleton and joints of a shape through the project's own stages (as pipeline.py chains them)."""
    from o3dcage.joints import predict_joints
    from o3dcage.medial import compute_medial_axis
    from o3dcage.sampling import sample_surface
    from o3dcage.skeleton import build_skeleton

    samples = sample_surface(shape, cfg.sampling, cfg.seed)
    medial = compute_medial_axis(shape, samples, cfg.medial)
    skel = build_skeleton(medial, shape, cfg.skeleton, cfg.seed)
    joints, skel = predict_joints(shape, skel, medial, cfg.joints, cfg.seed)
    return skel, joints


def summarise(rows: list[dict]) -> dict:
    out = {}
    for family in sorted({r["family"] for r in rows}):
        rs = [r for r in rows if r["family"] == family]
        faces = np.array([r["faces"] for r in rs])
        out[family] = {
            "shapes": len(rs),
            "mean_faces": float(faces.mean()),
            "max_faces": int(faces.max()),
            "all_manifold": all(r["status"] == "NoError" and r["volume"] > 0 for r in rs),
            "one_shell": sum(r["shells"] == 1 for r in rs),
            "self_intersecting": sum(r["self_intersecting_pairs"] > 0 for r in rs),
            "branches_without_tube": int(sum(r["branches"] - r["branches_with_tube"] for r in rs)),
            "branches": int(sum(r["branches"] for r in rs)),
            "joints_within_0.05": float(np.mean([r.get("joints_within_0.05", np.nan) for r in rs])),
            "mean_time_s": float(np.mean([r["t_total"] for r in rs])),
            "max_time_s": float(np.max([r["t_total"] for r in rs])),
        }
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seeds", type=int, default=5, help="shapes per synthetic family")
    ap.add_argument("--meshes", action="store_true", help="also run the shared meshes and the T-pose through the skeleton stage")
    ap.add_argument("--no-synthetic", action="store_true", help="skip the synthetic families")
    ap.add_argument("--mesh-dir", type=Path, default=ROOT.parent / "shared" / "meshes")
    args = ap.parse_args()
    rows = [] if args.no_synthetic else synthetic_rows(args.seeds)
    if args.meshes and args.mesh_dir.is_dir():
        rows += mesh_rows(args.mesh_dir)
    summary = summarise(rows)
    print(json.dumps({"rows": rows, "summary": summary}, indent=1))
    print()
    print("| family | shapes | mean faces | max faces | manifold | 1 shell | self-int. | branches w/o tube | joints<=0.05 | mean s | max s |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for fam, s in summary.items():
        print(
            f"| {fam} | {s['shapes']} | {s['mean_faces']:.1f} | {s['max_faces']} | {s['all_manifold']} | {s['one_shell']} "
            f"| {s['self_intersecting']} | {s['branches_without_tube']}/{s['branches']} | {s['joints_within_0.05']:.3f} "
            f"| {s['mean_time_s']:.3f} | {s['max_time_s']:.3f} |"
        )


if __name__ == "__main__":
    main()
