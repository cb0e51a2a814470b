"""Benchmark of the synthetic dataset generator (data_synth).

    python scripts/bench_synth.py [--per-family 5] [--n 50] [--out DIR]

Per family: mean faces, joints and time to generate one shape (wall and
process CPU; manifold3d may use more than one thread, so CPU can exceed wall).
Then the whole writer (`write_dataset`, medial stage off) on ``--n`` shapes:
shapes per second.  Prints JSON, then a markdown table.
"""
from __future__ import annotations

import argparse
import json
import os
import tempfile
import time

import numpy as np

from data_synth.config import SynthConfig, SynthOutputConfig
from data_synth.dataset import write_dataset
from data_synth.families import FAMILIES, make_shape
from data_synth.labels import check_shape, is_valid


def bench_families(per_family: int, seed: int) -> dict[str, dict[str, float]]:
    out: dict[str, dict[str, float]] = {}
    for fam in FAMILIES:
        faces, joints, wall, cpu, valid = [], [], [], [], 0
        for k in range(per_family):
            t0, c0 = time.perf_counter(), time.process_time()
            s = make_shape(fam, seed + k)
            wall.append(time.perf_counter() - t0)
            cpu.append(time.process_time() - c0)
            faces.append(len(s.faces))
            joints.append(len(s.joints))
            valid += is_valid(check_shape(s))
        out[fam] = {
            "shapes": per_family,
            "valid": valid,
            "faces_mean": float(np.mean(faces)),
            "faces_min": int(np.min(faces)),
            "faces_max": int(np.max(faces)),
            "joints_mean": float(np.mean(joints)),
            "make_wall_s": float(np.mean(wall)),
            "make_cpu_s": float(np.mean(cpu)),
        }
    return out


def bench_writer(n: int, out_dir: str) -> dict[str, float]:
    cfg = SynthConfig(n=n, output=SynthOutputConfig(dir=out_dir), progress=False)
    cfg.medial.enabled = False
    t0, c0 = time.perf_counter(), time.process_time()
    write_dataset(cfg)
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    return {"n": n, "wall_s": wall, "cpu_s": cpu, "shapes_per_s": n / wall, "shapes_per_cpu_s": n / cpu}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--per-family", type=int, default=5)
    ap.add_argument("--n", type=int, default=50)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", default=None, help="dataset directory (default: a temporary one)")
    args = ap.parse_args()
    families = bench_families(args.per_family, args.seed)
    if args.out:
        writer = bench_writer(args.n, args.out)
    else:
        with tempfile.TemporaryDirectory() as tmp:
            writer = bench_writer(args.n, os.path.join(tmp, "synth"))
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else None
    result = {"families": families, "writer": writer, "cpu_count": os.cpu_count(), "load_1min": load}
    print(json.dumps(result, indent=2))
    print()
    print("| family | faces (mean, min-max) | joints | make wall s | make CPU s | valid |")
    print("|---|---|---|---|---|---|")
    for fam, r in families.items():
        print(
            f"| {fam} | {r['faces_mean']:.0f} ({r['faces_min']}-{r['faces_max']}) | {r['joints_mean']:.1f} | "
            f"{r['make_wall_s']:.3f} | {r['make_cpu_s']:.3f} | {r['valid']}/{r['shapes']} |"
        )
    print()
    print(
        f"writer, medial off: {writer['n']} shapes in {writer['wall_s']:.1f} s wall = "
        f"{writer['shapes_per_s']:.2f} shapes/s ({writer['shapes_per_cpu_s']:.2f} shapes per CPU-second; "
        f"1-min load {load})"
    )


if __name__ == "__main__":
    main()
