"""The bend test: how rigidly a mesh follows its cage when a ground-truth joint bends.

For a data_synth shape and a cage around it, the mesh vertices are bound to
the cage with mean value coordinates once; then every ground-truth joint in
turn: the distal cage vertices are picked by the one rule of
:func:`o3dcage.deform.bend.distal_cage_vertices` (the far side of the joint's
plane, reached along its distal branch), rotated by the angle (45°) about an
axis through the joint perpendicular to the bone (the flexion axis of a bent
joint), and the deformed mesh is measured against the ground-truth sides
(:mod:`o3dcage.deform.ground_truth`): rigidity, leak, angle error
(:func:`o3dcage.deform.bend.measure_bend`). Every cage method gets the same
rule, so the rows compare the cages.
"""
from __future__ import annotations

import time
import traceback
from dataclasses import asdict, dataclass
from typing import Any, Sequence

import numpy as np

from o3dcage.deform.binding import bind
from o3dcage.deform.ground_truth import face_segments, truth_sides
from o3dcage.deform.joint_bend import bend_at_joint
from o3dcage.deform.bend import measure_bend

#: the overrides of each cage method of the test (mat = the default pipeline)
CAGE_OVERRIDES: dict[str, tuple[str, ...]] = {"mat": ("cage=mat",), "hull": ("cage=hull",), "obb": ("cage=obb",)}
#: the measures a row holds, averaged by the summary
MEASURES: tuple[str, ...] = ("rigidity", "leak", "angle_error_deg")


@dataclass(frozen=True, slots=True)
class JointRow:
    """One joint of one shape bent inside one cage; the measures are None when ``error`` says why."""

    family: str
    seed: int
    method: str
    joint: str
    joint_type: str
    rigidity: float | None = None
    leak: float | None = None
    angle_error_deg: float | None = None
    fitted_angle_deg: float | None = None
    distal_vertices: int = 0
    proximal_vertices: int = 0
    moved_cage_vertices: int = 0
    cage_faces: int = 0
    cage_verified: bool | None = None
    cage_seconds: float | None = None
    error: str | None = None

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


def joint_rows(shape: Any, cage_vertices: np.ndarray, cage_faces: np.ndarray, angle_deg: float,
               base: dict[str, Any]) -> list[JointRow]:
    """A row per ground-truth joint of ``shape`` bent by ``angle_deg`` in the cage (c, 3) / (f, 3);
    ``base``: the row fields shared by the shape's rows (family, seed, method, cage facts)."""
    binding = bind(cage_vertices, cage_faces, shape.vertices, "mvc")
    segments = face_segments(shape)
    rows = []
    for k in range(len(shape.joints)):
        named = {**base, "joint": shape.joint_names[k], "joint_type": shape.joint_types[k]}
        sides = truth_sides(shape, k, segments)
        if not sides.distal.any():
            rows.append(JointRow(**named, error="no distal mesh vertex"))
            continue
        bend = bend_at_joint(cage_vertices, cage_faces, sides.branch, angle_deg)
        deformed = binding.deform(bend.apply(cage_vertices))
        m = measure_bend(shape.vertices, deformed, sides.distal, sides.proximal, sides.branch.center,
                         sides.branch.radius, angle_deg)
        rows.append(JointRow(**named, rigidity=m.rigidity, leak=m.leak, angle_error_deg=m.angle_error_deg,
                             fitted_angle_deg=m.fitted_angle_deg, distal_vertices=m.distal,
                             proximal_vertices=m.proximal, moved_cage_vertices=int(bend.distal.sum())))
    return rows


def shape_rows(shape: Any, methods: Sequence[str], angle_deg: float,
               extra_overrides: Sequence[str] = ()) -> tuple[list[JointRow], dict[str, str]]:
    """Every method's rows for one SynthShape, and {method: error} for the methods whose cage or
    binding failed (a benchmark records them and goes on)."""
    from o3dcage.pipeline import generate_cage

    rows: list[JointRow] = []
    failed: dict[str, str] = {}
    for method in methods:
        try:
            start = time.perf_counter()
            result = generate_cage((shape.vertices, shape.faces), overrides=[*CAGE_OVERRIDES[method], *extra_overrides])
            base = {"family": shape.family, "seed": int(shape.seed), "method": method,
                    "cage_faces": int(len(result.cage.faces)), "cage_verified": bool(result.verification.ok),
                    "cage_seconds": round(time.perf_counter() - start, 3)}
            rows.extend(joint_rows(shape, result.cage.vertices, result.cage.faces, angle_deg, base))
        except Exception as exc:  # noqa: BLE001 - recorded with its trace, the batch goes on
            failed[method] = f"{type(exc).__name__}: {exc} | {traceback.format_exc(limit=2).splitlines()[-1]}"
    return rows, failed
