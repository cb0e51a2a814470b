"""Benchmark pointnet2 joint inference per shape (CPU), against the radius rule's cost.

    nice .venv/bin/python scripts/bench_joints.py [--shapes 21] [--threads 1] [--weights PATH]

Shapes are held-out examples (``--cache``/heldout, as written by
scripts/eval_joints.py), round-robin over the families.  Timed per shape:
``load`` (reading the weights file), ``infer`` (resampling, local features,
FPS, network, NMS), ``place`` (merging and putting the joints on the shape's
skeleton with the inside test of the pulled edges, ``o3dcage.joints.place_joints``;
skeletons from ``--skeletons``, built and cached there when missing) and
``total`` = load + infer + place: all that ``predict_joints(joints=pointnet2)``
does in a run; ``total_cpu`` is the process CPU time of the same (wall-clock
times grow when other jobs share the cores; the 1-minute load average is printed).
Prints JSON and a markdown table.
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

import numpy as np

FAMILIES = ("humanoid", "hand", "quadruped", "octopus", "chair", "table", "airplane")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--cache", default="/tmp/o3dcage_joints")
    ap.add_argument("--seed0", type=int, default=1_000_000)
    ap.add_argument("--shapes", type=int, default=21)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--weights", default=None)
    ap.add_argument("--skeletons", default="/tmp/o3dcage_joints/eval/skeletons")
    args = ap.parse_args(argv)
    from eval_joints import cached_skeleton, shape_inputs

    from o3dcage.config import JointsConfig
    from o3dcage.joints import place_joints

    import torch

    from o3dcage.joints.train.data import example_name
    from o3dcage.joints.pointnet2 import load_weights, predict_from_model

    torch.set_num_threads(args.threads)
    rows = []
    model = load_weights(args.weights)
    predict_from_model(model, np.random.default_rng(0).normal(size=(2000, 3)) * 0.3, np.full(2000, 0.05))  # warm-up
    for i in range(args.shapes):
        fam = FAMILIES[i % len(FAMILIES)]
        path = Path(args.cache) / "heldout" / f"{example_name(fam, args.seed0 + i // len(FAMILIES))}.npz"
        ex, medial, shape = shape_inputs(str(path))
        skeleton, _ = cached_skeleton(ex, medial, shape, Path(args.skeletons))
        c0, t0 = time.process_time(), time.perf_counter()
        model = load_weights(args.weights)
        t1 = time.perf_counter()
        pred = predict_from_model(model, ex.medial_centers, ex.medial_radii, seed=0)
        t2 = time.perf_counter()
        placed = place_joints(shape, skeleton, pred.centers, pred.radii, JointsConfig())
        t3, c3 = time.perf_counter(), time.process_time()
        rows.append({"name": ex.name, "balls": len(ex.medial_radii), "joints": len(placed.centers),
                     "load": t1 - t0, "infer": t2 - t1, "place": t3 - t2, "total": t3 - t0, "total_cpu": c3 - c0})
    table = {k: {"median": float(np.median([r[k] for r in rows])), "max": float(np.max([r[k] for r in rows]))}
             for k in ("load", "infer", "place", "total", "total_cpu")}
    load_avg = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(json.dumps({"threads": args.threads, "shapes": len(rows), "load_average_1min": load_avg, "seconds": table}, indent=2))
    print("\n| step | median s | max s |\n|---|---|---|")
    for k, v in table.items():
        print(f"| {k} | {v['median']:.3f} | {v['max']:.3f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
