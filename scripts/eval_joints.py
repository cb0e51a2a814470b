"""Evaluate joint prediction on held-out synthetic shapes: pointnet2 vs radius, per family.

    nice .venv/bin/python scripts/eval_joints.py [--per-family 200] [--workers 1] [--out DIR]
        [--weights PATH] [--renders ../shared/meshes]

Held-out shapes are ``data_synth.families.make_shape(family, seed)`` with seeds
``--seed0 .. --seed0 + per_family - 1`` (default 1,000,000: disjoint from the
training seeds 0..299), turned into examples exactly like the training data
(``o3dcage.joints.train.data``; cached under ``--cache``/heldout).  Per shape:

* ``pointnet2_raw``  — the network's joints (threshold + NMS from the weights);
* ``pointnet2``      — the same, merged and put on the skeleton
  (``o3dcage.skeleton.reeb.build_skeleton``) by ``o3dcage.joints.place_joints`` with
  the default JointsConfig (pull / project, inside test), i.e. exactly what
  ``predict_joints`` returns and the pipeline uses;
* ``radius``         — the paper's radius-change rule on that skeleton;
* ``pointnet2@skel`` / ``radius@skel`` — the same two scored against the
  ground-truth joints projected onto the (unbent) skeleton (many labels, e.g. a
  chair's leg-seat joints or a quadruped's hips, lie farther than the tolerance
  from any skeleton, which bounds what *projected* joints can score against the
  raw labels; pulled pointnet2 joints leave the skeleton on purpose, so
  ``pointnet2@skel`` is a diagnostic only).

Metrics: precision / recall / F1 of joints matched one-to-one to the ground
truth within ``--tolerance`` (0.05, unit-sphere space), mean localisation
error of the matches, and CD-Con / HD-Con of the joint-sphere unions
(:mod:`o3dcage.joints.metrics`).  Inference time of pointnet2 per shape
(resampling + network + NMS; weights loaded once) is reported too.

Writes ``<out>/eval_joints.json``, ``<out>/eval_joints.md`` and per-shape
results ``<out>/shapes.jsonl`` (reused on a rerun with the same weights) and
the skeletons ``<out>/skeletons/*.npz`` (built once; ``--skeletons-only`` builds
them ahead of the weights);
with ``--renders DIR`` one PNG per mesh of DIR (skeleton + both joint sets).
"""
from __future__ import annotations

import argparse
import concurrent.futures as cf
import json
import math
import multiprocessing
import os
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

FAMILIES = ("humanoid", "hand", "quadruped", "octopus", "chair", "table", "airplane")
METHODS = ("pointnet2", "pointnet2_raw", "radius", "pointnet2@skel", "radius@skel")

_MODEL: Any = None


def _init_worker(weights: str | None, threads: int) -> None:
    global _MODEL
    import torch

    from o3dcage.joints.pointnet2 import load_weights

    torch.set_num_threads(threads)
    _MODEL = load_weights(weights)


def _pair(c: np.ndarray, r: np.ndarray) -> dict[str, list]:
    return {"centers": np.asarray(c).tolist(), "radii": np.asarray(r).tolist()}


def cached_skeleton(example: Any, medial: Any, shape: Any, folder: Path) -> tuple[Any, float]:
    """The example's skeleton from ``folder`` (built and saved when missing) and its build time."""
    from o3dcage.config import SkeletonConfig
    from o3dcage.records import Skeleton
    from o3dcage.skeleton.reeb import build_skeleton

    path = folder / f"{example.name}.npz"
    if path.exists():
        with np.load(path) as z:
            return Skeleton(nodes=z["nodes"], radii=z["radii"], edges=z["edges"]), float(z["seconds"])
    t0 = time.perf_counter()
    sk = build_skeleton(medial, shape, SkeletonConfig(), 0)
    seconds = time.perf_counter() - t0
    folder.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".tmp.npz")
    np.savez(tmp, nodes=sk.nodes, radii=sk.radii, edges=sk.edges, seconds=seconds)
    os.replace(tmp, path)
    return sk, seconds


def shape_inputs(path: str) -> tuple[Any, Any, Any]:
    """(example, medial axis record, unit-space Shape) of one cached example."""
    from data_synth.dataset import unit_shape
    from data_synth.families import make_shape

    from o3dcage.joints.train.data import load_example
    from o3dcage.records import MedialAxis

    ex = load_example(path)
    medial = MedialAxis(
        centers=ex.medial_centers.astype(np.float64),
        radii=ex.medial_radii.astype(np.float64),
        contacts=np.zeros((len(ex.medial_radii), 2), np.int32),
    )
    synth = make_shape(ex.family, ex.seed)
    return ex, medial, unit_shape(synth, synth.normalization())


def skeleton_only(args: tuple[str, str]) -> str:
    """Worker: build and cache one example's skeleton."""
    path, folder = args
    ex, medial, shape = shape_inputs(path)
    cached_skeleton(ex, medial, shape, Path(folder))
    return ex.name


def evaluate_shape(args: tuple[str, str, float, str]) -> dict[str, Any]:
    """Predict and score one cached example (runs in a worker)."""
    path, tag, tolerance, skeleton_dir = args
    from o3dcage.config import JointsConfig, JointsMethod
    from o3dcage.joints import place_joints, predict_joints
    from o3dcage.joints.metrics import match_joints, sphere_cd_hd
    from o3dcage.joints.pointnet2 import predict_from_model
    from o3dcage.joints.snap import closest_on_edges

    ex, medial, shape = shape_inputs(path)
    t0 = time.perf_counter()
    pred = predict_from_model(_MODEL, medial.centers, medial.radii, seed=0)
    t_pn = time.perf_counter() - t0
    skeleton, t_sk = cached_skeleton(ex, medial, shape, Path(skeleton_dir))
    jcfg = JointsConfig(method=JointsMethod.radius)
    t0 = time.perf_counter()
    snapped = place_joints(shape, skeleton, pred.centers, pred.radii, jcfg)  # exactly as predict_joints
    t_place = time.perf_counter() - t0
    radius_joints, _ = predict_joints(shape, skeleton, medial, jcfg, 0)
    sets = {
        "pointnet2_raw": (pred.centers, pred.radii),
        "pointnet2": (snapped.centers, snapped.radii),
        "radius": (np.asarray(radius_joints.centers), np.asarray(radius_joints.radii)),
    }
    result: dict[str, Any] = {
        "name": ex.name, "family": ex.family, "seed": ex.seed, "tag": tag, "truth": len(ex.joints),
        "seconds": {"pointnet2": t_pn, "skeleton": t_sk, "place": t_place}, "skeleton_nodes": int(len(skeleton.nodes)),
        "pulled": int(snapped.pulled.sum()),
    }
    # the ground truth projected onto the skeleton: the best any on-skeleton joint can do
    truth = ex.joints.astype(np.float64)
    if len(skeleton.edges) and len(truth):
        edge, t, _ = closest_on_edges(truth, np.asarray(skeleton.nodes), np.asarray(skeleton.edges, np.int64))
        a = np.asarray(skeleton.nodes)[np.asarray(skeleton.edges)[edge, 0]]
        b = np.asarray(skeleton.nodes)[np.asarray(skeleton.edges)[edge, 1]]
        truth_skel = a + t[:, None] * (b - a)
    else:
        truth_skel = truth
    sets["pointnet2@skel"] = sets["pointnet2"]
    sets["radius@skel"] = sets["radius"]
    for method, (c, r) in sets.items():
        g = truth_skel if method.endswith("@skel") else truth
        m = match_joints(c, g, tolerance)
        cd, hd = sphere_cd_hd(c, r, g, ex.joint_radii)
        result[method] = {"tp": m.tp, "predicted": m.predicted, "error_sum": m.error_sum, "cd": cd, "hd": hd}
    return result


def summarize_results(rows: list[dict[str, Any]], method: str) -> dict[str, Any]:
    from o3dcage.joints.metrics import MatchCounts, summarize

    counts = [MatchCounts(r[method]["tp"], r[method]["predicted"], r["truth"], r[method]["error_sum"]) for r in rows]
    out = summarize(counts)
    cds = [r[method]["cd"] for r in rows if r[method]["cd"] is not None and math.isfinite(r[method]["cd"])]
    hds = [r[method]["hd"] for r in rows if r[method]["hd"] is not None and math.isfinite(r[method]["hd"])]
    out["cd_con"] = float(np.mean(cds)) if cds else float("nan")
    out["hd_con"] = float(np.mean(hds)) if hds else float("nan")
    out["empty_predictions"] = sum(r[method]["predicted"] == 0 for r in rows)
    return out


def markdown(summary: dict[str, Any]) -> str:
    lines = [
        "| family | shapes | method | precision | recall | F1@0.05 | loc. error | CD-Con | HD-Con |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for fam, per in summary["families"].items():
        for method in METHODS:
            s = per[method]
            lines.append(
                f"| {fam} | {s['shapes']} | {method} | {s['precision']:.3f} | {s['recall']:.3f} | {s['f1']:.3f} | "
                f"{s['loc_error']:.4f} | {s['cd_con']:.4f} | {s['hd_con']:.4f} |"
            )
    t = summary["timing"]
    lines.append("")
    if "median" not in t:
        return "\n".join(lines) + "\n"
    lines.append(
        f"pointnet2 inference per shape (resample + network + NMS, weights loaded once, "
        f"{summary['threads']} thread): median {t['median']:.3f} s, p95 {t['p95']:.3f} s, max {t['max']:.3f} s; "
        f"weights load {t['load']:.3f} s"
    )
    return "\n".join(lines) + "\n"


def render_meshes(mesh_dir: Path, out: Path, weights: str | None, points: int) -> list[str]:
    """One PNG per mesh: surface samples, skeleton, pointnet2 (red) and radius (blue) joints."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from o3dcage.config import JointsConfig, JointsMethod, MedialConfig, SamplingConfig, SkeletonConfig
    from o3dcage.joints import predict_joints
    from o3dcage.medial.shrinking_ball import compute_medial_axis
    from o3dcage.mesh.sampling import sample_surface
    from o3dcage.mesh.shape import load_shape
    from o3dcage.skeleton.reeb import build_skeleton

    written = []
    out.mkdir(parents=True, exist_ok=True)
    meshes = sorted(p for p in mesh_dir.iterdir() if p.suffix.lower() in {".obj", ".off", ".ply", ".stl"})
    for path in meshes:
        try:
            shape = load_shape(path)
            samples = sample_surface(shape, SamplingConfig(points=points), 0)
            medial = compute_medial_axis(shape, samples, MedialConfig())
            skeleton = build_skeleton(medial, shape, SkeletonConfig(), 0)
            pn, sk_pn = predict_joints(shape, skeleton, medial, JointsConfig(method=JointsMethod.pointnet2, weights=weights), 0)
            rd, sk_rd = predict_joints(shape, skeleton, medial, JointsConfig(method=JointsMethod.radius), 0)
        except Exception as exc:  # report and go on with the next mesh
            print(f"render {path.name}: {type(exc).__name__}: {exc}", file=sys.stderr)
            continue
        fig = plt.figure(figsize=(12, 6))
        pts = np.asarray(samples.points)[:: max(1, len(samples.points) // 4000)]
        for k, (title, joints, sk, colour) in enumerate(
            (("pointnet2", pn, sk_pn, "red"), ("radius", rd, sk_rd, "blue"))
        ):
            ax = fig.add_subplot(1, 2, k + 1, projection="3d")
            ax.scatter(pts[:, 0], pts[:, 1], pts[:, 2], s=0.3, c="0.8", alpha=0.3)
            nodes = np.asarray(sk.nodes)
            for a, b in np.asarray(sk.edges):
                ax.plot(*nodes[[a, b]].T, color="0.3", lw=0.8)
            c = np.asarray(joints.centers)
            if len(c):
                ax.scatter(c[:, 0], c[:, 1], c[:, 2], s=40, c=colour, depthshade=False)
            ax.set_title(f"{path.stem}: {title} ({len(c)} joints)", fontsize=10)
            mid = 0.5 * (pts.max(axis=0) + pts.min(axis=0))
            half = 0.5 * float((pts.max(axis=0) - pts.min(axis=0)).max())
            ax.set_box_aspect((1, 1, 1))
            ax.set_xlim(mid[0] - half, mid[0] + half)
            ax.set_ylim(mid[1] - half, mid[1] + half)
            ax.set_zlim(mid[2] - half, mid[2] + half)
            ax.view_init(elev=20, azim=-70)
            ax.set_axis_off()
        png = out / f"{path.stem}_joints.png"
        fig.subplots_adjust(left=0, right=1, bottom=0, top=0.93, wspace=0)
        fig.savefig(png, dpi=90)
        plt.close(fig)
        written.append(str(png))
        print(f"rendered {png}", flush=True)
    return written


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--cache", default="/tmp/o3dcage_joints")
    ap.add_argument("--families", nargs="+", default=list(FAMILIES))
    ap.add_argument("--seed0", type=int, default=1_000_000)
    ap.add_argument("--per-family", type=int, default=200)
    ap.add_argument("--weights", default=None, help="weights file (default: the shipped ones)")
    ap.add_argument("--tolerance", type=float, default=0.05)
    ap.add_argument("--workers", type=int, default=1)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--out", default="/tmp/o3dcage_joints/eval")
    ap.add_argument("--renders", default=None, help="render skeleton + joints of every mesh in this directory")
    ap.add_argument("--render-points", type=int, default=20000)
    ap.add_argument("--no-generate", action="store_true")
    ap.add_argument("--skeletons-only", action="store_true", help="only build and cache the skeletons")
    args = ap.parse_args(argv)

    import torch

    from o3dcage.joints.train.data import build_examples, example_name
    from o3dcage.joints.pointnet2 import DEFAULT_WEIGHTS, load_weights, sha256

    torch.set_num_threads(args.threads)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    heldout = Path(args.cache) / "heldout"
    seeds = range(args.seed0, args.seed0 + args.per_family)
    if not args.no_generate:
        build_examples(args.families, seeds, heldout, workers=args.workers)
    skeleton_dir = out / "skeletons"
    if args.skeletons_only:
        from tqdm import tqdm

        paths = [
            (str(heldout / f"{example_name(f, s)}.npz"), str(skeleton_dir))
            for s in seeds for f in args.families if (heldout / f"{example_name(f, s)}.npz").exists()
        ]
        paths = [p for p in paths if not (skeleton_dir / f"{Path(p[0]).stem}.npz").exists()]
        for _ in tqdm(map(skeleton_only, paths), total=len(paths), desc="skeletons", unit="shape"):
            pass
        return 0
    weights_path = Path(args.weights) if args.weights else DEFAULT_WEIGHTS
    t0 = time.perf_counter()
    load_weights(args.weights)
    t_load = time.perf_counter() - t0
    tag = sha256(weights_path)[:16]
    jobs = [
        (str(heldout / f"{example_name(f, s)}.npz"), tag, args.tolerance, str(skeleton_dir))
        for s in seeds for f in args.families if (heldout / f"{example_name(f, s)}.npz").exists()
    ]
    store = out / "shapes.jsonl"
    done: dict[str, dict[str, Any]] = {}
    if store.exists():
        for line in store.read_text().splitlines():
            row = json.loads(line)
            if row.get("tag") == tag:
                done[row["name"]] = row
    todo = [j for j in jobs if Path(j[0]).stem not in done]
    print(f"{len(jobs)} held-out shapes, {len(done)} already evaluated, {len(todo)} to go", flush=True)
    with open(store, "a") as fh:
        if args.workers <= 1:
            _init_worker(args.weights, args.threads)
            results = map(evaluate_shape, todo)
            pool = None
        else:
            pool = cf.ProcessPoolExecutor(
                max_workers=args.workers, mp_context=multiprocessing.get_context("spawn"),
                initializer=_init_worker, initargs=(args.weights, args.threads),
            )
            results = pool.map(evaluate_shape, todo, chunksize=2)
        from tqdm import tqdm

        for row in tqdm(results, total=len(todo), desc="eval", unit="shape"):
            done[row["name"]] = row
            fh.write(json.dumps(row) + "\n")
            fh.flush()
        if pool is not None:
            pool.shutdown()
    rows = [done[Path(j[0]).stem] for j in jobs if Path(j[0]).stem in done]
    times = np.array([r["seconds"]["pointnet2"] for r in rows])
    summary: dict[str, Any] = {
        "weights": str(weights_path),
        "weights_sha256_16": tag,
        "tolerance": args.tolerance,
        "seeds": [args.seed0, args.seed0 + args.per_family],
        "threads": args.threads,
        "overall": {m: summarize_results(rows, m) for m in METHODS},
        "families": {
            f: {m: summarize_results([r for r in rows if r["family"] == f], m) for m in METHODS}
            for f in args.families
        },
        "timing": {
            "median": float(np.median(times)), "p95": float(np.percentile(times, 95)),
            "max": float(times.max()), "load": t_load,
            "skeleton_median": float(np.median([r["seconds"]["skeleton"] for r in rows])),
        } if len(rows) else {"load": t_load},
    }
    summary["families"]["ALL"] = summary["overall"]
    if args.renders:
        summary["renders"] = render_meshes(Path(args.renders), out / "renders", args.weights, args.render_points)
    (out / "eval_joints.json").write_text(json.dumps(summary, indent=2) + "\n")
    md = markdown(summary)
    (out / "eval_joints.md").write_text(md)
    print(md)
    print(json.dumps({m: {k: summary["overall"][m][k] for k in ("precision", "recall", "f1", "loc_error")} for m in METHODS}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
