"""Rings, tightness, faces and time of the default pipeline on a folder of meshes.

    python scripts/bench_rings.py --meshes ../shared/meshes [--out rows.jsonl] [override ...]
    python scripts/bench_rings.py --synth 5 [--out rows.jsonl]

One JSON line per shape (ring fraction of the final and the coarse cage,
sections, sections dropped for the face budget, c/v, faces, verified, seconds),
then a summary line (means, medians, totals) and the time of a pure-Python
loop of 1e7 squares measured at the same moment.
"""
from __future__ import annotations

import argparse
import json
import time
from pathlib import Path
from typing import Any, Iterator

import numpy as np

MESH_SUFFIXES = (".obj", ".off", ".ply", ".stl")


def loop_seconds() -> float:
    """Seconds of a pure-Python loop of 1e7 squares (the machine's speed just now)."""
    t = time.perf_counter()
    s = 0
    for i in range(10**7):
        s += i * i
    return time.perf_counter() - t


def row_of(name: str, result, seconds: float, cpu_seconds: float) -> dict[str, Any]:
    """The figures of one cage as a JSON row."""
    stats = result.stats
    sec = stats.get("sections", {})
    ver = result.verification
    return {
        "name": name, "verified": bool(ver.ok), "volume_ratio": float(ver.volume_ratio), "faces": int(ver.faces),
        "sections": int(sec.get("count", 0)), "ringed": int(sec.get("ringed", 0)),
        "ringed_fraction": float(sec.get("ringed_fraction", 0.0)),
        "coarse_ringed_fraction": float(sec.get("coarse", {}).get("ringed_fraction", 0.0)),
        "dropped": len(sec.get("dropped", [])), "method": stats.get("inflation", {}).get("method"),
        "seconds": seconds, "cpu_seconds": cpu_seconds, "inflate_seconds": float(result.timings.get("inflate", 0.0)),
    }


def shared_sources(folder: Path) -> Iterator[tuple[str, Any]]:
    for path in sorted(folder.iterdir()):
        if path.suffix.lower() in MESH_SUFFIXES:
            yield path.stem, path


def synth_sources(per_family: int) -> Iterator[tuple[str, Any]]:
    from data_synth.families import FAMILIES, make_shape

    for family in FAMILIES:
        for seed in range(per_family):
            shape = make_shape(family, seed)
            yield f"{family}-{seed}", (np.asarray(shape.vertices), np.asarray(shape.faces))


def summary(rows: list[dict[str, Any]]) -> dict[str, Any]:
    seconds = np.array([r["seconds"] for r in rows])
    return {
        "shapes": len(rows), "verified": sum(r["verified"] for r in rows),
        "mean_ringed_fraction": float(np.mean([r["ringed_fraction"] for r in rows])),
        "min_ringed_fraction": float(np.min([r["ringed_fraction"] for r in rows])),
        "mean_coarse_ringed_fraction": float(np.mean([r["coarse_ringed_fraction"] for r in rows])),
        "mean_volume_ratio": float(np.mean([r["volume_ratio"] for r in rows])),
        "max_faces": max(r["faces"] for r in rows), "over_160": sum(r["faces"] > 160 for r in rows),
        "sections": sum(r["sections"] for r in rows), "dropped": sum(r["dropped"] for r in rows),
        "median_seconds": float(np.median(seconds)), "max_seconds": float(seconds.max()),
        "median_inflate_seconds": float(np.median([r["inflate_seconds"] for r in rows])),
        "max_inflate_seconds": float(np.max([r["inflate_seconds"] for r in rows])),
    }


def main() -> None:
    from o3dcage.api import generate_cage

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--meshes", type=Path)
    parser.add_argument("--synth", type=int, default=0, help="shapes per data_synth family")
    parser.add_argument("--only", default="", help="comma-separated names to run")
    parser.add_argument("--out", type=Path)
    parser.add_argument("overrides", nargs="*")
    args = parser.parse_args()
    sources = synth_sources(args.synth) if args.synth else shared_sources(args.meshes)
    only = {s for s in args.only.split(",") if s}
    rows = []
    from o3dcage.kernels import load_kernels

    load_kernels()  # compiled once here (a fresh checkout compiles its kernels), not in the first shape's time
    before = loop_seconds()
    for name, source in sources:
        if only and name not in only:
            continue
        t, c = time.perf_counter(), time.process_time()
        result = generate_cage(source, overrides=list(args.overrides))
        rows.append(row_of(name, result, time.perf_counter() - t, time.process_time() - c))
        print(json.dumps(rows[-1]), flush=True)
        if args.out:
            with args.out.open("a") as fh:
                fh.write(json.dumps(rows[-1]) + "\n")
    print(json.dumps({"summary": summary(rows), "loop_1e7_before": before, "loop_1e7_after": loop_seconds()}))


if __name__ == "__main__":
    main()
