"""``o3dcage-bend input=PATH joint=K angle=DEG [cage=PATH] [deform=mvc|green] output.dir=DIR``.

Builds the cage with the pipeline (``cage=mat``, the default; ``cage=hull`` /
``cage=obb`` select a baseline) or reuses a cage file (``cage=PATH``: any
other value), finds the curve skeleton and joints (:func:`o3dcage.pipeline.
skeleton_and_joints` when the cage did not bring them), then bends the part
beyond joint K (``joint=K``, an index, or ``joint=[x,y,z]``: the joint nearest
to that point in input coordinates) by DEG degrees about the joint. The
joint's skeleton branch fixes the distal side and the bone
(:mod:`o3dcage.deform.joint_branch`); the axis is ``axis=[x,y,z]`` made
perpendicular to the bone, else the flexion axis of a bent joint, else the
perpendicular nearest to +z. Without ``input`` the built-in T-pose character
is bent.

Writes the files of :mod:`o3dcage.apps.deform_outputs` (``deformed.<fmt>``
keeps the input's vertex order) and the bend's measures in ``report.json``
(rigidity, leak, fitted angle of the distal part, median change of its edge
lengths); with ``output.html`` (the default) also ``report.html``, the run's
page with a bend slider per joint in its 3D view (:mod:`o3dcage.report.
bend_frames`; a cage file is verified against the input for it). Exit 0 when
written, 2 on a bad input or configuration (one line, no file written), 1 on
an internal error.
"""
from __future__ import annotations

import dataclasses
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Sequence

import hydra
import numpy as np

from o3dcage.apps.cli import EXIT_FAILED, EXIT_INVALID, EXIT_OK, error_line, run_output_dir, release_stderr, run_app
from o3dcage.apps.deform_outputs import Deformation, displacement_facts, write_deformation
from o3dcage.apps.overrides import CommandLine, prepare_argv
from o3dcage.config import CONFIG_PATH, BendAppConfig, CageMethod, register_configs, rewrite_overrides, to_object
from o3dcage.deform.binding import bind
from o3dcage.deform.joint_bend import bend_at_joint, measure_joint_bend
from o3dcage.deform.joint_branch import joint_branch
from o3dcage.errors import ConfigError, InvalidMeshError, O3dcageError
from o3dcage.mesh.io import read_mesh
from o3dcage.records import CageResult, Joints, Shape, Skeleton

PROG = "o3dcage-bend"


def joint_spec(spec: Any) -> int | np.ndarray:
    """``joint=`` checked before anything runs: an index (int >= 0) or a point (3,) float64."""
    if spec is None:
        raise ConfigError(f"{PROG} needs joint=K (an index) or joint=[x,y,z]")
    if isinstance(spec, (list, tuple)):
        try:
            point = np.asarray(list(spec), dtype=np.float64)
        except (TypeError, ValueError):
            point = np.zeros(0)
        if point.shape != (3,) or not np.isfinite(point).all():
            raise ConfigError(f"joint=[x,y,z] needs three finite numbers, got {list(spec)}")
        return point
    if isinstance(spec, bool) or not isinstance(spec, int) or spec < 0:
        raise ConfigError(f"joint must be an index >= 0 or [x,y,z], got {spec!r}")
    return spec


def pick_joint(joints: Joints, spec: int | np.ndarray) -> int:
    """Index of the joint a checked ``spec`` names: an index into ``joints``, or the nearest centre to a point."""
    count = len(joints.centers)
    if count == 0:
        raise InvalidMeshError("no joints were found on this mesh: there is nothing to bend")
    if isinstance(spec, np.ndarray):
        return int(np.argmin(np.linalg.norm(joints.centers - spec, axis=1)))
    if spec >= count:
        raise ConfigError(f"joint={spec} but {count} joints were found (0..{count - 1})")
    return spec


def _mesh_arrays(config: BendAppConfig) -> tuple[np.ndarray, np.ndarray]:
    """The input mesh as stored (its vertex order), or the built-in character's arrays."""
    if config.input.path:
        return read_mesh(config.input.path)
    from data_synth.character import tpose_character

    character = tpose_character(seed=config.seed)
    return np.asarray(character.vertices), np.asarray(character.faces, dtype=np.int64)


@dataclass(frozen=True, eq=False, slots=True)
class BendCage:
    """The cage to bend and the skeleton it bends on, in input coordinates.

    vertices: (c, 3) float64; faces: (f, 3) int64; facts: for report.json;
    result: the run that built the cage (None for a cage file); shape: the validated input.
    """

    vertices: np.ndarray
    faces: np.ndarray
    skeleton: Skeleton
    joints: Joints
    facts: dict[str, Any]
    shape: Shape
    result: CageResult | None


def cage_and_skeleton(config: BendAppConfig, source: Any) -> BendCage:
    """The cage file and the skeleton stages, or the pipeline (and the skeleton stages when its
    method brings no skeleton)."""
    from o3dcage.pipeline import generate_cage, skeleton_and_joints

    result, shape = None, None
    if config.cage_path:
        cage_v, cage_f = read_mesh(config.cage_path)
        facts: dict[str, Any] = {"path": config.cage_path, "built": False}
        skeleton = joints = None
    else:
        result = generate_cage(source, cfg=config)
        cage_v, cage_f, shape = result.cage.vertices, result.cage.faces, result.shape
        facts = {"built": True, "method": result.method, "verified": bool(result.verification.ok),
                 "volume_ratio": float(result.verification.volume_ratio), "seconds": result.timings.get("total")}
        skeleton, joints = result.skeleton, result.joints
    if skeleton is None or joints is None:
        found = skeleton_and_joints(source, cfg=config)
        skeleton, joints, shape = found.skeleton, found.joints, found.shape
    facts.update(vertices=int(len(cage_v)), faces=int(len(cage_f)))
    return BendCage(vertices=np.asarray(cage_v), faces=np.asarray(cage_f), skeleton=skeleton, joints=joints,
                    facts=facts, shape=shape, result=result)


def page_result(config: BendAppConfig, cage: BendCage) -> CageResult:
    """The run report.html shows: the pipeline's with the skeleton the bend used, or for a cage
    file that cage verified against the input (as ``o3dcage-verify`` does)."""
    from o3dcage.report.html import verification_result
    from o3dcage.verify.checks import verify_arrays

    if cage.result is not None:
        return dataclasses.replace(cage.result, skeleton=cage.skeleton, joints=cage.joints)
    mesh_v = cage.shape.input_vertices()
    verification = verify_arrays(mesh_v, cage.shape.faces, cage.vertices, cage.faces, config.verify)
    external = verification_result(cage.shape, cage.vertices, cage.faces, verification, method="external")
    return dataclasses.replace(external, skeleton=cage.skeleton, joints=cage.joints)


def bend_deformation(config: BendAppConfig, cage: BendCage) -> Deformation:
    """The joint, the bend and the deformed mesh for the cage and skeleton of :func:`cage_and_skeleton`."""
    source = config.input.path
    spec = joint_spec(config.joint)
    mesh_v, mesh_f = _mesh_arrays(config)
    cage_v, cage_f, skeleton, joints = cage.vertices, cage.faces, cage.skeleton, cage.joints
    k = pick_joint(joints, spec)
    branch = joint_branch(skeleton, joints.centers[k], float(joints.radii[k]))
    hint = None if config.axis is None else np.asarray(config.axis, dtype=np.float64)
    bend = bend_at_joint(cage_v, cage_f, branch, config.angle, hint)
    if not bend.distal.any():
        raise InvalidMeshError(f"no cage vertex lies beyond joint {k}'s plane on its distal branch: nothing to bend")
    start = time.perf_counter()
    binding = bind(cage_v, cage_f, mesh_v, config.deform.method.value)
    bound = time.perf_counter()
    moved = bend.apply(cage_v)
    deformed = binding.deform(moved)
    report = {
        "status": "ok", "input": {"path": source or "built-in T-pose character", "vertices": len(mesh_v),
                                  "faces": len(mesh_f)},
        "cage": {**cage.facts, "hash": binding.cage_hash},
        "joint": {"index": k, "center": branch.center.tolist(), "radius": branch.radius, "found": len(joints.centers),
                  "bone": branch.bone.tolist(), "source": joints.source},
        "bend": {"angle_deg": config.angle, "axis": bend.axis.tolist(), "moved_cage_vertices": int(bend.distal.sum())},
        "deform": {"method": binding.method},
        "timings": {"bind": bound - start, "deform": time.perf_counter() - bound},
    }
    d = Deformation(rest=mesh_v, deformed=deformed, faces=np.asarray(mesh_f), cage_rest=cage_v, cage_deformed=moved,
                    cage_faces=cage_f, binding=binding, report=report, write_rest_cage=not config.cage_path)
    report["deformation"] = displacement_facts(d)
    report["measures"] = _measures(d, branch, config.angle)
    return d


def bend_page(config: BendAppConfig, cage: BendCage, d: Deformation) -> str:
    """report.html of the bend: the run's page with a bend slider per joint (the page says why
    when there are none)."""
    from o3dcage.apps.cli import bend_options
    from o3dcage.report.html import report_html

    start = time.perf_counter()
    result = page_result(config, cage)
    timings = dict(d.report["timings"])
    if cage.result is None:  # the cage file was verified for the page
        timings["verify"] = time.perf_counter() - start
    return report_html({**d.report, "timings": timings}, result, bend_options(config))


def _measures(d: Deformation, branch: Any, angle: float) -> dict[str, Any]:
    try:
        return measure_joint_bend(d.rest, d.deformed, d.faces, branch, angle).to_dict()
    except InvalidMeshError as error:  # e.g. no mesh vertex beyond the blend zone
        return {"error": str(error)}


def run_bend(cfg: Any) -> int:
    """The body of ``o3dcage-bend``: the exit code (one line on stderr when not 0)."""
    try:
        config: BendAppConfig = to_object(cfg)
        joint_spec(config.joint)
        cage = cage_and_skeleton(config, config.input.path)
        d = bend_deformation(config, cage)
        page = bend_page(config, cage, d) if config.output.html else None
        protect = tuple(Path(p) for p in (config.input.path, config.cage_path) if p)
        name = Path(config.input.path).name if config.input.path else "T-pose character"
        files = write_deformation(run_output_dir(config.output.dir), d, config.output.format.value,
                                  title=f"{name}: joint {d.report['joint']['index']} bent by {config.angle:g}°",
                                  png=config.output.html, protect=protect, page=page)
    except O3dcageError as error:
        error_line(PROG, error)
        return EXIT_INVALID
    except Exception as error:  # a bug: one line, the exit code says so
        error_line(PROG, RuntimeError(f"internal error {type(error).__name__}: {error}"))
        return EXIT_FAILED
    m = d.report["measures"]
    shown = (f"fitted {m['fitted_angle_deg']:.2f}°, rigidity {m['rigidity']:.4f}, leak {m['leak']:.4g}, "
             f"edge change {100 * m['distal_median_edge_change']:.2f} %") if "error" not in m else m["error"]
    print(f"{PROG}: ok: {files['deformed']} (joint {d.report['joint']['index']}, {config.angle:g}°, "
          f"{d.binding.method}; {shown})")
    return EXIT_OK


def rewrite_bend_overrides(overrides: Sequence[str]) -> list[str]:
    """``cage=mat|hull|obb`` selects the cage method; any other ``cage=VALUE`` is ``cage_path=VALUE``;
    then the ``input=`` rewrite of :func:`o3dcage.config.rewrite_overrides`."""
    methods = {m.value for m in CageMethod}
    out = []
    for item in overrides:
        if item.startswith("cage=") and item.split("=", 1)[1] not in methods:
            out.append("cage_path=" + item.split("=", 1)[1])
        else:
            out.append(item)
    return rewrite_overrides(out)


@hydra.main(config_path=CONFIG_PATH, config_name="bend_app", version_base=None)
def _bend_app(cfg: Any) -> int:
    release_stderr()
    code = run_bend(cfg)
    if code != EXIT_OK:
        sys.exit(code)
    return code


BEND_COMMAND_LINE = CommandLine(PROG, rewrite=rewrite_bend_overrides)


def main() -> None:
    """Console script ``o3dcage-bend``."""
    register_configs()
    prepare_argv(BEND_COMMAND_LINE)
    run_app(PROG, _bend_app)


if __name__ == "__main__":
    main()
