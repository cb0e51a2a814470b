"""Bend sliders for the 3D view of ``report.html``: precomputed poses as plotly frames.

:func:`build_bend_view` picks the joints, builds the view of
:mod:`o3dcage.report.view3d` with its mesh simplified to fit the frames'
budget for that many sliders (:func:`o3dcage.report.bend_poses.
bend_mesh_faces`), computes the poses of
:mod:`o3dcage.report.bend_poses` and adds, per joint, a slider whose steps
animate to a frame. A frame restyles only the moving traces (mesh, cage shell,
cage edges) with the pose's float32 coordinates, and sets every other slider
back to 0°: a slider shows its joint bent alone. The step at 0° of every slider
shows the one rest frame. All of it is plotly's own slider and frame machinery;
the page runs no JavaScript of ours.
"""
from __future__ import annotations

import base64
import dataclasses
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from o3dcage.records import CageResult
from o3dcage.report.bend_poses import (MIN_BEND_FACES, BendOptions, BendPoses, bend_mesh_faces, bend_poses,
                                      bendable_joints)
from o3dcage.report.polylines import strips_xyz
from o3dcage.report.view3d import (VIEW3D_FACES, VIEW3D_HEIGHT, VIEW3D_TOP_MARGIN, View3d, build_view3d,
                                   cage_edge_strips, displayed_mesh)

#: the name of the frame of the rest pose
REST_FRAME = "rest"
#: sliders side by side below the plot
SLIDER_COLUMNS = 2
#: CSS pixels per row of sliders (current value above the rail, angle labels below)
SLIDER_ROW_PX = 78


@dataclass(frozen=True, eq=False, slots=True)
class BendView:
    """A 3D view with bend sliders: the ``view`` (its figure holds the sliders, its frames the poses)
    and the ``poses`` behind them."""

    view: View3d
    poses: BendPoses


def frame_name(joint_index: int, angle: int) -> str:
    """``joint3+30``: the frame of the run's joint 3 bent by +30°; 0° is :data:`REST_FRAME`."""
    return REST_FRAME if angle == 0 else f"joint{joint_index}{angle:+d}"


def angle_label(angle: int) -> str:
    return f"{angle:+d}°" if angle else "0°"


def typed_array(values: np.ndarray) -> dict[str, str]:
    """(k,) values as a plotly.js typed-array spec: float32, base64 (NaN stays NaN: a line's gap)."""
    raw = np.ascontiguousarray(values, dtype=np.float32).tobytes()
    return {"dtype": "f4", "bdata": base64.b64encode(raw).decode("ascii")}


def _coordinates(kind: str, points: np.ndarray) -> dict[str, Any]:
    p = np.asarray(points, dtype=np.float32)
    return {"type": kind, "x": typed_array(p[:, 0]), "y": typed_array(p[:, 1]), "z": typed_array(p[:, 2])}


def pose_frame(name: str, mesh: np.ndarray, cage: np.ndarray, strips: np.ndarray, view: View3d,
               sliders: list[dict[str, Any]]) -> dict[str, Any]:
    """A plotly frame: the moving traces of ``view`` at mesh (n, 3) / cage (c, 3) positions, the
    cage edges along ``strips`` (q,), and the slider states ``sliders`` (layout updates)."""
    moving = view.moving
    return {"name": name, "traces": [moving.mesh, moving.cage_shell, moving.cage_edges],
            "data": [_coordinates("mesh3d", mesh), _coordinates("mesh3d", cage),
                     _coordinates("scatter3d", strips_xyz(cage, strips))],
            "layout": {"sliders": sliders}}


def pose_frames(view: View3d, result: CageResult, poses: BendPoses) -> list[dict[str, Any]]:
    """The rest frame (every slider at 0°) and one frame per pose (the other sliders at 0°)."""
    strips = cage_edge_strips(result.cage.faces)
    rest = poses.angles.index(0)
    count = len(poses.joints)
    at_rest = [{"active": rest} for _ in range(count)]
    frames = [pose_frame(REST_FRAME, view.mesh.vertices, result.cage.vertices, strips, view, at_rest)]
    for pose in poses.poses:
        others = [{} if s == pose.joint else {"active": rest} for s in range(count)]
        name = frame_name(poses.joints[pose.joint].index, pose.angle)
        frames.append(pose_frame(name, pose.mesh, pose.cage, strips, view, others))
    return frames


def slider_rows(count: int) -> int:
    return math.ceil(count / SLIDER_COLUMNS)


def bend_sliders(poses: BendPoses, plot_height_px: float) -> list[dict[str, Any]]:
    """One slider per joint, in rows of :data:`SLIDER_COLUMNS` below a plot area ``plot_height_px`` high."""
    animate = {"mode": "immediate", "frame": {"duration": 0, "redraw": True}, "transition": {"duration": 0}}
    sliders = []
    for s, joint in enumerate(poses.joints):
        row, column = divmod(s, SLIDER_COLUMNS)
        steps = [{"method": "animate", "label": angle_label(a), "value": str(a),
                  "args": [[frame_name(joint.index, a)], animate]} for a in poses.angles]
        sliders.append({
            "active": poses.angles.index(0), "steps": steps, "name": f"joint {joint.index}",
            "x": column / SLIDER_COLUMNS + 0.01, "len": 1.0 / SLIDER_COLUMNS - 0.03, "xanchor": "left",
            "y": -(row * SLIDER_ROW_PX + 6) / plot_height_px, "yanchor": "top", "pad": {"t": 0, "b": 0},
            "currentvalue": {"prefix": f"bend joint {joint.index}: ", "font": {"size": 12}},
            "font": {"size": 10}, "transition": {"duration": 0},
        })
    return sliders


def build_bend_view(result: CageResult, options: BendOptions) -> BendView:
    """The 3D view of ``result`` with a bend slider per joint :func:`bendable_joints` picks (ranked on
    the mesh simplified to :data:`MIN_BEND_FACES`); the view's mesh fits the frames' budget."""
    mesh_v, mesh_f = result.shape.input_vertices(), result.shape.faces
    coarse = displayed_mesh(mesh_v, mesh_f, MIN_BEND_FACES)
    joints = bendable_joints(result, coarse.vertices, coarse.faces, options.joints)
    cage_points = len(result.cage.vertices) + len(cage_edge_strips(result.cage.faces))
    faces = bend_mesh_faces(cage_points, len(joints), len(options.angles), most=VIEW3D_FACES)
    view = build_view3d(result, max_faces=faces)
    poses = bend_poses(result, view.mesh.vertices, joints, options)
    rows = slider_rows(len(poses.joints))
    plot_height = VIEW3D_HEIGHT - VIEW3D_TOP_MARGIN
    view.figure.update_layout(height=VIEW3D_HEIGHT + rows * SLIDER_ROW_PX,
                              margin={"b": rows * SLIDER_ROW_PX}, sliders=bend_sliders(poses, plot_height))
    return BendView(view=dataclasses.replace(view, frames=tuple(pose_frames(view, result, poses))), poses=poses)


def bend_note(bend: BendView) -> str:
    """Sentences for the page: what the sliders do and how the poses were made."""
    poses, mesh = bend.poses, bend.view.mesh
    shown = (f"the mesh is shown simplified to {len(mesh.faces)} of its {mesh.input_faces} faces so that the "
             f"{len(poses.poses) + 1} poses keep the page small"
             if mesh.simplified else f"the mesh is shown with all its {len(mesh.faces)} faces")
    return (f"Each slider bends one joint (the largest limbs first; the other joints go back to rest) from "
            f"{angle_label(poses.angles[0])} to {angle_label(poses.angles[-1])}: the cage vertices beyond the "
            f"joint turn about it, and the mesh follows through its {poses.method.upper()} coordinates to the "
            f"cage; the skeleton, joints and sections stay at rest. The poses are computed when the page is "
            f"written; {shown}.")
