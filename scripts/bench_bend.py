"""The bend test of cage-based deformation: bend every ground-truth joint of data_synth shapes.

For each shape (``make_shape(family, seed)``) the cage methods (mat = the
default pipeline, hull and obb = ``cage=hull`` / ``cage=obb``) build their
cages in the same run; every ground-truth joint in turn is bent by
``--angle`` (45) degrees with mean value coordinates and measured (rigidity,
leak, angle error): see :mod:`o3dcage.deform.bend_test`. The same section
runs in ``o3dcage-bench bend.enabled=true``.

Prints a markdown table (means per family and method, mat / hull ratios,
the verdict against the acceptance targets) and writes the JSON with every
joint's row to ``--out``.

    .venv/bin/python scripts/bench_bend.py --out bend.json
    .venv/bin/python scripts/bench_bend.py --families hand,octopus --seeds 2 --methods mat,hull
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Sequence

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from o3dcage.apps.bench_bend import FAMILIES, BendBenchConfig, bend_markdown, run_bend_test  # noqa: E402
from o3dcage.errors import ConfigError  # noqa: E402
from o3dcage.mesh.io import write_json  # noqa: E402


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seeds", type=int, default=10, help="shapes per family (default 10)")
    ap.add_argument("--seed-start", type=int, default=0)
    ap.add_argument("--families", default=",".join(FAMILIES))
    ap.add_argument("--methods", default="mat,hull,obb")
    ap.add_argument("--angle", type=float, default=45.0, help="bend angle, degrees")
    ap.add_argument("--override", action="append", default=[], help="extra pipeline override (repeatable)")
    ap.add_argument("--out", type=Path, default=None, help="write the JSON (with every row) here")
    args = ap.parse_args(argv)
    cfg = BendBenchConfig(enabled=True, families=[f for f in args.families.split(",") if f], seeds=args.seeds,
                          seed_start=args.seed_start, methods=[m for m in args.methods.split(",") if m],
                          angle=args.angle, overrides=list(args.override))
    try:
        section = run_bend_test(cfg, on_shape=lambda f, s: print(f"# {f} {s} done", file=sys.stderr, flush=True))
    except ConfigError as error:
        ap.error(str(error))
    print(bend_markdown(section))
    if args.out:
        write_json(args.out, section)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
