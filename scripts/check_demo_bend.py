"""Measure the demo's bent elbow on the deformed mesh against the built-in character's labels.

``make demo`` bends the built-in T-pose character (seed 0) at its left elbow
with ``o3dcage-bend``; this reads ``deformed.obj`` from that folder (the
character's own vertex order) and prints, from the ground-truth parts: the
rotation angle of the best rigid fit of the forearm and hand, the fit's
rigidity, and the median change of the forearm's edge lengths, each beside
its target (within 5° of the request; below 5 %). Exit 0 either way (the
figures are the output); 2 when the folder holds no deformed mesh.

    .venv/bin/python scripts/check_demo_bend.py demo_output/bend_left_elbow --angle 60
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from data_synth.character import tpose_character  # noqa: E402
from o3dcage.deform.ground_truth import measure_truth_bend  # noqa: E402
from o3dcage.errors import O3dcageError  # noqa: E402
from o3dcage.mesh.io import read_mesh  # noqa: E402

#: the demo's targets: the fitted angle within this many degrees of the request, the edge change below this
ANGLE_TOLERANCE_DEG = 5.0
EDGE_CHANGE_TARGET = 0.05


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("folder", type=Path, help="the output.dir of o3dcage-bend")
    ap.add_argument("--angle", type=float, default=60.0, help="the requested bend, degrees")
    ap.add_argument("--side", default="left", choices=("left", "right"))
    args = ap.parse_args()
    try:
        deformed, _ = read_mesh(args.folder / "deformed.obj")
    except O3dcageError as error:
        print(f"check_demo_bend: error: {error}", file=sys.stderr)
        return 2
    truth = measure_truth_bend(tpose_character(seed=0), deformed, f"{args.side}_elbow", f"{args.side}_forearm")
    angle_ok = abs(truth.fitted_angle_deg - abs(args.angle)) <= ANGLE_TOLERANCE_DEG
    edge_ok = truth.part_edge_change < EDGE_CHANGE_TARGET
    print(f"{args.side} elbow bent by {truth.fitted_angle_deg:.2f}° (requested {args.angle:g}°, within "
          f"{ANGLE_TOLERANCE_DEG:g}°: {'met' if angle_ok else 'missed'}); forearm and hand rigidity "
          f"{truth.rigidity:.4f}; forearm median edge-length change {100 * truth.part_edge_change:.2f} % over "
          f"{truth.part_edges} edges (below {100 * EDGE_CHANGE_TARGET:g} %: {'met' if edge_ok else 'missed'})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
