"""The poses behind the bend sliders of ``report.html``: which joints, and the shape at each angle.

A slider bends one joint of the run's skeleton. :func:`bendable_joints`
takes the joints whose skeleton branch has a distal side that moves cage
vertices (:func:`o3dcage.deform.joint_bend.bend_at_joint`, the one distal
rule), one per skeleton node, the largest limbs first: ranked by the surface
area of a (simplified) mesh that the same rule puts on the distal side.
:func:`bend_poses` binds the displayed mesh's vertices to the cage once (mean
value coordinates by default) and deforms them for every joint and angle; the
poses are float32, as the page stores them.
"""
from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass

import numpy as np

from o3dcage.deform.bend import Bend, distal_cage_vertices
from o3dcage.deform.binding import METHODS, bind
from o3dcage.deform.joint_bend import bend_at_joint
from o3dcage.deform.joint_branch import JointBranch, joint_branch
from o3dcage.errors import ConfigError, InvalidMeshError
from o3dcage.geometry.normals import face_areas
from o3dcage.records import CageResult

#: the slider steps, degrees
BEND_ANGLES: tuple[int, ...] = tuple(range(-60, 61, 10))
#: sliders at most
MAX_BEND_JOINTS = 12
#: float32 coordinate bytes all pose frames together may hold; the mesh they show is simplified to fit
#: (base64 makes them 4/3 larger in the page)
POSE_BYTES = 4_500_000
#: the mesh of the pose frames keeps at least this many faces, whatever the budget
MIN_BEND_FACES = 2_000


@dataclass(frozen=True, slots=True)
class BendOptions:
    """What the bend sliders show: up to ``joints`` joints, bound by ``method`` (``mvc`` or
    ``green``), at ``angles`` degrees (0 among them: the rest pose)."""

    joints: int = MAX_BEND_JOINTS
    method: str = "mvc"
    angles: tuple[int, ...] = BEND_ANGLES

    def __post_init__(self) -> None:
        if not 1 <= self.joints <= MAX_BEND_JOINTS:
            raise ConfigError(f"bend sliders: {self.joints} joints asked, 1..{MAX_BEND_JOINTS} allowed")
        if self.method not in METHODS:
            raise ConfigError(f"bend sliders: unknown binding method {self.method!r}")
        if 0 not in self.angles or len(self.angles) < 2 or list(self.angles) != sorted(set(self.angles)):
            raise ConfigError(f"bend sliders: angles {list(self.angles)} must rise, without repeats, through 0 "
                              "(the rest pose) to at least one other")


@dataclass(frozen=True, eq=False, slots=True)
class BendJoint:
    """A joint a slider bends: ``index`` into the run's joints, its skeleton ``branch``, the
    ``bend`` at 0° (its axis and the (c,) bool cage vertices that move) and ``distal_area``,
    the area of the displayed mesh on its distal side (input units²)."""

    index: int
    branch: JointBranch
    bend: Bend
    distal_area: float


@dataclass(frozen=True, eq=False, slots=True)
class Pose:
    """One slider step: joint ``joint`` (an index into :attr:`BendPoses.joints`) bent by ``angle``
    degrees; mesh: (n, 3) float32 displayed mesh vertices; cage: (c, 3) float32 cage vertices."""

    joint: int
    angle: int
    mesh: np.ndarray
    cage: np.ndarray


@dataclass(frozen=True, eq=False, slots=True)
class BendPoses:
    """Every slider's poses: ``poses`` holds each joint at each angle but 0, joint by joint;
    ``method`` the binding's; ``seconds`` of binding and deforming."""

    joints: tuple[BendJoint, ...]
    angles: tuple[int, ...]
    poses: tuple[Pose, ...]
    method: str
    seconds: dict[str, float]


def bend_mesh_faces(cage_points: int, sliders: int, steps: int, most: int) -> int:
    """Faces the mesh of the pose frames may keep so that the frames of ``sliders`` sliders of
    ``steps`` steps fit :data:`POSE_BYTES`, between :data:`MIN_BEND_FACES` and ``most``.

    cage_points: cage vertices + points of its edge strips, redrawn in every frame too; a mesh
    has about half as many vertices as faces.
    """
    frames = sliders * (steps - 1) + 1
    points = POSE_BYTES // (3 * 4 * frames)
    return int(min(most, max(MIN_BEND_FACES, 2 * (points - cage_points))))


def distal_area(vertices: np.ndarray, faces: np.ndarray, branch: JointBranch) -> float:
    """Area of the faces (m, 3) of a mesh (n, 3) whose three vertices the distal rule puts beyond
    ``branch``'s joint."""
    distal = distal_cage_vertices(vertices, faces, branch.center, branch.bone, branch.distal_nodes,
                                  branch.other_nodes)
    inside = distal[np.asarray(faces, dtype=np.int64)].all(axis=1)
    return float(face_areas(vertices, faces)[inside].sum())


def bendable_joints(result: CageResult, vertices: np.ndarray, faces: np.ndarray, most: int) -> tuple[BendJoint, ...]:
    """Up to ``most`` joints of ``result`` to bend, the largest distal part of the mesh (n, 3) /
    (m, 3) first; InvalidMeshError when the run has no skeleton or no joint moves the cage."""
    skeleton, joints = result.skeleton, result.joints
    if skeleton is None or joints is None or not len(joints.centers):
        raise InvalidMeshError(f"method {result.method} found no skeleton joints here: there is nothing to bend")
    cage_v, cage_f = result.cage.vertices, result.cage.faces
    found: list[BendJoint] = []
    nodes: set[int] = set()
    for k, (center, radius) in enumerate(zip(joints.centers, joints.radii)):
        try:
            branch = joint_branch(skeleton, center, float(radius))
        except InvalidMeshError:  # a joint on a leaf node: nothing lies beyond it
            continue
        bend = bend_at_joint(cage_v, cage_f, branch, 0.0)
        if branch.node in nodes or not bend.distal.any():
            continue
        nodes.add(branch.node)
        found.append(BendJoint(index=k, branch=branch, bend=bend, distal_area=distal_area(vertices, faces, branch)))
    if not found:
        raise InvalidMeshError(f"none of the {len(joints.centers)} joints has cage vertices beyond it to bend")
    found.sort(key=lambda j: (-j.distal_area, j.index))
    return tuple(found[:most])


def bend_poses(result: CageResult, vertices: np.ndarray, joints: tuple[BendJoint, ...],
               options: BendOptions) -> BendPoses:
    """The displayed mesh's vertices (n, 3) and the cage of ``result`` at every angle of every one
    of ``joints`` (:func:`bendable_joints`); the mesh is bound to the cage once."""
    cage_v = np.asarray(result.cage.vertices, dtype=np.float64)
    start = time.perf_counter()
    binding = bind(cage_v, result.cage.faces, vertices, options.method)
    bound = time.perf_counter()
    steps = [(j, int(a)) for j in range(len(joints)) for a in options.angles if a != 0]
    cages = np.stack([dataclasses.replace(joints[j].bend, angle_deg=float(a)).apply(cage_v) for j, a in steps])
    meshes = binding.deform_many(cages).astype(np.float32)
    poses = tuple(Pose(joint=j, angle=a, mesh=mesh, cage=cage.astype(np.float32))
                  for (j, a), mesh, cage in zip(steps, meshes, cages))
    seconds = {"bind": bound - start, "deform": time.perf_counter() - bound}
    return BendPoses(joints=joints, angles=tuple(int(a) for a in options.angles), poses=poses,
                     method=binding.method, seconds=seconds)
