"""Hash the default cage of every shared mesh and of synthetic shapes, to prove a refactor changes nothing.

    python scripts/cage_hashes.py --meshes ../shared/meshes --seeds 10 --out hashes.json
    python scripts/cage_hashes.py --compare before.json after.json

Each row is the sha256 of the cage's vertex bytes (float64) and face bytes (int64), with its face
count and whether it verified. Two runs of the same code give the same hashes (the pipeline is
deterministic), so any difference is a changed result.
"""
from __future__ import annotations

import argparse
import hashlib
import json
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

FAMILIES = ("humanoid", "hand", "quadruped", "octopus", "chair", "table", "airplane")
MESH_SUFFIXES = (".obj", ".off", ".ply", ".stl")


def _cage_row(job: tuple[str, str, int]) -> tuple[str, dict]:
    kind, name, seed = job
    import o3dcage

    if kind == "mesh":
        result = o3dcage.generate_cage(name)
        key = Path(name).stem
    else:
        from data_synth.families import make_shape

        shape = make_shape(name, seed)
        result = o3dcage.generate_cage((shape.vertices, shape.faces))
        key = f"{name}_{seed}"
    vertices = np.ascontiguousarray(result.cage.vertices, dtype=np.float64)
    faces = np.ascontiguousarray(result.cage.faces, dtype=np.int64)
    digest = hashlib.sha256(vertices.tobytes() + faces.tobytes()).hexdigest()
    return key, {"sha256": digest, "faces": int(len(faces)), "ok": bool(result.verification.ok)}


def _jobs(meshes: Path | None, seeds: int, seed_start: int) -> list[tuple[str, str, int]]:
    jobs: list[tuple[str, str, int]] = []
    if meshes is not None and meshes.is_dir():
        jobs += [("mesh", str(p), 0) for p in sorted(meshes.iterdir()) if p.suffix in MESH_SUFFIXES]
    jobs += [("synth", fam, seed_start + s) for fam in FAMILIES for s in range(seeds)]
    return jobs


def _compare(before: Path, after: Path) -> int:
    """Every cage of ``after`` must hash as in ``before``; cages ``after`` did not run are listed apart."""
    a, b = json.loads(before.read_text()), json.loads(after.read_text())
    same = [k for k in b if k in a and a[k]["sha256"] == b[k]["sha256"]]
    differ = [k for k in b if k in a and a[k]["sha256"] != b[k]["sha256"]]
    unknown = sorted(set(b) - set(a))
    print(f"{len(same)} of {len(b)} cages hash equal; {len(differ)} differ; {len(unknown)} not in {before.name};"
          f" {len(set(a) - set(b))} of {before.name} not run")
    for k in differ + unknown:
        print(f"  {k}")
    return 0 if not differ and not unknown else 1


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--meshes", type=Path, default=None, help="folder of closed meshes (skipped when absent)")
    ap.add_argument("--seeds", type=int, default=10, help="synthetic shapes per family")
    ap.add_argument("--seed-start", type=int, default=0)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--out", type=Path, default=None)
    ap.add_argument("--compare", type=Path, nargs=2, default=None, metavar=("BEFORE", "AFTER"))
    args = ap.parse_args(argv)
    if args.compare:
        return _compare(*args.compare)
    jobs = _jobs(args.meshes, args.seeds, args.seed_start)
    with ProcessPoolExecutor(max_workers=args.jobs) as pool:
        rows = dict(sorted(pool.map(_cage_row, jobs)))
    text = json.dumps(rows, indent=1)
    if args.out:
        args.out.write_text(text + "\n")
    else:
        print(text)
    print(f"{len(rows)} cages, {sum(r['ok'] for r in rows.values())} verified", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
