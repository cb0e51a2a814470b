"""Benchmark of the sections -> symmetry -> coarse-cage stages.

Synthetic shapes (data_synth families + the T-pose character) use, with
``--skeleton gt`` (default), their ground-truth skeletons (node radii =
distance to the surface) and joints; with ``--skeleton pipeline`` the
project's own sampling -> medial -> skeleton -> joints stages (``--joints``
picks the joint method; ``manual`` = the ground-truth joints snapped onto our
skeleton).  Shared meshes (``../shared/meshes``) always use the project's
stages.  ``--cache DIR`` keeps those skeletons (pickles) between runs.

Counted per shape: ``branches`` = the paths of ``Skeleton.branches()`` of the
skeleton the sections are cut on (between leaf / branch nodes, or a cycle),
``branches_with_tube`` = those with a tube part (between two consecutive
sections of that branch, or the tapered tube of a leaf branch the face budget
left with one section) that owns at least one face of the coarse cage;
``joints_within_0.05`` = fraction of ground-truth joints with a section origin
within 0.05 (unit space).  Prints one JSON object (per-shape rows and
summaries) and markdown tables.

    .venv/bin/python scripts/bench_coarse.py --seeds 50            # all families, 50 shapes each
    .venv/bin/python scripts/bench_coarse.py --seeds 5 --meshes    # plus the shared meshes
    .venv/bin/python scripts/bench_coarse.py --skeleton pipeline --joints pointnet2 --seed-start 300 \
        --seeds 50 --cache /tmp/skel                               # held-out seeds, our skeleton + joints
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

from o3dcage.coarse.plan import sections_and_coarse
from o3dcage.coarse.build import plan_parts
from o3dcage.config import CageConfig, SectionsConfig, SymmetryConfig
from o3dcage.geometry.intersect import self_intersecting_pairs
from o3dcage.geometry.manifold_ops import status_name, to_manifold
from o3dcage.pipeline import StageTimer
from o3dcage.skeleton.paths import branch_paths

ROOT = Path(__file__).resolve().parents[1]


def run_case(name: str, shape, skeleton, joints, gt_joints=None, seed: int = 0,
             sections_cfg: SectionsConfig | None = None, clock=time.process_time) -> dict:
    """Run the three stages on one input and measure the acceptance facts.

    Times are read from ``clock``: CPU seconds of this process by default (the
    machine may be shared; Open3D's and numpy's worker threads count too), or
    wall seconds (``--clock wall``, for an idle machine); Open3D is imported
    and the compiled kernels are loaded beforehand, as the pipeline's earlier
    stages (its ``kernels`` stage) have done by then.
    """
    import open3d  # noqa: F401

    from o3dcage.kernels import load_kernels

    load_kernels()
    timer = StageTimer(clock)
    plan = sections_and_coarse(shape, skeleton, joints, sections_cfg or SectionsConfig(), SymmetryConfig(),
                               CageConfig(), seed, timer)
    skeleton, sections, plane, coarse = plan.skeleton, plan.sections, plan.plane, plan.coarse
    cage = coarse.cage
    m = to_manifold(cage.vertices, cage.faces)
    pairs = self_intersecting_pairs(cage.vertices, cage.faces, eps=1e-9)
    parts = plan_parts(skeleton, sections)  # kinds and branches only: no tip apexes needed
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
        "exact_mirror": plan.facts["exact_mirror"],
        "t_sections": timer.timings["sections"],
        "t_symmetry": timer.timings["symmetry"],
        "t_coarse": timer.timings["coarse"],
        "t_total": sum(timer.timings.values()),
    }
    jc = np.asarray(joints.centers).reshape(-1, 3)
    if gt_joints is not None and len(gt_joints):
        origins = np.array([s.origin for s in sections])
        d = np.linalg.norm(gt_joints[:, None, :] - origins[None, :, :], axis=2).min(axis=1)
        row["joint_max_distance"] = float(d.max())
        row["joints_within_0.05"] = float(np.mean(d <= 0.05))
        # how many of them the joints given to the sections stage found (predictor recall)
        dj = np.linalg.norm(gt_joints[:, None, :] - jc[None, :, :], axis=2).min(axis=1) if len(jc) else np.full(len(gt_joints), np.inf)
        row["joint_recall_0.05"] = float(np.mean(dj <= 0.05))
        row["gt_joints"] = int(len(gt_joints))
    row["joints"] = int(len(jc))
    return row


def synthetic_rows(seeds: int, seed_start: int = 0, skeleton: str = "gt", joints_method: str = "pointnet2",
                   cache: Path | None = None, sections_cfg: SectionsConfig | None = None,
                   clock=time.process_time) -> list[dict]:
    from data_synth.character import tpose_character
    from o3dcage.testing.synth_cases import from_synth

    rows = []
    if skeleton == "gt":
        shape, skel, joints = from_synth(tpose_character())
        rows.append({"family": "tpose", **run_case("tpose_000000", shape, skel, joints, np.asarray(joints.centers),
                                                   sections_cfg=sections_cfg, clock=clock)})
    else:
        cfg = _config(joints_method)
        synth = tpose_character()
        rows.append({"family": "tpose", **_pipeline_case(synth, "tpose_000000", cfg, cache, sections_cfg, clock)})
    try:
        from data_synth.families import FAMILIES, make_shape
    except ImportError:
        return rows
    for family in FAMILIES:
        for seed in range(seed_start, seed_start + seeds):
            synth = make_shape(family, seed)
            if skeleton == "gt":
                shape, skel, joints = from_synth(synth)
                rows.append({"family": family, **run_case(synth.name, shape, skel, joints, np.asarray(joints.centers), seed,
                                                          sections_cfg, clock)})
            else:
                try:
                    rows.append({"family": family, **_pipeline_case(synth, synth.name, cfg, cache, sections_cfg, clock)})
                except Exception as exc:  # an invalid procedural mesh: recorded, not measured
                    rows.append({"family": family, "name": synth.name, "error": f"{type(exc).__name__}: {exc}"})
    return rows


def _config(joints_method: str | None):
    """The CLI's configuration, with ``joints=joints_method`` unless None."""
    from o3dcage.config import Config, JointsMethod, compose, to_object

    try:
        cfg = to_object(compose([f"joints={joints_method}"] if joints_method is not None else []))
    except Exception as exc:  # a config group being edited elsewhere: fall back to the schema defaults
        print(f"config composition failed ({exc}); using the schema defaults", file=sys.stderr)
        cfg = Config()
        if joints_method is not None:
            cfg.joints.method = JointsMethod(joints_method)
    return cfg


def _pipeline_case(synth, name: str, cfg, cache: Path | None, sections_cfg: SectionsConfig | None = None,
                   clock=time.process_time) -> dict:
    """One synthetic shape through the project's skeleton + joints (ground-truth joints only for scoring)."""
    from dataclasses import replace

    from o3dcage.config import JointsMethod
    from o3dcage.mesh.shape import make_shape

    shape = make_shape(synth.vertices, synth.faces, cfg.input, name=name)
    gt = shape.normalization.to_unit(np.asarray(synth.joints))
    jcfg = cfg.joints
    if JointsMethod(jcfg.method) is JointsMethod.manual:
        jcfg = replace(jcfg, points=np.asarray(synth.joints).tolist())
    skel, joints = _skeleton_and_joints(shape, cfg, jcfg, cache)
    return run_case(name, shape, skel, joints, gt, cfg.seed, sections_cfg, clock)


def mesh_rows(mesh_dir: Path, tpose_pipeline: bool = True, joints_method: str | None = None,
              cache: Path | None = None, sections_cfg: SectionsConfig | None = None,
              clock=time.process_time) -> list[dict]:
    try:
        from o3dcage.skeleton import reeb as skeleton_stage  # noqa: F401
    except ImportError:
        print("o3dcage.skeleton.reeb not available: shared meshes skipped", file=sys.stderr)
        return []
    from o3dcage.mesh.shape import load_shape, make_shape

    cfg = _config(joints_method)
    rows = []
    for path in sorted(p for p in mesh_dir.iterdir() if p.suffix in {".obj", ".off", ".ply", ".stl"}):
        shape = load_shape(path, cfg.input)
        skel, joints = _skeleton_and_joints(shape, cfg, cfg.joints, cache)
        rows.append({"family": "mesh", **run_case(path.name, shape, skel, joints, None, cfg.seed, sections_cfg, clock)})
    if tpose_pipeline:
        from data_synth.character import tpose_character

        synth = tpose_character()
        shape = make_shape(synth.vertices, synth.faces, cfg.input, name="tpose")
        skel, joints = _skeleton_and_joints(shape, cfg, cfg.joints, cache)
        gt = shape.normalization.to_unit(np.asarray(synth.joints))
        rows.append({"family": "tpose_pipeline", **run_case("tpose_000000", shape, skel, joints, gt, cfg.seed,
                                                            sections_cfg, clock)})
    return rows


def _skeleton_and_joints(shape, cfg, joints_cfg, cache: Path | None = None):
    """Skeleton and joints of a shape through the project's own stages (as pipeline.py chains them).

    With ``cache``, the medial axis and skeleton are kept in ``cache/<name>.pkl``
    (keyed by shape name and vertex count); joints are always predicted afresh.
    """
    import pickle

    from o3dcage.joints import predict_joints
    from o3dcage.medial.shrinking_ball import compute_medial_axis
    from o3dcage.mesh.sampling import sample_surface
    from o3dcage.skeleton.reeb import build_skeleton

    entry = None if cache is None else cache / f"{shape.name}_{len(shape.vertices)}.pkl"
    if entry is not None and entry.exists():
        with open(entry, "rb") as fh:
            medial, skel = pickle.load(fh)
    else:
        samples = sample_surface(shape, cfg.sampling, cfg.seed)
        medial = compute_medial_axis(shape, samples, cfg.medial)
        skel = build_skeleton(medial, shape, cfg.skeleton, cfg.seed)
        if entry is not None:
            entry.parent.mkdir(parents=True, exist_ok=True)
            with open(entry, "wb") as fh:
                pickle.dump((medial, skel), fh)
    joints, skel = predict_joints(shape, skel, medial, joints_cfg, cfg.seed)
    return skel, joints


def summarise(rows: list[dict]) -> dict:
    out = {}
    for family in sorted({r["family"] for r in rows}):
        errors = [r for r in rows if r["family"] == family and "error" in r]
        rs = [r for r in rows if r["family"] == family and "error" not in r]
        if not rs:
            continue
        faces = np.array([r["faces"] for r in rs])
        out[family] = {
            "shapes": len(rs),
            "invalid_inputs": len(errors),
            "mean_faces": float(faces.mean()),
            "max_faces": int(faces.max()),
            "all_manifold": all(r["status"] == "NoError" and r["volume"] > 0 for r in rs),
            "one_shell": sum(r["shells"] == 1 for r in rs),
            "self_intersecting": sum(r["self_intersecting_pairs"] > 0 for r in rs),
            "branches_without_tube": int(sum(r["branches"] - r["branches_with_tube"] for r in rs)),
            "branches": int(sum(r["branches"] for r in rs)),
            "joints_within_0.05": float(np.mean([r.get("joints_within_0.05", np.nan) for r in rs])),
            "shapes_all_joints_within_0.05": int(sum(r.get("joints_within_0.05", 0.0) == 1.0 for r in rs)),
            "joint_recall_0.05": float(np.mean([r.get("joint_recall_0.05", np.nan) for r in rs])),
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
    ap.add_argument("--seed-start", type=int, default=0, help="first synthetic seed (joints training uses 0-299)")
    ap.add_argument("--skeleton", choices=["gt", "pipeline"], default="gt", help="synthetic skeletons: ground truth or ours")
    ap.add_argument("--joints", default=None, help="joint method for our skeletons (default: the config's)")
    ap.add_argument("--cache", type=Path, default=None, help="directory keeping medial axes + skeletons between runs")
    ap.add_argument("--set", nargs="*", default=[], metavar="KEY=VALUE", help="SectionsConfig overrides")
    ap.add_argument("--clock", choices=["cpu", "wall"], default="cpu",
                    help="stage times: CPU seconds of this process (default; worker threads count) or wall seconds")
    args = ap.parse_args()
    clock = time.process_time if args.clock == "cpu" else time.perf_counter
    sections_cfg = SectionsConfig()
    for item in args.set:
        key, value = item.split("=", 1)
        setattr(sections_cfg, key, type(getattr(sections_cfg, key))(value))
    rows = [] if args.no_synthetic else synthetic_rows(
        args.seeds, args.seed_start, args.skeleton, args.joints or "pointnet2", args.cache, sections_cfg, clock
    )
    if args.meshes and args.mesh_dir.is_dir():
        rows += mesh_rows(args.mesh_dir, joints_method=args.joints, cache=args.cache, sections_cfg=sections_cfg,
                          clock=clock)
    summary = summarise(rows)
    print(json.dumps({"rows": rows, "summary": summary}, indent=1))
    print()
    print("| family | shapes | mean faces | max faces | manifold | 1 shell | self-int. | branches w/o tube "
          "| joints<=0.05 | shapes all joints | joint recall | mean s | max s |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for fam, s in summary.items():
        print(
            f"| {fam} | {s['shapes']} | {s['mean_faces']:.1f} | {s['max_faces']} | {s['all_manifold']} | {s['one_shell']} "
            f"| {s['self_intersecting']} | {s['branches_without_tube']}/{s['branches']} | {s['joints_within_0.05']:.3f} "
            f"| {s['shapes_all_joints_within_0.05']} | {s['joint_recall_0.05']:.3f} "
            f"| {s['mean_time_s']:.3f} | {s['max_time_s']:.3f} |"
        )
    meshes = [r for r in rows if r["family"] in ("mesh", "tpose_pipeline") and "error" not in r]
    if meshes:
        print()
        print("| mesh | faces | sections | joints | branches | with tube | shells | self-int. | s |")
        print("|---|---|---|---|---|---|---|---|---|")
        for r in meshes:
            print(f"| {r['name']} | {r['faces']} | {r['sections']} | {r['joints']} | {r['branches']} "
                  f"| {r['branches_with_tube']} | {r['shells']} | {r['self_intersecting_pairs']} | {r['t_total']:.2f} |")


if __name__ == "__main__":
    main()
