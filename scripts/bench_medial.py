"""Benchmark of sampling -> medial axis -> skeleton.

Inputs: every top-level mesh of ``../shared/meshes`` (or, when that folder is
absent, the synthetic stars, capsule, torus and T-pose character), plus the
pathological cases of a shrinking-ball kd-tree — a sphere and a long
cylinder — and a capsule with the same sample count (the sphere's reference).

Per input: medial-axis time and samples/s of the default method
(``medial.method=tree``), skeleton time, node / branch / leaf counts, skeleton
vs mesh components, CD-Con / HD-Con.  In the same run, the straightforward
alternative — Ma et al.'s iteration with scipy's ``cKDTree`` from the same
Embree start (``medial.method=kdtree``) — is timed on a random subset of the
same samples (its cost per sample does not depend on how many are queried;
the full set would take minutes on the sphere) and reported as samples/s and
the speed ratio.

Times are wall seconds and CPU seconds of this process (the machine may be
shared: CPU seconds are the steadier figure).  Prints one JSON object and a
markdown table; ``--out DIR`` also writes ``bench_medial.json`` / ``.md``.

    nice .venv/bin/python scripts/bench_medial.py                 # 50k samples, all meshes
    nice .venv/bin/python scripts/bench_medial.py --points 20000 --alt-subset 1000
"""
from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from pathlib import Path

import numpy as np

from o3dcage.config import InputConfig, MedialConfig, MedialMethod, SamplingConfig, SkeletonConfig
from o3dcage.medial.shrinking_ball import compute_medial_axis, shrink_balls
from o3dcage.mesh.sampling import sample_surface
from o3dcage.skeleton.reeb import build_skeleton
from o3dcage.skeleton.metrics import skeleton_quality
from o3dcage.mesh.topology import face_components
from o3dcage.testing.analytic_shapes import capsule, long_cylinder, sphere, star, torus

ROOT = Path(__file__).resolve().parents[1]

MESH_SUFFIXES = {".obj", ".off", ".ply", ".stl", ".glb"}


class Clock:
    """Wall and CPU seconds of a block."""

    def __enter__(self) -> "Clock":
        self.w0, self.c0 = time.perf_counter(), time.process_time()
        return self

    def __exit__(self, *exc: object) -> None:
        self.wall = time.perf_counter() - self.w0
        self.cpu = time.process_time() - self.c0


def inputs(meshes_dir: Path) -> list[tuple[str, str, object]]:
    """(kind, name, shape) for every benchmark input."""
    out: list[tuple[str, str, object]] = []
    files = sorted(p for p in meshes_dir.iterdir() if p.suffix.lower() in MESH_SUFFIXES) if meshes_dir.is_dir() else []
    if files:
        from o3dcage.mesh.shape import load_shape

        for path in files:
            out.append(("mesh", path.stem, load_shape(path, InputConfig())))
    else:
        for k in (3, 4, 5, 6):
            out.append(("synthetic", f"star{k}", star(k)[0]))
        out.append(("synthetic", "torus", torus()[0]))
        try:
            from data_synth.character import tpose_character
            from o3dcage.mesh.shape import make_shape

            synth = tpose_character(0)
            out.append(("synthetic", "tpose", make_shape(synth.vertices, synth.faces, name="tpose")))
        except ImportError:
            pass
    out.append(("pathological", "sphere", sphere(segments=128)[0]))
    out.append(("pathological", "long_cylinder", long_cylinder(length=8.0, radius=0.5)[0]))
    out.append(("reference", "capsule", capsule(length=2.0, radius=0.5)[0]))
    return out


def run_case(kind: str, name: str, shape, args: argparse.Namespace) -> dict:
    samples = sample_surface(shape, SamplingConfig(points=args.points, oversample=args.oversample), args.seed)
    cfg = MedialConfig(workers=args.workers)
    compute_medial_axis(shape, samples, cfg) if args.warmup else None
    with Clock() as t_med:
        medial = compute_medial_axis(shape, samples, cfg)
    with Clock() as t_skel:
        skeleton = build_skeleton(medial, shape, SkeletonConfig(), args.seed)
    quality = skeleton_quality(shape, skeleton, seed=args.seed)

    # the alternative, on a random subset of the same samples
    rng = np.random.default_rng(args.seed)
    subset = rng.choice(args.points, size=min(args.alt_subset, args.points), replace=False)
    alt_cfg = MedialConfig(method=MedialMethod.kdtree, workers=args.workers)
    with Clock() as t_alt:
        shrink_balls(shape, samples, alt_cfg, subset=subset)
    with Clock() as t_sub:
        shrink_balls(shape, samples, cfg, subset=subset)
    # per-sample costs of the shrinking alone: the fixed costs (rays, tree build)
    # of the subset run are measured on the full run anyway
    tree_rate = args.points / t_med.wall
    alt_rate = len(subset) / t_alt.wall
    return {
        "kind": kind,
        "name": name,
        "samples": int(args.points),
        "balls": int(len(medial.radii)),
        "medial_s": round(t_med.wall, 3),
        "medial_cpu_s": round(t_med.cpu, 3),
        "samples_per_s": round(tree_rate),
        "skeleton_s": round(t_skel.wall, 3),
        "skeleton_cpu_s": round(t_skel.cpu, 3),
        "nodes": int(len(skeleton.nodes)),
        "branch_nodes": int(len(skeleton.branch_nodes)),
        "leaf_nodes": int(len(skeleton.leaf_nodes)),
        "cycles": int(len(skeleton.edges) - len(skeleton.nodes) + skeleton.components().max() + 1),
        "skeleton_components": int(skeleton.components().max() + 1),
        "mesh_components": int(face_components(shape.faces).max() + 1),
        "cd_con": round(quality["cd_con"], 5),
        "hd_con": round(quality["hd_con"], 5),
        "alt_subset": int(len(subset)),
        "alt_s": round(t_alt.wall, 3),
        "alt_samples_per_s": round(alt_rate),
        "tree_subset_s": round(t_sub.wall, 3),
        "speedup_vs_alt": round(tree_rate / alt_rate, 2),
    }


def summarise(rows: list[dict]) -> dict:
    meshes = [r for r in rows if r["kind"] in ("mesh", "synthetic")]
    by_name = {r["name"]: r for r in rows}
    out = {
        "inputs": len(meshes),
        "median_medial_s": statistics.median(r["medial_s"] for r in meshes) if meshes else None,
        "median_medial_cpu_s": statistics.median(r["medial_cpu_s"] for r in meshes) if meshes else None,
        "max_skeleton_s": max(r["skeleton_s"] for r in meshes) if meshes else None,
        "median_skeleton_s": statistics.median(r["skeleton_s"] for r in meshes) if meshes else None,
        "mean_cd_con": float(np.mean([r["cd_con"] for r in meshes])) if meshes else None,
        "mean_hd_con": float(np.mean([r["hd_con"] for r in meshes])) if meshes else None,
        "components_match": all(r["skeleton_components"] == r["mesh_components"] for r in meshes),
        "median_speedup_vs_alt": statistics.median(r["speedup_vs_alt"] for r in rows),
    }
    if "sphere" in by_name and "capsule" in by_name:
        out["sphere_over_capsule"] = round(by_name["sphere"]["medial_s"] / by_name["capsule"]["medial_s"], 3)
        out["sphere_over_capsule_cpu"] = round(
            by_name["sphere"]["medial_cpu_s"] / by_name["capsule"]["medial_cpu_s"], 3
        )
    return out


def markdown(rows: list[dict], summary: dict) -> str:
    cols = [
        "name", "samples", "medial_s", "medial_cpu_s", "samples_per_s", "skeleton_s", "nodes", "branch_nodes",
        "leaf_nodes", "skeleton_components", "mesh_components", "cd_con", "hd_con", "alt_samples_per_s",
        "speedup_vs_alt",
    ]
    lines = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    for r in rows:
        lines.append("| " + " | ".join(str(r[c]) for c in cols) + " |")
    lines.append("")
    for k, v in summary.items():
        lines.append(f"- {k}: {v:.4g}" if isinstance(v, float) else f"- {k}: {v}")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--points", type=int, default=50000)
    parser.add_argument("--oversample", type=int, default=SamplingConfig().oversample)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--workers", type=int, default=MedialConfig().workers)
    parser.add_argument("--alt-subset", type=int, default=2000, help="samples given to the alternative method")
    parser.add_argument("--meshes", type=Path, default=ROOT.parent / "shared" / "meshes")
    parser.add_argument("--only", nargs="*", default=None, help="input names to run (default: all)")
    parser.add_argument("--warmup", action="store_true", help="run the medial stage once before timing it")
    parser.add_argument("--out", type=Path, default=None)
    args = parser.parse_args(argv)
    rows = []
    for kind, name, shape in inputs(args.meshes):
        if args.only and name not in args.only:
            continue
        row = run_case(kind, name, shape, args)
        rows.append(row)
        print(json.dumps(row), file=sys.stderr, flush=True)
    summary = summarise(rows)
    result = {"rows": rows, "summary": summary, "points": args.points, "oversample": args.oversample, "workers": args.workers}
    print(json.dumps(result, indent=1))
    print(markdown(rows, summary))
    if args.out:
        args.out.mkdir(parents=True, exist_ok=True)
        (args.out / "bench_medial.json").write_text(json.dumps(result, indent=1))
        (args.out / "bench_medial.md").write_text(markdown(rows, summary) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
