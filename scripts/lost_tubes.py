"""Why a skeleton branch has no tube in the coarse cage (a diagnosis).

For every branch whose tube part owns no face of the coarse cage (the count of
``scripts/bench_coarse.py``), prints the tube's length and quad half-sizes, how
deep its face centroids lie inside the cage, and which other parts (tubes,
junctions, caps) hold them.  Skeletons and joints come from the project's own
stages (as in ``bench_coarse.py --skeleton pipeline``; ``--cache DIR`` shares
that script's cache).

    .venv/bin/python scripts/lost_tubes.py --meshes ../shared/meshes --cache /tmp/skel
    .venv/bin/python scripts/lost_tubes.py --synth table,chair --seed-start 300 --seeds 10 --cache /tmp/skel
"""
from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np



def holders(points: np.ndarray, parts, sections, skip: int) -> list[tuple[int, str, int]]:
    """(part index, kind, how many of ``points`` (k, 3) it holds) for every part but ``skip`` holding any."""
    import open3d as o3d

    from o3dcage.coarse.part_mesh import part_mesh
    from o3dcage.geometry.distance_scene import distance_scene

    out = []
    for q, part in enumerate(parts):
        if q == skip or part.flat:
            continue
        mesh = part_mesh(part, sections)
        if mesh is None:
            continue
        scene = distance_scene(*mesh)
        inside = scene.compute_occupancy(o3d.core.Tensor(points.astype(np.float32)), nsamples=3).numpy() > 0.5
        if inside.any():
            out.append((q, part.kind, int(inside.sum())))
    return out


def diagnose(name: str, shape, skeleton, joints, cfg) -> list[str]:
    """Lines describing each branch of ``shape`` without a tube."""
    from o3dcage.coarse.plan import sections_and_coarse
    from o3dcage.coarse.part_mesh import part_mesh
    from o3dcage.coarse.part_plan import plan_parts
    from o3dcage.skeleton.paths import branch_paths
    from o3dcage.geometry.tridist import point_triangle_distance

    plan = sections_and_coarse(shape, skeleton, joints, cfg.sections, cfg.symmetry, cfg.cage, cfg.seed)
    sections, cage = plan.sections, plan.coarse.cage
    parts = plan_parts(plan.skeleton, sections, shape=shape)
    alive = set(np.unique(cage.face_part).tolist())
    paths = branch_paths(plan.skeleton)
    degree = plan.skeleton.degree
    tri = np.asarray(cage.vertices)[np.asarray(cage.faces)]
    with_tube = {p.branch for j, p in enumerate(parts) if p.kind == "tube" and j in alive}
    lines = []
    for k, part in enumerate(parts):
        if part.kind != "tube" or part.branch in with_tube:
            continue
        path = paths[part.branch]
        ids = [i for i, _ in part.borders]
        length = float(np.linalg.norm(np.asarray(sections[ids[0]].origin) - np.asarray(sections[ids[-1]].origin)))
        mesh = part_mesh(part, sections)
        line = (f"{name}: branch {part.branch} (length {path.length:.3f}, node degrees {degree[path.start]}, "
                f"{degree[path.end]}): tube {k} {'tapered' if len(ids) == 1 else f'{length:.3f} long'}, quads "
                + ", ".join(f"{sections[i].kind.name} {sections[i].half_size:.3f}" for i in ids))
        if mesh is not None:
            centroids = mesh[0][mesh[1]].mean(axis=1)
            depth = point_triangle_distance(centroids, tri).min(axis=1)
            line += (f"; its face centroids {depth.min():.3f}-{depth.max():.3f} inside the cage, held by "
                     + (", ".join(f"{kind} {q} ({n}/{len(centroids)})" for q, kind, n in
                                  holders(centroids, parts, sections, k)) or "no other part"))
        lines.append(line)
    return lines


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--meshes", type=Path, help="directory of meshes (top-level files)")
    ap.add_argument("--synth", help="comma-separated data_synth families")
    ap.add_argument("--seed-start", type=int, default=300)
    ap.add_argument("--seeds", type=int, default=10)
    ap.add_argument("--cache", type=Path, default=None, help="bench_coarse.py's skeleton cache")
    args = ap.parse_args()
    from bench_coarse import _config, _skeleton_and_joints

    from o3dcage.mesh.shape import load_shape, make_shape

    cfg = _config("pointnet2")
    cases = []
    if args.meshes:
        for path in sorted(p for p in args.meshes.iterdir() if p.suffix in {".obj", ".off", ".ply", ".stl"}):
            cases.append((path.stem, lambda path=path: load_shape(path, cfg.input)))
    if args.synth:
        from data_synth.families import make_shape as synth_shape

        for family in args.synth.split(","):
            for seed in range(args.seed_start, args.seed_start + args.seeds):
                synth = synth_shape(family, seed)
                cases.append((synth.name, lambda s=synth: make_shape(s.vertices, s.faces, cfg.input, name=s.name)))
    for name, load in cases:
        shape = load()
        skeleton, joints = _skeleton_and_joints(shape, cfg, cfg.joints, args.cache)
        for line in diagnose(name, shape, skeleton, joints, cfg):
            print(line)


if __name__ == "__main__":
    main()
