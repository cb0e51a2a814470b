"""Joint prediction stage: ``predict_joints`` dispatches on ``joints.method``.

* ``pointnet2`` — the PointNet++ regressor on the medial balls
  (:mod:`o3dcage.joints.pointnet2`, shipped weights in ``weights/``);
* ``radius`` — the paper's radius-change rule along skeleton branches
  (:mod:`o3dcage.joints.radius`), the baseline;
* ``manual`` — ``joints.points`` in the input's own coordinates
  (:mod:`o3dcage.joints.manual`);
* ``none`` — no joints.

``joints.extra`` (input coordinates) adds manual points to any method.  All
joints are then merged (closer than ``joints.merge_distance``) and snapped onto
the skeleton, splitting its edges (:mod:`o3dcage.joints.snap`).
"""
from __future__ import annotations

import numpy as np

from ..config import JointsConfig, JointsMethod
from ..errors import ConfigError
from ..records import Joints, MedialAxis, Shape, Skeleton
from .manual import manual_joints
from .radius import radius_joints
from .snap import snap_to_skeleton

__all__ = ["predict_joints", "raw_joints"]


def raw_joints(
    shape: Shape, skeleton: Skeleton, medial: MedialAxis, cfg: JointsConfig, seed: int = 0
) -> tuple[np.ndarray, np.ndarray, str]:
    """Joints of ``cfg.method`` (plus ``cfg.extra``) before merging and snapping.

    Returns ((j, 3) float64 unit-space centres, (j,) float64 radii (nan =
    unknown), source string).  Raises ConfigError for a bad method or points,
    StageError / WeightsError from the model.
    """
    try:
        method = JointsMethod(getattr(cfg.method, "value", cfg.method))
    except ValueError as exc:
        choices = ", ".join(m.value for m in JointsMethod)
        raise ConfigError(f"joints.method must be one of {choices}, got {cfg.method!r}") from exc
    if method is JointsMethod.none:
        centers, radii = np.zeros((0, 3)), np.zeros(0)
    elif method is JointsMethod.radius:
        centers, radii = radius_joints(skeleton, cfg.radius_change, cfg.radius_window, cfg.radius_end_margin)
    elif method is JointsMethod.manual:
        if not cfg.points:
            raise ConfigError("joints=manual needs joints.points=[[x,y,z],...] (input coordinates)")
        centers, radii = manual_joints(cfg.points, shape.normalization, "joints.points")
    else:
        from .pointnet2 import predict_pointnet2

        pred = predict_pointnet2(medial, cfg, seed=seed)
        centers, radii = pred.centers, pred.radii
    source = method.value
    if cfg.extra:
        extra_c, extra_r = manual_joints(cfg.extra, shape.normalization, "joints.extra")
        centers = np.vstack([centers, extra_c])
        radii = np.concatenate([radii, extra_r])
        if method is not JointsMethod.manual:
            source += "+manual"
    return centers, radii, source


def predict_joints(
    shape: Shape, skeleton: Skeleton, medial: MedialAxis, cfg: JointsConfig, seed: int = 0
) -> tuple[Joints, Skeleton]:
    """Joint spheres of ``shape`` snapped onto ``skeleton``.

    Returns (Joints in unit space, every centre on a node of the returned
    skeleton; the skeleton with edges split at joints).  Deterministic for a
    given input, config and ``seed``.
    """
    if cfg.merge_distance < 0:
        raise ConfigError(f"joints.merge_distance must be >= 0, got {cfg.merge_distance}")
    centers, radii, source = raw_joints(shape, skeleton, medial, cfg, seed)
    snapped = snap_to_skeleton(skeleton, centers, radii, cfg.merge_distance)
    return Joints(centers=snapped.centers, radii=snapped.radii, source=source), snapped.skeleton
