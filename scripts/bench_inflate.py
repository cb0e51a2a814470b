"""Benchmark of cage inflation (o3dcage.inflate.driver) on real and synthetic shapes.

Coarse cages come from the medial-axis stages (sampling -> medial -> skeleton ->
joints -> sections -> symmetry -> coarse) for the shared meshes, and from the
ground-truth skeletons of data_synth shapes (``--synth``).  Prints one JSON
object per shape and a markdown table; baselines (convex hull, oriented box)
are measured in the same run.

    .venv/bin/python scripts/bench_inflate.py --meshes ../shared/meshes
    .venv/bin/python scripts/bench_inflate.py --synth humanoid,hand --count 10
    .venv/bin/python scripts/bench_inflate.py --meshes ../shared/meshes inflate.delta=0.001
"""
from __future__ import annotations

import argparse
import glob
import json
import os
import pickle
import time
from pathlib import Path

import numpy as np



def coarse_from_mesh(shape, cfg):
    """The pipeline's stages up to the coarse cage (sampling to joints, then
    :func:`o3dcage.coarse.plan.sections_and_coarse`, as the pipeline chains them);
    returns (coarse, {"stages": seconds before the coarse stage, "coarse": its seconds})."""
    from o3dcage.coarse.plan import sections_and_coarse
    from o3dcage.joints import predict_joints
    from o3dcage.medial.shrinking_ball import compute_medial_axis
    from o3dcage.pipeline import StageTimer
    from o3dcage.mesh.sampling import sample_surface
    from o3dcage.skeleton.reeb import build_skeleton

    t = time.perf_counter()
    samples = sample_surface(shape, cfg.sampling, cfg.seed)
    medial = compute_medial_axis(shape, samples, cfg.medial)
    skeleton = build_skeleton(medial, shape, cfg.skeleton, cfg.seed)
    joints, skeleton = predict_joints(shape, skeleton, medial, cfg.joints, cfg.seed)
    timer = StageTimer()
    plan = sections_and_coarse(shape, skeleton, joints, cfg.sections, cfg.symmetry, cfg.cage, cfg.seed, timer)
    coarse_s = timer.timings["coarse"]
    return plan.coarse, {"stages": time.perf_counter() - t - coarse_s, "coarse": coarse_s}


def coarse_from_synth(synth, cfg):
    """Coarse cage of a data_synth shape from its ground-truth skeleton and joints."""
    from o3dcage.testing.synth_cases import from_synth

    from o3dcage.coarse.build import build_coarse_cage
    from o3dcage.sections.cut import cut_sections

    shape, skeleton, joints = from_synth(synth)
    t = time.perf_counter()
    sections = cut_sections(shape, skeleton, joints, cfg.sections)
    coarse = build_coarse_cage(shape, skeleton, sections)
    return shape, coarse, {"coarse": time.perf_counter() - t}


def measure(shape, coarse, cfg, times):
    from o3dcage.baselines import hull_cage, obb_cage
    from o3dcage.inflate.driver import inflate_cage
    from o3dcage.verify.checks import verify_arrays

    t = time.perf_counter()
    result = inflate_cage(shape, coarse, cfg.inflate, cfg.verify)
    times["inflate"] = time.perf_counter() - t
    v = result.verification
    row = {
        "shape": shape.name,
        "ok": v.ok,
        "watertight": v.watertight,
        "enclosing": v.enclosing,
        "self_intersecting": v.self_intersecting,
        "method": result.stats["method"],
        "faces": v.faces,
        "c_over_v": v.volume_ratio,
        "coarse_faces": result.stats["coarse_faces_in"],
        "repair_rounds": result.repair_rounds,
        "inflate_cpu": round(result.stats["cpu_total"], 3),
        "times": {k: round(x, 3) for k, x in times.items()},
        "methods": {
            m: {k: result.stats[m].get(k) for k in ("ok", "volume_ratio", "faces", "time", "error")}
            for m in ("mesh", "eq5", "split", "parts", "hull")
            if m in result.stats
        },
    }
    for name, make in (("hull", hull_cage), ("obb", obb_cage)):
        base = make(shape, cfg.cage.offset * shape.bbox_diagonal)
        bv = verify_arrays(shape.vertices, shape.faces, base.vertices, base.faces, cfg.verify)
        row[f"{name}_c_over_v"] = bv.volume_ratio
        row[f"{name}_faces"] = bv.faces
    return row


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--meshes", help="directory of meshes (top-level files only)")
    ap.add_argument("--synth", help="comma-separated data_synth families")
    ap.add_argument("--count", type=int, default=5, help="shapes per synthetic family")
    ap.add_argument("--start", type=int, default=0, help="first synthetic seed")
    ap.add_argument("--only", help="comma-separated mesh stems to run")
    ap.add_argument("--json", help="also write the rows to this file")
    ap.add_argument("--cache", help="directory: reuse / store the coarse cages (pickles) to rerun inflation only")
    ap.add_argument("overrides", nargs="*", help="Hydra overrides, e.g. inflate.delta=0.001")
    args = ap.parse_args(argv)

    from o3dcage.config import compose, to_object

    cfg = to_object(compose(list(args.overrides)))
    rows = []
    jobs = []
    if args.meshes:
        exts = ("*.obj", "*.off", "*.ply", "*.stl")
        files = sorted(f for e in exts for f in glob.glob(os.path.join(args.meshes, e)))
        if args.only:
            keep = set(args.only.split(","))
            files = [f for f in files if Path(f).stem in keep]
        jobs += [("mesh", f) for f in files]
    if args.synth:
        jobs += [("synth", (fam, s)) for fam in args.synth.split(",") for s in range(args.start, args.start + args.count)]
    for kind, item in jobs:
        try:
            name = Path(item).stem if kind == "mesh" else f"{item[0]}_{item[1]:06d}"
            cached = Path(args.cache) / f"{name}.pkl" if args.cache else None
            if cached is not None and cached.exists():
                shape, coarse, times = pickle.loads(cached.read_bytes())
            elif kind == "mesh":
                from o3dcage.mesh.shape import load_shape

                shape = load_shape(item, cfg.input)
                coarse, times = coarse_from_mesh(shape, cfg)
            else:
                from data_synth.families import make_shape

                shape, coarse, times = coarse_from_synth(make_shape(item[0], item[1]), cfg)
            if cached is not None and not cached.exists():
                cached.parent.mkdir(parents=True, exist_ok=True)
                cached.write_bytes(pickle.dumps((shape, coarse, times)))
            row = measure(shape, coarse, cfg, dict(times))
        except Exception as exc:  # a stage failed: report it, keep going
            row = {"shape": name, "ok": False, "error": f"{type(exc).__name__}: {exc}"[:200]}
        rows.append(row)
        print(json.dumps(row), flush=True)
    if args.json:
        Path(args.json).write_text(json.dumps(rows, indent=1))
    _table(rows)
    return 0


def _table(rows: list[dict]) -> None:
    print("\n| shape | ok | method | f | c/v | hull c/v (f) | obb c/v | inflate s (cpu) | rounds |")
    print("|---|---|---|---|---|---|---|---|---|")
    good = [r for r in rows if "error" not in r]
    for r in rows:
        if "error" in r:
            print(f"| {r['shape']} | error | {r['error'][:60]} | | | | | | |")
            continue
        print(
            f"| {r['shape']} | {'yes' if r['ok'] else 'NO'} | {r['method']} | {r['faces']} | {r['c_over_v']:.3f} | "
            f"{r['hull_c_over_v']:.2f} ({r['hull_faces']}) | {r['obb_c_over_v']:.2f} | {r['times']['inflate']:.2f} "
            f"({r['inflate_cpu']:.2f}) | "
            f"{r['repair_rounds']} |"
        )
    if good:
        ok = sum(r["ok"] for r in good)
        cv = np.mean([r["c_over_v"] for r in good])
        f = np.mean([r["faces"] for r in good])
        t = np.median([r["times"]["inflate"] for r in good])
        cpu = np.median([r["inflate_cpu"] for r in good])
        med = np.median([r["c_over_v"] for r in good])
        hull = np.mean([r["hull_c_over_v"] for r in good])
        obb = np.mean([r["obb_c_over_v"] for r in good])
        methods = {m: sum(r["method"] == m for r in good) for m in ("mesh", "eq5", "split", "parts", "hull")}
        print(
            f"\n**{ok}/{len(rows)} ok** ({len(rows) - len(good)} stage errors); mean c/v {cv:.3f} at {f:.0f} faces "
            f"(median {med:.3f}; hull {hull:.2f}, obb {obb:.2f}); median inflate {t:.2f} s wall, {cpu:.2f} s cpu; "
            f"methods {methods}"
        )


if __name__ == "__main__":
    raise SystemExit(main())
